"""The batched step of :class:`attn_cli.env.vector_env.TargetTrackingVectorEnv`: N environments'
simulation in compiled loops.

Why numba: a step is about 40 small array operations whose cost is Python's and numpy's call
overhead, not arithmetic. One compiled loop over N environments removes it, keeps the code
readable as plain loops, and takes the same ``np.random.Generator`` objects the single
environment draws from (numba's Generator reproduces numpy's streams bit for bit and advances
the same state). Compiled with ``cache=True`` and without ``fastmath``, so IEEE operations keep
their order and no multiply-add is fused.

**One formulation.** The numerics both simulators compute (the Kalman filter, log det, the
noise product, repulsion, the robot's step, the features, exp) are the functions of
``attn_cli.env.numerics``, which the single environment calls too: the batched environment
reproduces the single one to the last bit.

The step mirrors ``TargetTrackingEnv.step`` line by line (its docstrings say what each part
computes and cite the reference code); the ray walks are the same Bresenham cells as
``attn_cli.env.geometry`` walked one cell at a time, with out-of-grid cells blocked.
"""

from __future__ import annotations

import math
import os

os.environ.setdefault("NUMBA_DISABLE_INTEL_SVML", "1")  # SVML would round exp/sin differently

import numba  # noqa: E402
import numpy as np  # noqa: E402

from attn_cli.env.numerics import (  # noqa: E402
    collision_response,
    jit,
    kf_predict_into,
    kf_update_into,
    logdet_spd,
    noise_product,
    repulsion,
    se2_step,
    target_features_into,
)

# Indices into the float64 constant vector ``cf`` of the batched kernel.
C_TAU, C_RANGE, C_HALF_FOV, C_MARGIN, C_TMARGIN, C_NU_BAR = 0, 1, 2, 3, 4, 5
C_CMEAN, C_CSTD, C_PENALTY, C_LOGDECAY, C_RES = 6, 7, 8, 9, 10
C_MIN0, C_MIN1, C_MAX0, C_MAX1, C_LO0, C_LO1, C_HI0, C_HI1 = 11, 12, 13, 14, 15, 16, 17, 18
C_REPULSION, C_SD_R, C_SD_B = 19, 20, 21
NUM_CONSTANTS = 22
FAR_RANGE = 1000.0  # [m]: the targets' closest-obstacle rays (geometry.closest_obstacle_far)


# ---------------------------------------------------------------- grid walks --------------
# ---------------------------------------------------------------- grid walks --------------
# Per environment, one int grid ``scan`` holds both the map and the visit stamps: BLOCKED for
# an obstacle cell, NEVER for a free cell not yet scanned, else the step at which the sensor
# last scanned it. It has a ring of one BLOCKED cell: cell (cx, cy) is scan[cy + 1, cx + 1],
# and any cell outside the grid reads as the ring (blocked).
BLOCKED = -2
NEVER = -1


@jit
def _cell(v: float, origin: float, res: float) -> int:
    return int(math.floor((v - origin) / res))


@jit
def _near_half(v: float) -> bool:
    return abs(v - math.floor(v) - 0.5) < 1e-9


@jit
def _ray_delta(px, py, sx, sy, heading, fan, j, ch, sh, r_max, cf) -> tuple[int, int]:
    """(dx, dy) from the start cell (sx, sy) to the end cell of ray j of ``fan`` (rows: the
    angles relative to ``heading``, their cos, their sin) of length r_max from (px, py):
    geometry.GridLookup.ray_deltas, rint((p + r_max [cos, sin](a)) / res - 0.5) with
    a = fan angle + heading and numpy's half-to-even rounding.

    [cos, sin](a) by the angle-addition formula, from the fan's table and [cos, sin] of the
    heading (ch, sh), is within 1e-14 of the C library's; only where the value to round lies
    within 1e-9 of a half-integer could that change the cell, and there the C library's
    cos and sin are called instead: the same cells as the single env, at a fraction of the
    calls."""
    res, o0, o1 = cf[C_RES], cf[C_MIN0], cf[C_MIN1]
    c = fan[1, j] * ch - fan[2, j] * sh
    s = fan[2, j] * ch + fan[1, j] * sh
    vx = (px - o0 + r_max * c) / res - 0.5
    vy = (py - o1 + r_max * s) / res - 0.5
    if _near_half(vx) or _near_half(vy):
        a = fan[0, j] + heading
        vx = (px - o0 + r_max * math.cos(a)) / res - 0.5
        vy = (py - o1 + r_max * math.sin(a)) / res - 0.5
    return int(np.rint(vx)) - sx, int(np.rint(vy)) - sy


