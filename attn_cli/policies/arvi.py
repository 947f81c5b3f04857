"""ARVI (Anytime Reduced Value Iteration): the paper's search-based planning baseline.

A reimplementation from the math of the ARVI paper (Schlotfeldt et al., RA-L 2018) and the
behaviour of the InfoPlanner C++ library's `PlanARVI` (bitbucket.org/brentsc/infoplanner) as
coco66/ttenv runs it (`ttenv/infoplanner_python/infoplanner.py`). The planner searches
sequences of the 12 motion primitives over ``horizon`` steps and minimizes Σ_t log det of the
planned posterior covariance, computed by the Kalman covariance recursion linearised at the
open-loop predicted belief means A^t m (no ζ term, no clipping). A measurement is assumed
wherever the predicted mean is within range, inside the field of view and in line of sight. The
tree is built layer by layer: a greedy pass first (not time-limited), then passes with a
shrinking crossing radius δ that open more nodes per depth, until the budget (wall time or a
node count) is used up.

Everything is batched per tree layer in numpy: one prediction and one log det per parent, the
12 children's updates by the matrix determinant lemma, collision and line of sight as gathers.

Modes: ``ttenv`` (the default) keeps the quirks of the implementation the authors ran (ε = ∞,
so pruning is purely spatial; the state metric sqrt(dxy² + 1) that ignores heading; one
first-arrival representative per grid cell; no early exit); ``paper`` uses a proper SE(2)
metric, a finite ε with a positive-semidefinite redundancy test and every node as a candidate.
Each quirk is its own switch in :class:`ARVIConfig`.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, fields, replace
from typing import Any

import numpy as np
from scipy.spatial import cKDTree

from attn_cli.env.dynamics import (
    TAU,
    action_table,
    noise_covariance,
    transition_matrix,
    wrap_angle,
)
from attn_cli.env.geometry import bresenham_offsets
from attn_cli.policies.base import Policy

MODES = ("ttenv", "paper")
METRICS = ("ttenv", "se2")
REDUNDANCY = ("diag", "psd")


@dataclass(frozen=True)
class ARVIConfig:
    """ARVI's parameters. Defaults: the ATTN authors' configuration (coco66/ttenv
    `ttenv/infoplanner_python/infoplanner.py`: T = 12, delta = 3, eps = inf;
    `pub/eval_anytime_planner.py` on branch dev: `--arvi_time 0.5`, `--n_controls 5`;
    paper Sec. V-A)."""

    horizon: int = 12
    delta: float = 3.0  # initial crossing threshold δ
    eps: float = math.inf  # initial redundancy tolerance ε (∞: pruning ignores covariances)
    budget_s: float | None = 0.5  # wall time per plan after the greedy pass; None: no limit
    budget_nodes: int | None = None  # node budget per plan (deterministic); None: no limit
    n_controls: int = 5  # planned controls executed open-loop before re-planning
    delta_step: float = 0.05
    eps_step: float = 0.5
    metric: str = "ttenv"  # ttenv: sqrt(dxy² + 1) (heading ignored) | se2: xy + heading
    heading_scale: float = 1.0  # se2 metric: metres per unit of 2 sin(dθ/2)
    first_arrival: bool = True  # one representative per grid cell: the first node to reach it
    redundancy: str = "diag"  # with finite ε: diag (InfoPlanner's quick test) | psd
    early_exit: bool = False  # stop once δ and ε reach 0 (the C++ tests the input δ: never)
    range_offset: float = 0.001  # added to r in the Jacobian's denominators (C++)
    micro_samples: int = 10  # points along a primitive checked against the occupancy grid
    max_nodes: int = 1_500_000  # memory cap per plan

    def __post_init__(self) -> None:
        if self.horizon < 1:
            raise ValueError(f"horizon={self.horizon!r} must be >= 1")
        if not 1 <= self.n_controls <= self.horizon:
            raise ValueError(f"n_controls={self.n_controls!r} must be in [1, horizon]")
        if self.delta < 0 or self.eps < 0:
            raise ValueError(f"delta={self.delta!r} and eps={self.eps!r} must be >= 0")
        if self.budget_s is not None and self.budget_s < 0:
            raise ValueError(f"budget_s={self.budget_s!r} must be >= 0 (or null)")
        if self.budget_nodes is not None and self.budget_nodes < 0:
            raise ValueError(f"budget_nodes={self.budget_nodes!r} must be >= 0 (or null)")
        if self.metric not in METRICS:
            raise ValueError(f"metric={self.metric!r} is not one of {list(METRICS)}")
        if self.redundancy not in REDUNDANCY:
            raise ValueError(f"redundancy={self.redundancy!r} is not one of {list(REDUNDANCY)}")
        if self.micro_samples < 1:
            raise ValueError(f"micro_samples={self.micro_samples!r} must be >= 1")

    @classmethod
    def for_mode(cls, mode: str = "ttenv", **overrides: Any) -> ARVIConfig:
        """The configuration of a mode (``ttenv`` or ``paper``) with overrides."""
        if mode not in MODES:
            raise ValueError(f"mode={mode!r} is not one of {list(MODES)}")
        base = cls()
        if mode == "paper":
            base = replace(
                base, metric="se2", first_arrival=False, eps=2.0, redundancy="psd",
                early_exit=True, range_offset=0.0,
            )  # fmt: skip
        valid = [f.name for f in fields(cls)]
        unknown = sorted(set(overrides) - set(valid))
        if unknown:
            raise ValueError(f"unknown ARVI key(s) {unknown}; valid keys: {valid}")
        return replace(base, **overrides)


@dataclass
class PlanResult:
    """A plan: the actions in execution order and what the search did."""

    actions: list[int]
    cost: float  # Σ over depths of Σ_i log det of the planned posterior
    poses: np.ndarray  # (horizon, 3) planned poses
    passes: int  # anytime passes completed after the greedy pass
    delta: float  # δ of the last pass started
    nodes: int  # nodes generated
    expanded: int  # nodes expanded
    opened_per_depth: list[int] = field(default_factory=list)
    elapsed_s: float = 0.0
    greedy_s: float = 0.0


class _Layer:
    """Append-only structure of arrays for the nodes of one depth."""

    def __init__(self, n_targets: int, cap: int = 64):
        self.n = 0
        self.pose = np.empty((cap, 3))
        self.cov = np.empty((cap, n_targets, 4, 4))
        self.g = np.empty(cap)
        self.parent = np.empty(cap, dtype=np.int64)
        self.action = np.empty(cap, dtype=np.int64)
        self.open = np.zeros(cap, dtype=bool)
        self.closed = np.zeros(cap, dtype=bool)
        self.rep = np.zeros(cap, dtype=bool)
        self.d_open = np.full(cap, np.inf)
        self.seen_cells: set[int] | np.ndarray | None = None

    _ARRAYS = ("pose", "cov", "g", "parent", "action", "open", "closed", "rep", "d_open")

    def grow(self, extra: int) -> None:
        need = self.n + extra
        cap = len(self.g)
        if need <= cap:
            return
        new = max(need, 2 * cap)
        for name in self._ARRAYS:
            old = getattr(self, name)
            arr = np.empty((new, *old.shape[1:]), dtype=old.dtype)
            arr[: self.n] = old[: self.n]
            if name in ("open", "closed", "rep"):
                arr[self.n :] = False
            elif name == "d_open":
                arr[self.n :] = np.inf
            setattr(self, name, arr)


class ARVIPlanner:
    """ARVI over a fixed map and belief model (see the module docstring).

    ``grid`` is the environment's GridLookup (occupancy, for micro-samples and line of sight);
    ``is_collision`` the environment's vectorized collision test of end positions, so that a
    planned move is never one the environment refuses.
    """

    def __init__(
        self,
        config: ARVIConfig,
        grid,
        is_collision,
        q_b: float,
        sensor_range: float = 10.0,
        fov: float = 2 * np.pi / 3,
        sensor_sd: tuple[float, float] = (0.2, 0.01),
        tau: float = TAU,
    ):
        self.cfg = config
        self.grid = grid
        self.is_collision = is_collision
        self.tau = float(tau)
        self.A = transition_matrix(tau)
        self.W = noise_covariance(q_b, tau)
        self.R = np.diag(np.square(sensor_sd))
        self.logdet_r = float(np.log(np.linalg.det(self.R)))
        self.sensor_range = float(sensor_range)
        self.half_fov = float(fov) / 2.0
        acts = action_table()
        self.v, self.w = acts[:, 0], acts[:, 1]
        self.moving = self.v > 0
        # Body-frame end displacement and micro-samples of every primitive (exact arcs).
        s = np.linspace(tau / config.micro_samples, tau, config.micro_samples)
        self.micro = np.stack([self._arc(self.v, self.w, si) for si in s], axis=1)  # (12, S, 3)
        self.end = self.micro[:, -1]  # (12, 3)

    @staticmethod
    def _arc(v: np.ndarray, w: np.ndarray, s: float) -> np.ndarray:
        """Pose reached after time s from the origin with speeds (v, w): the sinc form."""
        half = w * s / 2
        sinc = np.where(np.abs(half) > 1e-12, np.sin(half) / np.where(half == 0, 1, half), 1.0)
        d = v * s * sinc
        return np.stack([d * np.cos(half), d * np.sin(half), w * s], axis=-1)

    def end_pose(self, pose: np.ndarray, a: int) -> np.ndarray:
        """The pose primitive ``a`` reaches from ``pose`` (3,)."""
        c, s = math.cos(pose[2]), math.sin(pose[2])
        ex, ey, et = self.end[a]
        return np.array(
            [pose[0] + c * ex - s * ey, pose[1] + s * ex + c * ey, float(wrap_angle(pose[2] + et))]
        )

    # ------------------------------------------------------------------ plan --------------
    def plan(self, pose: np.ndarray, mean: np.ndarray, cov: np.ndarray) -> PlanResult:
        """Plan from robot ``pose`` (3,) and the *predicted* beliefs ``mean`` (N, 4) and
        ``cov`` (N, 4, 4) of the next step (what the environment reports): depth 1 updates
        them directly, deeper depths predict first; the linearisation points are A^(t-1) m."""
        cfg = self.cfg
        t0 = time.perf_counter()
        mean = np.asarray(mean, dtype=np.float64)
        n_tg = mean.shape[0]
        self._yhat = [None, mean.copy()]
        for _ in range(2, cfg.horizon + 1):
            self._yhat.append(self._yhat[-1] @ self.A.T)
        self.layers = [_Layer(n_tg) for _ in range(cfg.horizon + 1)]
        root = self.layers[0]
        root.grow(1)
        root.pose[0] = pose
        root.cov[0] = cov
        root.g[0] = 0.0
        root.parent[0] = -1
        root.action[0] = -1
        root.open[0] = root.rep[0] = True
        root.d_open[0] = 0.0
        root.n = 1
        for layer in self.layers:
            layer.seen_cells = np.zeros(self.grid.nx * self.grid.ny, dtype=bool)
        self.nodes = 1
        self.expanded = 0
        self._deadline = math.inf
        self._node_limit = math.inf

        self._improve(math.inf, math.inf)  # greedy pass: not limited
        t_greedy = time.perf_counter() - t0
        if cfg.budget_s is not None:
            self._deadline = time.perf_counter() + cfg.budget_s
        if cfg.budget_nodes is not None:
            self._node_limit = self.nodes + cfg.budget_nodes
        delta, eps = float(cfg.delta), float(cfg.eps)
        passes = 0
        last_delta = math.inf
        while not self._out():
            last_delta = delta
            work = self._improve(eps, delta)
            passes += 1
            if cfg.early_exit and delta == 0 and eps == 0:
                break
            if not work and delta == 0 and (eps == 0 or math.isinf(eps)):
                break  # nothing left that a later pass could open or expand
            delta = max(delta - cfg.delta_step, 0.0)
            eps = max(eps - cfg.eps_step, 0.0)
        return self._result(passes, last_delta, time.perf_counter() - t0, t_greedy)

    def _out(self) -> bool:
        return (
            time.perf_counter() >= self._deadline
            or self.nodes >= self._node_limit
            or self.nodes >= self.cfg.max_nodes
        )

    def _result(self, passes: int, delta: float, elapsed: float, greedy: float) -> PlanResult:
        T = self.cfg.horizon
        depth = T if self.layers[T].n else 1
        L = self.layers[depth]
        elig = L.rep[: L.n] if self.cfg.first_arrival else np.ones(L.n, dtype=bool)
        idx = np.flatnonzero(elig)
        best = int(idx[np.argmin(L.g[idx])])  # argmin: ties go to the first inserted
        actions, poses = [], []
        k = best
        for t in range(depth, 0, -1):
            lay = self.layers[t]
            actions.append(int(lay.action[k]))
            poses.append(lay.pose[k].copy())
            k = int(lay.parent[k])
        return PlanResult(
            actions=actions[::-1],
            cost=float(L.g[best]),
            poses=np.array(poses[::-1]),
            passes=passes,
            delta=delta,
            nodes=self.nodes,
            expanded=self.expanded,
            opened_per_depth=[int(lay.open[: lay.n].sum()) for lay in self.layers],
            elapsed_s=elapsed,
            greedy_s=greedy,
        )

    def rollout(
        self, pose: np.ndarray, mean: np.ndarray, cov: np.ndarray, actions: list[int]
    ) -> tuple[float, np.ndarray]:
        """The planner's cost and posterior covariances (len(actions), N, 4, 4) of one action
        sequence, by the same recursion the search uses (collisions are not checked)."""
        mean = np.asarray(mean, dtype=np.float64)
        yh = mean.copy()
        p = np.asarray(cov, dtype=np.float64)[None].copy()
        x = np.asarray(pose, dtype=np.float64).copy()
        total, covs = 0.0, []
        for t, a in enumerate(actions):
            if t > 0:
                p = self.A @ p @ self.A.T + self.W
                yh = yh @ self.A.T
            x = self.end_pose(x, a)
            ld = np.linalg.slogdet(p)[1]
            for i in range(len(yh)):
                self._update(p, ld, i, yh[i], x[:1], x[1:2], x[2:3])
            total += float(ld.sum())
            covs.append(p[0].copy())
        return total, np.array(covs)

    # ------------------------------------------------------------------ one pass ----------
    def _improve(self, eps: float, delta: float) -> bool:
        """ImprovePath: expand the open, unexpanded nodes depth by depth, opening nodes of each
        depth with the crossing radius of δ. Returns whether it expanded or opened anything."""
        work = False
        T = self.cfg.horizon
        for t in range(1, T + 1):
            if self._out():
                return work
            prev = self.layers[t - 1]
            todo = np.flatnonzero(prev.open[: prev.n] & ~prev.closed[: prev.n])
            for start in range(0, len(todo), 2048):
                if start and self._out():
                    return True
                self._expand(t, todo[start : start + 2048])
                work = True
            if t < T and self.layers[t].n:
                work |= self._prune(t, eps, delta)
        return work

    def _expand(self, t: int, parents: np.ndarray) -> None:
        """Generate the collision-free children of ``parents`` (depth t-1) at depth t."""
        prev, lay = self.layers[t - 1], self.layers[t]
        pp = prev.pose[parents]
        c, s = np.cos(pp[:, 2])[:, None], np.sin(pp[:, 2])[:, None]
        ex, ey = self.end[:, 0][None], self.end[:, 1][None]
        cx = pp[:, 0, None] + c * ex - s * ey
        cy = pp[:, 1, None] + s * ex + c * ey
        ok = ~(self.is_collision(np.stack([cx, cy], axis=-1)) & self.moving[None])
        # Micro-samples against the raw occupancy: a primitive may not cut through a wall.
        mx, my = self.micro[None, :, :, 0], self.micro[None, :, :, 1]
        px = pp[:, 0, None, None] + c[..., None] * mx - s[..., None] * my
        py = pp[:, 1, None, None] + s[..., None] * mx + c[..., None] * my
        cells = self.grid.cell_of(np.stack([px, py], axis=-1))
        hit = self.grid.blocked(cells[..., 0], cells[..., 1]).any(axis=-1)
        ok &= ~(hit & self.moving[None])
        prev.closed[parents] = True
        self.expanded += len(parents)
        pi, ki = np.nonzero(ok)  # parent-major, primitive-minor: the insertion order
        m = len(pi)
        if m == 0:
            return
        # One prediction (and one log det) per parent; depth 1 starts from the given
        # predicted belief.
        prior = prev.cov[parents]
        if t > 1:
            prior = self.A @ prior @ self.A.T + self.W
        sign, ld_prior = np.linalg.slogdet(prior)
        cov = prior[pi]
        ld = ld_prior[pi].copy()
        x, y = cx[pi, ki], cy[pi, ki]
        th = wrap_angle(pp[pi, 2] + self.end[ki, 2])
        for i, yh in enumerate(self._yhat[t]):
            self._update(cov, ld, i, yh, x, y, th)
        g = prev.g[parents][pi] + ld.sum(axis=1)

        lay.grow(m)
        sl = slice(lay.n, lay.n + m)
        lay.pose[sl, 0], lay.pose[sl, 1], lay.pose[sl, 2] = x, y, th
        lay.cov[sl] = cov
        lay.g[sl] = g
        lay.parent[sl] = parents[pi]
        lay.action[sl] = ki
        # First arrival per grid cell (quirk Q3).
        cell = self.grid.cell_of(np.stack([x, y], axis=-1))
        flat = np.clip(cell[:, 1], 0, self.grid.ny - 1) * self.grid.nx + np.clip(
            cell[:, 0], 0, self.grid.nx - 1
        )
        uniq, first = np.unique(flat, return_index=True)
        fresh = ~lay.seen_cells[uniq]
        rep = np.zeros(m, dtype=bool)
        rep[first[fresh]] = True
        lay.seen_cells[uniq] = True
        lay.rep[sl] = rep
        # Distance to the nearest open node of this depth (the crossing test's cache).
        op = np.flatnonzero(lay.open[: lay.n])
        if op.size:
            d, _ = cKDTree(self._embed(lay, op)).query(self._embed_xyz(x, y, th))
            lay.d_open[sl] = d
        lay.n += m
        self.nodes += m

    def _update(self, cov, ld, i, yh, x, y, th) -> None:
        """Kalman update of target i's covariance in place where its predicted mean yh is
        visible from the children; ld gets log det by the determinant lemma."""
        dx, dy = yh[0] - x, yh[1] - y
        r = np.hypot(dx, dy)
        bearing = wrap_angle(np.arctan2(dy, dx) - th)
        vis = (r > 0) & (r < self.sensor_range) & (np.abs(bearing) < self.half_fov)
        cand = np.flatnonzero(vis)
        if cand.size:
            vis[cand[self._los_blocked(x[cand], y[cand], yh)]] = False
        idx = np.flatnonzero(vis)
        if idx.size == 0:
            return
        ro = r[idx] + self.cfg.range_offset
        jx, jy = dx[idx], dy[idx]
        jac = np.stack(
            [np.stack([jx / ro, jy / ro], -1), np.stack([-jy / ro**2, jx / ro**2], -1)], axis=1
        )  # (k, 2, 2) over the position block
        p = cov[idx, i]
        ph = p[:, :, :2] @ np.transpose(jac, (0, 2, 1))  # P Hᵀ, (k, 4, 2)
        s_ = jac @ ph[:, :2, :] + self.R
        det = s_[:, 0, 0] * s_[:, 1, 1] - s_[:, 0, 1] * s_[:, 1, 0]
        inv = np.empty_like(s_)
        inv[:, 0, 0], inv[:, 1, 1] = s_[:, 1, 1] / det, s_[:, 0, 0] / det
        inv[:, 0, 1], inv[:, 1, 0] = -s_[:, 0, 1] / det, -s_[:, 1, 0] / det
        k_gain = ph @ inv
        new = p - k_gain @ np.transpose(ph, (0, 2, 1))
        cov[idx, i] = 0.5 * (new + np.transpose(new, (0, 2, 1)))
        ld[idx, i] += self.logdet_r - np.log(det)

    def _los_blocked(self, x: np.ndarray, y: np.ndarray, target: np.ndarray) -> np.ndarray:
        """Bresenham line of sight from many robot positions to one point, as the
        environment's sensor tests it (robot cell to target cell, both included)."""
        sa = self.grid.cell_of(np.stack([x, y], axis=-1))
        sb = self.grid.cell_of(np.asarray(target[:2]))
        d = sb[None, :] - sa
        n = int(np.abs(d).max())
        ox, oy, valid = bresenham_offsets(d[:, 0], d[:, 1], np.arange(n + 1))
        hit = self.grid.blocked(ox + sa[:, 0, None], oy + sa[:, 1, None]) & valid
        return hit.any(axis=1)

    # ------------------------------------------------------------------ pruning -----------
    def _embed_xyz(self, x, y, th) -> np.ndarray:
        if self.cfg.metric == "ttenv":
            return np.stack([x, y], axis=-1)
        h = self.cfg.heading_scale
        return np.stack([x, y, h * np.cos(th), h * np.sin(th)], axis=-1)

    def _embed(self, lay: _Layer, idx) -> np.ndarray:
        p = lay.pose[idx]
        return self._embed_xyz(p[..., 0], p[..., 1], p[..., 2])

    def _radius(self, delta: float) -> float | None:
        """Crossing radius in the embedding, or None when nothing can cross (ttenv metric with
        δ < 1: its heading term is a constant 1)."""
        if math.isinf(delta):
            return math.inf
        if self.cfg.metric == "ttenv":
            return math.sqrt(delta * delta - 1.0) if delta >= 1.0 else None
        return delta

    def _open(self, lay: _Layer, k: int, emb: np.ndarray, tree, rho: float) -> None:
        lay.open[k] = True
        lay.d_open[k] = 0.0
        if math.isinf(rho) or tree is None:
            d = np.linalg.norm(emb[: lay.n] - emb[k], axis=1)
            np.minimum(lay.d_open[: lay.n], d, out=lay.d_open[: lay.n])
            return
        near = np.asarray(tree.query_ball_point(emb[k], rho), dtype=np.int64)
        if near.size:
            d = np.linalg.norm(emb[near] - emb[k], axis=1)
            lay.d_open[near] = np.minimum(lay.d_open[near], d)

    def _prune(self, t: int, eps: float, delta: float) -> bool:
        """Open the best node of depth t, then every node not crossing an open one (or, with
        finite ε, not redundant with those it crosses), in order of cost."""
        lay = self.layers[t]
        n = lay.n
        opened = False
        emb = self._embed(lay, slice(0, n))
        elig = lay.rep[:n] if self.cfg.first_arrival else np.ones(n, dtype=bool)
        idx = np.flatnonzero(elig)
        best = int(idx[np.argmin(lay.g[idx])])
        rho = self._radius(delta)
        if not lay.open[best]:
            self._open(lay, best, emb, None, math.inf if rho is None else rho)
            opened = True
        if rho is None:  # nothing crosses: everything opens
            rest = ~lay.open[:n]
            opened |= bool(rest.any())
            lay.open[:n] = True
            lay.d_open[:n] = 0.0
            return opened
        if math.isinf(rho):
            return opened
        cand = ~lay.open[:n]
        if math.isinf(eps):
            cand &= lay.d_open[:n] > rho
        cidx = np.flatnonzero(cand)
        if cidx.size == 0:
            return opened
        cidx = cidx[np.argsort(lay.g[cidx], kind="stable")]  # by cost, ties by insertion
        if not math.isinf(eps):
            return self._prune_redundant(lay, cidx, emb, rho, eps) or opened
        tree = cKDTree(emb)
        for j, c in enumerate(cidx):
            if j % 256 == 255 and self._out():
                break
            c = int(c)
            if lay.d_open[c] > rho:
                self._open(lay, c, emb, tree, rho)
                opened = True
        return opened

    def _prune_redundant(self, lay: _Layer, cidx, emb, rho: float, eps: float) -> bool:
        """Finite ε: open each candidate that crosses no open node or is not ε-redundant with
        one it crosses. Batched against the open set at the start of the pass (candidates
        opened in the same pass do not prune each other: a deviation from the sequential
        rule, made so that the covariance tests run as one array operation)."""
        n = lay.n
        op = np.flatnonzero(lay.open[:n])
        near = cKDTree(emb[op]).query_ball_point(emb[cidx], rho)
        counts = np.fromiter((len(v) for v in near), dtype=np.int64, count=len(cidx))
        keep = counts == 0
        pairs_c = np.repeat(np.arange(len(cidx)), counts)
        if pairs_c.size:
            pairs_q = op[np.concatenate([np.asarray(v, dtype=np.int64) for v in near if v])]
            red = np.zeros(len(cidx), dtype=bool)
            for s in range(0, pairs_c.size, 20000):
                pc, pq = pairs_c[s : s + 20000], pairs_q[s : s + 20000]
                hit = self._redundant_pairs(lay.cov[cidx[pc]], lay.cov[pq], eps)
                red[pc[hit]] = True
            keep |= (counts > 0) & ~red
        new = cidx[keep]
        if new.size == 0:
            return False
        lay.open[new] = True
        lay.d_open[new] = 0.0
        return True

    def _redundant_pairs(self, cov: np.ndarray, other: np.ndarray, eps: float) -> np.ndarray:
        """Per pair: Σ is ε-redundant with respect to Σ' (variant `diag`: InfoPlanner's
        `checkRedundancyQuick`, a diagonal test; otherwise pairwise PSD, a sufficient condition
        for the eps-algebraic redundancy of RVI, Atanasov et al., ICRA 2014)."""
        diff = cov - other  # (P, N, 4, 4)
        if self.cfg.redundancy == "diag":
            dg = np.diagonal(diff, axis1=-2, axis2=-1)
            return np.all(dg >= -eps, axis=(1, 2))
        lam = np.linalg.eigvalsh(diff + eps * np.eye(4))
        return np.all(lam[..., 0] >= -1e-12, axis=1)


