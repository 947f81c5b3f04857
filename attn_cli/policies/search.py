"""Map-aware heuristic baselines: a searcher, and an oracle that knows where the target is.

Both plan on the known map, as ARVI does, with a geodesic cost-to-go field (skimage's
``MCP_Geometric``, 8-connected, over the cells a robot may occupy, with a small extra cost
near obstacles for clearance) and take, each step, the collision-free motion primitive whose
next pose has the lowest cost-to-go, a heading term breaking ties towards the path.

- ``search``: tracks the belief while the target is in sight (the greedy follower's step
  rule), walks the shortest path to the belief while it is out of line of sight, and, once
  the target is not where the belief says, goes to the not yet scanned free cell with the
  most belief mass (a Gaussian of the belief's position covariance, discounted by distance).
  It is the "navigate, then explore near the belief" behaviour the paper credits ATTN with,
  written by hand; it learns nothing.
- ``oracle``: until a target is first seen, walks the shortest path to its *true* position;
  then tracks like ``search``. It cheats on purpose: its discovery rate bounds what any policy
  can reach with these motion primitives, horizon and maps, and so tells whether an
  evaluation set allows a rate like the paper's 0.93.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from scipy.ndimage import binary_dilation, uniform_filter
from skimage.graph import MCP_Geometric

from attn_cli.env.dynamics import se2_step, wrap_angle
from attn_cli.policies.base import Policy
from attn_cli.policies.baselines import GreedyPolicy, free_moves


def _check_number(key: str, value: Any, low: float, strict: bool) -> None:
    ok = isinstance(value, int | float) and not isinstance(value, bool) and np.isfinite(value)
    if not ok or value < low or (strict and value == low):
        bound = f"> {low:g}" if strict else f">= {low:g}"
        raise ValueError(f"agent.{key}={value!r}: must be a finite number {bound}")


class _FieldPlanner(Policy):
    """Shared machinery: the free-cell cost grid of the episode's map and cost-to-go fields."""

    def __init__(
        self,
        standoff: float = 2.0,
        heading_weight: float = 0.5,
        clearance_cost: float = 2.0,
        replan_dist: float = 2.0,
        edge_cost: float = 0.0,
    ):
        for key, value in (
            ("standoff", standoff),
            ("heading_weight", heading_weight),
            ("clearance_cost", clearance_cost),
            ("replan_dist", replan_dist),
            ("edge_cost", edge_cost),
        ):
            _check_number(key, value, 0.0, strict=False)
        self.heading_weight = float(heading_weight)
        self.clearance_cost = float(clearance_cost)
        self.replan_dist = float(replan_dist)
        self.edge_cost = float(edge_cost)
        self._track = GreedyPolicy(standoff=standoff, heading_weight=2.0)

    def reset(self, env: Any, seed: int) -> None:
        super().reset(env, seed)
        self._track.reset(env, seed)
        self._centres = env.grid.centres()
        blocked = env.is_collision(self._centres)
        near = binary_dilation(blocked, iterations=2) & ~blocked
        cost = np.where(blocked, np.inf, 1.0 + self.clearance_cost * near)
        self._blocked = blocked
        self._cost = cost
        # Free cells touching the collision margin (a diagonal neighbour included): a next
        # pose there costs edge_cost more, so that moves keep a cell of slack from the walls.
        self._edge = binary_dilation(blocked, structure=np.ones((3, 3), bool)) & ~blocked
        self._field: np.ndarray | None = None
        self._field_goal: np.ndarray | None = None

    def _cell(self, xy: np.ndarray) -> tuple[int, int]:
        """(cy, cx) of the grid cell holding ``xy``, clipped to the map."""
        ny, nx = self._cost.shape
        c = self.env.grid.cell_of(xy)
        return int(np.clip(c[1], 0, ny - 1)), int(np.clip(c[0], 0, nx - 1))

    def _field_to(self, goal_xy: np.ndarray) -> np.ndarray:
        """Cost-to-go [m] to ``goal_xy``, recomputed only when the goal moved."""
        goal_xy = np.asarray(goal_xy, dtype=np.float64)
        if (
            self._field is None
            or self._field_goal is None
            or np.hypot(*(goal_xy - self._field_goal)) > self.replan_dist
        ):
            cost = self._cost.copy()
            gy, gx = self._cell(goal_xy)
            cost[gy, gx] = 1.0  # a goal inside the margin (a target by a wall) stays reachable
            mcp = MCP_Geometric(cost, fully_connected=True)
            field, _ = mcp.find_costs([(gy, gx)])
            self._field = field * self.env.grid.res
            self._field_goal = goal_xy
        return self._field

    def _follow(self, pose: np.ndarray, field: np.ndarray) -> int:
        """The primitive whose collision-free next pose has the lowest cost-to-go; the heading
        term prefers facing the next cell downhill (the direction of the path)."""
        env = self.env
        best, best_cost = None, np.inf
        for a, nxt in free_moves(env, pose):
            cy, cx = self._cell(nxt[:2])
            d = field[cy, cx]
            if not np.isfinite(d):
                continue
            y0, y1, x0, x1 = max(cy - 4, 0), cy + 5, max(cx - 4, 0), cx + 5
            win = field[y0:y1, x0:x1]
            k = np.unravel_index(np.argmin(win), win.shape)
            aim = self._centres[y0 + k[0], x0 + k[1]] - nxt[:2]
            bearing = abs(float(wrap_angle(np.arctan2(aim[1], aim[0]) - nxt[2])))
            c = d + self.heading_weight * bearing + self._edge_penalty(nxt)
            if c < best_cost - 1e-12:
                best, best_cost = a, c
        if best is None:  # boxed in: turn in place
            return int(np.argmin([abs(v) + (w == 0) for v, w in env.actions]))
        return best

    def _edge_penalty(self, nxt: np.ndarray) -> float:
        """``edge_cost`` [m] if the pose ``nxt`` lies next to the collision margin, else 0."""
        if self.edge_cost == 0:
            return 0.0
        cy, cx = self._cell(nxt[:2])
        return self.edge_cost * float(self._edge[cy, cx])

    def _go(self, pose: np.ndarray, goal_xy: np.ndarray) -> int:
        """Head for ``goal_xy``: straight at it when it is in line of sight and near,
        else along the shortest path."""
        env = self.env
        d = float(np.hypot(*(goal_xy - pose[:2])))
        if d <= env.sensor_range and not env.grid.line_of_sight_blocked(pose[:2], goal_xy)[0]:
            penalty = self._edge_penalty if self.edge_cost else None
            a = self._track.act_towards(pose, goal_xy, penalty)
            v, w = env.actions[a]
            nxt = se2_step(pose, v, w, env.tau)
            # The one-step rule, unless a wall margin holds it back while still far off.
            if d <= self._track.standoff + 1.0 or np.hypot(*(goal_xy - nxt[:2])) < d - 0.3 or w:
                return a
        return self._follow(pose, self._field_to(goal_xy))