@jit
def _line_setup(dx: int, dy: int):
    """A Bresenham line to offset (dx, dy): (steep, major, minor, floor(major / 2), sign x,
    sign y); ties of |dx| and |dy| are not steep (geometry.bresenham_offsets)."""
    adx, ady = abs(dx), abs(dy)
    return ady > adx, max(adx, ady), min(adx, ady), max(adx, ady) // 2, np.sign(dx), np.sign(dy)


@jit
def _minor_at(k: int, minor: int, half: int, major: int) -> tuple[int, int]:
    """Bresenham's minor offset m = ceil((k minor - half) / major) at step k (closed form of
    the reference's error recurrence, geometry.bresenham_offsets), and the remainder
    m major - (k minor - half) that the next steps update without a division."""
    num = k * minor - half
    # In floating point (an integer division costs several times more): exact, as a
    # quotient that is not an integer lies at least 1 / major from one (geometry).
    m = int(math.ceil(num / max(major, 1)))
    return m, m * major - num


@jit
def _free_at(free: np.ndarray, cx: int, cy: int) -> int:
    """free's entry for cell (cx, cy): the chessboard distance to the nearest blocked cell, 0
    for a blocked cell or any cell outside the grid (free has a ring of 0 cells, like scan)."""
    cx = min(max(cx, -1), free.shape[1] - 2)
    cy = min(max(cy, -1), free.shape[0] - 2)
    return free[cy + 1, cx + 1]


@jit
def _line_blocked(free, sx: int, sy: int, ex: int, ey: int) -> bool:
    """Any blocked cell on the Bresenham line from (sx, sy) to (ex, ey), both included
    (geometry.GridLookup.line_of_sight_blocked). Both ends lie in the grid or its ring, and
    so does every cell between them (_flat_walk)."""
    dx, dy = ex - sx, ey - sy
    steep, major, minor, half, stx, sty = _line_setup(dx, dy)
    base, step_major, step_minor = _flat_walk(free, sx, sy, steep, stx, sty)
    flat = free.ravel()
    k = 0
    while k <= major:
        m, _ = _minor_at(k, minor, half, major)
        f = flat[base + k * step_major + m * step_minor]
        if f == 0:
            return True
        k += f  # the next f - 1 cells along the line are free
    return False


@jit
def _flat_walk(grid, sx: int, sy: int, steep: bool, stx: int, sty: int) -> tuple[int, int, int]:
    """(flat index of the start cell, flat steps along the major and the minor axis) of a
    Bresenham walk on a ringed grid. A walk from a cell of the grid or its ring meets the
    ring before it could leave: each step moves at most one cell along each axis, and a
    skip of f cells (the chessboard distance to a blocked cell, the ring included) lands at
    most on the ring; so no cell needs the clamp of _free_at. The start is clamped
    to the ring (cells and targets are kept inside the map, so this never moves it)."""
    w2 = grid.shape[1]
    sx = min(max(sx, -1), w2 - 2)
    sy = min(max(sy, -1), grid.shape[0] - 2)
    base = (sy + 1) * w2 + sx + 1
    return (base, sty * w2, stx) if steep else (base, stx, sty * w2)


