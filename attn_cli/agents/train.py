"""``attn train``: Deep ADFQ (ATTN), DQN and Double DQN on the target-tracking environment.

The loop reads top to bottom like CleanRL's DQN: act, step, store, learn, copy the target
network, log, evaluate, checkpoint. Deep ADFQ (ADFQ_SPEC sections 2, 3, 7):

- act by Thompson sampling on the online network, one independent draw per action
  (``agent.thompson=shared`` reproduces the reference code's single draw for all actions);
- regress the online network's mean and -log sigma of Q(s, a) onto the ADFQ posterior
  computed (float64, no gradient) from the *target* network's beliefs at s and s';
- Huber loss on both, importance-weighted with prioritized replay; per-tensor gradient
  clipping; hard target copies every 500 steps.

Every ``checkpoint_every`` steps (at an episode boundary) the whole training state goes to
``checkpoint.pt``: networks, optimizer, replay buffer, RNG states, logs' position. Ctrl-C
finishes the current episode, saves and exits (a second Ctrl-C saves at once).
"""

from __future__ import annotations

import copy
import json
import math
import shutil
import signal
import time
from collections import deque
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F

from attn_cli.agents import checkpoint as C
from attn_cli.agents.adfq import posterior_adfq
from attn_cli.agents.config import AgentConfig, RunConfig
from attn_cli.agents.network import QNetwork, feature_scale, obs_tensors
from attn_cli.agents.replay import ReplayBuffer
from attn_cli.config import override_keys
from attn_cli.io import atomic_write_json, atomic_write_text
from attn_cli.policies.base import Policy
from attn_cli.policies.learned import LearnedPolicy, greedy_action

PROGRESS_FIELDS = [
    "step",
    "episode",
    "return",
    "length",
    "collisions",
    "mean_nlogdetcov",
    "loss",
    "q_mean",
    "sigma_mean",
    "epsilon",
    "sps",
    "wall_s",
]
EVAL_FIELDS = [
    "step",
    "task",
    "episodes",
    "return",
    "j_bar",
    "eta",
    "discovered",
    "collisions",
    "score",
]


# ---------------------------------------------------------------------------- small pieces


def huber(x: torch.Tensor) -> torch.Tensor:
    """Huber loss with delta = 1: x^2/2 for |x| < 1, |x| - 1/2 beyond."""
    return F.smooth_l1_loss(x, torch.zeros_like(x), reduction="none", beta=1.0)


def clip_grad_per_tensor(params, max_norm: float) -> None:
    """Rescale each parameter's gradient to L2 norm <= max_norm (not a global-norm clip)."""
    for p in params:
        if p.grad is not None:
            n = float(p.grad.norm())
            if n > max_norm:
                p.grad.mul_(max_norm / n)


def linear_schedule(start: float, end: float, duration: float, t: int) -> float:
    frac = min(1.0, t / max(duration, 1.0))
    return start + frac * (end - start)


def _rng_state(g: np.random.Generator) -> str:
    return json.dumps(g.bit_generator.state)


def _set_rng_state(g: np.random.Generator, state: str) -> None:
    g.bit_generator.state = json.loads(state)


# ----------------------------------------------------------------------------- the trainer


