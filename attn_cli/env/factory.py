"""Build the environment from a Hydra/OmegaConf config, with clear errors for bad keys."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import gymnasium as gym

from attn_cli import ENV_ID
from attn_cli.config import plain
from attn_cli.env.tracking_env import constructor_keys


def env_kwargs(env_cfg: Mapping[str, Any], map_name: str | None = None) -> dict[str, Any]:
    """Constructor kwargs from a config mapping; unknown keys raise, naming the valid ones."""
    kwargs = {k: (tuple(v) if isinstance(v, list) else v) for k, v in plain(env_cfg).items()}
    valid = constructor_keys()
    unknown = sorted(set(kwargs) - set(valid))
    if unknown:
        raise ValueError(f"unknown env key(s) {unknown}; valid keys: {valid}")
    if map_name is not None:
        kwargs["map"] = map_name
    return kwargs


def make_env(env_cfg: Mapping[str, Any], map_name: str | None = None, **overrides: Any) -> gym.Env:
    """``gymnasium.make(ENV_ID, ...)`` from an env config and a map name."""
    kwargs = env_kwargs(env_cfg, map_name)
    kwargs.update(overrides)
    return gym.make(ENV_ID, **kwargs)
