"""Motion models as small pure functions: the robot (SE(2) differential drive), the targets
(double integrator with obstacle repulsion) and the linear-Gaussian model the belief uses."""

from __future__ import annotations

import functools

import numpy as np

from attn_cli.env.numerics import agent_velocity, collision_response, repulsion
from attn_cli.env.numerics import se2_step as kernel_se2_step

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
    return _noise_covariance(float(q), float(tau)).copy()


@functools.cache
def _noise_covariance(q: float, tau: float) -> np.ndarray:  # every reset asks for it
    i2 = np.eye(2)
    return q * np.block([[tau**3 / 3 * i2, tau**2 / 2 * i2], [tau**2 / 2 * i2, tau * i2]])


def wrap_angle(a):
    """Wrap into [-pi, pi)."""
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


def se2_step(pose: np.ndarray, v: float, w: float, tau: float = TAU) -> np.ndarray:
    """One differential-drive step: v tau sinc(w tau / 2) [cos, sin](theta + w tau / 2).

    The new heading is wrapped once into [-pi, pi), as the reference does. Computed in
    ``attn_cli.env.numerics.se2_step`` (one formulation for both environments).
    """
    return np.array(kernel_se2_step(float(pose[0]), float(pose[1]), float(pose[2]), v, w, tau))


def agent_velocity_feature(theta: float, v: float, w: float) -> np.ndarray:
    """The robot velocity the reference uses in the relative-velocity features.

    Faithful quirk (coco66/ttenv `ttenv/util.py`: `vw_to_xydot`, used by
    `relative_velocity_polar`): the straight-line branch is taken for w < 0.001 with a *signed*
    test, so right turns are treated as straight; there is no tau factor.
    """
    return np.array(agent_velocity(float(theta), float(v), float(w)))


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
    # Computed in attn_cli.env.numerics (one formulation for both environments).
    has = closest is not None
    r_o, th_o = closest if has else (0.0, 0.0)
    out = repulsion(float(vel[0]), float(vel[1]), has, float(r_o), float(th_o), nu_bar, r_min, tau)
    return np.array(out)


def collision_velocity(
    vel: np.ndarray, closest: tuple[float, float] | None, n: float, u: float
) -> np.ndarray:
    """The reference's collision response: a new velocity of speed |v| + n (n ~ N(0, 1)),
    turned away from the closest obstacle by (1 + u) pi / 2 (u ~ U[0, 1))."""
    has = closest is not None
    th_o = float(closest[1]) if has else 0.0
    return np.array(collision_response(float(vel[0]), float(vel[1]), has, th_o, n, u))


def cap_speed(vel: np.ndarray, nu_max: float) -> np.ndarray:
    """Scale the velocity down to nu_max if faster, keeping its direction."""
    sp2 = vel[0] ** 2 + vel[1] ** 2
    if sp2 > nu_max**2:
        return vel * (nu_max / np.sqrt(sp2))
    return vel