class ARVIPolicy(Policy):
    """ARVI as an evaluation agent: plans every ``n_controls`` steps (or when the plan runs
    out) from the environment's pose, predicted beliefs, map and belief model, and executes
    the plan open-loop in between, as the ATTN authors ran it.

    One addition: when the next planned move would collide from where the robot actually is
    (the environment refused an earlier move, e.g. one within 1 m of a target, so the robot is
    not where the plan put it), it re-plans at once. The C++ robot always followed its plan.
    """

    name = "arvi"

    @classmethod
    def settings(cls) -> list[str]:
        """``mode`` and the planner's settings (``overrides`` go to ARVIConfig)."""
        return ["mode", *(f.name for f in fields(ARVIConfig))]

    def __init__(self, mode: str = "ttenv", **overrides: Any):
        self.config = ARVIConfig.for_mode(mode, **overrides)
        self.mode = mode
        self.last: PlanResult | None = None
        self.plans: list[PlanResult] = []

    def reset(self, env: Any, seed: int) -> None:
        self.env = env
        self.planner = ARVIPlanner(
            self.config,
            env.grid,
            env.is_collision,
            q_b=env.q_b,
            sensor_range=env.sensor_range,
            fov=env.fov,
            sensor_sd=tuple(np.sqrt(np.diag(env.R))),
            tau=env.tau,
        )
        self.queue: list[int] = []
        self.step = 0
        self.plans = []

    def act(self, obs, info) -> int:
        pose = np.asarray(info["agent_pose"], dtype=np.float64)
        if self.step % self.config.n_controls == 0 or not self.queue or self._blocked(pose):
            self.last = self.planner.plan(pose, info["belief_mean"], info["belief_cov"])
            self.plans.append(self.last)
            self.queue = list(self.last.actions[: self.config.n_controls])
            self.step = 0
        self.step += 1
        return int(self.queue.pop(0))

    def _blocked(self, pose: np.ndarray) -> bool:
        """Whether the next queued move collides from ``pose``."""
        a = self.queue[0] if self.queue else None
        if a is None or self.planner.end[a, 0] == 0.0 and self.planner.end[a, 1] == 0.0:
            return False
        return bool(self.env.is_collision(self.planner.end_pose(pose, a)[:2]))
