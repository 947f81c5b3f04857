"""The evaluation metrics (paper, Sec. V-D, Eq. (16)): the J̄ bounds against reference values
(the prediction-only recursion from P0 = 30 I of coco66/ttenv `ttenv/util.py`
`get_nlogdetcov_bounds`) and a hand recursion, J̄ on real environment episodes, per-target J̄,
resilience η (this project's edge cases; paper Sec. V-D), discovery, distances, frames,
confidence intervals and the per-episode metric row."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy import stats

from attn_cli.env.tracking_env import TargetTrackingEnv
from attn_cli.evaluation.metrics import (
    EpisodeRecord,
    episode_metrics,
    first_discovery,
    j_bounds,
    mean_ci95,
    mean_target_distance,
    normalize,
    objective,
    per_target_j_bar,
    resilience,
    to_agent_frame,
)

TAU = 0.5
STILL = 10  # v = 0, w = 0
I2 = np.eye(2)
A = np.block([[I2, TAU * I2], [np.zeros((2, 2)), I2]])


def w_cov(q, tau=TAU):
    """W(q) = q [[tau^3/3 I, tau^2/2 I], [tau^2/2 I, tau I]] (paper, Eq. (7))."""
    return q * np.block([[tau**3 / 3 * I2, tau**2 / 2 * I2], [tau**2 / 2 * I2, tau * I2]])


def ld(m):
    sign, value = np.linalg.slogdet(m)
    assert sign > 0
    return value


# ---------------------------------------------------------------------------- j_bounds ------
# Reference J̄ bounds, T = 100 (coco66/ttenv `ttenv/util.py` `get_nlogdetcov_bounds`):
# q -> (J_max, J_min over X_2..X_{T+1}).
SPEC_BOUNDS = {
    0.002: (3537.3, -1451.5),
    0.02: (2616.3, -1672.8),
    0.1: (1972.5, -1906.6),
    0.2: (1695.3, -2023.2),
    0.5: (1328.8, -2192.3),
    1.0: (1051.5, -2334.4),
    2.0: (774.2, -2492.7),
}


@pytest.mark.parametrize("q", sorted(SPEC_BOUNDS))
def test_j_bounds_match_the_spec_table(q):
    j_max, j_min = SPEC_BOUNDS[q]
    lo, hi = j_bounds(q, 100, 30.0, TAU)
    assert lo == pytest.approx(j_min, abs=0.1)
    assert hi == pytest.approx(j_max, abs=0.1)
    assert lo < 0 < hi


@pytest.mark.parametrize("q, expected", [(0.5, -13.29), (0.2, -16.95), (0.02, -26.16)])
def test_logdet_w_reference_values(q, expected):
    # log det W(q) of the paper's Eq. (7) with tau = 0.5; J_max = -T log det W.
    assert ld(w_cov(q)) == pytest.approx(expected, abs=0.01)
    assert j_bounds(q, 7)[1] == pytest.approx(-7 * ld(w_cov(q)), rel=1e-12)


@pytest.mark.parametrize("q, init_cov", [(0.5, 30.0), (0.02, 5.0)])
def test_j_bounds_small_horizon_by_hand(q, init_cov):
    w = w_cov(q)
    x1 = A @ (init_cov * np.eye(4)) @ A.T + w
    x2 = A @ x1 @ A.T + w
    x3 = A @ x2 @ A.T + w
    x4 = A @ x3 @ A.T + w
    j_min, j_max = j_bounds(q, 3, init_cov, TAU)
    assert j_min == pytest.approx(-(ld(x2) + ld(x3) + ld(x4)), rel=1e-12)
    assert j_max == pytest.approx(-3 * ld(w), rel=1e-12)
    # The other convention (X_1..X_T) is a different sum: the bounds pick X_2..X_{T+1}.
    assert j_min != pytest.approx(-(ld(x1) + ld(x2) + ld(x3)), rel=1e-6)


def test_j_bounds_reject_bad_arguments():
    with pytest.raises(ValueError, match="q_b"):
        j_bounds(0.0)
    with pytest.raises(ValueError, match="horizon"):
        j_bounds(0.5, 0)


# ---------------------------------------------------------------------------- J̄ on the env --
def explicit(agent, beliefs, targets, **extra):
    return {"episode": {"agent": agent, "beliefs": beliefs, "targets": targets, **extra}}


def rollout(env, options, steps=100, action=STILL):
    _, info = env.reset(seed=0, options=options)
    infos = [info]
    for _ in range(steps):
        *_, info = env.step(action)
        infos.append(info)
    return infos


def test_no_observation_episode_scores_zero():
    env = TargetTrackingEnv(map="empty", q=0.5, frozen=True)
    # Robot at (30, 30) facing +x; the target 20 m behind it is never in the field of view.
    infos = rollout(env, explicit([30.0, 30.0, 0.0], [[10.0, 30.0]], [[10.0, 30.0]]))
    assert not any(i["observed"].any() for i in infos)
    assert not infos[-1]["discovered"].any()
    x1 = A @ (30.0 * np.eye(4)) @ A.T + w_cov(0.5)
    assert infos[0]["logdet_pred"][0] == pytest.approx(ld(x1), rel=1e-12)
    lds = np.array([i["logdet_pred"] for i in infos[1:]])
    assert lds.shape == (100, 1)
    j_min, j_max = j_bounds(env.q_b, 100, env.init_cov, env.tau)
    assert env.q_b == 0.5
    j_bar = normalize(objective(lds), j_min, j_max)
    assert abs(j_bar) < 1e-9


def riccati_logdets(p0, h, r, w, steps):
    """log det of the predicted covariance after steps 1..T when every state 0..T observes."""
    p = p0
    out = []
    for _ in range(steps + 1):
        s = h @ p @ h.T + r
        k = p @ h.T @ np.linalg.inv(s)
        p = (np.eye(4) - k @ h) @ p
        p = A @ p @ A.T + w
        out.append(ld(p))
    return np.array(out[1:])


def test_always_observed_episode_is_below_j_max():
    env = TargetTrackingEnv(map="empty", q=0.5, frozen=True)
    # Target 3 m straight ahead of a still robot; once seen it "moves" along a constant path.
    path = np.tile([33.0, 30.0, 0.0, 0.0], (1, 100, 1))
    opts = explicit([30.0, 30.0, 0.0], [[33.0, 30.0]], [[33.0, 30.0]], target_paths=path)
    infos = rollout(env, opts)
    assert all(i["observed"][0] for i in infos)
    w = w_cov(env.q_b)
    for i in infos[1:]:
        # The predicted covariance is at least the process noise: P_pred - W is PSD.
        assert np.linalg.eigvalsh(i["belief_cov"][0] - w).min() > -1e-12
        assert i["logdet_pred"][0] > ld(w)
    lds = np.array([i["logdet_pred"] for i in infos[1:]])
    j_min, j_max = j_bounds(env.q_b, 100, env.init_cov, env.tau)
    j = objective(lds)
    j_bar = normalize(j, j_min, j_max)
    assert 0 < j_bar < 1
    assert j < j_max
    # The EKF linearised at the belief mean stays close to the Riccati recursion linearised at
    # the true position (range 3 m, bearing 0): H = [[1, 0, 0, 0], [0, 1/3, 0, 0]].
    h = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 1.0 / 3.0, 0.0, 0.0]])
    ref = riccati_logdets(30.0 * np.eye(4), h, np.diag([0.2**2, 0.01**2]), w, 100)
    assert j == pytest.approx(-ref.sum(), rel=1e-3)
    assert normalize(-ref.sum(), j_min, j_max) > 0.8  # "close to" J_max


def test_partly_observed_frozen_target_scores_between():
    # Target 5 m behind: frozen and unseen until the robot has turned far enough.
    env = TargetTrackingEnv(map="empty", q=0.5, frozen=True)
    path = np.tile([25.0, 30.0, 0.0, 0.0], (1, 100, 1))
    opts = explicit([30.0, 30.0, 0.0], [[25.0, 30.0]], [[25.0, 30.0]], target_paths=path)
    _, info = env.reset(seed=0, options=opts)
    flags, lds = [info["observed"][0]], []
    for t in range(100):
        *_, info = env.step(9 if t < 3 else STILL)  # 3 turns of 45 degrees, then stay
        flags.append(info["observed"][0])
        lds.append(info["logdet_pred"])
    assert flags[:3] == [False] * 3 and all(flags[3:])
    j_min, j_max = j_bounds(env.q_b, 100, env.init_cov, env.tau)
    j_bar = normalize(objective(np.array(lds)), j_min, j_max)
    assert 0 < j_bar < 1


# ---------------------------------------------------------------------------- objective -----
def test_objective_and_per_target_by_hand():
    lds = np.array([[-1.0, -3.0], [-2.0, -5.0]])
    # J = -(mean of row 0) - (mean of row 1) = 2 + 3.5.
    assert objective(lds) == pytest.approx(5.5)
    np.testing.assert_allclose(per_target_j_bar(lds, 0.0, 10.0), [0.3, 0.8])
    np.testing.assert_allclose(per_target_j_bar(lds, -2.0, 8.0), [0.5, 1.0])
    assert normalize(5.5, 0.0, 10.0) == pytest.approx(0.55)
    with pytest.raises(ValueError, match="shape"):
        objective(np.zeros(3))


def test_per_target_mean_is_the_episode_j_bar():
    rng = np.random.default_rng(0)
    lds = rng.normal(-10.0, 3.0, (100, 2))
    j_min, j_max = -2000.0, 1700.0
    per = per_target_j_bar(lds, j_min, j_max)
    assert per.shape == (2,)
    assert per.mean() == pytest.approx(normalize(objective(lds), j_min, j_max), rel=1e-12)
    for i in range(2):
        assert per[i] == pytest.approx((-lds[:, i].sum() - j_min) / (j_max - j_min))


# ---------------------------------------------------------------------------- resilience ----
@pytest.mark.parametrize(
    "flags, eta, losses, rediscoveries",
    [
        ([1, 1, 1, 1], 1.0, 0, 0),
        ([1, 0, 1], 1.0, 1, 1),
        ([1, 0, 0, 1, 0], 0.5, 2, 1),
        ([0, 1, 0], 0.0, 1, 0),  # the first discovery is not a rediscovery
        ([0, 0, 1, 1], 1.0, 0, 0),  # never lost
        ([1], 1.0, 0, 0),
        ([0, 1, 0, 1, 0, 1], 1.0, 2, 2),
        ([1, 0, 0, 0, 0], 0.0, 1, 0),
    ],
)
def test_resilience_by_hand(flags, eta, losses, rediscoveries):
    r = resilience(np.array(flags))
    assert (r.eta, r.losses, r.rediscoveries) == (pytest.approx(eta), losses, rediscoveries)


def test_resilience_undefined_when_never_observed():
    r = resilience(np.zeros(101, dtype=bool))
    assert math.isnan(r.eta) and r.losses == 0 and r.rediscoveries == 0
    with pytest.raises(ValueError, match="shape"):
        resilience(np.zeros((3, 2)))


def resilience_loop(flags):
    """η as defined in attn_cli/evaluation/metrics.py (paper, Sec. V-D), written as a plain
    loop."""
    losses = rediscoveries = 0
    for t in range(1, len(flags)):
        if flags[t - 1] and not flags[t]:
            losses += 1
        elif not flags[t - 1] and flags[t] and losses > 0:
            rediscoveries += 1
    if losses:
        return rediscoveries / losses, losses, rediscoveries
    return (1.0 if any(flags) else math.nan), losses, rediscoveries


@given(st.lists(st.booleans(), min_size=1, max_size=60))
def test_resilience_matches_the_definition(flags):
    eta, losses, rediscoveries = resilience_loop(flags)
    r = resilience(np.array(flags))
    assert (r.losses, r.rediscoveries) == (losses, rediscoveries)
    if math.isnan(eta):
        assert math.isnan(r.eta)
    else:
        assert r.eta == pytest.approx(eta, rel=1e-12)
        assert 0.0 <= r.eta <= 1.0


# ---------------------------------------------------------------------------- small helpers -
def test_first_discovery():
    assert first_discovery(np.array([0, 0, 1, 0, 1])) == 2.0
    assert first_discovery(np.array([1, 0])) == 0.0
    assert math.isnan(first_discovery(np.zeros(5)))
    two = np.array([[0, 0], [0, 0], [0, 1], [1, 1]])
    assert first_discovery(two) == 2.0
    assert math.isnan(first_discovery(np.zeros((4, 2))))


def test_mean_target_distance():
    t = np.arange(6.0)
    # Target 1 is always (3, 4) from target 0: distance 5.
    xy = np.stack([np.stack([t, 2 * t], 1), np.stack([t + 3.0, 2 * t - 4.0], 1)], axis=1)
    assert xy.shape == (6, 2, 2)
    assert mean_target_distance(xy) == pytest.approx(5.0, rel=1e-12)
    # Distances 1 then 3: mean 2.
    xy2 = np.array([[[0.0, 0.0], [1.0, 0.0]], [[0.0, 0.0], [0.0, 3.0]]])
    assert mean_target_distance(xy2) == pytest.approx(2.0)
    # Three targets on a 3-4-5 triangle: pairwise mean (3 + 4 + 5) / 3.
    tri = np.array([[[0.0, 0.0], [3.0, 0.0], [0.0, 4.0]]])
    assert mean_target_distance(tri) == pytest.approx(4.0)
    assert math.isnan(mean_target_distance(np.zeros((6, 1, 2))))


def test_to_agent_frame():
    pose = np.array([2.0, 3.0, math.pi / 2])  # facing +y
    ahead_left = np.array([[2.0, 4.0], [1.0, 3.0], [4.0, 3.0]])
    np.testing.assert_allclose(
        to_agent_frame(ahead_left, pose), [[1.0, 0.0], [0.0, 1.0], [0.0, -2.0]], atol=1e-12
    )
    # Batched over steps: (T, N, 2) points with (T, 3) poses.
    poses = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, math.pi / 4], [1.0, 1.0, math.pi]])
    pts = np.array([[[1.0, 1.0]], [[1.0, 1.0]], [[0.0, 1.0]]])
    np.testing.assert_allclose(
        to_agent_frame(pts, poses), [[[1.0, 1.0]], [[math.sqrt(2), 0.0]], [[1.0, 0.0]]], atol=1e-12
    )


def test_mean_ci95_against_scipy():
    x = np.array([1.0, 2.0, 4.0, 7.0, 11.0])
    lo, hi = stats.t.interval(0.95, len(x) - 1, loc=x.mean(), scale=stats.sem(x))
    mean, half = mean_ci95(x)
    assert mean == pytest.approx(5.0)
    assert half == pytest.approx((hi - lo) / 2, rel=1e-12)
    # By hand: squared deviations 16 + 9 + 1 + 4 + 36 = 66, t_{0.975, 4} = 2.776.
    assert half == pytest.approx(2.776 * math.sqrt(66 / 4) / math.sqrt(5), rel=1e-3)
    # NaNs are dropped.
    m2, h2 = mean_ci95(np.array([np.nan, 1.0, 2.0, 4.0, np.nan, 7.0, 11.0]))
    assert (m2, h2) == (pytest.approx(mean), pytest.approx(half))
    one = mean_ci95(np.array([3.0, np.nan]))
    assert one[0] == 3.0 and math.isnan(one[1])
    assert all(math.isnan(v) for v in mean_ci95(np.array([np.nan])))


# ---------------------------------------------------------------------------- episode row ---
def hand_record(observed, n_targets=2):
    t_plus_1 = len(observed)
    t = np.arange(t_plus_1, dtype=np.float64)
    # Target 1 sits (3, 4) from target 0 at every step: distance 5.
    target_xy = np.stack([np.stack([t, 0 * t], 1), np.stack([t + 3.0, 0 * t + 4.0], 1)], axis=1)
    logdet = np.array([[100.0, 100.0], [-1.0, 0.0], [-2.0, -1.0], [-3.0, -1.0], [-4.0, -2.0]])
    return EpisodeRecord(
        observed=np.array(observed, dtype=bool)[:, :n_targets],
        logdet_pred=logdet[:, :n_targets],
        std_nlogdetcov=np.array([-9.0, -1.0, -2.0, -3.0, -4.0]),
        agent_pose=np.zeros((t_plus_1, 3)),
        target_xy=target_xy[:, :n_targets],
        belief_xy=target_xy[:, :n_targets],
        collisions=2,
        ret=1.5,
        decision_s=np.array([0.001, 0.002, 0.003, 0.006]),
    )


KEYS = {
    "j",
    "j_min",
    "j_max",
    "j_bar",
    "j_bar_t0",
    "j_bar_t1",
    "sd_j_bar",
    "mean_std_nlogdetcov",
    "eta",
    "losses",
    "rediscoveries",
    "discovered",
    "steps_to_discovery",
    "collisions",
    "return",
    "observed_fraction",
    "mean_target_distance",
    "decision_ms",
}


def test_episode_metrics_by_hand():
    # T = 4, N = 2. Target 0: 0 1 0 1 1 (lost at 2, rediscovered at 3: eta 1).
    # Target 1: 0 0 0 1 0 (first found at 3, lost at 4: eta 0).
    obs = [[0, 0], [1, 0], [0, 0], [1, 1], [1, 0]]
    m = episode_metrics(hand_record(obs), -6.0, 14.0)
    assert set(m) == KEYS
    # Steps 1..4 only (the reset row of 100s is excluded): per-target J = 10 and 4.
    assert m["j"] == pytest.approx(7.0)
    assert (m["j_min"], m["j_max"]) == (-6.0, 14.0)
    assert m["j_bar"] == pytest.approx(13.0 / 20.0)
    assert m["j_bar_t0"] == pytest.approx(16.0 / 20.0)
    assert m["j_bar_t1"] == pytest.approx(10.0 / 20.0)
    assert m["sd_j_bar"] == pytest.approx(0.15)  # population std of 0.8 and 0.5
    assert m["mean_std_nlogdetcov"] == pytest.approx(-2.5)
    assert m["eta"] == pytest.approx(0.5)
    assert (m["losses"], m["rediscoveries"]) == (2, 1)
    assert m["discovered"] is True
    assert m["steps_to_discovery"] == 1.0
    assert m["collisions"] == 2 and m["return"] == 1.5
    assert m["observed_fraction"] == pytest.approx(4.0 / 8.0)
    assert m["mean_target_distance"] == pytest.approx(5.0)
    assert m["decision_ms"] == pytest.approx(3.0)


def test_episode_metrics_undefined_eta_and_undiscovered_target():
    # Target 1 never observed: its eta is undefined and left out of the mean; target 0 is
    # found at step 2 and never lost (eta 1).
    obs = [[0, 0], [0, 0], [1, 0], [1, 0], [1, 0]]
    m = episode_metrics(hand_record(obs), -6.0, 14.0)
    assert m["eta"] == 1.0
    assert (m["losses"], m["rediscoveries"]) == (0, 0)
    assert m["discovered"] is False
    assert m["steps_to_discovery"] == 2.0
    assert m["observed_fraction"] == pytest.approx(3.0 / 8.0)
    # Nothing observed at all.
    m = episode_metrics(hand_record([[0, 0]] * 5), -6.0, 14.0)
    assert math.isnan(m["eta"]) and math.isnan(m["steps_to_discovery"])
    assert m["discovered"] is False and m["observed_fraction"] == 0.0


def test_episode_metrics_single_target():
    obs = [[1], [1], [0], [1], [1]]
    m = episode_metrics(hand_record(obs, n_targets=1), -6.0, 14.0)
    assert set(m) == KEYS - {"j_bar_t1"}
    assert m["j"] == pytest.approx(10.0)
    assert m["j_bar"] == pytest.approx(m["j_bar_t0"]) and m["j_bar"] == pytest.approx(0.8)
    assert math.isnan(m["sd_j_bar"]) and math.isnan(m["mean_target_distance"])
    assert (m["eta"], m["losses"], m["rediscoveries"]) == (1.0, 1, 1)
    assert m["steps_to_discovery"] == 0.0
    assert m["observed_fraction"] == pytest.approx(3.0 / 4.0)
