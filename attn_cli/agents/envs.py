"""The training environments: N simulators as one Gymnasium vector env, the starts of their
training episodes, and what a checkpoint keeps of them.

The vector env follows Gymnasium 1.x's same-step autoreset (``AutoresetMode.SAME_STEP``): on
the step an episode ends, ``infos["final_obs"]`` and ``infos["final_info"]`` hold its last
observation and info and the returned observation is already the next episode's. The trainers
start every training episode themselves, though: each env whose episode ended is reset again,
with a mask (``options["reset_mask"]``), and with that episode's own options (``episode_mix``,
``frozen_fraction``: :class:`EpisodeStarts`). A training episode then depends only on the
env's generator when it starts, which a checkpoint keeps, so a resumed run starts exactly the
episodes an uninterrupted one would.
"""

from __future__ import annotations

import importlib.util
from collections.abc import Callable, Mapping, Sequence
from copy import deepcopy
from functools import partial
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, SyncVectorEnv
from gymnasium.vector.utils import concatenate

from attn_cli import ENV_ID
from attn_cli.agents import checkpoint as C


def native_vector_env() -> bool:
    """Whether ``attn/TargetTracking-v0`` registers a batched env (a ``vector_entry_point``)
    whose module is there."""
    entry = gym.spec(ENV_ID).vector_entry_point
    if not isinstance(entry, str):
        return entry is not None
    try:
        return importlib.util.find_spec(entry.split(":")[0]) is not None
    except ModuleNotFoundError:
        return False


def make_vector_env(
    env_kwargs: Mapping[str, Any], num_envs: int, native: bool | None = None
) -> gym.vector.VectorEnv:
    """``num_envs`` simulators built from ``env_kwargs``: the simulator's own batched env
    (``native``; None: when :func:`native_vector_env`), else a ``SyncVectorEnv`` of single
    envs with the same autoreset."""
    if native_vector_env() if native is None else native:
        return gym.make_vec(
            ENV_ID, num_envs=num_envs, vectorization_mode="vector_entry_point", **env_kwargs
        )
    from attn_cli.env.tracking_env import TargetTrackingEnv

    return sync_vector_env([partial(TargetTrackingEnv, **env_kwargs)] * num_envs)


class PerEnvSyncVectorEnv(SyncVectorEnv):
    """Gymnasium's ``SyncVectorEnv`` that also takes the batched simulator's per-env reset
    options, ``options={"reset_mask": (N,) bools, "per_env": [mapping or None] * N}`` (the
    masked envs are reset, env i with ``per_env[i]``); other options as Gymnasium's."""

    def reset(self, *, seed=None, options=None):
        if not isinstance(options, Mapping) or "per_env" not in options:
            return super().reset(seed=seed, options=options)
        per = list(options["per_env"])
        mask = np.asarray(options.get("reset_mask", np.ones(self.num_envs, dtype=bool)), bool)
        if len(per) != self.num_envs or mask.shape != (self.num_envs,):
            raise ValueError(f"per_env and reset_mask need one entry per env ({self.num_envs})")
        if any(o is None and not m for o, m in zip(self._env_obs, mask, strict=True)):
            raise ValueError("options['reset_mask']: the first reset must reset every env")
        seeds = [seed + i for i in range(self.num_envs)] if isinstance(seed, int) else None
        infos: dict[str, Any] = {}
        for i in np.flatnonzero(mask):
            s = None if seeds is None else seeds[i]
            self._env_obs[i], info = self.envs[i].reset(seed=s, options=per[i])
            infos = self._add_info(infos, info, i)
        self._terminations[mask] = False
        self._truncations[mask] = False
        self._autoreset_envs[mask] = False
        self._observations = concatenate(
            self.single_observation_space, self._env_obs, self._observations
        )
        return (deepcopy(self._observations) if self.copy else self._observations), infos


def sync_vector_env(env_fns: Sequence[Callable[[], gym.Env]]) -> SyncVectorEnv:
    """A ``SyncVectorEnv`` of single envs with the same-step autoreset and per-env reset
    options (:class:`PerEnvSyncVectorEnv`; tests: toy envs)."""
    return PerEnvSyncVectorEnv(list(env_fns), autoreset_mode=AutoresetMode.SAME_STEP)


