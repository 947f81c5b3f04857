"""Deep ADFQ, DQN and Double DQN on N environments stepped together:
``attn train agent=attn num_envs=N`` (and ``agent=dqn``, ``agent=ddqn``).

:class:`Trainer`'s loop on a Gymnasium vector env with the same-step autoreset (:mod:`envs`):
one forward of the online network chooses the N actions (Thompson sampling or epsilon-greedy,
each row drawing as one env does, :meth:`Trainer.choose`); the N steps go to the replay, each
env's through its own n-step window (:class:`replay.NStepWindow`), so that no transition spans
two envs; then come the gradient steps and target updates of those N env steps in order
(:meth:`Trainer.learn_at`). Every count is of env steps, all envs together, as PPO's:
``total_steps``, ``learning_starts``, the epsilon schedule (a vector step's N actions take the
epsilon of its first env step), ``train_freq`` or ``replay_ratio``, the target period, PER's
beta, ``eval_every`` and ``checkpoint_every``. ``num_envs=1`` is :class:`Trainer` itself.

Episodes start as PPO's do: the trainer resets each env whose episode ended, with its own draw
of :class:`envs.EpisodeStarts`. An ended episode's last observation comes from
``infos["final_obs"]`` and is stored with done = terminated, as one env's is (a time limit is
not the task's end). A checkpoint is written at the first vector step past each
``checkpoint_every`` at which every env is between episodes (no n-step window holds a step
then); it holds every env's generator, the replay and the trainer's generators, so that
``resume`` continues bit for bit. The teacher's keys need num_envs=1
(:func:`config.check_together`).
"""

from __future__ import annotations

import math
import signal
import time
from collections.abc import Mapping
from typing import Any

import numpy as np
import torch

from attn_cli.agents import envs as E
from attn_cli.agents.logs import TrainingLogs, mean_of
from attn_cli.agents.network import obs_tensors, with_collision_flags
from attn_cli.agents.replay import NStepWindow
from attn_cli.agents.train import Trainer


