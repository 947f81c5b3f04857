"""Grid geometry against literal, loop-by-loop implementations of coco66/ttenv
`ttenv/maps/map_utils.py` (`bresenham2D`, `is_collision`, `se2_to_cell`)."""

import math

import numpy as np
import pytest

from attn_cli.env.geometry import GridLookup, bresenham_line, fan_angles
from attn_cli.env.maps import (
    ROTATIONS_DEG,
    builtin_library,
    collision_grid,
    compose_map,
    sample_map_layout,
)

RES = 0.4


def spec_bresenham(s, e):
    """The error-term recurrence of `bresenham2D` in coco66/ttenv `ttenv/maps/map_utils.py`,
    written out: error terms e_k = (floor(dx/2) - k dy) mod dx."""
    sx, sy = s
    ex, ey = e
    dx, dy = abs(ex - sx), abs(ey - sy)
    steep = dy > dx
    if steep:
        dx, dy = dy, dx
    incs = [0] * (dx + 1)
    if dy != 0:
        err = [(dx // 2 - k * dy) % dx for k in range(dx + 1)]
        for k in range(1, dx + 1):
            incs[k] = 1 if err[k] - err[k - 1] >= 0 else 0
    cells = []
    minor = 0
    step_x = 1 if ex >= sx else -1
    step_y = 1 if ey >= sy else -1
    for k in range(dx + 1):
        minor += incs[k]
        if steep:
            cells.append((sx + minor * step_x, sy + k * step_y))
        else:
            cells.append((sx + k * step_x, sy + minor * step_y))
    return cells


def test_bresenham_matches_the_spec_recurrence():
    rng = np.random.default_rng(0)
    cases = [((0, 0), (0, 0)), ((0, 0), (5, 5)), ((3, 4), (3, -7)), ((0, 0), (7, 2))]
    cases += [
        (tuple(rng.integers(-30, 30, 2)), tuple(rng.integers(-30, 30, 2))) for _ in range(300)
    ]
    for s, e in cases:
        got = [tuple(c) for c in bresenham_line(s, e)]
        assert got == spec_bresenham(s, e), (s, e)


def test_bresenham_endpoints_and_connectivity():
    line = bresenham_line((2, 3), (17, -4))
    assert tuple(line[0]) == (2, 3) and tuple(line[-1]) == (17, -4)
    steps = np.abs(np.diff(line, axis=0))
    assert steps.max() == 1  # 8-connected, one step per major-axis cell


def test_fan_angles_match_the_reference_counts():
    sensor = fan_angles(math.radians(120))
    assert len(sensor) == 42
    assert sensor[0] == pytest.approx(-1.0472, abs=1e-4)
    assert sensor[-1] == pytest.approx(1.0028, abs=1e-4)
    assert len(fan_angles(2 * math.pi)) == 126


def random_grid(rng, density=0.02):
    occ = rng.random((181, 181)) < density
    occ[0, :] = occ[-1, :] = occ[:, 0] = occ[:, -1] = True
    return occ


def naive_blocked(occ, cx, cy):
    return not (0 <= cx < occ.shape[1] and 0 <= cy < occ.shape[0]) or bool(occ[cy, cx])


def naive_first_hits(occ, p, angles, r_max):
    """Per ray: (first blocked cell or None, the cells walked before it)."""
    start = (int(math.floor(p[0] / RES)), int(math.floor(p[1] / RES)))
    out = []
    for a in angles:
        end = (
            int(np.round((p[0] + r_max * math.cos(a)) / RES - 0.5)),
            int(np.round((p[1] + r_max * math.sin(a)) / RES - 0.5)),
        )
        walked = []
        hit = None
        # Walk lazily: rays of 1000 m would be 2500 cells long.
        for c in spec_bresenham(start, end) if r_max < 100 else _lazy(start, end):
            if naive_blocked(occ, *c):
                hit = c
                break
            walked.append(c)
        out.append((hit, walked))
    return out


def _lazy(start, end):
    # The spec's recurrence is costly for 2500-cell rays; the closed form agrees with it
    # (test above), so walk the closed form cell by cell until the caller stops.
    line = bresenham_line(start, end)
    yield from (tuple(c) for c in line)


def naive_closest(occ, p, angles, r_max):
    best, best_i = r_max, None
    for i, (hit, _) in enumerate(naive_first_hits(occ, p, angles, r_max)):
        if hit is None:
            continue
        d = math.hypot((hit[0] + 0.5) * RES - p[0], (hit[1] + 0.5) * RES - p[1])
        if d < best:
            best, best_i = d, i
    return None if best_i is None else (best, best_i)


@pytest.mark.parametrize("table", [True, False])
def test_sensor_fan_scan_and_closest_hit_match_a_naive_walk(table, monkeypatch):
    # With its table of offsets, and walking each ray (as for reaches past the table's).
    if not table:
        monkeypatch.setattr("attn_cli.env.geometry.FAN_TABLE_REACH", 0)
    rng = np.random.default_rng(1)
    occ = random_grid(rng, 0.03)
    grid = GridLookup(occ, RES, (0.0, 0.0))
    rel = fan_angles(math.radians(120))
    for _ in range(60):
        p = rng.uniform(1.0, 71.4, 2)
        th = rng.uniform(-math.pi, math.pi)
        fan = grid.fan(p, rel + th, 10.0)
        naive = naive_first_hits(occ, p, rel + th, 10.0)
        pad = grid.PAD
        scanned = {
            (int(i % grid._stride) - pad, int(i // grid._stride) - pad) for i in fan.scanned()
        }
        assert scanned == {c for _, walked in naive for c in walked}
        got = fan.closest_hit(10.0)
        want = naive_closest(occ, p, rel + th, 10.0)
        if want is None:
            assert got is None
        else:
            assert got[1] == want[1] and got[0] == pytest.approx(want[0], abs=1e-12)


def test_far_fan_closest_obstacle_matches_a_naive_walk():
    rng = np.random.default_rng(2)
    rel = fan_angles(2 * math.pi)
    for density in (0.002, 0.02):
        occ = random_grid(rng, density)
        grid = GridLookup(occ, RES, (0.0, 0.0))
        for _ in range(25):
            p = rng.uniform(0.5, 71.9, 2)
            h = rng.uniform(-math.pi, math.pi)
            got = grid.closest_obstacle_far(p, rel + h, 1000.0)
            want = naive_closest(occ, p, rel + h, 1000.0)
            assert got[1] == want[1]
            assert got[0] == pytest.approx(want[0], abs=1e-12)


def test_line_of_sight():
    occ = np.zeros((181, 181), dtype=bool)
    occ[50, 40:60] = True  # a wall along y = 20.0..20.4 m
    grid = GridLookup(occ, RES, (0.0, 0.0))
    a = np.array([20.0, 15.0])
    ends = np.array([[20.0, 25.0], [10.0, 25.0], [20.0, 19.0], [30.0, 15.0]])
    np.testing.assert_array_equal(grid.line_of_sight_blocked(a, ends), [True, False, False, False])


def brute_collision(occ, p, margin=1.0):
    if min(p) < margin or max(p) > 72.4 - margin:
        return True
    cx = min(int(math.floor(p[0] / RES)), 180)
    cy = min(int(math.floor(p[1] / RES)), 180)
    n = math.ceil(margin / RES)
    for oy in range(-n, n):
        for ox in range(-n, n):
            x = min(max(cx + ox, 0), 180)
            y = min(max(cy + oy, 0), 180)
            if occ[y, x]:
                return True
    return False


def test_reference_collision_window_matches_brute_force():
    rng = np.random.default_rng(3)
    occ = random_grid(rng, 0.005)
    col = collision_grid(occ, 1.0, RES, "reference")
    for p in rng.uniform(0.0, 72.4, (3000, 2)):
        cx = min(int(math.floor(p[0] / RES)), 180)
        cy = min(int(math.floor(p[1] / RES)), 180)
        in_bounds = 1.0 <= p[0] <= 71.4 and 1.0 <= p[1] <= 71.4
        assert (not in_bounds or bool(col[cy, cx])) == brute_collision(occ, p)


def test_reference_window_is_asymmetric_0p8_and_1p2_m():
    occ = np.zeros((181, 181), dtype=bool)
    occ[:, 100:] = True  # obstacle face at x = 40.0 m, towards +x
    col = collision_grid(occ, 1.0, RES, "reference")
    cell = lambda x: col[90, int(math.floor(x / RES))]  # noqa: E731
    assert not cell(40.0 - 0.81) and cell(40.0 - 0.79)
    occ = np.zeros((181, 181), dtype=bool)
    occ[:, :100] = True  # obstacle face at x = 40.0 m, towards -x
    col = collision_grid(occ, 1.0, RES, "reference")
    assert cell(40.0 + 1.19) and not cell(40.0 + 1.21)


def test_disc_collision_window_is_symmetric():
    occ = np.zeros((181, 181), dtype=bool)
    occ[90, 90] = True
    col = collision_grid(occ, 1.0, RES, "disc")
    np.testing.assert_array_equal(col, col[::-1, ::-1])
    np.testing.assert_array_equal(col, col.T)


def test_builtin_libraries_and_footprints():
    train, unseen = builtin_library("dynamic"), builtin_library("unseen")
    assert len(train) == 8 and len(unseen) == 4
    counts = [1480, 1608, 637, 1242, 884, 960, 1073, 981]
    assert [int(g.sum()) for g in train.grids] == counts
    assert [int(g.sum()) for g in unseen.grids] == [917, 989, 994, 612]
    for i, g in enumerate(train.grids):
        np.testing.assert_array_equal(train.footprint(i, 0.0), g.astype(bool))
        for ang in ROTATIONS_DEG:
            fp = train.footprint(i, ang)
            # Bilinear rotation plus "any nonzero" dilates slightly (as `DynamicMap.generate_map`
            # in coco66/ttenv `ttenv/maps/dynamic_map.py` rotates: 0 to about 130 extra cells
            # with skimage 0.26), never shrinks; canvases of 50, 63 or 69.
            assert counts[i] <= fp.sum() <= counts[i] + 140
            assert fp.shape in ((50, 50), (63, 63), (69, 69))
        # Even -180 degrees adds a thin ring from round-off, as in the reference.
        assert train.footprint(i, -180.0).sum() > counts[i]


def test_novel_library_holds_six_shapes_of_no_other_library():
    novel = builtin_library("novel")
    assert len(novel) == 6
    # by hand: plus 2 x 10 x 44 - 10 x 10; room 44^2 - 32^2 - 6 x 10; 4 pillars of 12^2
    assert [int(g.sum()) for g in novel.grids[:3]] == [780, 852, 576]
    others = [*builtin_library("dynamic").grids, *builtin_library("unseen").grids]
    for g in novel.grids:
        assert not any(g.shape == o.shape and np.array_equal(g, o) for o in others)
        assert 0.1 < g.mean() < 0.8  # each is a sizeable obstacle within its 50 x 50 canvas
    from attn_cli.env.tracking_env import TargetTrackingEnv

    env = TargetTrackingEnv(map="novel")
    env.reset(seed=0)
    assert env.library is novel and env.grid.occ.any()


def test_random_map_layout_and_placement():
    rng = np.random.default_rng(4)
    lib = builtin_library("dynamic")
    for _ in range(20):
        idx, rot = sample_map_layout(lib, rng)
        assert len(set(idx)) == 4 and all(0 <= i < 8 for i in idx)
        assert all(r in ROTATIONS_DEG for r in rot)
    occ = compose_map(lib, [0, 1, 2, 3], [0, 0, 0, 0])
    assert occ[0].all() and occ[-1].all() and occ[:, 0].all() and occ[:, -1].all()
    # Obstacle 0 (rows 1-40, cols 2-38 of its canvas) centred at cell (45, 45): the canvas
    # starts at 45 - 25 = 20, canvas row -> map y and canvas column -> map x.
    np.testing.assert_array_equal(occ[20:70, 20:70], lib.grids[0].astype(bool))
    np.testing.assert_array_equal(occ[20:70, 110:160], lib.grids[1].astype(bool))
    np.testing.assert_array_equal(occ[110:160, 20:70], lib.grids[2].astype(bool))


def test_compose_map_rejects_bad_indices():
    lib = builtin_library("unseen")
    with pytest.raises(ValueError, match="out of range.*valid: 0..3"):
        compose_map(lib, [0, 1, 2, 9], [0, 0, 0, 0])
    with pytest.raises(ValueError, match="4 obstacle indices"):
        compose_map(lib, [0, 1], [0, 0])
    with pytest.raises(ValueError, match="without an obstacle library"):
        compose_map(None, [0, 1, 2, 3], [0, 0, 0, 0])
    assert compose_map(None, [-1] * 4, [0] * 4).sum() == 4 * 180  # border walls only


def test_cell_centres_lie_half_a_cell_in_and_map_back_to_their_cells():
    grid = GridLookup(np.zeros((3, 5), dtype=bool), 0.4, (-1.0, 2.0))
    c = grid.centres()
    assert c.shape == (3, 5, 2)
    assert c[0, 0] == pytest.approx([-0.8, 2.2]) and c[2, 4] == pytest.approx([0.8, 3.0])
    cy, cx = np.mgrid[0:3, 0:5]
    assert np.array_equal(grid.cell_of(c), np.stack([cx, cy], axis=-1))
