"""Statistical tests of the target noise, the sensor noise and the Kalman update.

Everything is built here with numpy from the paper's models (target Eq. (7), sensor Eq. (15),
Kalman filter Sec. IV-C) and the reference's constants (coco66/ttenv `ttenv/metadata.py`), not
from the package's helpers, and every random draw comes from fixed seeds: the tests are
deterministic and cannot flake. Tolerances are 5 standard errors of the tested statistic.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import attn_cli  # noqa: F401  (registers the environment)
from attn_cli.env.kalman import kf_update

ENV_ID = "attn/TargetTracking-v0"
TAU = 0.5
R_SD = np.array([0.2, 0.01])  # sensor standard deviations (range m, bearing rad)
R = np.diag(R_SD**2)
STILL = 10  # action (v, omega) = (0, 0)
CENTRE = 36.2
Z = 5.0  # tolerance in standard errors


def transition() -> np.ndarray:
    a = np.eye(4)
    a[0, 2] = a[1, 3] = TAU
    return a


def process_noise(q: float) -> np.ndarray:
    i2 = np.eye(2)
    return q * np.block([[TAU**3 / 3 * i2, TAU**2 / 2 * i2], [TAU**2 / 2 * i2, TAU * i2]])


def measure(y: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """Noise-free [range, bearing] of position y from pose (x, y, theta)."""
    dx, dy = y[0] - pose[0], y[1] - pose[1]
    c, s = np.cos(pose[2]), np.sin(pose[2])
    return np.array([np.hypot(dx, dy), np.arctan2(-s * dx + c * dy, c * dx + s * dy)])


def jacobian(p: np.ndarray, pose: np.ndarray) -> np.ndarray:
    dx, dy = p[0] - pose[0], p[1] - pose[1]
    r2 = dx * dx + dy * dy
    r = np.sqrt(r2)
    return np.array([[dx / r, dy / r, 0.0, 0.0], [-dy / r2, dx / r2, 0.0, 0.0]])


def check_covariance(w: np.ndarray, cov: np.ndarray) -> None:
    """Each entry of the (known-zero-mean) sample covariance of the rows of w within Z
    standard errors of cov, with var(S_jk) = (C_jj C_kk + C_jk^2) / n for Gaussian data."""
    n = len(w)
    s = w.T @ w / n
    d = np.diag(cov)
    se = np.sqrt((np.outer(d, d) + cov**2) / n)
    assert (np.abs(s - cov) <= Z * se).all(), (s, cov, se)


def check_mean_zero(w: np.ndarray, cov: np.ndarray) -> None:
    se = np.sqrt(np.diag(cov) / len(w))
    assert (np.abs(w.mean(axis=0)) <= Z * se).all(), (w.mean(axis=0), se)


# ---------------------------------------------------------------------------------------------
# Target process noise (paper, Eq. (7)): y_{t+1} = A y_t + w_t, w_t ~ N(0, W(q)).


def target_increments(q: float, episodes: int, steps: int, seed0: int) -> np.ndarray:
    env = gym.make(ENV_ID, map="empty", num_targets=1, target_repulsion=False)
    a = transition()
    episode = {
        "agent": [5.0, 5.0, 0.0],
        "beliefs": [[CENTRE, CENTRE]],
        "targets": [[CENTRE, CENTRE]],
    }
    out = []
    for s in range(episodes):
        _, info = env.reset(seed=seed0 + s, options={"q": q, "nu_max": 1e6, "episode": episode})
        y = info["target_states"][0]
        assert np.array_equal(y, [CENTRE, CENTRE, 0.0, 0.0])
        for _ in range(steps):
            _, _, _, _, info = env.step(STILL)
            y_next = info["target_states"][0]
            assert not info["collision"]
            # Far from the walls (free area [1.6, 71.2)), so no target collision happened.
            assert (y_next[:2] > 5.0).all() and (y_next[:2] < 67.0).all()
            out.append(y_next - a @ y)
            y = y_next
    return np.array(out)


@pytest.mark.parametrize(("q", "seed0"), [(0.5, 1000), (0.02, 5000)])
def test_target_noise_covariance(q, seed0):
    # 400 short episodes (4000 increments): the walk stays far from the walls.
    w = target_increments(q, episodes=400, steps=10, seed0=seed0)
    cov = process_noise(q)
    check_mean_zero(w, cov)
    check_covariance(w, cov)
    # Whitened: L^-1 w ~ N(0, I).
    u = np.linalg.solve(np.linalg.cholesky(cov), w.T).T
    check_mean_zero(u, np.eye(4))
    check_covariance(u, np.eye(4))
    # Mahalanobis norm: mean 4 (chi^2_4), variance 8.
    m = np.einsum("ij,ij->i", u, u)
    assert abs(m.mean() - 4.0) <= Z * np.sqrt(8.0 / len(m))


def test_target_noise_q_zero_is_deterministic():
    """q = 0 (with an explicit q_b): the target moves as y_{t+1} = A y_t exactly."""
    env = gym.make(ENV_ID, map="empty", num_targets=1, target_repulsion=False)
    a = transition()
    ep = {
        "agent": [5.0, 5.0, 0.0],
        "beliefs": [[CENTRE, CENTRE]],
        "targets": [[CENTRE, CENTRE, 1.0, -0.5]],
    }
    _, info = env.reset(seed=0, options={"q": 0.0, "q_b": 0.1, "episode": ep})
    y = info["target_states"][0]
    for _ in range(10):
        _, _, _, _, info = env.step(STILL)
        np.testing.assert_allclose(info["target_states"][0], a @ y, rtol=0, atol=1e-12)
        y = info["target_states"][0]


# ---------------------------------------------------------------------------------------------
# Sensor noise through the environment (paper, Eq. (15) and Sec. IV-C; standard deviations
# 0.2 m and 0.01 rad as `sensor_r_sd`, `sensor_b_sd` in coco66/ttenv `ttenv/metadata.py`),
# read off the reset update.
#
# The belief starts at the true target position with P = 30 I. The EKF is then linearised at
# the true position, so the innovation is exactly the sensor noise v, the velocity part of the
# gain is 0, and the posterior position is y + K_p v with H_p K_p = I - R S^-1 ~ I (to 1e-3):
# h(posterior position) - h(y) recovers v. The prediction keeps the position mean (velocity
# 0), so the predicted mean in info is the posterior one; the posterior covariance is
# A^-1 (P_pred - W) A^-T.


def reset_posteriors(seeds: range, dist: float):
    env = gym.make(ENV_ID, map="empty", num_targets=1)
    a_inv = np.linalg.inv(transition())
    errs, nees = [], []
    for s in seeds:
        theta = np.random.default_rng(s).uniform(-np.pi, np.pi)
        pose = np.array([CENTRE, CENTRE, theta])
        y = pose[:2] + dist * np.array([np.cos(theta), np.sin(theta)])  # straight ahead
        ep = {"agent": pose.tolist(), "beliefs": [y.tolist()], "targets": [y.tolist()]}
        _, info = env.reset(seed=s, options={"episode": ep, "frozen": True})
        assert info["observed"][0] and info["discovered"][0]
        m = info["belief_mean"][0]
        assert np.array_equal(m[2:], [0.0, 0.0])
        errs.append(measure(m[:2], pose) - measure(y, pose))
        p_post = a_inv @ (info["belief_cov"][0] - process_noise(env.unwrapped.q_b)) @ a_inv.T
        np.testing.assert_allclose(p_post[2:, 2:], 30.0 * np.eye(2), rtol=1e-9)
        e = y - m[:2]
        nees.append(e @ np.linalg.solve(p_post[:2, :2], e))
    return np.array(errs), np.array(nees)


def test_sensor_noise_statistics_at_reset():
    errs, nees = reset_posteriors(range(2000), dist=5.0)
    n = len(errs)
    # Range and bearing errors: mean 0, standard deviations 0.2 m and 0.01 rad (not variances).
    check_mean_zero(errs, R)
    check_covariance(errs, R)
    sd = errs.std(axis=0)
    np.testing.assert_allclose(sd, R_SD, rtol=0.1)
    # The posterior covariance is consistent with the error: NEES ~ chi^2_2, mean 2.
    assert abs(nees.mean() - 2.0) <= Z * np.sqrt(4.0 / n)


# ---------------------------------------------------------------------------------------------
# kf_update against an independent simulation.


def _prior_and_pose(rng, pos_var: float):
    pose = np.array([rng.uniform(20, 50), rng.uniform(20, 50), rng.uniform(-np.pi, np.pi)])
    rho, phi = rng.uniform(5.0, 8.0), rng.uniform(-1.0, 1.0)
    g = pose[2] + phi
    m = np.array([pose[0] + rho * np.cos(g), pose[1] + rho * np.sin(g), rng.normal(), rng.normal()])
    p = np.diag([pos_var, pos_var, 1.0, 1.0])
    return pose, m, p


def test_kf_update_matches_information_form():
    """P_post^-1 = P^-1 + H^T R^-1 H and m_post = m + P_post H^T R^-1 (z - h(m))."""
    rng = np.random.default_rng(7)
    for _ in range(50):
        pose, m, _ = _prior_and_pose(rng, 0.5)
        b = rng.normal(size=(4, 4))
        p = b @ b.T + 0.1 * np.eye(4)  # a full (correlated) prior
        z = measure(m[:2], pose) + R_SD * rng.standard_normal(2)
        m_post, p_post = kf_update(m, p, z, pose, R)
        h = jacobian(m[:2], pose)
        info = np.linalg.inv(p) + h.T @ np.linalg.inv(R) @ h
        p_ref = np.linalg.inv(info)
        np.testing.assert_allclose(p_post, p_ref, rtol=1e-6, atol=1e-10)
        innov = z - measure(m[:2], pose)
        m_ref = m + p_ref @ h.T @ np.linalg.solve(R, innov)
        np.testing.assert_allclose(m_post, m_ref, rtol=0, atol=1e-8)
        assert np.array_equal(p_post, p_post.T)


def test_kf_update_consistent_linear_gaussian():
    """With measurements drawn from the model linearised at the prior mean, the EKF update is
    the exact Bayesian posterior: the 4-D NEES has mean 4, the position NEES mean 2."""
    rng = np.random.default_rng(11)
    n = 2000
    nees4, nees2, errs = np.empty(n), np.empty(n), np.empty((n, 4))
    for k in range(n):
        pose, m, p = _prior_and_pose(rng, 0.5)
        y = m + np.linalg.cholesky(p) @ rng.standard_normal(4)
        h = jacobian(m[:2], pose)
        z = measure(m[:2], pose) + h @ (y - m) + R_SD * rng.standard_normal(2)
        m_post, p_post = kf_update(m, p, z, pose, R)
        e = y - m_post
        errs[k] = e
        nees4[k] = e @ np.linalg.solve(p_post, e)
        nees2[k] = e[:2] @ np.linalg.solve(p_post[:2, :2], e[:2])
    assert abs(nees4.mean() - 4.0) <= Z * np.sqrt(8.0 / n)
    assert abs(nees2.mean() - 2.0) <= Z * np.sqrt(4.0 / n)
    # The velocity is unobserved and uncorrelated a priori: its error keeps variance 1.
    check_mean_zero(errs[:, 2:], np.eye(2))
    check_covariance(errs[:, 2:], np.eye(2))


def test_kf_update_consistent_nonlinear():
    """True range-bearing measurements, prior position sd 0.22 m at 5-8 m: the EKF is near
    linear there, so the position NEES has mean ~2.

    (With a prior position variance of 0.5 m^2 the second-order bearing error, ~0.5/r^2 rad,
    exceeds the 0.01 rad sensor noise and the plain EKF is overconfident, NEES ~4: a known
    limit of the EKF, not a bug, so the prior here is tighter.)
    """
    rng = np.random.default_rng(12)
    n = 2000
    nees2 = np.empty(n)
    for k in range(n):
        pose, m, p = _prior_and_pose(rng, 0.05)
        y = m + np.linalg.cholesky(p) @ rng.standard_normal(4)
        z = measure(y[:2], pose) + R_SD * rng.standard_normal(2)
        m_post, p_post = kf_update(m, p, z, pose, R)
        e = y[:2] - m_post[:2]
        nees2[k] = e @ np.linalg.solve(p_post[:2, :2], e)
    assert abs(nees2.mean() - 2.0) <= Z * np.sqrt(4.0 / n)
