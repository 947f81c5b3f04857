"""The compiled numerics both simulators share: the Kalman update and prediction, log det by
Cholesky, the targets' noise product, repulsion and collision response, the robot's step, the
target features and exp.

**One formulation.** Where numpy and the C library round a function differently (numpy's SIMD
``exp``, ``arctan2``, ``hypot``, ``log``), both environments use the C library's (``math.*`` in
Python, the same calls here) and write ``hypot`` as ``sqrt(x*x + y*y)``; the small linear
algebra is one function here that the single environment calls and the batched step
(``attn_cli.env.kernels``) runs, so the two reproduce each other to the last bit. Compiled
with numba, ``cache=True`` and no ``fastmath``: IEEE operations keep their order and no
multiply-add is fused.
"""

from __future__ import annotations

import math
import os

os.environ.setdefault("NUMBA_DISABLE_INTEL_SVML", "1")  # SVML would round exp/sin differently

import numba  # noqa: E402
import numpy as np  # noqa: E402

jit = numba.njit(cache=True, fastmath=False, nogil=True)


@jit
def exp_array(x: np.ndarray) -> np.ndarray:
    """``exp`` elementwise with the C library's rounding (the visit-frequency map)."""
    out = np.empty_like(x)
    flat_in = x.ravel()
    flat_out = out.ravel()
    for i in range(flat_in.size):
        flat_out[i] = math.exp(flat_in[i])
    return out


@jit
def logdet_spd(cov: np.ndarray) -> float:
    """log det of one symmetric positive definite matrix, by Cholesky: 2 sum log L_ii."""
    n = cov.shape[0]
    lo = np.zeros((n, n))
    total = 0.0
    for j in range(n):
        d = cov[j, j]
        for k in range(j):
            d -= lo[j, k] * lo[j, k]
        if not (d > 0.0) or not math.isfinite(d):
            raise FloatingPointError("covariance is not positive definite (or not finite)")
        ljj = math.sqrt(d)
        lo[j, j] = ljj
        total += math.log(ljj)
        for i in range(j + 1, n):
            s = cov[i, j]
            for k in range(j):
                s -= lo[i, k] * lo[j, k]
            lo[i, j] = s / ljj
    return 2.0 * total


@jit
def logdet_batch(cov: np.ndarray) -> np.ndarray:
    """``logdet_spd`` of each matrix of a (M, d, d) stack."""
    out = np.empty(cov.shape[0])
    for i in range(cov.shape[0]):
        out[i] = logdet_spd(cov[i])
    return out


@jit
def kf_predict_into(mean: np.ndarray, cov: np.ndarray, a: np.ndarray, w: np.ndarray) -> None:
    """In place, for one belief: x <- A x, P <- A P A^T + W, then symmetrised."""
    n = mean.shape[0]
    m = np.empty(n)
    for i in range(n):
        s = 0.0
        for j in range(n):
            s += a[i, j] * mean[j]
        m[i] = s
    ap = np.empty((n, n))
    for i in range(n):
        for j in range(n):
            s = 0.0
            for k in range(n):
                s += a[i, k] * cov[k, j]
            ap[i, j] = s
    p = np.empty((n, n))
    for i in range(n):
        for j in range(n):
            s = 0.0
            for k in range(n):
                s += ap[i, k] * a[j, k]
            p[i, j] = s + w[i, j]
    for i in range(n):
        mean[i] = m[i]
        for j in range(n):
            cov[i, j] = 0.5 * (p[i, j] + p[j, i])


