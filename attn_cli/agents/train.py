"""The training loop: Deep ADFQ (ATTN), DQN and Double DQN on the target-tracking environment.

The loop reads top to bottom like CleanRL's DQN: act, step, store, learn, copy the target
network, log, validate, checkpoint. What is specific to an algorithm is its loss
(:mod:`attn_cli.agents.losses`) and how it acts in training:

- Deep ADFQ acts by Thompson sampling on the online network, one independent draw per action
  (``agent.thompson=shared`` reproduces the single draw for all actions of coco66/ADFQ
  `deep_adfq/build_graph.py`); DQN and Double DQN act epsilon-greedily;
- ``agent.gradient_steps`` gradient steps every ``agent.train_freq`` env steps (1 and 1), or
  with ``agent.replay_ratio`` = r as many that gradient steps / env steps stays at r;
- hard target copies every ``agent.target_update_freq`` steps (500; < 1: a Polyak rate);
- with ``agent.reward_centering`` = beta > 0, every algorithm learns on r - r_bar (Naik et
  al., "Reward Centering", RLC 2024): r_bar the running mean of the rewards (r_bar += beta
  (r - r_bar) each step, ``simple``) or moved by the mean TD error of each batch (r_bar +=
  beta mean delta, ``value``, their off-policy variant);
- with ``agent.reward_norm``, every algorithm learns on rewards divided by the running SD of
  the discounted return (:mod:`reward_norm`): the statistics follow every step taken, the
  replay keeps the raw rewards and each batch is scaled when it is sampled (SB3's off-policy
  learners under ``VecNormalize``). The logs and the validation keep the paper's reward.

Replay lives in :mod:`replay`, logs in :mod:`logs`, validation in :mod:`validation` (through
the evaluation code), the ``attn train`` job (folders, resume) in :mod:`run`, the loop on N
envs stepped together (``num_envs``) in :mod:`vector_trainer`. Every
``checkpoint_every`` steps (at an episode boundary) the whole training state goes to
``checkpoint.pt``: networks, optimizer, replay buffer, RNG states, logs' position. Ctrl-C
finishes the current episode, saves and exits (a second Ctrl-C saves at once).
"""

from __future__ import annotations

import copy
import math
import signal
import time
from collections import deque
from collections.abc import Callable, Mapping
from fractions import Fraction
from pathlib import Path
from typing import Any

import numpy as np
import torch

from attn_cli.agents import checkpoint as C
from attn_cli.agents import demonstrations
from attn_cli.agents.augment import Mirror
from attn_cli.agents.config import AgentConfig, RunConfig, check_together
from attn_cli.agents.envs import EpisodeStarts
from attn_cli.agents.learner import Learner, linear_schedule
from attn_cli.agents.logs import TrainingLogs, mean_of
from attn_cli.agents.losses import DEMO_LOSSES, LOSSES, Batch, clip_grad_per_tensor, rho_bounds
from attn_cli.agents.network import CollisionInput, QNetwork, obs_tensors
from attn_cli.agents.replay import NStepWindow, ReplayBuffer
from attn_cli.agents.reward_norm import ReturnNormalizer
from attn_cli.policies.base import Policy
from attn_cli.policies.learned import greedy_action

# ---------------------------------------------------------------------------- small pieces


# ----------------------------------------------------------------------------- the trainer


