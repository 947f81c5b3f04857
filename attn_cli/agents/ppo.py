"""PPO on the ATTN network: ``attn train agent=ppo num_envs=N``.

Proximal Policy Optimization (Schulman et al. 2017) as CleanRL's ``ppo.py`` writes it, on N
simulators stepped together (:mod:`envs`). The network is the ATTN network as a shared torso
with two linear heads, the policy's 12 logits and the state value (``QNetwork(critic=True)``).
Each update:

1. a rollout of ``agent.num_steps`` steps of every env, actions sampled from the policy; a
   time limit is not an end of the task: a truncated step's reward gets gamma V(final obs)
   (SB3's bootstrap; here every episode ends by truncation);
2. GAE (:func:`rollout.gae`, ``gamma``, ``gae_lambda``);
3. ``update_epochs`` passes over the rollout in ``num_minibatches`` shuffled minibatches: the
   clipped surrogate (``clip_coef``) on advantages normalized per minibatch (``norm_adv``),
   the value loss (clipped around the rollout's values with ``clip_vloss``), an entropy bonus
   (``ent_coef``), one global gradient norm clip (``max_grad_norm``), Adam with the learning
   rate annealed linearly to 0 over ``total_steps`` (``anneal_lr``); optionally stopped past
   ``target_kl``.

With ``agent.lstm`` the network has an LSTM core (``ppo_atari_lstm.py``'s semantics): each env's
core state is carried through the rollout and zeroed at each episode's start, and the rollout
keeps the state of every step. The rollout is cut into sequences of ``agent.lstm_seq_len``
steps (default: the whole rollout, as CleanRL's); each minibatch is whole sequences, run
through the core again from the state each began with (R2D2's "stored state"; with the whole
rollout, CleanRL's).

With ``agent.reward_norm`` the rewards are divided by the running SD of the discounted return
as they are collected (:mod:`reward_norm`, SB3's ``VecNormalize``); the logs and the
validation keep the paper's reward. ``agent.count_bonus``, ``agent.collision_shaping`` and
``agent.geodesic_shaping`` add training-only terms before that scaling (:mod:`shaping`).
Validation, model selection and the model files are the value learners' (:mod:`learner`):
an evaluated PPO model acts epsilon-greedily on its logits (``agent.test_eps``, 0.05), as a
value learner does on its Q.

Every draw comes from a seeded generator: the episode starts and the minibatch order from the
trainer's, the actions from a torch generator on the CPU (so they do not depend on the
device), each env from its own. A checkpoint is written after an update at which every env is
between episodes (with ``num_steps`` a multiple of the episode length, after every update),
so that ``resume`` continues bit for bit. Ctrl-C goes on to such an update, saves and exits (a
second Ctrl-C saves at once; a resume from there is not exact).
"""

from __future__ import annotations

import math
import signal
import time
from collections import deque
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from attn_cli.agents import checkpoint as C
from attn_cli.agents import envs as E
from attn_cli.agents.config import RunConfig, resolve_device
from attn_cli.agents.learner import Learner, linear_schedule
from attn_cli.agents.logs import TrainingLogs
from attn_cli.agents.network import QNetwork, feature_scale, with_collision_flags
from attn_cli.agents.ppo_config import PPOConfig, check_ppo
from attn_cli.agents.reward_norm import ReturnNormalizer
from attn_cli.agents.rollout import Rollout, gae
from attn_cli.agents.shaping import Shaping
from attn_cli.policies.base import Policy