@jit
def chessboard_distance(scan: np.ndarray, out: np.ndarray) -> None:
    """Per cell, the chessboard (L-infinity) distance in cells to the nearest blocked cell,
    the grid's outside counting as blocked (the two-pass 8-neighbour transform, a row at a
    time: the row before, then along the row). ``out`` has scan's shape and ring: the ring
    and the blocked cells get 0, so ``out`` alone says which cells are blocked. The cell k
    steps along any Bresenham ray is k cells away in this metric, so a ray that reaches a
    cell c can skip the next out[c] - 1 cells: they are free."""
    ny, nx = out.shape[0] - 2, out.shape[1] - 2
    out[0, :] = 0
    out[ny + 1, :] = 0
    out[:, 0] = 0
    out[:, nx + 1] = 0
    for cy in range(1, ny + 1):  # the row above (the ring reads 0: outside is blocked)
        edge_y = min(cy, ny + 1 - cy)
        for cx in range(1, nx + 1):
            up = min(out[cy - 1, cx - 1], out[cy - 1, cx], out[cy - 1, cx + 1])
            d = min(edge_y, cx, nx + 1 - cx, up + 1)
            out[cy, cx] = 0 if scan[cy, cx] == BLOCKED else d
        for cx in range(2, nx + 1):
            out[cy, cx] = min(out[cy, cx], out[cy, cx - 1] + 1)
    for cy in range(ny, 0, -1):  # the row below
        for cx in range(1, nx + 1):
            down = min(out[cy + 1, cx - 1], out[cy + 1, cx], out[cy + 1, cx + 1])
            out[cy, cx] = min(out[cy, cx], down + 1)
        for cx in range(nx - 1, 0, -1):
            out[cy, cx] = min(out[cy, cx], out[cy, cx + 1] + 1)


# The far fan's pruning (see _closest_far). A ray's cells lie within 1.21 cells of the true
# ray from p: 0.5 cell from the ideal line between its end cells' centres, whose ends lie
# within 0.71 cell of the true ray's. So a cell whose centre is r cells from p (r > 1.41)
# lies on no ray more than asin(1.21 / r) from its direction (1.3 used); closer, on any.
PRUNE_CELLS = 25
_REACH = 1.3
_REACH_ANY = 1.6


@jit
def _far_candidates(free, px, py, sx, sy, h, full_fan, cf, bound, marks) -> bool:
    """Mark (``marks``) every ray of the far fan that could meet an obstacle cell whose
    centre lies within ``bound`` of (px, py): the blocked cells of the box around the start
    cell with a free 8-neighbour (a ray's first blocked cell follows a free one), each with
    the rays within asin(_REACH res / r) of its direction. False: every ray could (a cell
    within _REACH_ANY cells)."""
    res, o0, o1 = cf[C_RES], cf[C_MIN0], cf[C_MIN1]
    nx, ny = free.shape[1] - 2, free.shape[0] - 2
    a0 = full_fan[0, 0]
    step = full_fan[0, 1] - a0
    rays = full_fan.shape[1]
    for cy in range(max(_cell(py - bound, o1, res), -1), min(_cell(py + bound, o1, res), ny) + 1):
        hy = (cy + 0.5) * res + o1 - py
        if abs(hy) > bound:
            continue
        w = math.sqrt(bound * bound - hy * hy)  # the row's cells within the bound
        for cx in range(max(_cell(px - w, o0, res), -1), min(_cell(px + w, o0, res), nx) + 1):
            if _free_at(free, cx, cy) != 0:
                continue
            hx = (cx + 0.5) * res + o0 - px
            r = math.sqrt(hx * hx + hy * hy)
            if r > bound:
                continue
            exposed = False
            for ny_ in range(cy - 1, cy + 2):
                for nx_ in range(cx - 1, cx + 2):
                    if _free_at(free, nx_, ny_) != 0:
                        exposed = True
            if not exposed:
                continue
            if r <= _REACH_ANY * res:
                return False
            hw = math.asin(_REACH * res / r)
            psi = math.atan2(hy, hx) - h
            for shift in (-2.0 * math.pi, 0.0, 2.0 * math.pi):
                lo = int(math.floor((psi + shift - hw - a0) / step))
                hi = int(math.ceil((psi + shift + hw - a0) / step))
                for j in range(max(lo, 0), min(hi, rays - 1) + 1):
                    marks[j] = True
    return True