class Trainer(Learner):
    """One training run of one agent on one environment.

    Args:
        agent: the agent's hyperparameters.
        run: the run's settings (steps, evaluation, checkpoints).
        env: a Gymnasium env with ``Dict(maps, features)`` observations and ``Discrete``
            actions; it is reset with ``run.seed`` once and then without a seed.
        out_dir: where logs and checkpoints go.
        evaluator: ``evaluator(policy) -> (rows, score)`` run every ``run.eval_every`` steps
            (rows: one dict per task; score: higher is better, selects ``best.pt``).
        config: the full run configuration, stored in every checkpoint.
    """

    def __init__(
        self,
        agent: AgentConfig,
        run: RunConfig,
        env,
        out_dir: str | Path,
        evaluator: Callable[[Policy], tuple[list[dict], float]] | None = None,
        config: Mapping[str, Any] | None = None,
    ) -> None:
        self.agent, self.run = agent, run
        self.out_dir = Path(out_dir)
        self.out_dir.mkdir(parents=True, exist_ok=True)
        self.evaluator = evaluator
        self.config = dict(config or {})
        check_together(agent, run)
        self.num_envs = 1
        self.map_shape, self.num_features, self.num_actions = self._bind_env(env)
        torch.set_num_threads(run.threads)
        torch.manual_seed(run.seed)
        self.rng = np.random.default_rng([run.seed, 0x41545454])
        # An optional teacher acts in a share of the episodes (RunConfig.teacher).
        self.teacher: Policy | None = None
        self.teacher_acts = False
        if run.uses_teacher:
            from attn_cli.policies.registry import make_policy

            self.teacher = make_policy({"name": run.teacher, **run.teacher_options})
        # Shares of the episodes that start as an evaluation task's (RunConfig.episode_mix).
        self.starts = EpisodeStarts(run.episode_mix, run.frozen_fraction)
        # The return's scale (agent.reward_norm): statistics of every step taken, applied to
        # the replay's rewards as they are sampled.
        self.return_norm = (
            ReturnNormalizer(self.num_envs, agent.gamma, agent.reward_norm_clip)
            if agent.reward_norm
            else None
        )
        # gradient steps per env step, exact (agent.replay_ratio; None: train_freq)
        self.replay_ratio = (
            None if agent.replay_ratio is None else Fraction(str(agent.replay_ratio))
        )
        self.online = QNetwork.for_agent(agent, self.map_shape, self.num_features, self.num_actions)
        self.mirror = (
            Mirror(self.num_features, self.num_actions, agent.mirror) if agent.mirror > 0 else None
        )
        self._bits = torch.arange(self.num_actions)  # to unpack the replay's blocked masks
        self.target = copy.deepcopy(self.online)
        for p in self.target.parameters():
            p.requires_grad_(False)
        self.optimizer = torch.optim.Adam(self.online.parameters(), lr=agent.lr, eps=1e-8)
        self.buffer = ReplayBuffer(  # the demonstrations (and DAgger rounds) come on top
            agent.buffer_size + run.permanent_steps,
            self.map_shape,
            self.num_features,
            prioritized=agent.prioritized,
            alpha=agent.per_alpha,
            eps=agent.per_eps,
            reserved=run.permanent_steps,
        )
        # rho = -log sigma is clipped to [-log sd_max, -log sd_min] wherever sigma is used.
        self.rho_lo, self.rho_hi = rho_bounds(agent)
        # n-step transitions wait here until they span n steps or the episode ends.
        self._pending = NStepWindow(agent.n_step, agent.gamma)
        self.step = 0
        self.episode = 0
        self.best_score = -math.inf
        self.best_online = -math.inf  # the reference's rule: best mean of 100 online returns
        self.recent_returns: deque[float] = deque(maxlen=100)
        self.reward_mean = 0.0  # r_bar of reward centering (stays 0 when it is off)
        self.wall_before = 0.0  # training wall time of earlier sessions (resumed runs)
        self._interrupts = 0
        # the demonstration phase's progress, in checkpoints written during it (step 0)
        self.pretraining: dict[str, Any] | None = None

    def _bind_env(self, env) -> tuple[tuple[int, ...], int, int]:
        """Take the training env; returns the map shape, the number of features the network
        sees and the number of actions."""
        a = self.agent
        if self.run.num_envs not in (None, 1):
            raise ValueError(
                f"num_envs={self.run.num_envs}: Trainer steps one env "
                "(vector_trainer.VectorTrainer steps more)"
            )
        # The network sees whether the last move collided (agent.collision_input).
        self.env = CollisionInput(env) if a.collision_input else env
        if a.collision_margin > 0 and not hasattr(env.unwrapped, "blocked_actions"):
            raise ValueError(
                f"agent.collision_margin={a.collision_margin}: the environment "
                f"{type(env.unwrapped).__name__} cannot tell which actions collide "
                "(blocked_actions); use 0"
            )
        space = self.env.observation_space
        return tuple(space["maps"].shape), int(space["features"].shape[0]), int(env.action_space.n)

    @property
    def network(self) -> QNetwork:
        return self.online

    def learning_started(self) -> bool:
        return self.step > self.agent.learning_starts

    # -- acting ------------------------------------------------------------------------

    def epsilon(self, t: int) -> float:
        a = self.agent
        return linear_schedule(a.eps_start, a.eps_end, a.eps_fraction * self.run.total_steps, t)

    @torch.no_grad()
    def act(self, obs: Mapping[str, np.ndarray], t: int) -> int:
        """The training action: Thompson sampling (ADFQ) or epsilon-greedy (DQN)."""
        return int(self.choose(self.online(*obs_tensors(obs)).numpy(), t)[0])

    def choose(self, out: np.ndarray, t: int) -> np.ndarray:
        """The training actions for a batch of network outputs (B, A or 2A) at step ``t``,
        row by row with the generator's draws in the order of one row's (so one env draws as
        it always has)."""
        out = np.asarray(out, dtype=np.float64)
        A, rng, bayesian = self.num_actions, self.rng, self.agent.bayesian
        eps = 0.0 if bayesian else self.epsilon(t)
        actions = np.empty(len(out), dtype=np.int64)
        for i, row in enumerate(out):
            if bayesian:
                mu = row[:A]
                sd = np.exp(-np.clip(row[A:], self.rho_lo, self.rho_hi))
                if self.agent.thompson == "independent":
                    z = rng.standard_normal(A)
                else:
                    z = np.full(A, rng.standard_normal())
                actions[i] = greedy_action(mu + z * sd, rng)
            elif rng.random() < eps:
                actions[i] = rng.integers(A)
            else:
                actions[i] = greedy_action(row[:A], rng)
        return actions

    def store(
        self,
        obs,
        action: int,
        reward: float,
        next_obs,
        terminated: bool,
        end: bool,
        label: int | None = None,
        blocked: int = 0,
    ) -> None:
        """Add one step to the replay as n-step transitions (n = ``agent.n_step``); ``label``:
        the teacher's advice at ``obs`` where the learner acted (``run.teacher_labels``);
        ``blocked``: the bit mask of the actions that would collide from ``obs``. The steps
        wait in ``_pending`` until they make n-step transitions (:class:`NStepWindow`).
        """
        if self.return_norm is not None:
            self.return_norm.update([reward], [end])
        self._pending.push(
            self.buffer,
            obs,
            action,
            reward,
            next_obs,
            terminated,
            end,
            self.teacher_acts,
            label,
            blocked,
        )

    def _blocked(self) -> int:
        """The bit mask of the actions that would collide now (0 unless
        ``agent.collision_margin`` needs it)."""
        if self.agent.collision_margin <= 0:
            return 0
        actions = np.flatnonzero(self.env.unwrapped.blocked_actions()).astype(np.int64)
        return int(np.sum(np.int64(1) << actions))

    # -- learning ------------------------------------------------------------------------

    def learn(self, t: int, td: bool = True) -> dict[str, float]:
        """One gradient step on a replay batch; returns the loss and Q statistics. ``td``
        false: the demonstration loss alone, priorities unchanged (supervised pre-training)."""
        a = self.agent
        beta = linear_schedule(a.per_beta0, 1.0, self.run.total_steps, t)
        sample = self.buffer.sample(a.batch_size, self.rng, beta=beta)
        batch = Batch.from_replay(sample, a.gamma)
        labels = torch.from_numpy(sample["labels"])
        blocked = None  # the actions that would collide, as a (B, A) mask, where needed
        if a.collision_margin > 0:
            blocked = (torch.from_numpy(sample["blocked"]).unsqueeze(1) >> self._bits) & 1 == 1
        if self.mirror is not None:  # the same rows of s and s' (and their actions) reflected
            flip = self.mirror.draw(len(labels), self.rng)
            batch.maps, batch.features, batch.actions = self.mirror(
                batch.maps, batch.features, batch.actions, flip
            )
            batch.next_maps, batch.next_features, labels = self.mirror(
                batch.next_maps, batch.next_features, labels, flip
            )
            if blocked is not None:
                blocked = self.mirror.action_sets(blocked, flip)
        if self.return_norm is not None:  # an n-step reward sums n: the clip is sum_k gamma^k
            n = sample["horizons"].astype(np.float64)
            bound = n if a.gamma == 1 else (1.0 - batch.discounts) / (1.0 - a.gamma)
            batch.rewards = self.return_norm.normalize(batch.rewards, bound).astype(np.float32)
        if a.reward_centering > 0:  # an n-step reward holds sum_k gamma^k r_bar of the offset
            offset = self.reward_mean * (1.0 - batch.discounts) / (1.0 - a.gamma)
            batch.rewards = (batch.rewards - offset).astype(np.float32)
        out = self.online(batch.maps, batch.features)
        if td:
            per_sample, td_error, stats = LOSSES[a.algo](self.online, self.target, batch, a, out)
            delta = stats.pop("delta")
        else:
            per_sample, stats = torch.zeros(len(batch.actions)), {}
        if td and a.reward_centering > 0 and a.reward_centering_mode == "value":
            # r_bar moves with the mean TD error per step (an n-step error holds
            # (1 - gamma^n) / (1 - gamma) steps' worth of r_bar)
            per_step = delta * (1.0 - a.gamma) / (1.0 - batch.discounts)
            self.reward_mean += a.reward_centering * float(per_step.mean())
        if a.demo_margin > 0:  # DQfD's large-margin loss where a teacher gave its action
            has = labels >= 0
            demo_loss = DEMO_LOSSES[a.demo_loss]
            # agent.collision_margin: actions that would collide trail the teacher's by more
            margin = a.demo_margin
            if blocked is not None:
                margin = margin + a.collision_margin * blocked.float()
            demo = demo_loss(out[:, : self.num_actions], labels.clamp(min=0), margin)
            per_sample = per_sample + a.demo_weight * has.float() * demo
        loss = (torch.from_numpy(sample["weights"]) * per_sample).mean()
        self.optimizer.zero_grad(set_to_none=True)
        loss.backward()
        if a.grad_clip is not None:
            clip_grad_per_tensor(self.online.parameters(), a.grad_clip)
        self.optimizer.step()
        if self.buffer.prioritized and td:
            self.buffer.update_priorities(sample["indices"], td_error.numpy())
        stats["loss"] = float(per_sample.detach().mean())
        return stats

    def gradient_steps_at(self, t: int) -> int:
        """The gradient steps after env step ``t`` (0-based, all envs counted): none up to
        ``learning_starts``; then ``gradient_steps`` every ``train_freq``-th step, or with
        ``replay_ratio`` = r floor(r k) - floor(r (k - 1)) at the k-th step past it, so that
        they total floor(r k) exactly (r as a fraction: no rounding accumulates)."""
        a = self.agent
        k = t - a.learning_starts
        if k <= 0:
            return 0
        r = self.replay_ratio
        if r is None:
            return a.gradient_steps if t % a.train_freq == 0 else 0
        return math.floor(r * k) - math.floor(r * (k - 1))

    def learn_at(self, t: int, stats: list[dict[str, float]]) -> None:
        """What follows env step ``t``: its gradient steps (their statistics to ``stats``)
        and the target network's update when one is due."""
        for _ in range(self.gradient_steps_at(t)):
            stats.append(self.learn(t))
        if t > self.agent.learning_starts and self.target_due(t + 1):
            self.update_target()

    def target_due(self, updates: int) -> bool:
        """Whether the target network is updated after this many updates: each time with a
        Polyak rate, else every ``agent.target_update_freq``-th."""
        f = self.agent.target_update_freq
        return f < 1 or updates % int(f) == 0

    def update_target(self) -> None:
        f = self.agent.target_update_freq
        if f >= 1:
            self.target.load_state_dict(self.online.state_dict())
        else:  # Polyak averaging
            with torch.no_grad():
                for pt, po in zip(self.target.parameters(), self.online.parameters(), strict=False):
                    pt.mul_(1.0 - f).add_(po, alpha=f)

    # -- the loop ------------------------------------------------------------------------

    def train(self) -> dict[str, Any]:
        """Train until ``run.total_steps``; returns the run's summary."""
        a, run = self.agent, self.run
        logs = TrainingLogs(self.out_dir, run.tensorboard, self.step)
        old_handler = signal.signal(signal.SIGINT, self._on_sigint)
        try:
            start = self._start(logs)
        except KeyboardInterrupt:  # a second Ctrl-C before the loop: the last part saved stands
            start = None
        except BaseException:
            signal.signal(signal.SIGINT, old_handler)
            logs.close()
            raise
        if start is None:
            signal.signal(signal.SIGINT, old_handler)
            logs.close()
            done = (self.pretraining or {}).get("done", 0)
            print(
                f"\ninterrupted before the training loop, {done} part(s) of the pre-training "
                "done: "
                + (
                    f"continue with `attn train resume={self.out_dir}`"
                    if (self.out_dir / "checkpoint.pt").is_file()
                    else "nothing was saved"
                )
            )
            return {"status": "interrupted", "step": self.step, "wall_s": self.wall_before}
        obs, info = start
        bar = self._progress_bar()  # after the step-0 validation: its rate counts training
        t_session = time.perf_counter()
        step_session = self.step
        ep_ret, ep_len, ep_stats, ep_logdet = 0.0, 0, [], []
        status = "finished"
        try:
            for t in range(self.step, run.total_steps):
                label = None
                if self.teacher_acts:
                    action = int(self.teacher.act(obs, info))
                else:
                    action = self.act(obs, t)
                    if run.teacher_labels:  # DAgger's advice on the learner's own states
                        label = self._label(obs, info)
                blocked = self._blocked()
                next_obs, reward, terminated, truncated, info = self.env.step(action)
                # Time limits are not terminal: the return goes on beyond them.
                end = terminated or truncated
                self.store(
                    obs, action, reward, next_obs, terminated, end, label=label, blocked=blocked
                )
                obs = next_obs
                if a.reward_centering > 0 and a.reward_centering_mode == "simple":
                    self.reward_mean += a.reward_centering * (float(reward) - self.reward_mean)
                ep_ret += float(reward)
                ep_len += 1
                ep_logdet.append(float(info.get("mean_nlogdetcov", math.nan)))

                self.learn_at(t, ep_stats)
                self.step = t + 1

                if terminated or truncated:
                    self.episode += 1
                    self.recent_returns.append(ep_ret)
                    self._select_online()
                    elapsed = time.perf_counter() - t_session
                    sps = (self.step - step_session) / max(elapsed, 1e-9)
                    row = {
                        "step": self.step,
                        "episode": self.episode,
                        "return": ep_ret,
                        "length": ep_len,
                        "collisions": int(info.get("num_collisions", 0)),
                        "mean_nlogdetcov": float(np.mean(ep_logdet)),
                        "loss": mean_of(ep_stats, "loss"),
                        "q_mean": mean_of(ep_stats, "q_mean"),
                        "sigma_mean": mean_of(ep_stats, "sigma_mean"),
                        "epsilon": 0.0 if a.bayesian else self.epsilon(t),
                        "sps": sps,
                        "wall_s": self.wall_before + elapsed,
                    }
                    logs.progress(row)
                    if bar is not None:
                        bar.set_postfix(
                            sps=f"{sps:.0f}",
                            ret=f"{np.mean(list(self.recent_returns)[-10:]):.1f}",
                            refresh=False,
                        )
                    ep_ret, ep_len, ep_stats, ep_logdet = 0.0, 0, [], []

                if (
                    self.evaluator is not None
                    and run.eval_episodes > 0
                    and (self.step % run.eval_every == 0)
                ):
                    self._evaluate(logs)

                if terminated or truncated:
                    last = self.step == run.total_steps
                    stop = run.stop_at is not None and self.step >= run.stop_at and not last
                    if self._interrupts or stop or last or self.step % run.checkpoint_every == 0:
                        self.save_state(time.perf_counter() - t_session)
                    if self._interrupts or stop:
                        status = "interrupted" if self._interrupts else "stopped"
                        if bar is not None:
                            bar.update(1)  # the bar shows the saved step
                        break
                    obs, info = self._reset()
                if bar is not None:
                    bar.update(1)
        except KeyboardInterrupt:  # a second Ctrl-C: save now, mid-episode
            self.save_state(time.perf_counter() - t_session, mid_episode=True)
            status = "interrupted"
        finally:
            signal.signal(signal.SIGINT, old_handler)
            if bar is not None:
                bar.close()
            logs.close()
        return self._end_session(status, t_session)

    def _start(self, logs: TrainingLogs):
        """This session's first episode: at step 0 after the demonstration phase (if any) and
        the step-0 validation; None if Ctrl-C stopped the demonstration phase."""
        run = self.run
        if self.step > 0:
            return self._reset()
        if run.demo_steps > 0:
            start = demonstrations.run(self)
            if start is None:
                return None
        else:
            start = self._reset(seed=run.seed)
        self._validate_at_start(logs)
        return start

    def _label(self, obs, info) -> int:
        """The teacher's label at a state the learner reached (``run.teacher_memory``)."""
        if self.run.teacher_memory:
            return int(self.teacher.act(obs, info))
        return int(self.teacher.advise(obs, info))

    def _on_sigint(self, signum, frame) -> None:
        self._interrupts += 1
        pre = self.pretraining
        if self._interrupts == 1 and pre is not None and pre["done"] < demonstrations.parts(self):
            print(
                "\nCtrl-C: finishing this part of the pre-training, then saving (Ctrl-C again: "
                "stop now, from the last part saved)"
            )
        elif self._interrupts == 1:
            print("\nCtrl-C: finishing this episode, then saving (Ctrl-C again: save now)")
        else:
            raise KeyboardInterrupt

    def _reset(self, seed: int | None = None):
        """Start a training episode: its reset options, and whether the teacher acts in it
        (with probability ``run.teacher_fraction``; no draw without a teacher)."""
        obs, info = self.env.reset(seed=seed, options=self._episode_options())
        if self.teacher is not None:
            self.teacher_acts = bool(self.rng.random() < self.run.teacher_fraction)
            self.teacher.reset(self.env.unwrapped, int(self.rng.integers(2**31)))
        return obs, info

    def _episode_options(self) -> dict[str, Any] | None:
        """This training episode's reset options: with ``run.episode_mix``, the start of an
        evaluation task with each task's share; otherwise, with ``run.frozen_fraction`` = p,
        targets that stand still until first observed with probability p (the reference's
        environment did so in every episode from 2020-02-27 to 2020-05-18). One draw of the
        trainer's generator (none without a mix or a fraction): :class:`EpisodeStarts`."""
        return self.starts.draw(self.rng)

    # -- files ---------------------------------------------------------------------------

    def save_state(self, session_wall: float, mid_episode: bool = False) -> Path:
        """Everything a resumed run needs, in one atomically written file."""
        state = self._model_entries(self.best_score)
        state.update(
            {
                "format": C.TRAIN_FORMAT,
                "target_state_dict": self.target.state_dict(),
                "optimizer": self.optimizer.state_dict(),
                "replay": {
                    k: torch.from_numpy(np.ascontiguousarray(v))
                    for k, v in self.buffer.state_dict().items()
                },
                "rng": C.rng_state(self.rng),
                "torch_rng": torch.get_rng_state(),
                **self._env_state(),
                "episode": self.episode,
                "best_score": self.best_score,
                "best_online": self.best_online,
                "recent_returns": list(self.recent_returns),
                "reward_mean": self.reward_mean,
                "return_norm": None if self.return_norm is None else self.return_norm.state_dict(),
                "wall_s": self.wall_before + session_wall,
                "mid_episode": mid_episode,
            }
        )
        if self.pretraining is not None:  # written in the demonstration phase, and after it
            losses = torch.tensor(self.pretraining["losses"], dtype=torch.float64)
            state["pretraining"] = dict(self.pretraining, losses=losses)
        return C.save(self.out_dir / "checkpoint.pt", state)

    def load_state(self, ckpt: Mapping[str, Any]) -> None:
        """Restore a ``checkpoint.pt`` (already checked to match this run's config)."""
        C.check_spaces(ckpt, self.map_shape, self._env_features(), self.num_actions)
        try:
            self.online.load_state_dict(ckpt["state_dict"])
            self.target.load_state_dict(ckpt["target_state_dict"])
            self.optimizer.load_state_dict(ckpt["optimizer"])
        except (RuntimeError, ValueError, KeyError) as e:
            raise ValueError(
                f"checkpoint {ckpt.get('path')!r} does not fit this run: {str(e).splitlines()[0]}"
            ) from None
        self.buffer.load_state_dict({k: v.numpy() for k, v in ckpt["replay"].items()})
        C.set_rng_state(self.rng, ckpt["rng"])
        torch.set_rng_state(ckpt["torch_rng"])
        self._load_env_state(ckpt)
        self.step = int(ckpt["step"])
        self.episode = int(ckpt["episode"])
        self.best_score = float(ckpt["best_score"])
        self.best_online = float(ckpt.get("best_online", -math.inf))
        self.recent_returns = deque(ckpt["recent_returns"], maxlen=100)
        self.reward_mean = float(ckpt.get("reward_mean", 0.0))
        if self.return_norm is not None:
            self.return_norm.load_state_dict(ckpt["return_norm"])
        self.wall_before = float(ckpt["wall_s"])
        if "pretraining" in ckpt:
            pre = dict(ckpt["pretraining"])
            self.pretraining = dict(pre, losses=pre["losses"].tolist())

    # the env's part of a checkpoint (VectorTrainer: every env's)

    def _env_features(self) -> int:
        """The features of the env's observations (without agent.collision_input's flag)."""
        return int(self.env.unwrapped.observation_space["features"].shape[0])

    def _env_state(self) -> dict[str, Any]:
        return {"env_rng": C.rng_state(self.env.unwrapped.np_random)}

    def _load_env_state(self, ckpt: Mapping[str, Any]) -> None:
        C.set_rng_state(self.env.unwrapped.np_random, ckpt["env_rng"])
