"""Kalman-filter beliefs over target states [x, y, vx, vy] with a range-bearing sensor."""

from __future__ import annotations

import math

import numpy as np

from attn_cli.env.numerics import kf_predict_into, kf_update_into, logdet_batch


def range_bearing(p: np.ndarray, pose: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Range and bearing (in the robot frame, (-pi, pi]) of points p (..., 2) seen from pose.

    With the C library's cos, sin and atan2 and sqrt(x*x + y*y) for the range: the formulation
    of the batched step (attn_cli.env.numerics), whose numpy counterparts round differently."""
    p = np.asarray(p, dtype=np.float64)
    x, y, th = (float(v) for v in pose[:3])
    c, s = math.cos(th), math.sin(th)
    pts = p.reshape(-1, 2).tolist()
    r, alpha = np.empty(len(pts)), np.empty(len(pts))
    for i, (px, py) in enumerate(pts):
        dx, dy = px - x, py - y
        r[i] = math.sqrt(dx * dx + dy * dy)
        alpha[i] = math.atan2(-s * dx + c * dy, c * dx + s * dy)
    return r.reshape(p.shape[:-1]), alpha.reshape(p.shape[:-1])


def range_bearing_jacobian(p: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """d[r, alpha]/d[x, y, vx, vy] at belief position p (2,): the paper's Jacobian."""
    dx, dy = p[0] - pose[0], p[1] - pose[1]
    r2 = dx * dx + dy * dy
    r = np.sqrt(r2)
    return np.array([[dx / r, dy / r, 0.0, 0.0], [-dy / r2, dx / r2, 0.0, 0.0]])


def kf_predict(mean: np.ndarray, cov: np.ndarray, a: np.ndarray, w: np.ndarray):
    """x <- A x, P <- A P A^T + W (batched over leading axes), returned symmetrised.

    Computed in ``attn_cli.env.numerics`` (one summation order for both environments)."""
    m = np.array(mean, dtype=np.float64)
    p = np.array(cov, dtype=np.float64)
    mf, pf = m.reshape(-1, m.shape[-1]), p.reshape(-1, *p.shape[-2:])
    a, w = np.ascontiguousarray(a, dtype=np.float64), np.ascontiguousarray(w, dtype=np.float64)
    for i in range(mf.shape[0]):
        kf_predict_into(mf[i], pf[i], a, w)
    return m, p


def kf_update(
    mean: np.ndarray, cov: np.ndarray, z: np.ndarray, pose: np.ndarray, r: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """EKF update of one belief with a range-bearing measurement z = [r, alpha].

    Linearised at the predicted mean as the reference does; the covariance uses the Joseph
    form, algebraically equal to (I - K H) P but symmetric positive definite in floating point.
    Where the predicted mean sits on the robot (closer than 1 mm) the bearing has no
    Jacobian, so the model is linearised at the measured position instead:
    z ~ h(x0) + H (x - x0), innovation z - h(x0) - H (m - x0). The bearing innovation is
    wrapped once into [-pi, pi). Computed in ``attn_cli.env.numerics.kf_update_into``.
    """
    m = np.array(mean, dtype=np.float64)
    p = np.array(cov, dtype=np.float64)
    kf_update_into(
        m,
        p,
        float(z[0]),
        float(z[1]),
        np.asarray(pose, dtype=np.float64),
        np.ascontiguousarray(r, dtype=np.float64),
    )
    return m, p


def logdet(cov: np.ndarray) -> np.ndarray:
    """log det of SPD matrices (batched over leading axes), by Cholesky; raises
    FloatingPointError for a matrix that is not positive definite."""
    c = np.ascontiguousarray(cov, dtype=np.float64)
    return logdet_batch(c.reshape(-1, *c.shape[-2:])).reshape(c.shape[:-2])
