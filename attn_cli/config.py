"""Config helpers shared by the command-line jobs."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from omegaconf import OmegaConf


def plain(cfg: Mapping[str, Any]) -> dict[str, Any]:
    """A plain, resolved ``dict`` of an OmegaConf node or any mapping."""
    if OmegaConf.is_config(cfg):
        return dict(OmegaConf.to_container(cfg, resolve=True))
    return dict(cfg)