class EpisodeStarts:
    """The reset options of each training episode (``RunConfig.episode_mix`` and
    ``frozen_fraction``): with a mix, one draw of the trainer's generator picks the episode's
    kind, a task's start with its share; otherwise, with ``frozen_fraction`` = p, targets that
    stand still until first observed with probability p; else no options and no draw."""

    def __init__(self, episode_mix: Mapping[str, float], frozen_fraction: float | None) -> None:
        from attn_cli.evaluation.tasks import load_task

        self.mix: list[tuple[float, dict[str, Any]]] = [
            (float(share), load_task(name).start_options())
            for name, share in sorted(episode_mix.items())
            if share > 0
        ]
        self.frozen_fraction = frozen_fraction

    def draw(self, rng: np.random.Generator) -> dict[str, Any] | None:
        if self.mix:
            u = rng.random()
            for share, options in self.mix:
                if u < share:
                    return dict(options)
                u -= share
        p = self.frozen_fraction
        if p is None:
            return None
        return {"frozen": bool(rng.random() < p)}


def reset_where(
    envs: gym.vector.VectorEnv, mask: np.ndarray, options: Sequence[Mapping[str, Any] | None]
):
    """Reset the envs where ``mask``, env i with ``options[i]``, in one call
    (``{"reset_mask", "per_env"}``, the batched simulator's and :class:`PerEnvSyncVectorEnv`'s
    form). Returns the batched observation and info of every env."""
    return envs.reset(options={"reset_mask": np.asarray(mask, bool), "per_env": list(options)})


def final_observations(infos: Mapping[str, Any], rows: np.ndarray, obs) -> dict[str, np.ndarray]:
    """The last observations of the episodes that ended at ``rows`` this step: from
    ``infos["final_obs"]`` (same-step autoreset; an array of per-env observations, or one
    batched observation), else ``obs`` itself (no autoreset)."""
    if "final_obs" not in infos:
        return {k: np.asarray(v)[rows] for k, v in obs.items()}
    final = infos["final_obs"]
    if isinstance(final, Mapping):
        return {k: np.asarray(v)[rows] for k, v in final.items()}
    return {k: np.stack([np.asarray(final[i][k]) for i in rows]) for k in final[rows[0]]}


def step_values(infos: Mapping[str, Any], key: str, ended: np.ndarray, default=np.nan):
    """The (N, ...) values of ``infos[key]`` this step, taken from ``infos["final_info"]`` for
    the envs whose episode ended (their info is the next episode's first); ``default`` where
    the env gives none (all of it, shape (N,), where no env gives the key)."""
    out = None
    for src, rows in ((infos, ~ended), (infos.get("final_info", {}), ended)):
        if key in src:
            values = np.asarray(src[key], dtype=np.float64)
            if out is None:
                out = np.full(values.shape, default, dtype=np.float64)
            have = np.asarray(src.get(f"_{key}", np.ones(len(ended), dtype=bool)), dtype=bool)
            sel = rows & have
            out[sel] = values[sel]
    return np.full(len(ended), default, dtype=np.float64) if out is None else out


def rng_states(envs: gym.vector.VectorEnv) -> list[str]:
    """The generators of the envs, as strings a checkpoint holds: one per env of a
    ``SyncVectorEnv``, else the vector env's own."""
    subs = getattr(envs, "envs", None)
    if subs is not None:
        return [C.rng_state(e.unwrapped.np_random) for e in subs]
    return [C.rng_state(envs.unwrapped.np_random)]


def set_rng_states(envs: gym.vector.VectorEnv, states: Sequence[str]) -> None:
    subs = getattr(envs, "envs", None)
    gens = [e.unwrapped.np_random for e in subs] if subs is not None else [envs.unwrapped.np_random]
    if len(gens) != len(states):
        raise ValueError(
            f"the checkpoint holds {len(states)} environment generator(s), this run has "
            f"{len(gens)} (num_envs must match)"
        )
    for g, s in zip(gens, states, strict=True):
        C.set_rng_state(g, s)
