"""Baseline policies: uniformly random actions, and a greedy belief follower."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from attn_cli.env.dynamics import se2_step, wrap_angle
from attn_cli.policies.base import Policy


class RandomPolicy(Policy):
    """Uniformly random motion primitives."""

    name = "random"
    batchable = True

    def act(self, obs: Mapping[str, np.ndarray], info: Mapping[str, Any]) -> int:
        return int(self.rng.integers(self.env.action_space.n))


def free_moves(env: Any, pose: np.ndarray) -> list[tuple[int, np.ndarray]]:
    """(action, next pose) of every motion primitive whose move does not
    collide from ``pose`` (turning in place never does)."""
    out = []
    for a, (v, w) in enumerate(env.actions):
        nxt = se2_step(pose, v, w, env.tau)
        if v == 0 or not env.collides(nxt[0], nxt[1]):
            out.append((a, nxt))
    return out


class GreedyPolicy(Policy):
    """Turn toward the predicted belief and drive toward it, one step ahead.

    Each step it scores the next pose of every collision-free motion primitive by
    ``|distance to the belief - standoff| + heading_weight * |bearing to the belief|`` and takes
    the best (ties: the first in the action table, i.e. the faster one). With several targets
    it follows the belief whose predicted covariance has the largest log det. It knows the map
    (as ARVI does) but plans no further than one step.
    """

    name = "greedy"
    batchable = True

    def __init__(self, standoff: float = 2.0, heading_weight: float = 2.0):
        if standoff < 0:
            raise ValueError(f"agent.standoff={standoff!r} must be >= 0")
        if heading_weight < 0:
            raise ValueError(f"agent.heading_weight={heading_weight!r} must be >= 0")
        self.standoff = float(standoff)
        self.heading_weight = float(heading_weight)

    def act(self, obs: Mapping[str, np.ndarray], info: Mapping[str, Any]) -> int:
        i = int(np.argmax(info["logdet_pred"]))
        return self.act_towards(info["agent_pose"], info["belief_mean"][i, :2])

    def act_towards(
        self,
        pose: np.ndarray,
        goal: np.ndarray,
        penalty: Callable[[np.ndarray], float] | None = None,
    ) -> int:
        """The step rule for any goal point: the collision-free primitive whose next pose is
        nearest ``standoff`` from ``goal`` and faces it (plus ``penalty(next pose)`` [m])."""
        env = self.env
        best, best_cost = 0, np.inf
        for a, nxt in free_moves(env, pose):
            d = goal - nxt[:2]
            bearing = float(wrap_angle(np.arctan2(d[1], d[0]) - nxt[2]))
            cost = abs(float(np.hypot(d[0], d[1])) - self.standoff)
            cost += self.heading_weight * abs(bearing)
            if penalty is not None:
                cost += penalty(nxt)
            if cost < best_cost - 1e-12:
                best, best_cost = a, cost
        return best
