"""The robot's geodesic distance to the nearest belief: the shortest path through free cells,
for a potential-based shaping term (``agent.geodesic_shaping``; Ng, Harada and Russell 1999:
a reward ``gamma Phi(s') - Phi(s)`` leaves the optimal policy unchanged).

Both simulators report it as ``info["geodesic_to_belief"]`` when built with
``geodesic_info=True`` (a breadth-first search per step, so it is off by default): the number
of 8-connected steps from the robot's cell to the cell of the nearest belief mean through the
map's free cells, times the cell size, in metres. The map is known, as in the paper. Where no
path exists (a belief inside an obstacle's enclosure), the chessboard distance between the two
cells stands in. Both ends count as passable, so a belief mean over an obstacle cell is
reached from its free neighbours.

The grids are ringed as the batched simulator's (``attn_cli.env.kernels``): cell (cx, cy) is
``passable[cy + 1, cx + 1]``, and the ring is 0 (impassable).
"""

from __future__ import annotations

import math

import numpy as np

from attn_cli.env.numerics import jit


@jit
def geodesic_steps(passable, sx: int, sy: int, gx: int, gy: int, seen, stamp: int, queue) -> int:
    """8-connected steps from cell (gx, gy) to cell (sx, sy) through the cells where
    ``passable`` is nonzero, or -1 without a path. ``seen`` (int64, passable's shape) marks
    the cells this search reached with ``stamp``, which must differ from every earlier
    search's, so that nothing is cleared between searches; ``queue``: int64 scratch of
    passable's size."""
    w = passable.shape[1]
    start = (sy + 1) * w + (sx + 1)
    goal = (gy + 1) * w + (gx + 1)
    if start == goal:
        return 0
    flat_pass, flat_seen = passable.ravel(), seen.ravel()
    queue[0] = goal
    flat_seen[goal] = stamp
    head, tail, level, level_end = 0, 1, 0, 1
    while head < tail:
        if head == level_end:  # the cells of the next ring of the search
            level += 1
            level_end = tail
        c = queue[head]
        head += 1
        for d in (-w - 1, -w, -w + 1, -1, 1, w - 1, w, w + 1):
            n = c + d
            if flat_seen[n] == stamp:
                continue
            if n == start:
                return level + 1
            if flat_pass[n] == 0:
                continue
            flat_seen[n] = stamp
            queue[tail] = n
            tail += 1
    return -1


@jit
def _cell_in(v: float, origin: float, res: float, n: int) -> int:
    return min(max(int(math.floor((v - origin) / res)), 0), n - 1)


@jit
def distance_to_beliefs(passable, agent, bmean, origin, res, seen, stamp, queue) -> float:
    """The geodesic distance in metres from the robot at ``agent`` (x, y, theta) to the
    nearest of the belief means ``bmean`` (M, 4); ``stamp`` and ``stamp + 1``, ... are used,
    one per belief (see :func:`geodesic_steps`)."""
    ny, nx = passable.shape[0] - 2, passable.shape[1] - 2
    sx = _cell_in(agent[0], origin[0], res, nx)
    sy = _cell_in(agent[1], origin[1], res, ny)
    best = -1
    for i in range(bmean.shape[0]):
        gx = _cell_in(bmean[i, 0], origin[0], res, nx)
        gy = _cell_in(bmean[i, 1], origin[1], res, ny)
        d = geodesic_steps(passable, sx, sy, gx, gy, seen, stamp + i, queue)
        if d < 0:
            d = max(abs(gx - sx), abs(gy - sy))
        if best < 0 or d < best:
            best = d
    return best * res


@jit
def distances_batch(passable, agent, bmean, origin, res, envs, seen, stamp, queue, out) -> None:
    """:func:`distance_to_beliefs` of the environments ``envs`` of a batch: ``passable`` (N,
    H + 2, W + 2), ``agent`` (N, 3), ``bmean`` (N, M, 4), into ``out`` (N,); the stamps used are
    ``stamp`` on, M per environment."""
    m = bmean.shape[1]
    for j in range(envs.shape[0]):
        e = envs[j]
        out[e] = distance_to_beliefs(
            passable[e], agent[e], bmean[e], origin, res, seen, stamp + j * m, queue
        )


class GeodesicScratch:
    """The search's scratch for one grid shape, and the next unused stamp."""

    def __init__(self, shape: tuple[int, int]) -> None:
        self.seen = np.zeros(shape, dtype=np.int64)
        self.queue = np.zeros(shape[0] * shape[1], dtype=np.int64)
        self.stamp = 1

    def take(self, n: int) -> int:
        """``n`` fresh stamps; returns the first."""
        first = self.stamp
        self.stamp += n
        return first
