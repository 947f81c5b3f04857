"""The motion, noise, sensor and filter models against values computed by hand or by an
independent formula (the paper's equations: Eqs. (7), (14), (15) and Sec. IV-C)."""

import math

import numpy as np
import pytest

from attn_cli.env import dynamics as dyn
from attn_cli.env.kalman import (
    kf_predict,
    kf_update,
    logdet,
    range_bearing,
    range_bearing_jacobian,
)

TAU = 0.5


def sinc(x):
    return 1.0 if x == 0 else math.sin(x) / x


@pytest.mark.parametrize(
    "pose, v, w",
    [
        ((0.0, 0.0, 0.0), 3.0, 0.0),
        ((1.0, 2.0, 0.3), 3.0, math.pi / 2),
        ((10.0, -4.0, -2.0), 2.0, -math.pi / 2),
        ((5.0, 5.0, 1.0), 0.0, math.pi / 2),
    ],
)
def test_se2_step_matches_the_papers_sinc_form(pose, v, w):
    x, y, th = pose
    out = dyn.se2_step(np.array(pose), v, w, TAU)
    s = v * TAU * sinc(w * TAU / 2)
    expect = (x + s * math.cos(th + w * TAU / 2), y + s * math.sin(th + w * TAU / 2))
    assert out[:2] == pytest.approx(expect, abs=1e-12)
    expected_th = (th + w * TAU + math.pi) % (2 * math.pi) - math.pi
    assert out[2] == pytest.approx(expected_th, abs=1e-12)


def test_se2_step_by_hand():
    # v = 3, w = pi/2 from the origin facing +x: arc of radius 3/(pi/2) through pi/4.
    out = dyn.se2_step(np.zeros(3), 3.0, math.pi / 2, TAU)
    radius = 3.0 / (math.pi / 2)
    assert out == pytest.approx(
        [radius * math.sin(math.pi / 4), radius * (1 - math.cos(math.pi / 4)), math.pi / 4]
    )
    # Straight at 3 m/s for 0.5 s.
    assert dyn.se2_step(np.zeros(3), 3.0, 0.0, TAU) == pytest.approx([1.5, 0.0, 0.0])
    # The heading wraps once into [-pi, pi): 3pi/4 + pi/4 = pi -> -pi.
    assert dyn.se2_step(np.array([0, 0, 3 * math.pi / 4]), 0.0, math.pi / 2)[2] == pytest.approx(
        -math.pi
    )


def test_action_table_layout():
    table = dyn.action_table()
    assert table.shape == (12, 2)
    for a in range(12):
        i, j = divmod(a, 3)
        assert tuple(table[a]) == ((3, 2, 1, 0)[i], (math.pi / 2, 0.0, -math.pi / 2)[j])


def test_noise_covariance_by_hand():
    w = dyn.noise_covariance(0.5, TAU)
    expect = 0.5 * np.array(
        [
            [TAU**3 / 3, 0, TAU**2 / 2, 0],
            [0, TAU**3 / 3, 0, TAU**2 / 2],
            [TAU**2 / 2, 0, TAU, 0],
            [0, TAU**2 / 2, 0, TAU],
        ]
    )
    np.testing.assert_allclose(w, expect, rtol=0, atol=1e-15)
    assert w[0, 0] == pytest.approx(0.0208333333) and w[0, 2] == 0.0625 and w[2, 2] == 0.25


@pytest.mark.parametrize(
    "q, expected", [(0.5, -13.29), (0.2, -16.95), (0.02, -26.16), (0.002, -35.37)]
)
def test_logdet_w_reference_values(q, expected):
    # log det W(q) of the paper's Eq. (7) with tau = 0.5.
    assert logdet(dyn.noise_covariance(q))[()] == pytest.approx(expected, abs=0.01)


def test_logdet_initial_covariance():
    assert logdet(30.0 * np.eye(4))[()] == pytest.approx(13.60, abs=0.01)


def test_transition_matrix():
    a = dyn.transition_matrix(TAU)
    y = np.array([1.0, 2.0, 3.0, -4.0])
    assert a @ y == pytest.approx([1 + 1.5, 2 - 2.0, 3.0, -4.0])