def actor_critic(agent: PPOConfig, map_shape, num_features: int, num_actions: int) -> QNetwork:
    """The ATTN network with a policy head and a value head; CleanRL's orthogonal
    initialisation with ``agent.ortho_init``."""
    flag = int(agent.collision_input)  # ``num_features`` counts the env's features only
    divisor = None
    if agent.normalize_features:  # the collision flag is 0 or 1 already
        divisor = [*feature_scale((num_features - 2) // 6), *[1.0] * flag]
    net = QNetwork(
        map_shape,
        num_features + flag,
        num_actions,
        bayesian=False,
        hiddens=agent.hiddens,
        feature_divisor=divisor,
        critic=True,
        layer_norm=agent.layer_norm,
        collision_input=agent.collision_input,
        lstm=agent.lstm,
    )
    if agent.ortho_init:
        for mod, gain in [
            *((m, math.sqrt(2)) for m in (net.conv1, net.conv2, *net.mlp)),
            (net.head, 0.01),
            (net.critic, 1.0),
        ]:
            if isinstance(mod, nn.Conv2d | nn.Linear):
                nn.init.orthogonal_(mod.weight, gain)
                nn.init.zeros_(mod.bias)
        if net.core is not None:  # CleanRL's ppo_atari_lstm: orthogonal weights, zero biases
            for name, param in net.core.named_parameters():
                (nn.init.zeros_ if "bias" in name else nn.init.orthogonal_)(param)
    return net


def explained_variance(pred: torch.Tensor, target: torch.Tensor) -> float:
    """1 - Var[target - pred] / Var[target] (NaN where the target does not vary)."""
    var = float(target.var())
    return math.nan if var == 0 else 1.0 - float((target - pred).var()) / var


class PPO(Learner):
    """One PPO training run.

    Args:
        agent: PPO's hyperparameters.
        run: the run's settings (steps, validation, checkpoints, device).
        envs: a Gymnasium vector env with ``Dict(maps, features)`` observations, ``Discrete``
            actions and the same-step autoreset (:func:`envs.make_vector_env`); reset with
            ``run.seed`` once (env i: seed + i), then each episode as :mod:`envs` says.
        out_dir: where logs and checkpoints go.
        evaluator: ``evaluator(policy) -> (rows, score)`` every ``run.eval_every`` steps.
        config: the full run configuration, stored in every checkpoint.
    """

    def __init__(
        self,
        agent: PPOConfig,
        run: RunConfig,
        envs,
        out_dir: str | Path,
        evaluator: Callable[[Policy], tuple[list[dict], float]] | None = None,
        config: Mapping[str, Any] | None = None,
    ) -> None:
        self.agent, self.run, self.envs = agent, run, envs
        self.num_envs = int(envs.num_envs)
        if check_ppo(agent, run) != self.num_envs:
            raise ValueError(f"num_envs={run.num_envs}: the vector env has {self.num_envs}")
        self.out_dir = Path(out_dir)
        self.out_dir.mkdir(parents=True, exist_ok=True)
        self.evaluator = evaluator
        self.config = dict(config or {})
        self.device = resolve_device(run.device)
        torch.set_num_threads(run.threads)
        torch.manual_seed(run.seed)
        self.rng = np.random.default_rng([run.seed, 0x50504F])  # episode starts, minibatches
        self.sampler = torch.Generator().manual_seed(run.seed)  # actions, on the CPU
        self.starts = E.EpisodeStarts(run.episode_mix, run.frozen_fraction)

        space = envs.single_observation_space
        self.map_shape = tuple(space["maps"].shape)
        self.num_features = int(space["features"].shape[0])
        self.num_actions = int(envs.single_action_space.n)
        self.net = actor_critic(agent, self.map_shape, self.num_features, self.num_actions)
        self.net.to(self.device)
        self.optimizer = torch.optim.Adam(self.net.parameters(), lr=agent.lr, eps=1e-5)
        self.return_norm = (
            ReturnNormalizer(self.num_envs, agent.gamma, agent.reward_norm_clip)
            if agent.reward_norm
            else None
        )
        self.shaping = Shaping(
            agent.count_bonus,
            agent.collision_shaping,
            agent.geodesic_shaping,
            agent.gamma,
            self.num_envs,
            agent.count_bonus_scope,
        )
        self.rollout = Rollout(
            agent.num_steps,
            self.num_envs,
            self.map_shape,
            self.num_features + int(agent.collision_input),
            self.device,
            agent.lstm,
        )
        self.batch_size = self.num_envs * agent.num_steps
        self.minibatch_size = self.batch_size // agent.num_minibatches
        self.seq_len = agent.lstm_seq_len or agent.num_steps  # agent.lstm's sequences
        # agent.lstm: each env's core state now
        self.state = self.net.initial_state(self.num_envs) if self.net.recurrent else None

        self.step = 0  # env steps, all envs together
        self.update = 0
        self.episode = 0
        self.best_score = -math.inf
        self.best_online = -math.inf
        self.recent_returns: deque[float] = deque(maxlen=100)
        self.wall_before = 0.0
        self._interrupts = 0
        # each env's episode so far (the paper's reward), and which envs start a new one
        self.obs: dict[str, np.ndarray] | None = None
        self.needs_reset = np.ones(self.num_envs, dtype=bool)
        self.collided = np.zeros(self.num_envs, dtype=np.float32)  # agent.collision_input
        self.ep_return = np.zeros(self.num_envs)
        self.ep_length = np.zeros(self.num_envs, dtype=np.int64)
        self.ep_logdet = np.zeros(self.num_envs)

    @property
    def network(self) -> QNetwork:
        return self.net

    def learning_started(self) -> bool:
        return self.update >= 1

    def ent_coef(self) -> float:
        """The entropy bonus's weight now: ``ent_coef``, or with ``ent_coef_end`` linear from
        ``ent_coef`` at step 0 to ``ent_coef_end`` at ``total_steps`` (an entropy schedule)."""
        a = self.agent
        if a.ent_coef_end is None:
            return a.ent_coef
        return linear_schedule(a.ent_coef, a.ent_coef_end, self.run.total_steps, self.step)

    # -- acting ------------------------------------------------------------------------

    def _with_flags(self, obs: Mapping[str, np.ndarray], flags: np.ndarray) -> dict:
        """``obs`` with agent.collision_input's flag (did the move that led to it collide)
        as one more feature, as the value learners' networks and the evaluation take it."""
        return with_collision_flags(obs, flags) if self.agent.collision_input else obs

    def _tensors(self, obs: Mapping[str, np.ndarray]) -> tuple[torch.Tensor, torch.Tensor]:
        maps = torch.as_tensor(np.asarray(obs["maps"], dtype=np.float32), device=self.device)
        feats = torch.as_tensor(np.asarray(obs["features"], dtype=np.float32), device=self.device)
        return maps, feats

    def _policy_value(
        self,
        maps: torch.Tensor,
        feats: torch.Tensor,
        starts: np.ndarray | None = None,
        envs=None,
        state=None,
    ) -> tuple[torch.Tensor, torch.Tensor, Any]:
        """Logits and values of one observation per env (of ``envs``, default all) and, with
        an LSTM core, its state after them (from ``state``, default ``self.state``, zeroed
        where ``starts``)."""
        if not self.net.recurrent:
            return (*self.net.policy_value(maps, feats), None)
        h, c = self.state if state is None else state
        if envs is not None:
            h, c = h[envs], c[envs]
        n = h.shape[0]
        s = torch.zeros(1, n, device=self.device)
        if starts is not None:
            s[0] = torch.as_tensor(starts, dtype=torch.float32, device=self.device)
        logits, values, state = self.net.recurrent_policy_value(maps, feats, (h, c), s)
        return logits[0], values[0], state

    def _sample(self, logits: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Actions drawn from the policy (on the CPU generator) and their log-probabilities."""
        logp = F.log_softmax(logits, dim=-1)
        probs = logp.exp().cpu().double()
        actions = torch.multinomial(probs, 1, generator=self.sampler).squeeze(1)
        actions = actions.to(self.device)
        return actions, logp.gather(1, actions[:, None]).squeeze(1)

    def _start_episodes(self) -> None:
        """Reset the envs whose episode ended, each with its own draw of options."""
        options = [self.starts.draw(self.rng) if r else None for r in self.needs_reset]
        obs, infos = E.reset_where(self.envs, self.needs_reset, options)
        self.collided[self.needs_reset] = 0.0
        self.obs = self._with_flags(obs, self.collided)
        self.shaping.begin(infos, self.needs_reset)
        self.needs_reset[:] = False

    # -- the rollout -------------------------------------------------------------------

    @torch.no_grad()
    def collect(self, logs: TrainingLogs) -> torch.Tensor:
        """One rollout into ``self.rollout``; returns V of the observations after it."""
        a, dev = self.agent, self.device
        for t in range(a.num_steps):
            starts = self.needs_reset.copy()
            if starts.any():
                self._start_episodes()
            maps, feats = self._tensors(self.obs)
            logits, values, state = self._policy_value(maps, feats, starts)
            actions, logprobs = self._sample(logits)
            raw, reward, terminated, truncated, infos = self.envs.step(actions.cpu().numpy())
            reward = np.asarray(reward, dtype=np.float64)
            ended = np.asarray(terminated, dtype=bool) | np.asarray(truncated, dtype=bool)
            if a.collision_input:  # an ended env's flag: its last move's (final_info)
                hit = E.step_values(infos, "collision", ended, default=0)
                self.collided = hit.astype(np.float32)
            obs = self._with_flags(raw, self.collided)
            learned = self.shaping(reward, infos, ended) if self.shaping.active else reward
            if self.return_norm is not None:
                learned = self.return_norm(learned, ended)
            cut = np.flatnonzero(np.asarray(truncated, dtype=bool) & ~np.asarray(terminated))
            if len(cut):  # a time limit: the return goes on past it
                final = E.final_observations(infos, cut, raw)
                final = self._with_flags(final, self.collided[cut])
                # (an LSTM core: the final observation goes on from this step's state)
                _, v_final, _ = self._policy_value(*self._tensors(final), envs=cut, state=state)
                learned = learned.copy()
                learned[cut] += a.gamma * v_final.double().cpu().numpy()
            self.rollout.add(
                t,
                maps,
                feats,
                actions,
                logprobs,
                values,
                torch.as_tensor(learned, dtype=torch.float32, device=dev),
                torch.as_tensor(ended, dtype=torch.float32, device=dev),
                torch.as_tensor(starts, dtype=torch.float32, device=dev),
                self.state,  # before this step (None without a core)
            )
            self.step += self.num_envs
            self._account(reward, ended, infos, logs)
            self.obs, self.needs_reset, self.state = obs, ended, state
        # an ended env's value here is not used (GAE stops at the end)
        return self._policy_value(*self._tensors(self.obs))[1]

    def _account(self, reward: np.ndarray, ended: np.ndarray, infos, logs: TrainingLogs) -> None:
        """Each env's episode return, length and mean -log det; a progress row per ended one."""
        self.ep_return += reward
        self.ep_length += 1
        self.ep_logdet += E.step_values(infos, "mean_nlogdetcov", ended)
        if not ended.any():
            return
        collisions = E.step_values(infos, "num_collisions", ended, default=0)
        for i in np.flatnonzero(ended):
            self.episode += 1
            self.recent_returns.append(float(self.ep_return[i]))
            logs.progress(
                {
                    "step": self.step,
                    "episode": self.episode,
                    "return": float(self.ep_return[i]),
                    "length": int(self.ep_length[i]),
                    "collisions": int(collisions[i]),
                    "mean_nlogdetcov": float(self.ep_logdet[i] / self.ep_length[i]),
                    "loss": math.nan,
                    "q_mean": math.nan,
                    "sigma_mean": math.nan,
                    "epsilon": math.nan,
                    "sps": math.nan,  # per update: updates.csv
                    "wall_s": math.nan,
                }
            )
        self.ep_return[ended] = 0.0
        self.ep_length[ended] = 0
        self.ep_logdet[ended] = 0.0
        self._select_online()

    # -- learning ----------------------------------------------------------------------

    def learn(self, last_values: torch.Tensor) -> dict[str, float]:
        """GAE, then the clipped-objective epochs over the rollout's minibatches."""
        a, r = self.agent, self.rollout
        with torch.no_grad():
            advantages, returns = gae(
                r.rewards, r.values, r.ended, last_values, a.gamma, a.gae_lambda
            )
        b_maps = r.maps.reshape(-1, *self.map_shape)
        b_feats = r.features.reshape(-1, r.features.shape[-1])
        b_actions = r.actions.reshape(-1)
        b_logprobs = r.logprobs.reshape(-1)
        b_adv = advantages.reshape(-1)
        b_returns = returns.reshape(-1)
        b_values = r.values.reshape(-1)
        clipfracs: list[float] = []
        for _ in range(a.update_epochs):
            for mb, seqs in self._minibatches():
                # channels-last maps: the convolutions' backward runs about 20 % faster on
                # the CPU (the same function; the rollout's forward keeps the default layout)
                mb_maps = b_maps[mb].contiguous(memory_format=torch.channels_last)
                if seqs is None:
                    logits, new_values = self.net.policy_value(mb_maps, b_feats[mb])
                else:  # whole sequences, through the core again from their stored states
                    state, starts = seqs
                    logits, new_values, _ = self.net.recurrent_policy_value(
                        mb_maps, b_feats[mb], state, starts
                    )
                    logits = logits.reshape(-1, self.num_actions)
                    new_values = new_values.reshape(-1)
                logp_all = F.log_softmax(logits, dim=-1)
                new_logprobs = logp_all.gather(1, b_actions[mb, None]).squeeze(1)
                entropy = -(logp_all.exp() * logp_all).sum(dim=1)
                logratio = new_logprobs - b_logprobs[mb]
                ratio = logratio.exp()
                with torch.no_grad():  # http://joschu.net/blog/kl-approx.html
                    old_approx_kl = (-logratio).mean()
                    approx_kl = ((ratio - 1) - logratio).mean()
                    clipfracs.append(float(((ratio - 1.0).abs() > a.clip_coef).float().mean()))

                mb_adv = b_adv[mb]
                if a.norm_adv:
                    mb_adv = (mb_adv - mb_adv.mean()) / (mb_adv.std() + 1e-8)
                pg_loss = torch.max(
                    -mb_adv * ratio, -mb_adv * ratio.clamp(1 - a.clip_coef, 1 + a.clip_coef)
                ).mean()

                v_loss_unclipped = (new_values - b_returns[mb]) ** 2
                if a.clip_vloss:
                    v_clipped = b_values[mb] + (new_values - b_values[mb]).clamp(
                        -a.clip_coef, a.clip_coef
                    )
                    v_loss_clipped = (v_clipped - b_returns[mb]) ** 2
                    v_loss = 0.5 * torch.max(v_loss_unclipped, v_loss_clipped).mean()
                else:
                    v_loss = 0.5 * v_loss_unclipped.mean()

                entropy_loss = entropy.mean()
                loss = pg_loss - self.ent_coef() * entropy_loss + a.vf_coef * v_loss
                self.optimizer.zero_grad(set_to_none=True)
                loss.backward()
                nn.utils.clip_grad_norm_(self.net.parameters(), a.max_grad_norm)
                self.optimizer.step()
            if a.target_kl is not None and float(approx_kl) > a.target_kl:
                break
        return {
            "learning_rate": float(self.optimizer.param_groups[0]["lr"]),
            "policy_loss": float(pg_loss.detach()),
            "value_loss": float(v_loss.detach()),
            "entropy": float(entropy_loss.detach()),
            "old_approx_kl": float(old_approx_kl),
            "approx_kl": float(approx_kl),
            "clipfrac": float(np.mean(clipfracs)),
            "explained_variance": explained_variance(b_values, b_returns),
            "reward_scale": math.nan if self.return_norm is None else self.return_norm.scale,
        }

    def _minibatches(self):
        """One epoch's shuffled minibatches as (indices into the flattened rollout, seqs).

        Without an LSTM core, ``minibatch_size`` single steps (seqs None). With one, whole
        sequences of ``seq_len`` steps (sequence k of env i: its steps k L .. k L + L - 1),
        time-major (row j * n + b is step j of the minibatch's sequence b, as
        ``recurrent_policy_value`` takes them); seqs is then ((h, c) each sequence began
        with, its (L, n) starts)."""
        dev, T, N, L = self.device, self.agent.num_steps, self.num_envs, self.seq_len
        if not self.net.recurrent:
            order = torch.as_tensor(self.rng.permutation(self.batch_size), device=dev)
            for start in range(0, self.batch_size, self.minibatch_size):
                yield order[start : start + self.minibatch_size], None
            return
        r, count = self.rollout, N * (T // L)
        order = torch.as_tensor(self.rng.permutation(count), device=dev)
        per = count // self.agent.num_minibatches
        steps = torch.arange(L, device=dev)[:, None]
        for start in range(0, count, per):
            seq = order[start : start + per]
            first, env = (seq // N) * L, seq % N  # each sequence's first step, and its env
            rows = (first[None, :] + steps) * N + env[None, :]
            state = (r.h[first, env], r.c[first, env])
            yield rows.reshape(-1), (state, r.starts.reshape(-1)[rows])

    # -- the loop ------------------------------------------------------------------------

    def train(self) -> dict[str, Any]:
        """Train until ``run.total_steps`` env steps; returns the run's summary."""
        a, run = self.agent, self.run
        logs = TrainingLogs(self.out_dir, run.tensorboard, self.step, updates=True)
        old_handler = signal.signal(signal.SIGINT, self._on_sigint)
        bar = None
        status = "finished"
        t_session = time.perf_counter()
        step_session = self.step
        try:
            self._start(logs)
            bar = self._progress_bar()
            t_session = time.perf_counter()
            checkpoint_due = False
            while self.step < run.total_steps:
                before = self.step
                if a.anneal_lr:
                    frac = max(1.0 - self.step / run.total_steps, 0.0)
                    self.optimizer.param_groups[0]["lr"] = frac * a.lr
                stats = self.learn(self.collect(logs))
                self.update += 1
                elapsed = time.perf_counter() - t_session
                sps = (self.step - step_session) / max(elapsed, 1e-9)
                row = {"step": self.step, "update": self.update, **stats, "sps": sps}
                logs.update({**row, "wall_s": self.wall_before + elapsed})
                if bar is not None:
                    bar.set_postfix(
                        sps=f"{sps:.0f}",
                        ret=f"{np.mean(list(self.recent_returns)[-10:] or [math.nan]):.1f}",
                        refresh=False,
                    )
                    bar.update(self.step - before)
                checkpoint_due, ended = self._after_steps(logs, before, t_session, checkpoint_due)
                if ended is not None:
                    status = ended
                    break
        except KeyboardInterrupt:  # a second Ctrl-C: save now, mid-rollout
            self.save_state(time.perf_counter() - t_session, mid_episode=True)
            status = "interrupted"
        finally:
            signal.signal(signal.SIGINT, old_handler)
            if bar is not None:
                bar.close()
            logs.close()
        return self._end_session(status, t_session, num_envs=self.num_envs, updates=self.update)

    def _start(self, logs: TrainingLogs) -> None:
        """A new run seeds the envs (env i: seed + i) and validates at step 0; a resumed one
        starts every env's episode at its first step."""
        if self.step > 0:
            return
        self.obs, _ = self.envs.reset(seed=self.run.seed)
        self.needs_reset[:] = True
        self._validate_at_start(logs)

    def _on_sigint(self, signum, frame) -> None:
        self._interrupts += 1
        if self._interrupts == 1:
            print(
                "\nCtrl-C: going on to the next update that ends between episodes, then "
                "saving (Ctrl-C again: save now)"
            )
        else:
            raise KeyboardInterrupt

    # -- files ---------------------------------------------------------------------------

    def save_state(self, session_wall: float, mid_episode: bool = False) -> Path:
        """Everything a resumed run needs, in one atomically written file."""
        state = self._model_entries(self.best_score)
        state.update(
            {
                "format": C.TRAIN_FORMAT,
                "optimizer": self.optimizer.state_dict(),
                "rng": C.rng_state(self.rng),
                "sampler": self.sampler.get_state(),
                "env_rngs": E.rng_states(self.envs),
                "return_norm": None if self.return_norm is None else self.return_norm.state_dict(),
                "update": self.update,
                "episode": self.episode,
                "best_score": self.best_score,
                "best_online": self.best_online,
                "recent_returns": list(self.recent_returns),
                "wall_s": self.wall_before + session_wall,
                "mid_episode": mid_episode,
            }
        )
        return C.save(self.out_dir / "checkpoint.pt", state)

    def load_state(self, ckpt: Mapping[str, Any]) -> None:
        """Restore a ``checkpoint.pt`` (already checked to match this run's config)."""
        C.check_spaces(ckpt, self.map_shape, self.num_features, self.num_actions)
        try:
            self.net.load_state_dict(ckpt["state_dict"])
            self.optimizer.load_state_dict(ckpt["optimizer"])
        except (RuntimeError, ValueError, KeyError) as e:
            raise ValueError(
                f"checkpoint {ckpt.get('path')!r} does not fit this run: {str(e).splitlines()[0]}"
            ) from None
        C.set_rng_state(self.rng, ckpt["rng"])
        self.sampler.set_state(ckpt["sampler"])
        E.set_rng_states(self.envs, ckpt["env_rngs"])
        if self.return_norm is not None:
            self.return_norm.load_state_dict(ckpt["return_norm"])
        self.step = int(ckpt["step"])
        self.update = int(ckpt["update"])
        self.episode = int(ckpt["episode"])
        self.best_score = float(ckpt["best_score"])
        self.best_online = float(ckpt["best_online"])
        self.recent_returns = deque(ckpt["recent_returns"], maxlen=100)
        self.wall_before = float(ckpt["wall_s"])
        self.needs_reset[:] = True  # every env starts an episode at the first step
