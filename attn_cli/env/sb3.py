"""Stable-Baselines3's ``VecEnv`` over the batched simulator.

    from attn_cli.env.sb3 import make_sb3_vec_env
    from stable_baselines3 import PPO
    venv = make_sb3_vec_env(num_envs=16, map="dynamic")      # any TargetTrackingEnv argument
    PPO("MultiInputPolicy", venv, n_steps=128).learn(10_000)

SB3 resets finished environments itself and expects the next episode's observation, with the
last one in ``infos[i]["terminal_observation"]`` and ``infos[i]["TimeLimit.truncated"]``: the
batched env's same-step autoreset, so this is a thin translation. ``VecMonitor`` and
``VecNormalize`` wrap it as any SB3 ``VecEnv``. Needs ``pip install -e '.[control]'``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

try:
    from stable_baselines3.common.vec_env.base_vec_env import VecEnv
except ImportError as e:  # pragma: no cover - the optional extra
    raise ImportError(
        "attn_cli.env.sb3 needs Stable-Baselines3: pip install -e '.[control]'"
    ) from e

from attn_cli.env.vector_env import INFO_KEYS, TargetTrackingVectorEnv


class SB3VecEnv(VecEnv):
    """``TargetTrackingVectorEnv`` as an SB3 ``VecEnv``. ``info_keys``: which of the
    simulator's info entries to copy into each environment's info dict (none by default:
    SB3 reads only its own keys, and copying costs time)."""

    def __init__(self, venv: TargetTrackingVectorEnv, info_keys: Sequence[str] = ()):
        unknown = sorted(set(info_keys) - set(INFO_KEYS))
        if unknown:
            raise ValueError(f"info_keys: unknown {unknown}; valid: {list(INFO_KEYS)}")
        self.venv = venv
        self.info_keys = tuple(info_keys)
        self.render_mode = venv.render_mode
        super().__init__(venv.num_envs, venv.single_observation_space, venv.single_action_space)
        self._actions: np.ndarray | None = None

    def reset(self):
        seeds = self._seeds
        seed = None if all(s is None for s in seeds) else list(seeds)
        options = None if not any(self._options) else [o or None for o in self._options]
        obs, info = self.venv.reset(seed=seed, options=options)
        self._reset_seeds()
        self._reset_options()
        self.reset_infos = self._infos(info)
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions).reshape(self.num_envs).astype(np.int64)

    def step_wait(self):
        obs, reward, term, trunc, info = self.venv.step(self._actions)
        infos = self._infos(info)
        done = term | trunc
        for i in np.flatnonzero(done):
            infos[i]["terminal_observation"] = info["final_obs"][i]
            infos[i]["TimeLimit.truncated"] = bool(trunc[i] and not term[i])
        return obs, reward.astype(np.float32), done, infos

    def _infos(self, info: dict[str, Any]) -> list[dict[str, Any]]:
        return [{k: info[k][i] for k in self.info_keys} for i in range(self.num_envs)]

    def close(self) -> None:
        self.venv.close()

    # The per-environment attributes are those of each slot's single env.
    def get_attr(self, attr_name, indices=None):
        if attr_name == "render_mode":
            return [self.render_mode] * len(list(self._get_indices(indices)))
        return [getattr(self.venv.envs[i], attr_name) for i in self._get_indices(indices)]

    def set_attr(self, attr_name, value, indices=None) -> None:
        for i in self._get_indices(indices):
            setattr(self.venv.envs[i], attr_name, value)

    def env_method(self, method_name, *method_args, indices=None, **method_kwargs):
        return [
            getattr(self.venv.envs[i], method_name)(*method_args, **method_kwargs)
            for i in self._get_indices(indices)
        ]

    def env_is_wrapped(self, wrapper_class, indices=None):
        return [False for _ in self._get_indices(indices)]

    def get_images(self):
        return [self.venv.render()]


def make_sb3_vec_env(num_envs: int = 1, info_keys: Sequence[str] = (), **env_kwargs) -> SB3VecEnv:
    """An SB3 ``VecEnv`` of ``num_envs`` batched environments (``env_kwargs``: every
    argument of ``TargetTrackingEnv``)."""
    return SB3VecEnv(TargetTrackingVectorEnv(num_envs=num_envs, **env_kwargs), info_keys)