class VectorTrainer(Trainer):
    """One training run of a value learner on a vector env (:func:`envs.make_vector_env`,
    ``run.num_envs`` envs; reset with ``run.seed`` once, env i with seed + i, then each
    episode as :mod:`envs` says). The arguments are :class:`Trainer`'s, ``env`` the vector
    env."""

    def _bind_env(self, envs) -> tuple[tuple[int, ...], int, int]:
        a, n = self.agent, int(envs.num_envs)
        if (self.run.num_envs or 1) != n:
            raise ValueError(f"num_envs={self.run.num_envs}: the vector env has {n}")
        self.envs, self.num_envs = envs, n
        self.windows = [NStepWindow(a.n_step, a.gamma) for _ in range(n)]
        self.obs: dict[str, np.ndarray] | None = None
        self.needs_reset = np.ones(n, dtype=bool)
        self.collided = np.zeros(n, dtype=np.float32)  # agent.collision_input's flags
        # each env's episode so far, and the gradient steps' statistics since the last row
        self.ep_return = np.zeros(n)
        self.ep_length = np.zeros(n, dtype=np.int64)
        self.ep_logdet = np.zeros(n)
        self.stats: list[dict[str, float]] = []
        space = envs.single_observation_space
        features = int(space["features"].shape[0]) + int(a.collision_input)
        return tuple(space["maps"].shape), features, int(envs.single_action_space.n)

    # -- one vector step -----------------------------------------------------------------

    def _with_flags(self, obs: Mapping[str, np.ndarray], flags: np.ndarray) -> dict:
        """A copy of a batch of observations (the env may reuse its arrays), with
        ``agent.collision_input``'s flag as one more feature."""
        if self.agent.collision_input:
            obs = with_collision_flags(obs, flags)
        return {"maps": np.array(obs["maps"]), "features": np.array(obs["features"], np.float32)}

    def _start_episodes(self) -> None:
        """Reset the envs whose episode ended, each with its own draw of options."""
        mask = self.needs_reset
        options = [self.starts.draw(self.rng) if r else None for r in mask]
        raw, _ = E.reset_where(self.envs, mask, options)
        self.collided[mask] = 0.0
        self.obs = self._with_flags(raw, self.collided)
        self.needs_reset[:] = False

    def vector_step(self, logs: TrainingLogs) -> None:
        """Act in every env, store the N steps, learn after each of them, log ended episodes."""
        a, n, t0 = self.agent, self.num_envs, self.step
        if self.needs_reset.any():
            self._start_episodes()
        with torch.no_grad():
            out = self.online(*obs_tensors(self.obs)).numpy()
        actions = self.choose(out, t0)
        raw, reward, terminated, truncated, infos = self.envs.step(actions)
        reward = np.asarray(reward, dtype=np.float64)
        terminated = np.asarray(terminated, dtype=bool)
        ended = terminated | np.asarray(truncated, dtype=bool)
        if a.collision_input:
            self.collided = E.step_values(infos, "collision", ended, default=0).astype(np.float32)
        obs = self._with_flags(raw, self.collided)
        rows = np.flatnonzero(ended)
        if len(rows):  # an ended env's row: its episode's last observation, not the next's
            final = self._with_flags(E.final_observations(infos, rows, raw), self.collided[rows])
            for k in obs:
                obs[k][rows] = final[k]
        if self.return_norm is not None:
            self.return_norm.update(reward, ended)
        for i, window in enumerate(self.windows):
            window.push(
                self.buffer,
                {k: v[i] for k, v in self.obs.items()},
                int(actions[i]),
                float(reward[i]),
                {k: v[i] for k, v in obs.items()},
                bool(terminated[i]),
                bool(ended[i]),
            )
        if a.reward_centering > 0 and a.reward_centering_mode == "simple":
            for r in reward:  # env by env, as their steps are counted
                self.reward_mean += a.reward_centering * (float(r) - self.reward_mean)
        for t in range(t0, t0 + n):
            self.learn_at(t, self.stats)
        self.step = t0 + n
        self._account(reward, ended, infos, logs, self.epsilon(t0))
        self.obs, self.needs_reset = obs, ended

    def _account(self, reward, ended: np.ndarray, infos, logs: TrainingLogs, eps: float) -> None:
        """Each env's episode return, length and mean -log det; a progress row per ended one
        (the loss and Q statistics: the gradient steps since the last row)."""
        self.ep_return += reward
        self.ep_length += 1
        self.ep_logdet += E.step_values(infos, "mean_nlogdetcov", ended)
        if not ended.any():
            return
        collisions = E.step_values(infos, "num_collisions", ended, default=0)
        elapsed = time.perf_counter() - self._t_session
        sps = (self.step - self._step_session) / max(elapsed, 1e-9)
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
                    "loss": mean_of(self.stats, "loss"),
                    "q_mean": mean_of(self.stats, "q_mean"),
                    "sigma_mean": mean_of(self.stats, "sigma_mean"),
                    "epsilon": 0.0 if self.agent.bayesian else eps,
                    "sps": sps,
                    "wall_s": self.wall_before + elapsed,
                }
            )
        self.stats = []
        self.ep_return[ended] = 0.0
        self.ep_length[ended] = 0
        self.ep_logdet[ended] = 0.0
        self._select_online()

    # -- the loop ------------------------------------------------------------------------

    def train(self) -> dict[str, Any]:
        """Train until ``run.total_steps`` env steps (all envs); returns the run's summary."""
        run = self.run
        logs = TrainingLogs(self.out_dir, run.tensorboard, self.step)
        old_handler = signal.signal(signal.SIGINT, self._on_sigint)
        bar, status = None, "finished"
        self._t_session, self._step_session = time.perf_counter(), self.step
        try:
            self._start(logs)
            bar = self._progress_bar()  # after the step-0 validation: its rate counts training
            self._t_session = time.perf_counter()
            checkpoint_due = False
            while self.step < run.total_steps:
                before = self.step
                self.vector_step(logs)
                if bar is not None:
                    recent = list(self.recent_returns)[-10:] or [math.nan]
                    bar.set_postfix(ret=f"{np.mean(recent):.1f}", refresh=False)
                    bar.update(self.step - before)
                checkpoint_due, ended = self._after_steps(
                    logs, before, self._t_session, checkpoint_due
                )
                if ended is not None:
                    status = ended
                    break
        except KeyboardInterrupt:  # a second Ctrl-C: save now, mid-episode
            self.save_state(time.perf_counter() - self._t_session, mid_episode=True)
            status = "interrupted"
        finally:
            signal.signal(signal.SIGINT, old_handler)
            if bar is not None:
                bar.close()
            logs.close()
        return self._end_session(status, self._t_session, num_envs=self.num_envs)

    def _start(self, logs: TrainingLogs) -> None:
        """A new run seeds the envs (env i: seed + i) and validates at step 0; every env then
        starts its episode at the first step (a resumed run's too)."""
        if self.step > 0:
            return
        self.envs.reset(seed=self.run.seed)
        self.needs_reset[:] = True
        self._validate_at_start(logs)

    # -- the envs' part of a checkpoint --------------------------------------------------

    def _env_features(self) -> int:
        return int(self.envs.single_observation_space["features"].shape[0])

    def _env_state(self) -> dict[str, Any]:
        return {"env_rngs": E.rng_states(self.envs)}

    def _load_env_state(self, ckpt: Mapping[str, Any]) -> None:
        E.set_rng_states(self.envs, ckpt["env_rngs"])
        self.needs_reset[:] = True  # every env starts an episode at the first step