def test_repulsion_velocity_by_hand():
    # Target moving at 2 m/s along +x, closest obstacle 5 m straight ahead.
    nu, r_o, th_o = 2.0, 5.0, 0.0
    th_rep = math.pi / 2 * (1 + 1 / (1 + math.exp(-(nu - 3.5 / 2))))
    a = nu * math.cos(th_o) / max(1.0, r_o - 2 * TAU * 3.5)  # 2 / 1.5, no square
    expect = a * TAU * np.array([math.cos(-th_rep), math.sin(-th_rep)])
    got = dyn.repulsion_velocity(np.array([2.0, 0.0]), (r_o, th_o), nu_bar=3.5, r_min=1.0)
    np.testing.assert_allclose(got, expect, atol=1e-12)
    assert a == pytest.approx(4 / 3)
    # Obstacle behind the target: cos_+ is zero, no push.
    assert np.all(dyn.repulsion_velocity(np.array([2.0, 0.0]), (2.0, 3.0)) == 0)
    # Negative theta_o turns the other way: mirror image of the positive case.
    up = dyn.repulsion_velocity(np.array([1.0, 0.0]), (4.0, 0.4))
    down = dyn.repulsion_velocity(np.array([1.0, 0.0]), (4.0, -0.4))
    np.testing.assert_allclose(up * [1, -1], down, atol=1e-12)
    # Very close: the denominator saturates at r_min.
    near = dyn.repulsion_velocity(np.array([3.0, 0.0]), (0.5, 0.0))
    assert np.hypot(*near) == pytest.approx(3.0 * TAU)


def test_collision_velocity_by_hand():
    vel = np.array([0.0, 2.0])  # heading pi/2
    got = dyn.collision_velocity(vel, (3.0, 0.3), n=0.5, u=0.25)
    th = 0.3 - 1.25 * math.pi / 2
    expect = 2.5 * np.array([math.cos(math.pi / 2 + th), math.sin(math.pi / 2 + th)])
    np.testing.assert_allclose(got, expect, atol=1e-12)
    got = dyn.collision_velocity(vel, (3.0, -0.3), n=0.0, u=0.0)
    th = -0.3 + math.pi / 2
    np.testing.assert_allclose(
        got, 2.0 * np.array([math.cos(math.pi / 2 + th), math.sin(math.pi / 2 + th)]), atol=1e-12
    )


def test_cap_speed():
    assert dyn.cap_speed(np.array([3.0, 4.0]), 2.5) == pytest.approx([1.5, 2.0])
    assert dyn.cap_speed(np.array([0.3, 0.4]), 2.5) == pytest.approx([0.3, 0.4])


def test_agent_velocity_feature_keeps_the_signed_omega_quirk():
    th = 0.4
    # w = 0 and w = -pi/2 both take the straight branch (signed test), with no tau.
    straight = dyn.agent_velocity_feature(th, 2.0, -math.pi / 2)
    expect = 2.0 * np.array([math.cos(th - math.pi / 4), math.sin(th - math.pi / 4)])
    np.testing.assert_allclose(straight, expect)
    w = math.pi / 2
    left = dyn.agent_velocity_feature(th, 2.0, w)
    np.testing.assert_allclose(
        left, 2.0 / w * np.array([math.sin(th + w) - math.sin(th), math.cos(th) - math.cos(th + w)])
    )


def test_range_bearing_and_wrapping():
    pose = np.array([1.0, 1.0, math.pi / 2])
    r, a = range_bearing(np.array([1.0, 3.0]), pose)
    assert (r, a) == pytest.approx((2.0, 0.0))
    r, a = range_bearing(np.array([0.0, 1.0]), pose)  # to the robot's left
    assert (r, a) == pytest.approx((1.0, math.pi / 2))
    r, a = range_bearing(np.array([1.0, 0.0]), pose)  # behind
    assert r == pytest.approx(1.0) and abs(a) == pytest.approx(math.pi)


