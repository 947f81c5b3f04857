"""The robot's geodesic distance to the beliefs (attn_cli.env.geodesic) against a literal
breadth-first search, and as the single env and the batched one report it."""

from __future__ import annotations

from collections import deque

import gymnasium as gym
import numpy as np
import pytest

from attn_cli import ENV_ID
from attn_cli.env.geodesic import GeodesicScratch, distance_to_beliefs, geodesic_steps
from attn_cli.env.maps import MAP_RES


def literal_steps(free: np.ndarray, start, goal) -> int:
    """8-connected steps between cells (cx, cy) of ``free`` [cy, cx], ends passable."""
    ny, nx = free.shape
    dist = {goal: 0}
    todo = deque([goal])
    while todo:
        cx, cy = todo.popleft()
        for dx in (-1, 0, 1):
            for dy in (-1, 0, 1):
                c = (cx + dx, cy + dy)
                if c in dist or not (0 <= c[0] < nx and 0 <= c[1] < ny):
                    continue
                if c == start:
                    return dist[(cx, cy)] + 1
                if free[c[1], c[0]]:
                    dist[c] = dist[(cx, cy)] + 1
                    todo.append(c)
    return 0 if start == goal else -1


def test_steps_are_the_literal_breadth_first_search():
    rng = np.random.default_rng(0)
    checked = unreachable = 0
    for _ in range(40):
        ny, nx = rng.integers(4, 30, 2)
        free = rng.random((ny, nx)) > rng.uniform(0.0, 0.5)
        passable = np.pad(free, 1).astype(np.uint8)  # a ring of 0
        scratch = GeodesicScratch(passable.shape)
        for _ in range(10):
            s = (int(rng.integers(nx)), int(rng.integers(ny)))
            g = (int(rng.integers(nx)), int(rng.integers(ny)))
            got = geodesic_steps(passable, *s, *g, scratch.seen, scratch.take(1), scratch.queue)
            ref = literal_steps(free, s, g)
            assert got == ref, (s, g)
            checked += 1
            unreachable += ref < 0
    assert checked == 400 and 0 < unreachable < checked


def test_distance_is_to_the_nearest_belief_around_the_walls():
    # A wall across the map with one gap: the belief behind it is farther than it looks.
    free = np.ones((20, 20), bool)
    free[10, :] = False
    free[10, 18] = True
    passable = np.pad(free, 1).astype(np.uint8)
    scratch = GeodesicScratch(passable.shape)
    cell = lambda cx, cy: [(cx + 0.5) * MAP_RES, (cy + 0.5) * MAP_RES]  # noqa: E731
    agent = np.array([*cell(2, 5), 0.0])
    behind, beside = np.array([[*cell(2, 15), 0, 0]]), np.array([[*cell(9, 5), 0, 0]])
    origin = np.zeros(2)

    def dist(bmean):
        return distance_to_beliefs(
            passable, agent, bmean, origin, MAP_RES, scratch.seen, scratch.take(2),
            scratch.queue,
        )  # fmt: skip

    # to the gap at (18, 10): 16 steps (diagonals), then 16 back: 32 steps, not 10
    assert dist(behind) == pytest.approx(32 * MAP_RES)
    assert dist(beside) == pytest.approx(7 * MAP_RES)
    assert dist(np.vstack([behind, beside])) == pytest.approx(7 * MAP_RES)
    free[10, 18] = False  # no path: the chessboard distance between the cells
    passable[1:-1, 1:-1] = free
    assert dist(behind) == pytest.approx(10 * MAP_RES)


def test_both_envs_report_it_only_when_asked():
    env = gym.make(ENV_ID)
    assert "geodesic_to_belief" not in env.reset(seed=0)[1]
    env = gym.make(ENV_ID, geodesic_info=True)
    _, info = env.reset(seed=0)
    d = info["geodesic_to_belief"]
    a, b = info["agent_pose"][:2], info["belief_mean"][0, :2]
    chessboard = np.abs(np.floor(a / MAP_RES) - np.floor(b / MAP_RES)).max() * MAP_RES
    assert d >= chessboard - 1e-12  # no path is shorter than the chessboard distance
    vec = gym.make_vec(ENV_ID, num_envs=2, vectorization_mode="vector_entry_point")
    assert "geodesic_to_belief" not in vec.reset(seed=0)[1]
    with pytest.raises(ValueError, match="geodesic_info"):
        gym.make(ENV_ID, geodesic_info="yes")