@jit
def _closest_far(free, px, py, h, full_fan, cf, start=0) -> tuple[bool, float, float, int]:
    """(hit, distance, relative angle, ray) of the closest obstacle along the targets' 2 pi
    fan of 1000 m rays from (px, py) with heading h (geometry.GridLookup.closest_obstacle_far:
    the first blocked cell of each ray, the strict minimum in ray order). Each ray jumps over
    cells the chessboard distance proves free, and stops once its cells lie farther than the
    best hit (a cell k major steps out is at least (k - 0.5) res away).

    Ray ``start`` (the last step's closest) is walked first, and ties go to the lower ray
    index, so any ``start`` gives the same answer. Its hit bounds the answer: when that is
    within PRUNE_CELLS, only the rays that can meet an obstacle cell within the bound are
    walked (_far_candidates; the others' first hits lie farther, so they cannot win)."""
    res, o0, o1 = cf[C_RES], cf[C_MIN0], cf[C_MIN1]
    sx, sy = _cell(px, o0, res), _cell(py, o1, res)
    best, best_ray = FAR_RANGE, -1
    ch, sh = math.cos(h), math.sin(h)
    rays = full_fan.shape[1]
    marks = np.ones(rays, dtype=np.bool_)
    flat = free.ravel()
    for jj in range(rays):
        j = jj + start
        if j >= rays:
            j -= rays
        if not marks[j]:
            continue
        dx, dy = _ray_delta(px, py, sx, sy, h, full_fan, j, ch, sh, FAR_RANGE, cf)
        steep, major, minor, half, stx, sty = _line_setup(dx, dy)
        base, step_major, step_minor = _flat_walk(free, sx, sy, steep, stx, sty)
        k = 0
        while k <= major and not (k - 0.5) * res > best:
            m, _ = _minor_at(k, minor, half, major)
            f = flat[base + k * step_major + m * step_minor]
            if f == 0:
                cx, cy = (sx + m * stx, sy + k * sty) if steep else (sx + k * stx, sy + m * sty)
                hx = (cx + 0.5) * res + o0 - px
                hy = (cy + 0.5) * res + o1 - py
                d = math.sqrt(hx * hx + hy * hy)
                if d < best or (d == best and j < best_ray):
                    best, best_ray = d, j
                break
            k += f
        if jj == 0 and best_ray >= 0 and best <= PRUNE_CELLS * res and _free_at(free, sx, sy):
            marks[:] = False
            if not _far_candidates(free, px, py, sx, sy, h, full_fan, cf, best, marks):
                marks[:] = True
    if best_ray < 0:
        return False, 0.0, 0.0, -1
    return True, best, full_fan[0, best_ray], best_ray


@jit
def _collides(col, x: float, y: float, cf) -> bool:
    """TargetTrackingEnv.collides: out of the map with the margin, or the collision grid."""
    if x < cf[C_LO0] or y < cf[C_LO1] or x > cf[C_HI0] or y > cf[C_HI1]:
        return True
    res = cf[C_RES]
    cx = min(int(math.floor((x - cf[C_MIN0]) / res)), col.shape[1] - 1)
    cy = min(int(math.floor((y - cf[C_MIN1]) / res)), col.shape[0] - 1)
    return col[cy, cx]


# ---------------------------------------------------------------- one environment ---------
# The batch's arrays travel in four tuples (leading axis: the environment):
#   grids   = (scan, free, col, count)         (N, H, W) each; scan, free and count ringed
#   ep      = (agent, targets, bmean, bcov, discovered, ncol, tstep, lhist,
#              paths, path_len, path_idx, chol_w, w_b, nu_max, blo, bhi, far_ray)
#             far_ray (N, M): each target's last closest-obstacle ray, where the next
#             search starts (a hint: it changes no result)
#   model   = (actions, a_mat, r_mat, sensor_fan, full_fan, lat, fwd, cf)   shared; the fans
#             are (3, rays): the angles relative to the heading, their cos and their sin
#   out     = (maps, feats, reward, observed, logdet_pred, logdet_post, collision, new_cells)