def test_range_bearing_jacobian_matches_finite_differences_and_the_paper():
    rng = np.random.default_rng(0)
    for _ in range(20):
        pose = np.array([*rng.uniform(0, 50, 2), rng.uniform(-math.pi, math.pi)])
        p = pose[:2] + rng.uniform(2, 10) * np.array(
            [math.cos(t := rng.uniform(-3, 3)), math.sin(t)]
        )
        jac = range_bearing_jacobian(p, pose)
        eps = 1e-6
        num = np.zeros((2, 4))
        for k in range(2):
            dp = np.zeros(2)
            dp[k] = eps
            r1, a1 = range_bearing(p + dp, pose)
            r0, a0 = range_bearing(p - dp, pose)
            num[:, k] = [(r1 - r0) / (2 * eps), (a1 - a0) / (2 * eps)]
        np.testing.assert_allclose(jac, num, atol=1e-6)
        # The paper's form: 1/r [[dx, dy], [-sin(theta + alpha), cos(theta + alpha)]].
        r, alpha = range_bearing(p, pose)
        d = p - pose[:2]
        paper = np.array(
            [
                [d[0] / r, d[1] / r, 0, 0],
                [-math.sin(pose[2] + alpha) / r, math.cos(pose[2] + alpha) / r, 0, 0],
            ]
        )
        np.testing.assert_allclose(jac, paper, atol=1e-12)


def test_kf_predict_by_hand():
    a = dyn.transition_matrix()
    w = dyn.noise_covariance(0.2)
    m, p = kf_predict(np.array([1.0, 2.0, 0.5, -0.5]), 2.0 * np.eye(4), a, w)
    assert m == pytest.approx([1.25, 1.75, 0.5, -0.5])
    expect = (
        2.0
        * np.array(
            [[1 + TAU**2, 0, TAU, 0], [0, 1 + TAU**2, 0, TAU], [TAU, 0, 1, 0], [0, TAU, 0, 1]]
        )
        + w
    )
    np.testing.assert_allclose(p, expect, atol=1e-14)


def test_kf_update_matches_the_information_form():
    rng = np.random.default_rng(1)
    r = np.diag([0.2**2, 0.01**2])
    for _ in range(20):
        pose = np.array([*rng.uniform(10, 60, 2), rng.uniform(-math.pi, math.pi)])
        m = np.concatenate([pose[:2] + rng.uniform(-8, 8, 2), rng.uniform(-2, 2, 2)])
        g = rng.normal(size=(4, 4))
        p = g @ g.T + 0.5 * np.eye(4)
        z = np.array([*range_bearing(m[:2], pose)]) + rng.normal(0, [0.3, 0.05])
        m_post, p_post = kf_update(m, p, z, pose, r)
        # Information form: P+ = (P^-1 + H^T R^-1 H)^-1, m+ = m + P+ H^T R^-1 (z - h(m)).
        h = range_bearing_jacobian(m[:2], pose)
        rinv = np.linalg.inv(r)
        p_info = np.linalg.inv(np.linalg.inv(p) + h.T @ rinv @ h)
        zhat = np.array([*range_bearing(m[:2], pose)])
        innov = z - zhat
        innov[1] = (innov[1] + math.pi) % (2 * math.pi) - math.pi
        m_info = m + p_info @ h.T @ rinv @ innov
        np.testing.assert_allclose(p_post, p_info, rtol=1e-7, atol=1e-10)
        np.testing.assert_allclose(m_post, m_info, rtol=1e-7, atol=1e-9)
        np.testing.assert_array_equal(p_post, p_post.T)
        np.linalg.cholesky(p_post)


def test_kf_update_wraps_the_bearing_innovation():
    pose = np.array([0.0, 0.0, 0.0])
    m = np.array([-5.0, 0.01, 0.0, 0.0])  # bearing just below pi
    z = np.array([5.0, -math.pi + 0.001])  # measured just above -pi: a tiny innovation
    m_post, _ = kf_update(m, 4.0 * np.eye(4), z, pose, np.diag([0.04, 1e-4]))
    assert np.linalg.norm(m_post[:2] - m[:2]) < 0.1


def test_logdet_rejects_indefinite():
    with pytest.raises(FloatingPointError):
        logdet(np.diag([1.0, -1.0, 1.0, 1.0]))