class Trainer:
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
        self.env = env
        self.out_dir = Path(out_dir)
        self.out_dir.mkdir(parents=True, exist_ok=True)
        self.evaluator = evaluator
        self.config = dict(config or {})
        torch.set_num_threads(run.threads)
        torch.manual_seed(run.seed)
        self.rng = np.random.default_rng([run.seed, 0x41545454])

        space = env.observation_space
        self.map_shape = tuple(space["maps"].shape)
        self.num_features = int(space["features"].shape[0])
        self.num_actions = int(env.action_space.n)
        num_targets = (self.num_features - 2) // 6
        self.online = QNetwork(
            self.map_shape,
            self.num_features,
            self.num_actions,
            bayesian=agent.bayesian,
            hiddens=agent.hiddens,
            init_mean=agent.init_mean,
            init_sd=agent.init_sd,
            feature_divisor=feature_scale(num_targets) if agent.normalize_features else None,
            dueling=agent.dueling,
        )
        self.target = copy.deepcopy(self.online)
        for p in self.target.parameters():
            p.requires_grad_(False)
        self.optimizer = torch.optim.Adam(self.online.parameters(), lr=agent.lr, eps=1e-8)
        self.buffer = ReplayBuffer(
            agent.buffer_size,
            self.map_shape,
            self.num_features,
            prioritized=agent.prioritized,
            alpha=agent.per_alpha,
            eps=agent.per_eps,
        )
        # rho = -log sigma is clipped to [-log sd_max, -log sd_min] wherever sigma is used.
        self.rho_lo = -math.log(agent.sd_max)
        self.rho_hi = -0.5 * math.log(agent.varth)
        # n-step transitions wait here until they span n steps or the episode ends.
        self._pending: deque[tuple[dict[str, np.ndarray], int, float]] = deque()
        self.step = 0
        self.episode = 0
        self.best_score = -math.inf
        self.best_online = -math.inf  # the reference's rule: best mean of 100 online returns
        self.recent_returns: deque[float] = deque(maxlen=100)
        self.wall_before = 0.0  # training wall time of earlier sessions (resumed runs)
        self._interrupts = 0

    # -- acting ------------------------------------------------------------------------

    def epsilon(self, t: int) -> float:
        a = self.agent
        return linear_schedule(a.eps_start, a.eps_end, a.eps_fraction * self.run.total_steps, t)

    @torch.no_grad()
    def act(self, obs: Mapping[str, np.ndarray], t: int) -> int:
        """The training action: Thompson sampling (ADFQ) or epsilon-greedy (DQN)."""
        out = self.online(*obs_tensors(obs))[0].numpy().astype(np.float64)
        A = self.num_actions
        if self.agent.bayesian:
            mu = out[:A]
            sd = np.exp(-np.clip(out[A:], self.rho_lo, self.rho_hi))
            if self.agent.thompson == "independent":
                z = self.rng.standard_normal(A)
            else:
                z = np.full(A, self.rng.standard_normal())
            return greedy_action(mu + z * sd, self.rng)
        if self.rng.random() < self.epsilon(t):
            return int(self.rng.integers(A))
        return greedy_action(out[:A], self.rng)

    def store(self, obs, action: int, reward: float, next_obs, terminated: bool, end: bool) -> None:
        """Add one step to the replay as n-step transitions (n = ``agent.n_step``).

        A transition leaves ``_pending`` once it spans n steps (reward: the discounted sum of
        the n rewards; next state: n steps on), and at the episode's end every waiting one
        leaves with the steps that remain. With n = 1 this is the one-step transition.
        """
        g = self.agent.gamma
        self._pending.append(({k: np.array(v) for k, v in obs.items()}, int(action), float(reward)))

        def emit() -> None:
            o, a, _ = self._pending[0]
            ret = sum(g**k * r for k, (_, _, r) in enumerate(self._pending))
            self.buffer.add(o, a, ret, next_obs, terminated, horizon=len(self._pending))
            self._pending.popleft()

        if len(self._pending) == self.agent.n_step:
            emit()
        while end and self._pending:
            emit()

    # -- learning ------------------------------------------------------------------------

    def _split(self, out: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        A = self.num_actions
        return out[:, :A], out[:, A:].clamp(self.rho_lo, self.rho_hi)

    def learn(self, t: int) -> dict[str, float]:
        """One gradient step on a replay batch; returns the loss and Q statistics."""
        a = self.agent
        beta = linear_schedule(a.per_beta0, 1.0, self.run.total_steps, t)
        b = self.buffer.sample(a.batch_size, self.rng, beta=beta)
        s_maps, s_feats = torch.from_numpy(b["maps"]), torch.from_numpy(b["features"])
        n_maps = torch.from_numpy(b["next_maps"])
        n_feats = torch.from_numpy(b["next_features"])
        actions = torch.from_numpy(b["actions"])
        weights = torch.from_numpy(b["weights"])
        B = len(actions)
        rows = torch.arange(B)
        discounts = a.gamma ** b["horizons"].astype(np.float64)  # gamma**n per transition
        out = self.online(s_maps, s_feats)
        stats: dict[str, float] = {}
        if a.bayesian:
            with torch.no_grad():
                tout = self.target(torch.cat([s_maps, n_maps]), torch.cat([s_feats, n_feats]))
                t_mu, t_rho = self._split(tout.double())
                prior_mu = t_mu[:B][rows, actions].numpy()
                prior_var = torch.exp(-2.0 * t_rho[:B][rows, actions]).numpy()
                next_mu = t_mu[B:].numpy()
                next_var = torch.exp(-2.0 * t_rho[B:]).numpy()
            mu_new, var_new = posterior_adfq(
                prior_mu,
                prior_var,
                next_mu,
                next_var,
                b["rewards"],
                discounts,
                done=b["dones"],
                noise=a.noise,
                var_floor=a.varth,
            )
            mu_pred, rho_pred = self._split(out)
            e_mu = mu_pred[rows, actions] - torch.from_numpy(mu_new).float()
            e_rho = rho_pred[rows, actions] + 0.5 * torch.from_numpy(np.log(var_new)).float()
            per_sample = huber(e_mu) + huber(e_rho)
            td = (e_mu.abs() + e_rho.abs()).detach()
            stats["sigma_mean"] = float(torch.exp(-rho_pred.detach()).mean())
            stats["q_mean"] = float(mu_pred.detach().mean())
        else:
            with torch.no_grad():
                q_next = self.target(n_maps, n_feats)
                if a.algo == "ddqn":
                    a_star = self.online(n_maps, n_feats).argmax(dim=1)
                else:
                    a_star = q_next.argmax(dim=1)
                y = (
                    torch.from_numpy(b["rewards"])
                    + torch.from_numpy(discounts).float()
                    * (1.0 - torch.from_numpy(b["dones"]))
                    * q_next[rows, a_star]
                )
            e = out[rows, actions] - y
            per_sample = huber(e)
            td = e.abs().detach()
            stats["q_mean"] = float(out.detach().mean())
        loss = (weights * per_sample).mean()
        self.optimizer.zero_grad(set_to_none=True)
        loss.backward()
        if a.grad_clip is not None:
            clip_grad_per_tensor(self.online.parameters(), a.grad_clip)
        self.optimizer.step()
        if self.buffer.prioritized:
            self.buffer.update_priorities(b["indices"], td.numpy())
        stats["loss"] = float(per_sample.detach().mean())
        return stats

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
        logs = _Logs(self.out_dir, run.tensorboard, self.step)
        if self.step == 0:
            obs, _ = self.env.reset(seed=run.seed, options=self._episode_options())
            if self.evaluator is not None and run.eval_episodes > 0:
                if run.progress:
                    print(f"validation at step 0 ({run.eval_episodes} episodes per task) ...")
                self._evaluate(logs)
        else:
            obs, _ = self.env.reset(options=self._episode_options())
        bar = None
        if run.progress:  # after the step-0 validation, so its rate counts training steps
            from tqdm import tqdm

            bar = tqdm(
                total=run.total_steps,
                initial=self.step,
                unit="step",
                dynamic_ncols=True,
                desc=f"{a.name} seed {run.seed}",
            )
        old_handler = signal.signal(signal.SIGINT, self._on_sigint)
        t_session = time.perf_counter()
        step_session = self.step
        ep_ret, ep_len, ep_stats, ep_logdet = 0.0, 0, [], []
        status = "finished"
        try:
            for t in range(self.step, run.total_steps):
                action = self.act(obs, t)
                next_obs, reward, terminated, truncated, info = self.env.step(action)
                # Time limits are not terminal: the return goes on beyond them.
                self.store(obs, action, reward, next_obs, terminated, terminated or truncated)
                obs = next_obs
                ep_ret += float(reward)
                ep_len += 1
                ep_logdet.append(float(info.get("mean_nlogdetcov", math.nan)))

                if t > a.learning_starts and t % a.train_freq == 0:
                    ep_stats.append(self.learn(t))
                if t > a.learning_starts and (
                    a.target_update_freq < 1 or (t + 1) % int(a.target_update_freq) == 0
                ):
                    self.update_target()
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
                        "loss": _mean(ep_stats, "loss"),
                        "q_mean": _mean(ep_stats, "q_mean"),
                        "sigma_mean": _mean(ep_stats, "sigma_mean"),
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
                    obs, _ = self.env.reset(options=self._episode_options())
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
        wall = self.wall_before + time.perf_counter() - t_session
        if status != "finished":
            print(
                f"\n{status} at step {self.step}: state saved to "
                f"{self.out_dir / 'checkpoint.pt'}; continue with "
                f"`attn train resume={self.out_dir}`"
            )
            return {"status": status, "step": self.step, "wall_s": wall}
        return self._finish(wall)

    def _on_sigint(self, signum, frame) -> None:
        self._interrupts += 1
        if self._interrupts == 1:
            print("\nCtrl-C: finishing this episode, then saving (Ctrl-C again: save now)")
        else:
            raise KeyboardInterrupt

    def _episode_options(self) -> dict[str, Any] | None:
        """This training episode's reset options: with ``run.frozen_fraction`` = p, its
        targets stand still until first observed with probability p (the reference's
        environment did so in every episode from 2020-02-27 to 2020-05-18)."""
        p = self.run.frozen_fraction
        if p is None:
            return None
        return {"frozen": bool(self.rng.random() < p)}

    def _select_online(self) -> None:
        """The reference's model selection (deepadfq.py): keep the weights whose mean online
        return over the last 100 training episodes is the best so far, once learning has
        started and 10 episodes are done."""
        if self.step <= self.agent.learning_starts or len(self.recent_returns) < 10:
            return
        m = float(np.mean(self.recent_returns))
        if m > self.best_online:
            self.best_online = m
            self.save_model(self.out_dir / "best_online.pt", m)

    def _evaluate(self, logs: _Logs) -> None:
        was_training = self.online.training
        self.online.eval()
        rows, score = self.evaluator(LearnedPolicy.from_network(self.online, self.agent.test_eps))
        self.online.train(was_training)
        for r in rows:
            logs.evaluation({"step": self.step, **r, "score": score})
        if self.run.snapshots:
            self.save_model(self.out_dir / "snapshots" / f"step_{self.step:06d}.pt", score)
        if score > self.best_score:
            self.best_score = score
            self.save_model(self.out_dir / "best.pt", score)

    # -- files ---------------------------------------------------------------------------

    def _model_entries(self, score: float | None) -> dict[str, Any]:
        return {
            "format": C.MODEL_FORMAT,
            "version": C.VERSION,
            "algo": self.agent.algo,
            "net": self.online.spec(),
            "state_dict": self.online.state_dict(),
            "config": json.dumps(self.config, sort_keys=True),
            "step": self.step,
            "score": float(score) if score is not None and math.isfinite(score) else None,
        }

    def save_model(self, path: Path, score: float | None = None) -> Path:
        return C.save(path, self._model_entries(score))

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
                "rng": _rng_state(self.rng),
                "torch_rng": torch.get_rng_state(),
                "env_rng": _rng_state(self.env.unwrapped.np_random),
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
            self.online.load_state_dict(ckpt["state_dict"])
            self.target.load_state_dict(ckpt["target_state_dict"])
            self.optimizer.load_state_dict(ckpt["optimizer"])
        except (RuntimeError, ValueError, KeyError) as e:
            raise ValueError(
                f"checkpoint {ckpt.get('path')!r} does not fit this run: {str(e).splitlines()[0]}"
            ) from None
        self.buffer.load_state_dict({k: v.numpy() for k, v in ckpt["replay"].items()})
        _set_rng_state(self.rng, ckpt["rng"])
        torch.set_rng_state(ckpt["torch_rng"])
        _set_rng_state(self.env.unwrapped.np_random, ckpt["env_rng"])
        self.step = int(ckpt["step"])
        self.episode = int(ckpt["episode"])
        self.best_score = float(ckpt["best_score"])
        self.best_online = float(ckpt.get("best_online", -math.inf))
        self.recent_returns = deque(ckpt["recent_returns"], maxlen=100)
        self.wall_before = float(ckpt["wall_s"])

    def _finish(self, wall: float) -> dict[str, Any]:
        self.save_model(self.out_dir / "last.pt", None)
        best = self.out_dir / {"best": "best.pt", "online": "best_online.pt"}.get(
            self.run.select, "last.pt"
        )
        if self.run.select != "last" and best.is_file():
            chosen = C.load(best)
            chosen.pop("path", None)
            C.save(self.out_dir / "model.pt", chosen)
            model_step = int(chosen["step"])
        else:
            self.save_model(self.out_dir / "model.pt", None)
            model_step = self.step
        summary = {
            "status": "finished",
            "agent": self.agent.name,
            "algo": self.agent.algo,
            "seed": self.run.seed,
            "steps": self.step,
            "episodes": self.episode,
            "wall_s": wall,
            "best_score": self.best_score if math.isfinite(self.best_score) else None,
            "best_online_return": self.best_online if math.isfinite(self.best_online) else None,
            "model": str(self.out_dir / "model.pt"),
            "model_step": model_step,
            "select": self.run.select,
            "mean_return_last_100": float(np.mean(self.recent_returns))
            if self.recent_returns
            else None,
        }
        atomic_write_json(self.out_dir / "summary.json", summary)
        return summary


def _mean(stats: list[dict[str, float]], key: str) -> float:
    vals = [s[key] for s in stats if key in s]
    return float(np.mean(vals)) if vals else math.nan


class _Logs:
    """``progress.csv`` (one row per training episode) and ``eval.csv`` (one row per task and
    evaluation), plus TensorBoard when it is installed. A resumed run first drops the rows
    written after its checkpoint, so the logs stay exactly those of one uninterrupted run."""

    def __init__(self, out_dir: Path, tensorboard: bool, step: int) -> None:
        self.files = {}
        for name, fields in (("progress", PROGRESS_FIELDS), ("eval", EVAL_FIELDS)):
            path = out_dir / f"{name}.csv"
            kept = [",".join(fields)]
            if path.is_file() and step > 0:
                lines = path.read_text().splitlines()[1:]
                kept += [ln for ln in lines if ln and int(ln.split(",", 1)[0]) <= step]
            atomic_write_text(path, "\n".join(kept) + "\n")
            self.files[name] = (path.open("a"), fields)
        self.tb = None
        if tensorboard:
            try:
                from torch.utils.tensorboard import SummaryWriter

                self.tb = SummaryWriter(str(out_dir / "tb"), purge_step=step or None)
            except ImportError:
                pass  # TensorBoard is optional: the CSV files hold the same numbers

    def _write(self, name: str, row: Mapping[str, Any]) -> None:
        f, fields = self.files[name]
        f.write(",".join(_fmt(row.get(k)) for k in fields) + "\n")
        f.flush()

    def progress(self, row: Mapping[str, Any]) -> None:
        self._write("progress", row)
        if self.tb is not None:
            s = row["step"]
            self.tb.add_scalar("charts/episodic_return", row["return"], s)
            self.tb.add_scalar("charts/SPS", row["sps"], s)
            for k in ("loss", "q_mean", "sigma_mean"):
                if math.isfinite(row[k]):
                    self.tb.add_scalar(f"losses/{k}", row[k], s)

    def evaluation(self, row: Mapping[str, Any]) -> None:
        self._write("eval", row)
        if self.tb is not None:
            for k in ("return", "j_bar", "discovered", "score"):
                v = row.get(k)
                if v is not None and math.isfinite(v):
                    self.tb.add_scalar(f"eval/{row['task']}/{k}", v, row["step"])

    def close(self) -> None:
        for f, _ in self.files.values():
            f.close()
        if self.tb is not None:
            self.tb.close()


def _fmt(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return "" if math.isnan(v) else f"{v:.6g}"
    return str(v)


# ---------------------------------------------------------------------- `attn train` entry

# Files of a finished job of any attn command: a new training run never writes over them.
RESULT_FILES = ("summary.json", "episodes.csv", "progress.csv", "eval.csv", "partial.json")
VALIDATION_SEED = 20201  # validation episodes; the evaluation sets use 20200
RESUMABLE_KEYS = (
    "resume",
    "total_steps",
    "stop_at",
    "progress",
    "threads",
    "tensorboard",
    "n_jobs",
)
PRIMARY = {
    "in_sight": "j_bar",
    "two_target": "j_bar",
    "navigation": "discovered",
    "discovery": "discovered",
}


def default_eval_tasks(num_targets: int) -> list[str]:
    return ["in_sight", "navigation", "discovery"] if num_targets == 1 else ["two_target"]


def make_evaluator(
    task_names: list[str],
    episodes: int,
    env_cfg: Mapping[str, Any],
    collision_cost: float = 0.0,
):
    """Validation on fixed episodes of each task, generated from their own seed so that model
    selection never sees the evaluation sets. Score: the mean over tasks of J-bar (in-sight,
    two-target) or the discovery rate (navigation, discovery), minus ``collision_cost`` times
    the mean number of collisions per episode."""
    from attn_cli.evaluation.episodes import generate_set
    from attn_cli.evaluation.metrics import episode_metrics, j_bounds
    from attn_cli.evaluation.runner import run_episode
    from attn_cli.evaluation.tasks import load_task

    jobs = []
    for name in task_names:
        task = load_task(name)
        eps = generate_set(task, episodes, set_seed=VALIDATION_SEED)
        env = task.make_env(env_cfg, episode_length=eps.paths.shape[2])
        jobs.append(
            (task, eps, env, j_bounds(task.q_b_eff, env.episode_length, env.init_cov, env.tau))
        )

    def evaluate(policy: Policy) -> tuple[list[dict], float]:
        rows, primaries = [], []
        for task, eps, env, (j_min, j_max) in jobs:
            ms = [
                episode_metrics(run_episode(env, policy, eps, k, task, seed=0), j_min, j_max)
                for k in range(len(eps))
            ]
            row = {"task": task.name, "episodes": len(ms)}
            for k in ("return", "j_bar", "eta", "discovered", "collisions"):
                vals = np.array([float(m[k]) for m in ms])
                row[k] = float(np.nanmean(vals)) if np.isfinite(vals).any() else math.nan
            rows.append(row)
            primaries.append(row[PRIMARY.get(task.name, "j_bar")])
        collisions = float(np.mean([r["collisions"] for r in rows]))
        return rows, float(np.mean(primaries)) - collision_cost * collisions

    return evaluate


def resume_config(cfg, saved: Mapping[str, Any], overrides: list[str]):
    """The saved run's config, with only the keys a resumed run may change taken from
    ``cfg``; any other command-line override that changes a saved value is an error."""
    from omegaconf import OmegaConf

    saved_cfg = OmegaConf.create(dict(saved))
    bad = []
    for key in override_keys(overrides):
        if key.split(".")[0] in RESUMABLE_KEYS or key.startswith("hydra"):
            continue
        given = OmegaConf.select(cfg, key, default=None)
        old = OmegaConf.select(saved_cfg, key, default=None)
        to_plain = lambda v: OmegaConf.to_container(v) if OmegaConf.is_config(v) else v  # noqa: E731
        if to_plain(given) != to_plain(old):
            bad.append(f"{key} (checkpoint: {to_plain(old)!r}, given: {to_plain(given)!r})")
    if bad:
        raise ValueError(
            f"resume: the checkpoint's run used other settings: {'; '.join(bad)}. Only "
            f"{list(RESUMABLE_KEYS[1:])} may change when resuming"
        )
    given = set(override_keys(overrides))
    for key in RESUMABLE_KEYS[1:]:
        if key in given:
            saved_cfg[key] = cfg[key]
    if "stop_at" not in given:  # a stop point of the earlier session is behind us
        saved_cfg["stop_at"] = None
    saved_cfg["resume"] = cfg.get("resume")
    return saved_cfg


def _drop_empty_run_dir(d: Path) -> None:
    """Remove the fresh folder Hydra made for a resume command (the run goes on in the
    checkpoint's folder), if it holds nothing but Hydra's own files."""
    try:
        names = {p.name for p in d.iterdir()}
        log = d / "train.log"
        if names <= {".hydra", "train.log"} and (not log.exists() or log.stat().st_size == 0):
            shutil.rmtree(d)
    except OSError:
        pass


def run_training(cfg, out_dir: Path) -> dict[str, Any]:
    """``attn train``: build the env, the agent and the evaluator from ``cfg`` and train
    (or resume ``cfg.resume``) into ``out_dir``."""
    from omegaconf import OmegaConf

    from attn_cli.config import plain
    from attn_cli.env.factory import env_kwargs
    from attn_cli.env.tracking_env import TargetTrackingEnv

    ckpt = None
    if cfg.get("resume") == "auto":  # sweeps: continue this folder's run, or start one
        done = Path(out_dir) / "summary.json"
        if done.is_file() and json.loads(done.read_text()).get("status") == "finished":
            summary = json.loads(done.read_text())
            print(f"{out_dir}: already trained ({summary['steps']} steps); skipped")
            return summary
        cfg.resume = str(out_dir) if (Path(out_dir) / "checkpoint.pt").is_file() else None
    if cfg.get("resume"):
        ckpt = C.load(cfg.resume, expect=C.TRAIN_FORMAT)
        try:
            from hydra.core.hydra_config import HydraConfig

            overrides = list(HydraConfig.get().overrides.task)
        except (ImportError, ValueError):
            overrides = []
        cfg = resume_config(cfg, C.config_of(ckpt), overrides)
        if Path(out_dir).resolve() != Path(ckpt["path"]).parent.resolve():
            _drop_empty_run_dir(Path(out_dir))
        out_dir = Path(ckpt["path"]).parent
        if ckpt.get("mid_episode"):
            print(
                "note: this checkpoint was saved mid-episode (second Ctrl-C); the resumed run "
                "starts a new episode there, so it will not match an uninterrupted run"
            )
    elif any((Path(out_dir) / f).exists() for f in ("checkpoint.pt", "model.pt")):
        raise ValueError(
            f"{out_dir} already holds a training run; continue it with resume={out_dir} or "
            "choose another hydra.run.dir"
        )
    else:
        held = [f for f in RESULT_FILES if (Path(out_dir) / f).exists()]
        if held:
            raise ValueError(
                f"{out_dir} already holds results ({', '.join(held)}); choose another hydra.run.dir"
            )
    config = OmegaConf.to_container(cfg, resolve=True)
    config.pop("hydra", None)
    if "algo" not in cfg.agent:
        raise ValueError(
            f"agent={cfg.agent.get('name')!r} is not a learning agent; attn train takes "
            "agent=attn, attn_reference, dqn or ddqn"
        )
    agent = AgentConfig.from_mapping(cfg.agent)
    run_keys = {f for f in RunConfig.__dataclass_fields__}
    run = RunConfig.from_mapping({k: plain(cfg)[k] for k in run_keys if k in cfg})
    if run.checkpoint_every % int(cfg.env.episode_length):
        raise ValueError(
            f"checkpoint_every={run.checkpoint_every} must be a multiple of "
            f"env.episode_length={cfg.env.episode_length} (checkpoints are "
            "written between episodes)"
        )
    if run.progress:
        print(f"run folder: {out_dir}\nbuilding the environment and the validation episodes ...")
    env = TargetTrackingEnv(**env_kwargs(cfg.env, str(cfg.map.name)))
    tasks = run.eval_tasks
    if tasks == "auto":
        tasks = default_eval_tasks(env.num_targets)
    tasks = [tasks] if isinstance(tasks, str) else list(tasks)
    evaluator = None
    if run.eval_episodes > 0 and tasks:
        want = 1 if env.num_targets == 1 else env.num_targets
        from attn_cli.evaluation.tasks import load_task

        for name in tasks:
            n = load_task(name).num_targets
            if n != want:
                raise ValueError(
                    f"eval_tasks: task {name!r} has {n} target(s), the training "
                    f"env has {env.num_targets}"
                )
        evaluator = make_evaluator(tasks, run.eval_episodes, cfg.env, run.collision_cost)
    trainer = Trainer(agent, run, env, out_dir, evaluator=evaluator, config=config)
    if ckpt is not None:
        trainer.load_state(ckpt)
        print(f"resuming {out_dir} at step {trainer.step}")
    else:  # validated, a new run: record its Hydra config (a resumed run keeps the original's)
        from attn_cli.config import record_job

        record_job(out_dir, cfg)
    summary = trainer.train()
    env.close()
    if summary["status"] == "interrupted":
        raise SystemExit(130)  # the shell's convention for Ctrl-C; the state is saved
    if summary["status"] == "finished":
        print(
            f"\ntrained {summary['steps']} steps in {summary['wall_s'] / 60:.1f} min; "
            f"best validation score {summary['best_score']}; model: {summary['model']}"
        )
    return summary