@jit
def kf_update_into(
    mean: np.ndarray, cov: np.ndarray, zr: float, za: float, pose: np.ndarray, r: np.ndarray
) -> None:
    """In place, the EKF update of one belief [x, y, vx, vy] with z = (range, bearing).

    As ``attn_cli.env.kalman.kf_update`` (its docstring has the model): linearised at the
    predicted mean (at the measured position when the mean sits on the robot), Joseph form.
    """
    px, py, th = pose[0], pose[1], pose[2]
    lx, ly = mean[0], mean[1]
    if math.sqrt((lx - px) * (lx - px) + (ly - py) * (ly - py)) < 1e-3:
        ang = th + za
        rho = max(zr, 1e-3)
        lx = px + rho * math.cos(ang)
        ly = py + rho * math.sin(ang)
    dx, dy = lx - px, ly - py
    r2 = dx * dx + dy * dy
    rn = math.sqrt(r2)
    h = np.zeros((2, 4))
    h[0, 0], h[0, 1] = dx / rn, dy / rn
    h[1, 0], h[1, 1] = -dy / r2, dx / r2
    c, s = math.cos(th), math.sin(th)
    a_hat = math.atan2(-s * dx + c * dy, c * dx + s * dy)
    ex, ey = mean[0] - lx, mean[1] - ly
    innov0 = (zr - rn) - (h[0, 0] * ex + h[0, 1] * ey)
    innov1 = (za - a_hat) - (h[1, 0] * ex + h[1, 1] * ey)
    innov1 = (innov1 + math.pi) % (2 * math.pi) - math.pi
    ph = np.zeros((4, 2))  # P H^T
    for i in range(4):
        for j in range(2):
            acc = 0.0
            for k in range(4):
                acc += cov[i, k] * h[j, k]
            ph[i, j] = acc
    sm = np.empty((2, 2))  # H P H^T + R
    for i in range(2):
        for j in range(2):
            acc = 0.0
            for k in range(4):
                acc += h[i, k] * ph[k, j]
            sm[i, j] = acc + r[i, j]
    det = sm[0, 0] * sm[1, 1] - sm[0, 1] * sm[1, 0]
    inv00, inv01 = sm[1, 1] / det, -sm[0, 1] / det
    inv10, inv11 = -sm[1, 0] / det, sm[0, 0] / det
    k = np.empty((4, 2))  # P H^T S^-1
    for i in range(4):
        k[i, 0] = ph[i, 0] * inv00 + ph[i, 1] * inv10
        k[i, 1] = ph[i, 0] * inv01 + ph[i, 1] * inv11
    ikh = np.empty((4, 4))
    for i in range(4):
        for j in range(4):
            ikh[i, j] = (1.0 if i == j else 0.0) - (k[i, 0] * h[0, j] + k[i, 1] * h[1, j])
    tmp = np.empty((4, 4))
    for i in range(4):
        for j in range(4):
            acc = 0.0
            for q in range(4):
                acc += ikh[i, q] * cov[q, j]
            tmp[i, j] = acc
    kr = np.empty((4, 2))
    for i in range(4):
        for j in range(2):
            kr[i, j] = k[i, 0] * r[0, j] + k[i, 1] * r[1, j]
    new = np.empty((4, 4))
    for i in range(4):
        for j in range(4):
            acc = 0.0
            for q in range(4):
                acc += tmp[i, q] * ikh[j, q]
            new[i, j] = acc + (kr[i, 0] * k[j, 0] + kr[i, 1] * k[j, 1])
    for i in range(4):
        mean[i] = mean[i] + (k[i, 0] * innov0 + k[i, 1] * innov1)
        for j in range(4):
            cov[i, j] = 0.5 * (new[i, j] + new[j, i])


@jit
def noise_product(chol: np.ndarray, noise: np.ndarray) -> np.ndarray:
    """chol @ noise for the targets' process noise (one summation order for both envs)."""
    n = noise.shape[0]
    out = np.empty(n)
    for i in range(n):
        acc = 0.0
        for j in range(n):
            acc += chol[i, j] * noise[j]
        out[i] = acc
    return out


