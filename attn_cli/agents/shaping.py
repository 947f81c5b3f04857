"""Training-only reward terms, added to the paper's reward before any scaling.

Two ways out of the single-action attractor (docs/experiments.md):

- ``count_bonus``: a per-episode count bonus on the visit-frequency map, paid while no
  target is in sight: ``count_bonus`` per cell scanned for the first time this episode
  (the simulator's ``info["new_cells"]``, which counts only scans without a target in sight).
  Where the map changes every episode, per-episode novelty is what makes exploration
  learnable (E3B, Henaff et al. 2022; NovelD, Zhang et al. 2021). ``count_bonus_scope``
  ``undiscovered`` pays it only until every target has been seen once (``info["discovered"]``;
  targets that do not start frozen count as discovered from the start), so that losing a
  target once found never pays; ``out_of_sight`` (the default) pays it whenever no target is
  in sight.
- ``collision_shaping``: a further penalty per collision on top of the simulator's
  ``collision_penalty``.
- ``geodesic_shaping``: potential-based shaping, ``gamma Phi(s') - Phi(s)`` with
  ``Phi = -geodesic_shaping * d``, d the robot's geodesic distance to the nearest belief mean
  in metres (``info["geodesic_to_belief"]``, an env built with ``geodesic_info=True``). It
  leaves the optimal policy unchanged (Ng, Harada and Russell 1999); the final step of an
  episode takes Phi of its final state (``final_info``). Phi of each episode's first state
  comes from its reset (:meth:`Shaping.begin`).

The evaluation, the validation and the logged returns keep the paper's reward.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from attn_cli.agents.envs import step_values

COUNT_BONUS_SCOPES = ("out_of_sight", "undiscovered")


def undiscovered(infos: Mapping[str, Any], ended: np.ndarray) -> np.ndarray:
    """(N,) bool: some target of the env was not yet seen this episode after this step
    (``info["discovered"]``, one flag per target; the final info where ``ended``)."""
    if "discovered" not in infos and "discovered" not in infos.get("final_info", {}):
        raise ValueError("agent.count_bonus_scope=undiscovered needs info['discovered']")
    flags = step_values(infos, "discovered", ended, default=1.0)  # an env without: all seen
    return ~(flags.reshape(len(ended), -1) != 0).all(axis=1)


class Shaping:
    """``shaping(reward, infos, ended)``: the training reward of one vector-env step."""

    def __init__(
        self,
        count_bonus: float = 0.0,
        collision_shaping: float = 0.0,
        geodesic_shaping: float = 0.0,
        gamma: float = 0.99,
        num_envs: int = 1,
        count_bonus_scope: str = "out_of_sight",
    ) -> None:
        if count_bonus_scope not in COUNT_BONUS_SCOPES:
            raise ValueError(
                f"agent.count_bonus_scope={count_bonus_scope!r}: expected one of "
                f"{', '.join(COUNT_BONUS_SCOPES)}"
            )
        self.count_bonus = float(count_bonus)
        self.count_bonus_scope = count_bonus_scope
        self.collision_shaping = float(collision_shaping)
        self.geodesic_shaping = float(geodesic_shaping)
        self.gamma = float(gamma)
        self.phi = np.full(num_envs, np.nan)  # Phi of each env's current state

    @property
    def active(self) -> bool:
        return any(
            c != 0.0 for c in (self.count_bonus, self.collision_shaping, self.geodesic_shaping)
        )

    def potential(self, infos: Mapping[str, Any], ended: np.ndarray) -> np.ndarray:
        """Phi of each env's state after this step (the final state where ``ended``)."""
        d = step_values(infos, "geodesic_to_belief", ended)
        if np.isnan(d).any():
            raise ValueError(
                "agent.geodesic_shaping needs info['geodesic_to_belief']: build the envs "
                "with geodesic_info=True"
            )
        return -self.geodesic_shaping * d

    def begin(self, infos: Mapping[str, Any], mask: np.ndarray) -> None:
        """Phi of the first states of the episodes just started where ``mask``."""
        if self.geodesic_shaping:
            started = np.asarray(mask, dtype=bool)
            self.phi[started] = self.potential(infos, np.zeros(len(started), bool))[started]

    def __call__(
        self, reward: np.ndarray, infos: Mapping[str, Any], ended: np.ndarray
    ) -> np.ndarray:
        out = np.asarray(reward, dtype=np.float64).copy()
        if self.count_bonus:
            bonus = self.count_bonus * step_values(infos, "new_cells", ended, default=0.0)
            if self.count_bonus_scope == "undiscovered":
                bonus *= undiscovered(infos, ended)
            out += bonus
        if self.collision_shaping:
            hit = step_values(infos, "collision", ended, default=0.0)
            out -= self.collision_shaping * hit
        if self.geodesic_shaping:
            if np.isnan(self.phi).any():
                raise RuntimeError("Shaping.begin must see every episode's first state")
            phi = self.potential(infos, ended)
            out += self.gamma * phi - self.phi
            self.phi = np.where(ended, np.nan, phi)  # an ended env's next Phi: its reset's
        return out