@jit
def _move_target(i, e, grids, ep, model, rng) -> None:
    """TargetTrackingEnv._move_target for target i of environment e."""
    scan, free, col, _ = grids
    targets, paths, path_len, path_idx = ep[1], ep[8], ep[9], ep[10]
    chol_w, nu_max = ep[11], ep[13]
    a_mat, full_fan, cf = model[1], model[4], model[7]
    if path_len[e, i] > 0:
        k = min(path_idx[e, i], path_len[e, i] - 1)
        targets[e, i, :] = paths[e, i, k, :]
        path_idx[e, i] += 1
        return
    y = targets[e, i]
    px, py, vx, vy = y[0], y[1], y[2], y[3]
    noise = np.empty(4)
    for c in range(4):
        noise[c] = rng.standard_normal()
    ln = noise_product(chol_w[e], noise)
    prop = np.empty(4)
    for r in range(4):  # A y: exact (A holds 0, 1 and tau = 0.5)
        acc = 0.0
        for c in range(4):
            acc += a_mat[r, c] * y[c]
        prop[r] = acc + ln[r]
    moving = vx != 0.0 or vy != 0.0
    repulse = cf[C_REPULSION] != 0.0
    collided = _collides(col[e], prop[0], prop[1], cf)
    has, r_o, th_o = False, 0.0, 0.0
    if collided or (repulse and moving):
        far_ray = ep[16]
        has, r_o, th_o, ray = _closest_far(
            free[e], px, py, math.atan2(vy, vx), full_fan, cf, max(far_ray[e, i], 0)
        )
        far_ray[e, i] = ray
    if collided:
        nx, ny = px, py
        n = rng.standard_normal()
        u = rng.random()
        nvx, nvy = collision_response(vx, vy, has, th_o, n, u)
    else:
        nx, ny, nvx, nvy = prop[0], prop[1], prop[2], prop[3]
    if repulse and moving:
        zx, zy = repulsion(vx, vy, has, r_o, th_o, cf[C_NU_BAR], cf[C_MARGIN], cf[C_TAU])
        nvx, nvy = nvx + zx, nvy + zy
    targets[e, i, 0] = min(max(nx, cf[C_MIN0]), cf[C_MAX0])
    targets[e, i, 1] = min(max(ny, cf[C_MIN1]), cf[C_MAX1])
    sp2 = nvx * nvx + nvy * nvy
    cap = nu_max[e]
    if sp2 > cap * cap:
        f = cap / math.sqrt(sp2)
        nvx, nvy = nvx * f, nvy * f
    targets[e, i, 2], targets[e, i, 3] = nvx, nvy


