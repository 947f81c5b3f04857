"""Kalman-filter beliefs over target states [x, y, vx, vy] with a range-bearing sensor."""

from __future__ import annotations

import numpy as np


def range_bearing(p: np.ndarray, pose: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Range and bearing (in the robot frame, (-pi, pi]) of points p (..., 2) seen from pose."""
    d = np.asarray(p) - pose[:2]
    c, s = np.cos(pose[2]), np.sin(pose[2])
    fx = c * d[..., 0] + s * d[..., 1]
    fy = -s * d[..., 0] + c * d[..., 1]
    return np.hypot(d[..., 0], d[..., 1]), np.arctan2(fy, fx)


def range_bearing_jacobian(p: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """d[r, alpha]/d[x, y, vx, vy] at belief position p (2,): the paper's Jacobian."""
    dx, dy = p[0] - pose[0], p[1] - pose[1]
    r2 = dx * dx + dy * dy
    r = np.sqrt(r2)
    return np.array([[dx / r, dy / r, 0.0, 0.0], [-dy / r2, dx / r2, 0.0, 0.0]])


def kf_predict(mean: np.ndarray, cov: np.ndarray, a: np.ndarray, w: np.ndarray):
    """x <- A x, P <- A P A^T + W (batched over leading axes)."""
    return mean @ a.T, a @ cov @ a.T + w


def kf_update(
    mean: np.ndarray, cov: np.ndarray, z: np.ndarray, pose: np.ndarray, r: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """EKF update of one belief with a range-bearing measurement z = [r, alpha].

    Linearised at the predicted mean as the reference does; the covariance uses the Joseph
    form, algebraically equal to (I - K H) P but symmetric positive definite in floating point.
    Where the predicted mean sits on the robot (closer than 1 mm) the bearing has no
    Jacobian, so the model is linearised at the measured position instead:
    z ~ h(x0) + H (x - x0), innovation z - h(x0) - H (m - x0).
    """
    lin = mean[:2]
    if np.hypot(lin[0] - pose[0], lin[1] - pose[1]) < 1e-3:
        a = pose[2] + z[1]
        lin = pose[:2] + max(z[0], 1e-3) * np.array([np.cos(a), np.sin(a)])
    h = range_bearing_jacobian(lin, pose)
    r_hat, a_hat = range_bearing(lin, pose)
    innov = np.array([z[0] - r_hat, z[1] - a_hat]) - h[:, :2] @ (mean[:2] - lin)
    # Wrap the bearing innovation once into [-pi, pi).
    innov[1] = (innov[1] + np.pi) % (2 * np.pi) - np.pi
    ph = cov @ h.T
    s = h @ ph + r
    k = np.linalg.solve(s, ph.T).T  # P H^T S^-1, S symmetric
    i_kh = np.eye(4) - k @ h
    new_cov = i_kh @ cov @ i_kh.T + k @ r @ k.T
    new_cov = 0.5 * (new_cov + new_cov.T)
    return mean + k @ innov, new_cov


def logdet(cov: np.ndarray) -> np.ndarray:
    """log det of SPD matrices (batched), via slogdet."""
    sign, ld = np.linalg.slogdet(cov)
    if not (np.all(sign > 0) and np.all(np.isfinite(ld))):
        raise FloatingPointError("covariance is not positive definite (or not finite)")
    return ld