@jit
def repulsion(
    vx: float,
    vy: float,
    has: bool,
    r_o: float,
    th_o: float,
    nu_bar: float,
    r_min: float,
    tau: float,
) -> tuple[float, float]:
    """zeta, the push away from the closest obstacle (``dynamics.repulsion_velocity``)."""
    if not has:
        return 0.0, 0.0
    nu = math.sqrt(vx * vx + vy * vy)
    h = math.atan2(vy, vx)
    th_rep = math.pi / 2 * (1.0 + 1.0 / (1.0 + math.exp(-(nu - nu_bar / 2))))
    r_margin = 2 * tau * nu_bar
    a = max(0.0, nu * math.cos(th_o)) / max(r_min, r_o - r_margin)
    th_rot = h + th_o - th_rep if th_o >= 0 else h + th_o + th_rep
    at = a * tau
    return at * math.cos(th_rot), at * math.sin(th_rot)


@jit
def collision_response(
    vx: float, vy: float, has: bool, th_o: float, n: float, u: float
) -> tuple[float, float]:
    """The velocity after a target's collision (``dynamics.collision_velocity``)."""
    h = math.atan2(vy, vx)
    if not has:
        th_o = 0.0
    s = math.sqrt(vx * vx + vy * vy) + n
    th = th_o - (1 + u) * math.pi / 2 if th_o >= 0 else th_o + (1 + u) * math.pi / 2
    return s * math.cos(h + th), s * math.sin(h + th)


@jit
def se2_step(x: float, y: float, th: float, v: float, w: float, tau: float):
    """One differential-drive step (``dynamics.se2_step``): the new (x, y, theta)."""
    tw = w * tau
    if abs(tw) < 0.001:
        dx = tau * v * math.cos(th + tw / 2)
        dy = tau * v * math.sin(th + tw / 2)
    else:
        dx = v / w * (math.sin(th + tw) - math.sin(th))
        dy = v / w * (math.cos(th) - math.cos(th + tw))
    th2 = th + tw
    if th2 >= math.pi:
        th2 -= 2 * math.pi
    elif th2 < -math.pi:
        th2 += 2 * math.pi
    return x + dx, y + dy, th2


@jit
def agent_velocity(th: float, v: float, w: float) -> tuple[float, float]:
    """The robot velocity of the relative-velocity features, with the reference's signed
    test (``dynamics.agent_velocity_feature``)."""
    if w < 0.001:
        return v * math.cos(th + w / 2), v * math.sin(th + w / 2)
    return v / w * (math.sin(th + w) - math.sin(th)), v / w * (math.cos(th) - math.cos(th + w))


@jit
def target_features_into(pose, v, w, bmean, logdet_pred, observed, out) -> None:
    """out[6 i : 6 i + 6] = [r, alpha, r_dot, alpha_dot, log det pred, observed] of belief i
    in the robot frame (``TargetTrackingEnv._target_features`` has the formulas)."""
    px, py, th = pose[0], pose[1], pose[2]
    c, s = math.cos(th), math.sin(th)
    ux, uy = agent_velocity(th, v, w)
    for i in range(bmean.shape[0]):
        dx, dy = bmean[i, 0] - px, bmean[i, 1] - py
        qx, qy = c * dx + s * dy, -s * dx + c * dy
        rx, ry = bmean[i, 2] - ux, bmean[i, 3] - uy
        qdx = w * (-s * dx + c * dy) + c * rx + s * ry
        qdy = w * (-c * dx - s * dy) - s * rx + c * ry
        r = math.sqrt(qx * qx + qy * qy)
        if r > 0:
            r_dot, a_dot = (qx * qdx + qy * qdy) / r, (qx * qdy - qdx * qy) / (r * r)
        else:
            r_dot = a_dot = 0.0
        out[6 * i] = r
        out[6 * i + 1] = math.atan2(qy, qx)
        out[6 * i + 2] = r_dot
        out[6 * i + 3] = a_dot
        out[6 * i + 4] = logdet_pred[i]
        out[6 * i + 5] = 1.0 if observed[i] else 0.0
