"""The compiled kernels' pieces against literal implementations: the chessboard distance, the
collision grid pasted from cached pieces, the ray ends, log det, exp."""

from __future__ import annotations

import math

import numpy as np
import pytest

from attn_cli.env import kernels as K
from attn_cli.env import numerics as N
from attn_cli.env.geometry import GridLookup, fan_angles
from attn_cli.env.maps import (
    MAP_RES,
    builtin_library,
    collision_grid,
    compose_map,
    layout_collision_grid,
    sample_map_layout,
)


def test_chessboard_distance_is_the_brute_force_minimum():
    rng = np.random.default_rng(1)
    for _ in range(25):
        ny, nx = rng.integers(3, 40, 2)
        occ = rng.random((ny, nx)) < rng.uniform(0.01, 0.3)
        scan = np.full((ny + 2, nx + 2), K.BLOCKED, dtype=np.int32)
        scan[1:-1, 1:-1] = np.where(occ, K.BLOCKED, K.NEVER)
        out = np.full((ny + 2, nx + 2), 99, dtype=np.int32)
        K.chessboard_distance(scan, out)
        blocked = np.ones((ny + 2, nx + 2), dtype=bool)  # the outside is blocked
        blocked[1:-1, 1:-1] = occ
        ys, xs = np.nonzero(blocked)
        yy, xx = np.mgrid[0:ny, 0:nx]
        ref = np.min(np.maximum(abs(yy[..., None] + 1 - ys), abs(xx[..., None] + 1 - xs)), -1)
        np.testing.assert_array_equal(out[1:-1, 1:-1], ref)
        ring = np.ones_like(out, dtype=bool)
        ring[1:-1, 1:-1] = False
        assert (out[ring] == 0).all()  # the outside reads blocked (0), like the obstacles


@pytest.mark.parametrize("name", ["dynamic", "unseen"])
@pytest.mark.parametrize("window", ["reference", "disc"])
def test_pasted_collision_grid_equals_the_full_filter(name, window):
    lib = builtin_library(name)
    rng = np.random.default_rng(0)
    for t in range(15):
        idx, rot = sample_map_layout(lib, rng)
        if t % 4 == 0:
            idx[t % 4] = -1  # an empty quadrant
        for margin in (1.0, 0.5, 2.3):
            full = collision_grid(compose_map(lib, idx, rot), margin, MAP_RES, window)
            pasted = layout_collision_grid(lib, idx, rot, margin, MAP_RES, window)
            np.testing.assert_array_equal(pasted, full)


def test_ray_ends_are_the_reference_cells():
    """The angle-addition ray ends (with their exact fallback) against GridLookup.ray_deltas,
    which takes numpy's cos and sin of each angle."""
    grid = GridLookup(np.zeros((181, 181), dtype=bool), MAP_RES, (0.0, 0.0))
    cf = np.zeros(K.NUM_CONSTANTS)
    cf[K.C_RES] = MAP_RES
    rng = np.random.default_rng(2)
    for rel, r_max in ((fan_angles(2 * np.pi), K.FAR_RANGE), (fan_angles(np.deg2rad(120)), 10.0)):
        fan = np.stack([rel, np.cos(rel), np.sin(rel)])
        for _ in range(300):
            p = rng.uniform(0.5, 72.0, 2)
            # Headings that put some ray ends on a half cell: the fallback's cases.
            h = (
                rng.uniform(-np.pi, np.pi)
                if rng.random() < 0.7
                else float(np.round(rng.uniform(-3, 3), 1))
            )
            start = grid.cell_of(p)
            dx, dy = grid.ray_deltas(p, start, rel + h, r_max)
            got = [
                K._ray_delta(
                    p[0], p[1], start[0], start[1], h, fan, j, math.cos(h), math.sin(h), r_max, cf
                )
                for j in range(len(rel))
            ]
            np.testing.assert_array_equal(np.array(got), np.stack([dx, dy], 1))


def test_logdet_and_exp_against_numpy_and_math():
    rng = np.random.default_rng(4)
    for _ in range(50):
        a = rng.normal(size=(4, 4))
        cov = a @ a.T + 0.1 * np.eye(4)
        assert N.logdet_spd(cov) == pytest.approx(np.linalg.slogdet(cov)[1], abs=1e-10)
    with pytest.raises(FloatingPointError, match="not positive definite"):
        N.logdet_spd(-np.eye(4))
    x = rng.uniform(-30, 0, 1000)
    assert N.exp_array(x).tolist() == [math.exp(v) for v in x]  # the C library's, bit for bit


def test_closest_far_from_any_start_ray_is_the_single_envs_closest_obstacle():
    """The targets' closest-obstacle search (kernels._closest_far) starts where the last one
    ended and, when that ray's hit is near, walks only the rays that can meet an obstacle
    within it; from every start ray it must give GridLookup.closest_obstacle_far's answer.
    Half the points lie within PRUNE_CELLS of an obstacle, where the pruning applies."""
    rng = np.random.default_rng(5)
    lib = builtin_library("dynamic")
    fan = fan_angles(2 * np.pi)
    table = np.stack([fan, np.cos(fan), np.sin(fan)])
    near = 0
    for _ in range(6):
        idx, rot = sample_map_layout(lib, rng)
        occ = compose_map(lib, idx, rot)
        grid = GridLookup(occ, MAP_RES, (0.0, 0.0))
        scan = np.full((occ.shape[0] + 2, occ.shape[1] + 2), K.BLOCKED, dtype=np.int16)
        scan[1:-1, 1:-1] = np.where(occ, K.BLOCKED, K.NEVER)
        free = np.zeros(scan.shape, dtype=np.uint8)
        K.chessboard_distance(scan, free)
        cf = np.zeros(K.NUM_CONSTANTS)
        cf[K.C_RES], (cf[K.C_MIN0], cf[K.C_MIN1]) = MAP_RES, grid.mapmin
        blocked = np.argwhere(occ)  # (cy, cx)
        for t in range(40):
            if t % 2:
                cy, cx = blocked[rng.integers(len(blocked))]
                p = (np.array([cx, cy]) + 0.5) * MAP_RES + rng.uniform(-4.0, 4.0, 2)
                p = np.clip(p, grid.mapmin + 0.01, grid.mapmax - 0.01)
            else:
                p = rng.uniform(grid.mapmin + 1.0, grid.mapmax - 1.0)
            if grid.blocked(*grid.cell_of(p)):
                continue
            h = rng.uniform(-np.pi, np.pi)
            ref = grid.closest_obstacle_far(p, fan + h, 1000.0)
            near += ref is not None and ref[0] <= K.PRUNE_CELLS * MAP_RES
            for start in (0, 1, 37, len(fan) - 1, int(rng.integers(len(fan)))):
                hit, d, ang, ray = K._closest_far(free, p[0], p[1], h, table, cf, start)
                assert hit == (ref is not None)
                if hit:
                    assert (d, ray) == (ref[0], ref[1]) and ang == fan[ref[1]]
    assert near >= 60