class OraclePolicy(_FieldPlanner):
    """Walks the shortest path to the true target until it is first seen, then tracks."""

    name = "oracle"

    def act(self, obs: Mapping[str, np.ndarray], info: Mapping[str, Any]) -> int:
        pose = info["agent_pose"]
        unseen = np.flatnonzero(~np.asarray(info["discovered"]))
        if unseen.size == 0:
            # Tracking, as the searcher does it (the belief is then the only goal).
            i = int(np.argmax(info["logdet_pred"]))
            return self._go(pose, info["belief_mean"][i, :2])
        targets = info["target_states"][unseen, :2]
        i = int(np.argmin(np.hypot(*(targets - pose[:2]).T)))
        return self._go(pose, targets[i])


class SearchPolicy(_FieldPlanner):
    """Track in sight, navigate to the belief, then search the unscanned cells around it."""

    name = "search"

    def __init__(
        self,
        lost_sd: float = 1.5,
        discount_dist: float = 10.0,
        view_cells: int = 13,
        search_sd: float = 10.0,
        **planner: float,
    ):
        # ``planner``: _FieldPlanner's settings (the registry lists them for a bad key)
        super().__init__(**planner)
        for key, value in (
            ("lost_sd", lost_sd),
            ("discount_dist", discount_dist),
            ("search_sd", search_sd),
        ):
            _check_number(key, value, 0.0, strict=True)
        if isinstance(view_cells, bool) or not isinstance(view_cells, int) or view_cells < 1:
            raise ValueError(f"agent.view_cells={view_cells!r}: must be an integer >= 1")
        self.lost_sd = float(lost_sd)
        self.discount_dist = float(discount_dist)
        self.view_cells = view_cells
        self.search_sd = float(search_sd)

    def reset(self, env: Any, seed: int) -> None:
        super().reset(env, seed)
        self._goal: np.ndarray | None = None
        # advise()'s own (field, goal) cache, kept apart from the one act() follows
        self._advice_cache: tuple[np.ndarray | None, np.ndarray | None] = (None, None)

    def act(self, obs: Mapping[str, np.ndarray], info: Mapping[str, Any]) -> int:
        env = self.env
        pose = info["agent_pose"]
        i = int(np.argmax(info["logdet_pred"]))
        mean, cov = info["belief_mean"][i, :2], info["belief_cov"][i, :2, :2]
        visit = env.visit_freq
        if not self._lost(info, i, visit):
            self._goal = None
            return self._go(pose, mean)
        # The target is not where the belief is: search. Keep a goal until it is scanned.
        if self._goal is not None:
            gy, gx = self._cell(self._goal)
            if visit[gy, gx] >= 0.5 or np.hypot(*(self._goal - pose[:2])) < 1.0:
                self._goal = None
        if self._goal is None:
            self._goal = self._search_goal(pose, mean, cov, visit)
            if self._goal is None:
                return self._go(pose, mean)
        return self._go(pose, self._goal)

    def _lost(self, info: Mapping[str, Any], i: int, visit: np.ndarray) -> bool:
        """Target ``i`` is not where its belief says: unseen, the belief spread past
        ``lost_sd`` and its spot already scanned (else: in sight, recently seen, or not yet
        looked at, and the searcher goes to the belief)."""
        cov = info["belief_cov"][i, :2, :2]
        sd = float(np.sqrt(np.linalg.eigvalsh(cov)[-1]))
        by, bx = self._cell(info["belief_mean"][i, :2])
        return not info["observed"][i] and sd > self.lost_sd and visit[by, bx] >= 0.5

    def advise(self, obs: Mapping[str, np.ndarray], info: Mapping[str, Any]) -> int:
        """The action with a search goal chosen afresh at this state: on a learner's states
        the remembered goal was picked from the learner's history, which its network does
        not see. The goal memory and the cost-to-go field the searcher acts on are left as
        they were (advice reuses fields of its own, so asking never changes what it does)."""
        kept = self._goal, self._field, self._field_goal
        self._goal = None
        self._field, self._field_goal = self._advice_cache
        try:
            return self.act(obs, info)
        finally:
            self._advice_cache = self._field, self._field_goal
            self._goal, self._field, self._field_goal = kept

    def _search_goal(self, pose, mean, cov, visit) -> np.ndarray | None:
        """The unscanned free cell with the most belief mass, discounted by its distance."""
        d = self._centres - mean
        # The belief's covariance grows without bound while nothing is seen; past
        # ``search_sd`` it would flatten the mass and the search would drift off.
        w, v = np.linalg.eigh(cov)
        icov = (v / np.minimum(w, self.search_sd**2)) @ v.T
        m2 = np.einsum("...i,ij,...j->...", d, icov, d)
        dist = np.hypot(*(self._centres - pose[:2]).transpose(2, 0, 1))
        mass = np.exp(-0.5 * (m2 - m2.min()))
        candidate = (visit < 0.5) & ~self._blocked
        mass[~candidate] = 0.0
        if self.view_cells > 1:  # the unscanned mass a look from there would take in
            mass = np.maximum(uniform_filter(mass, size=self.view_cells, mode="constant"), 0)
        with np.errstate(divide="ignore"):
            log_score = np.log(mass) - dist / self.discount_dist
        log_score[~candidate] = -np.inf
        k = int(np.argmax(log_score))
        if not np.isfinite(log_score.ravel()[k]):
            return None
        return self._centres.reshape(-1, 2)[k].copy()


