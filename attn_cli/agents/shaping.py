"""Training-only reward terms, added to the paper's reward before any scaling.

Two ways out of the single-action attractor (docs/experiments.md):

- ``count_bonus``: a per-episode count bonus on the visit-frequency map, paid while no
  target is in sight: ``count_bonus`` per cell scanned for the first time this episode
  (the simulator's ``info["new_cells"]``, which counts only scans without a target in sight).
  Where the map changes every episode, per-episode novelty is what makes exploration
  learnable (E3B, Henaff et al. 2022; NovelD, Zhang et al. 2021).
- ``collision_shaping``: a further penalty per collision on top of the simulator's
  ``collision_penalty``.

The evaluation, the validation and the logged returns keep the paper's reward.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from attn_cli.agents.envs import step_values


class Shaping:
    """``shaping(reward, infos, ended)``: the training reward of one vector-env step."""

    def __init__(self, count_bonus: float = 0.0, collision_shaping: float = 0.0) -> None:
        self.count_bonus = float(count_bonus)
        self.collision_shaping = float(collision_shaping)

    @property
    def active(self) -> bool:
        return self.count_bonus != 0.0 or self.collision_shaping != 0.0

    def __call__(
        self, reward: np.ndarray, infos: Mapping[str, Any], ended: np.ndarray
    ) -> np.ndarray:
        out = np.asarray(reward, dtype=np.float64).copy()
        if self.count_bonus:
            out += self.count_bonus * step_values(infos, "new_cells", ended, default=0.0)
        if self.collision_shaping:
            hit = step_values(infos, "collision", ended, default=0.0)
            out -= self.collision_shaping * hit
        return out