@jit
def _observe_finish(e, v, w, collision, grids, ep, model, out, rng, cells, box) -> None:
    """TargetTrackingEnv._observe_and_update then _finish_step, for environment e.
    ``cells``, ``box``: scratch of the local maps' shape (5, im, im), int64 and bool."""
    scan_all, free_all, _, count_all = grids
    agent, targets, bmean, bcov, discovered = ep[0], ep[1], ep[2], ep[3], ep[4]
    lhist, w_b, blo, bhi = ep[7], ep[12], ep[14], ep[15]
    a_mat, r_mat, sensor_fan, lat, fwd, cf = (
        model[1],
        model[2],
        model[3],
        model[5],
        model[6],
        model[7],
    )
    maps, feats, reward, observed, logdet_pred, logdet_post = out[:6]
    new_cells = out[7]
    scan, free, count = scan_all[e], free_all[e], count_all[e]
    t = ep[6][e]
    n = targets.shape[1]
    px, py, th = agent[e, 0], agent[e, 1], agent[e, 2]
    c, s = math.cos(th), math.sin(th)
    res, o0, o1 = cf[C_RES], cf[C_MIN0], cf[C_MIN1]

    # Sense every target, then update the beliefs of those observed (in target order).
    rng_r = np.empty(n)
    rng_a = np.empty(n)
    for i in range(n):
        dx, dy = targets[e, i, 0] - px, targets[e, i, 1] - py
        rr = math.sqrt(dx * dx + dy * dy)
        al = math.atan2(-s * dx + c * dy, c * dx + s * dy)
        rng_r[i], rng_a[i] = rr, al
        ok = rr <= cf[C_RANGE] and abs(al) <= cf[C_HALF_FOV]
        if ok:
            ok = not _line_blocked(
                free,
                _cell(px, o0, res),
                _cell(py, o1, res),
                _cell(targets[e, i, 0], o0, res),
                _cell(targets[e, i, 1], o1, res),
            )
        observed[e, i] = ok
    any_obs = False
    for i in range(n):
        if observed[e, i]:
            any_obs = True
            zr = rng_r[i] + cf[C_SD_R] * rng.standard_normal()
            za = rng_a[i] + cf[C_SD_B] * rng.standard_normal()
            kf_update_into(bmean[e, i], bcov[e, i], zr, za, agent[e], r_mat)
            for k in range(4):
                bmean[e, i, k] = min(max(bmean[e, i, k], blo[e, k]), bhi[e, k])
            discovered[e, i] = True
    for i in range(n):
        logdet_post[e, i] = logdet_spd(bcov[e, i])

    # Reward from the posterior (numpy's mean and std of n values, as the single env).
    ld_mean = 0.0
    for i in range(n):
        ld_mean += logdet_post[e, i]
    ld_mean = ld_mean / n if n > 1 else logdet_post[e, 0]
    ld_std = 0.0
    if n > 1:
        acc = 0.0
        for i in range(n):
            d = logdet_post[e, i] - ld_mean
            acc += d * d
        ld_std = math.sqrt(acc / n)
    rew = cf[C_CMEAN] * -ld_mean + cf[C_CSTD] * -ld_std
    if collision:
        rew = min(0.0, rew) - cf[C_PENALTY]
    reward[e] = rew

    # Predict the beliefs.
    for i in range(n):
        kf_predict_into(bmean[e, i], bcov[e, i], a_mat, w_b[e])
        for k in range(4):
            bmean[e, i, k] = min(max(bmean[e, i, k], blo[e, k]), bhi[e, k])
        logdet_pred[e, i] = logdet_spd(bcov[e, i])

    # Visit-frequency decay, then the sensor fan: the scanned cells, and the closest first
    # hit of any ray (the first of equal minima; only hits closer than the range count).
    v_bar = 0.0
    for i in range(n):
        v_bar += math.sqrt(bmean[e, i, 2] * bmean[e, i, 2] + bmean[e, i, 3] * bmean[e, i, 3])
    v_bar = v_bar / n
    prev = lhist[e, t - 1] if t > 0 else 0.0
    lhist[e, t] = prev + cf[C_TAU] * v_bar / cf[C_RANGE] * cf[C_LOGDECAY]
    rmax = cf[C_RANGE]
    w2 = scan.shape[1]  # the rays walk flat indices of the ringed grids (_flat_walk)
    sx, sy = _cell(px, o0, res), _cell(py, o1, res)
    flat_scan, flat_count = scan.ravel(), count.ravel()
    best, best_ray = rmax, -1
    fresh = 0  # cells scanned for the first time this episode without a target in sight
    for j in range(sensor_fan.shape[1]):
        dx, dy = _ray_delta(px, py, sx, sy, th, sensor_fan, j, c, s, rmax, cf)
        steep, major, minor, half, stx, sty = _line_setup(dx, dy)
        q, step_major, step_minor = _flat_walk(scan, sx, sy, steep, stx, sty)
        rem = half
        for k in range(major + 1):
            if k > 0:  # the next cell, without a division
                q += step_major
                rem -= minor
                if rem < 0:
                    q += step_minor
                    rem += major
            code = flat_scan[q]
            if code == BLOCKED:
                cy, cx = q // w2 - 1, q % w2 - 1
                hx = (cx + 0.5) * res + o0 - px
                hy = (cy + 0.5) * res + o1 - py
                d = math.sqrt(hx * hx + hy * hy)
                if best_ray < 0 or d < best:
                    best, best_ray = d, j
                break
            if code != t:  # each scanned cell counted once per step
                flat_scan[q] = t
                if not any_obs:
                    flat_count[q] += 1
                    if flat_count[q] == 1:
                        fresh += 1
    if best_ray >= 0 and not best < rmax:
        best_ray = -1
    new_cells[e] = fresh

    # Features: per target [r, alpha, r_dot, alpha_dot, log det pred, observed], then o.
    f = feats[e]
    target_features_into(agent[e], v, w, bmean[e], logdet_pred[e], observed[e], f)
    if best_ray < 0:
        f[6 * n], f[6 * n + 1] = rmax, math.pi
    else:
        f[6 * n], f[6 * n + 1] = best, sensor_fan[0, best_ray]

    # Local maps: occupancy ahead, lambda - 1 in the other four (+1 obstacle, -1 outside the
    # margin box). A cell's value is value_of[j]: j = 0 blocked (+1), 1 free and outside
    # the box or in the occupancy channel (-1), scan + 2 inside the box, where lambda of a
    # cell last scanned at step k is exp(L_t - L_k), one exp per step. Positions and cells
    # first, then the look-ups: two loops without branches on the map.
    lnow = lhist[e, t]
    value_of = np.empty(t + 3)
    value_of[0], value_of[1] = 1.0, -1.0
    for k in range(t + 1):
        value_of[k + 2] = math.exp(lnow - lhist[e, k]) - 1.0
    flat_lat, flat_fwd = lat.ravel(), fwd.ravel()
    flat_idx, inside = cells.ravel(), box.ravel()
    per = flat_lat.size // 5  # the occupancy channel's cells come first
    lo0, hi0, lo1, hi1 = cf[C_LO0], cf[C_HI0], cf[C_LO1], cf[C_HI1]
    nx, ny = w2 - 2, scan.shape[0] - 2
    for q in range(flat_lat.size):
        x = flat_lat[q] * s + flat_fwd[q] * c + px
        y = flat_fwd[q] * s - flat_lat[q] * c + py
        cx = min(max(int(math.floor((x - o0) / res)), -1), nx) + 1
        cy = min(max(int(math.floor((y - o1) / res)), -1), ny) + 1
        flat_idx[q] = cy * w2 + cx
        inside[q] = (q >= per) & (x >= lo0) & (x <= hi0) & (y >= lo1) & (y <= hi1)
    flat_maps = maps[e].ravel()
    for q in range(flat_lat.size):
        code = flat_scan[flat_idx[q]]
        flat_maps[q] = value_of[code + 2 if inside[q] else (0 if code == BLOCKED else 1)]


