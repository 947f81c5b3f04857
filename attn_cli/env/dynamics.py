"""Motion models as small pure functions: the robot (SE(2) differential drive), the targets
(double integrator with obstacle repulsion) and the linear-Gaussian model the belief uses."""

from __future__ import annotations

import numpy as np

TAU = 0.5  # sampling period [s]
ACTION_V = (3.0, 2.0, 1.0, 0.0)  # m/s
ACTION_W = (np.pi / 2, 0.0, -np.pi / 2)  # rad/s


def action_table() -> np.ndarray:
    """The 12 motion primitives (v, omega); action a = 3 i + j uses ACTION_V[i], ACTION_W[j]."""
    return np.array([(v, w) for v in ACTION_V for w in ACTION_W], dtype=np.float64)


def transition_matrix(tau: float = TAU) -> np.ndarray:
    """A of the double integrator, state [x, y, vx, vy]."""
    a = np.eye(4)
    a[0, 2] = a[1, 3] = tau
    return a


def noise_covariance(q: float, tau: float = TAU) -> np.ndarray:
    """W(q) = q [[tau^3/3 I, tau^2/2 I], [tau^2/2 I, tau I]]: white-noise acceleration."""
    i2 = np.eye(2)
    return q * np.block([[tau**3 / 3 * i2, tau**2 / 2 * i2], [tau**2 / 2 * i2, tau * i2]])


def wrap_angle(a):
    """Wrap into [-pi, pi)."""
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


def se2_step(pose: np.ndarray, v: float, w: float, tau: float = TAU) -> np.ndarray:
    """One differential-drive step: v tau sinc(w tau / 2) [cos, sin](theta + w tau / 2).

    The new heading is wrapped once into [-pi, pi), as the reference does.
    """
    x, y, th = pose
    tw = w * tau
    if abs(tw) < 0.001:
        dx = tau * v * np.cos(th + tw / 2)
        dy = tau * v * np.sin(th + tw / 2)
    else:
        dx = v / w * (np.sin(th + tw) - np.sin(th))
        dy = v / w * (np.cos(th) - np.cos(th + tw))
    th2 = th + tw
    if th2 >= np.pi:
        th2 -= 2 * np.pi
    elif th2 < -np.pi:
        th2 += 2 * np.pi
    return np.array([x + dx, y + dy, th2])


def agent_velocity_feature(theta: float, v: float, w: float) -> np.ndarray:
    """The robot velocity the reference uses in the relative-velocity features.

    Faithful quirk (coco66/ttenv `ttenv/util.py`: `vw_to_xydot`, used by
    `relative_velocity_polar`): the straight-line branch is taken for w < 0.001 with a *signed*
    test, so right turns are treated as straight; there is no tau factor.
    """
    if w < 0.001:
        return v * np.array([np.cos(theta + w / 2), np.sin(theta + w / 2)])
    return v / w * np.array([np.sin(theta + w) - np.sin(theta), np.cos(theta) - np.cos(theta + w)])


def repulsion_velocity(
    vel: np.ndarray,
    closest: tuple[float, float] | None,
    nu_bar: float = 3.5,
    r_min: float = 1.0,
    tau: float = TAU,
) -> np.ndarray:
    """zeta: the velocity increment pushing a target away from its closest obstacle.

    ``closest`` is (r_o, theta_o) with theta_o relative to the target heading
    atan2(vy, vx). a = max(0, nu cos theta_o) / max(r_min, r_o - r_margin) with
    r_margin = 2 tau nu_bar (the reference has no square), and the push points at
    heading + theta_o -/+ theta_rep with theta_rep = pi/2 (1 + sigmoid(nu - nu_bar / 2)).
    """
    if closest is None:
        return np.zeros(2)
    r_o, th_o = closest
    nu = float(np.hypot(vel[0], vel[1]))
    h = float(np.arctan2(vel[1], vel[0]))
    th_rep = np.pi / 2 * (1.0 + 1.0 / (1.0 + np.exp(-(nu - nu_bar / 2))))
    r_margin = 2 * tau * nu_bar
    a = max(0.0, nu * np.cos(th_o)) / max(r_min, r_o - r_margin)
    th_rot = h + th_o - th_rep if th_o >= 0 else h + th_o + th_rep
    return a * tau * np.array([np.cos(th_rot), np.sin(th_rot)])


def collision_velocity(
    vel: np.ndarray, closest: tuple[float, float] | None, n: float, u: float
) -> np.ndarray:
    """The reference's collision response: a new velocity of speed |v| + n (n ~ N(0, 1)),
    turned away from the closest obstacle by (1 + u) pi / 2 (u ~ U[0, 1))."""
    h = float(np.arctan2(vel[1], vel[0]))
    th_o = 0.0 if closest is None else closest[1]
    s = float(np.hypot(vel[0], vel[1])) + n
    th = th_o - (1 + u) * np.pi / 2 if th_o >= 0 else th_o + (1 + u) * np.pi / 2
    return s * np.array([np.cos(h + th), np.sin(h + th)])


def cap_speed(vel: np.ndarray, nu_max: float) -> np.ndarray:
    """Scale the velocity down to nu_max if faster, keeping its direction."""
    sp2 = vel[0] ** 2 + vel[1] ** 2
    if sp2 > nu_max**2:
        return vel * (nu_max / np.sqrt(sp2))
    return vel