class WatchPolicy(SearchPolicy):
    """With several targets: stand where every belief is in the field of view at once.

    The sensor's range noise (0.2 m) dominates its bearing noise (0.01 rad, 0.1 m at 10 m),
    so a target seen from 8 m is tracked almost as well as from 2 m, and J̄ is concave in the
    share of steps a target is seen (seen every other step, a target scores 0.79 of J̄ against
    0.85 when always seen and 0.04 when seen once). So the policy walks the shortest path to
    the nearest free cell from which every belief is within ``view_range``, inside a
    ``view_fov_deg`` cone and in line of sight, and there faces the beliefs' mean direction.
    Where there is no such cell, it goes to the nearest one from which every belief is within
    ``pair_range`` and in line of sight, and there turns to the most uncertain belief, so that
    it alternates between them by turning. Where neither exists (the beliefs too far apart,
    or a target not where its belief says), it acts as ``search`` (the most uncertain belief
    first). With one target it is ``search``. It counts a target as lost later than the
    searcher does (``lost_sd`` 4 m, not 1.5 m): watching from afar, the belief of a target
    seen a few steps ago is still worth walking to, and searching early cost J̄ on the
    two-target tuning sets (0.63 against 0.61 at q = 0.02).
    """

    name = "watch"

    def __init__(
        self,
        view_range: float = 8.0,
        view_fov_deg: float = 90.0,
        pair_range: float = 9.0,
        min_range: float = 1.5,
        face_weight: float = 2.0,
        lost_sd: float = 4.0,
        **search: Any,
    ):
        # ``search``: SearchPolicy's and _FieldPlanner's settings
        super().__init__(lost_sd=lost_sd, **search)
        for key, value in (
            ("view_range", view_range),
            ("view_fov_deg", view_fov_deg),
            ("pair_range", pair_range),
        ):
            _check_number(key, value, 0.0, strict=True)
        for key, value in (("min_range", min_range), ("face_weight", face_weight)):
            _check_number(key, value, 0.0, strict=False)
        self.view_range = float(view_range)
        self.view_fov = float(np.deg2rad(view_fov_deg))
        self.pair_range = float(pair_range)
        self.min_range = float(min_range)
        self.face_weight = float(face_weight)

    def act(self, obs: Mapping[str, np.ndarray], info: Mapping[str, Any]) -> int:
        means = info["belief_mean"][:, :2]
        visit = self.env.visit_freq
        if len(means) < 2 or any(self._lost(info, i, visit) for i in range(len(means))):
            return super().act(obs, info)
        pose = info["agent_pose"]
        field = self._goal_field(self._view_mask(means, cone=True))
        if field is not None:
            face = means  # every belief: face their mean direction
        else:
            field = self._goal_field(self._view_mask(means, cone=False))
            if field is None:
                return super().act(obs, info)
            face = means[[int(np.argmax(info["logdet_pred"]))]]
        self._goal = None
        cy, cx = self._cell(pose[:2])
        if field[cy, cx] > self.env.grid.res * 2:
            return self._follow(pose, field)
        return self._face(pose, field, face)

    def _view_mask(self, means: np.ndarray, cone: bool) -> np.ndarray:
        """Free cells (clear of the wall margin) with every mean in line of sight, within
        ``view_range`` and the cone (``cone``), or within ``pair_range`` (not ``cone``)."""
        far = self.view_range if cone else self.pair_range
        ok = np.zeros(self._cost.shape, dtype=bool)
        # Only the cells of the box within ``far`` of every mean can qualify.
        lo, hi = means.max(axis=0) - far, means.min(axis=0) + far
        if np.any(lo > hi):
            return ok
        (y0, x0), (y1, x1) = self._cell(lo), self._cell(hi)
        box = np.s_[y0 : y1 + 1, x0 : x1 + 1]
        d = means[None, None, :, :] - self._centres[box][:, :, None, :]  # (y, x, N, 2)
        r = np.hypot(d[..., 0], d[..., 1])
        sub = (self._cost[box] == 1.0) & np.all((r <= far) & (r >= self.min_range), axis=2)
        if cone:  # every bearing within half the cone of the beliefs' mean direction
            u = d / np.maximum(r, 1e-9)[..., None]
            c = u.sum(axis=2)
            c /= np.maximum(np.hypot(c[..., 0], c[..., 1]), 1e-9)[..., None]
            cos = np.einsum("yxnk,yxk->yxn", u, c)
            sub &= np.all(cos >= np.cos(self.view_fov / 2), axis=2)
        ok[box] = sub
        ys, xs = np.nonzero(ok)
        if ys.size:
            pts = self._centres[ys, xs]
            for m in means:
                hit = self.env.grid.line_of_sight_blocked(m, pts)
                ok[ys[hit], xs[hit]] = False
        return ok

    def _goal_field(self, ok: np.ndarray) -> np.ndarray | None:
        """Cost-to-go [m] to the nearest cell of ``ok``; None where there is none."""
        if not ok.any():
            return None
        mcp = MCP_Geometric(self._cost, fully_connected=True)
        field, _ = mcp.find_costs(list(zip(*np.nonzero(ok), strict=True)))
        return field * self.env.grid.res

    def _face(self, pose: np.ndarray, field: np.ndarray, points: np.ndarray) -> int:
        """At a goal cell: the primitive that stays there and faces the mean direction of
        ``points`` (standing still is a primitive)."""
        env = self.env
        best, best_cost = 0, np.inf
        for a, nxt in free_moves(env, pose):
            cy, cx = self._cell(nxt[:2])
            if not np.isfinite(field[cy, cx]):
                continue
            d = points - nxt[:2]
            u = d / np.maximum(np.hypot(d[:, 0], d[:, 1]), 1e-9)[:, None]
            aim = u.sum(axis=0)
            off = abs(float(wrap_angle(np.arctan2(aim[1], aim[0]) - nxt[2])))
            c = field[cy, cx] + self.face_weight * off
            if c < best_cost - 1e-12:
                best, best_cost = a, c
        return best