@jit
def _step_one(e, act, grids, ep, model, out, rng, cells, box) -> None:
    """TargetTrackingEnv.step for environment e."""
    col = grids[2]
    agent, targets, discovered, ncol, tstep = ep[0], ep[1], ep[4], ep[5], ep[6]
    actions, cf = model[0], model[7]
    v, w = actions[act, 0], actions[act, 1]
    tau = cf[C_TAU]
    x, y = agent[e, 0], agent[e, 1]
    nx, ny, th2 = se2_step(x, y, agent[e, 2], v, w, tau)
    hit = _collides(col[e], nx, ny, cf)
    if hit:
        nx, ny = x, y
        ncol[e] += 1
    else:
        for i in range(targets.shape[1]):
            ddx, ddy = targets[e, i, 0] - nx, targets[e, i, 1] - ny
            if math.sqrt(ddx * ddx + ddy * ddy) < cf[C_TMARGIN]:
                nx, ny = x, y  # the robot may not drive into a target
                break
    agent[e, 0] = min(max(nx, cf[C_MIN0]), cf[C_MAX0])
    agent[e, 1] = min(max(ny, cf[C_MIN1]), cf[C_MAX1])
    agent[e, 2] = th2
    for i in range(targets.shape[1]):
        if discovered[e, i]:
            _move_target(i, e, grids, ep, model, rng)
    tstep[e] += 1
    out[6][e] = hit
    _observe_finish(e, v, w, hit, grids, ep, model, out, rng, cells, box)


# ---------------------------------------------------------------- the batch ---------------
@jit
def step_batch(actions, grids, ep, model, out, rngs, cells, box) -> None:
    """One step of every environment (``actions`` (N,) in 0..11)."""
    for e in range(actions.shape[0]):
        _step_one(e, actions[e], grids, ep, model, out, rngs[e], cells, box)


@numba.njit(cache=True, fastmath=False, nogil=True, parallel=True)
def step_batch_threads(actions, grids, ep, model, out, rngs, cells, box) -> None:
    """``step_batch`` with the environments shared among numba's threads (each has its own
    state and generator, so the results do not depend on the threads); ``cells`` and ``box``
    hold one scratch per environment here."""
    for k in numba.prange(actions.shape[0]):
        e = np.int64(k)  # numba gives prange an unsigned index; _step_one takes a signed one
        _step_one(e, actions[e], grids, ep, model, out, rngs[e], cells[e], box[e])


@jit
def observe_reset(envs, grids, ep, model, out, rngs, cells, box) -> None:
    """The first observation of the environments ``envs`` just reset (t = 0, no motion)."""
    for j in range(envs.shape[0]):
        e = envs[j]
        out[6][e] = False
        _observe_finish(e, 0.0, 0.0, False, grids, ep, model, out, rngs[e], cells, box)
