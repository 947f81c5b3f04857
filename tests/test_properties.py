"""Property-based tests of ``attn/TargetTracking-v0`` (paper Eqs. (5), (7), (14) and Sec. IV-C;
step order, observation and reset of coco66/ttenv `ttenv/base.py`, `ttenv/target_tracking.py`,
`ttenv/target_imtracking.py`).

Hypothesis draws a seed, a map, the number of targets and an action sequence; each property
is checked after the reset and after every step. The examples are derandomised (and the
example database is off) so that the suite is deterministic.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import attn_cli  # noqa: F401  (registers the environment)
from attn_cli.env.dynamics import noise_covariance

ENV_ID = "attn/TargetTracking-v0"
MAPS = ("dynamic", "unseen", "empty")
MAP_MAX = 72.4
INFO_ARRAYS = (
    "logdet_pred",
    "logdet_post",
    "belief_mean",
    "belief_cov",
    "target_states",
    "agent_pose",
)
# (v, omega) of the 12 motion primitives, written out from the paper's action set (Sec. V-B) in
# the order of coco66/ttenv `ttenv/metadata.py` (`action_v`, `action_w`; a = 3 i + j).
ACTION_V = np.repeat([3.0, 2.0, 1.0, 0.0], 3)
ACTION_W = np.tile([np.pi / 2, 0.0, -np.pi / 2], 4)
TAU = 0.5

_ENVS: dict[tuple[str, int], gym.Env] = {}


def get_env(map_name: str, num_targets: int) -> gym.Env:
    """One cached env per (map, num_targets): construction (map library) is the slow part."""
    key = (map_name, num_targets)
    if key not in _ENVS:
        _ENVS[key] = gym.make(ENV_ID, map=map_name, num_targets=num_targets)
    return _ENVS[key]


def rollout(env: gym.Env, seed: int, actions: list[int], start: dict | None = None) -> list:
    """[(obs, reward, terminated, truncated, info)], the reset first (reward None)."""
    obs, info = env.reset(seed=seed, options=start)
    out = [(obs, None, False, False, info)]
    for a in actions:
        out.append(env.step(a))
    return out


def wrap(a):
    """Wrap into (-pi, pi]."""
    return np.pi - np.mod(np.pi - np.asarray(a), 2 * np.pi)


PROPS = settings(
    max_examples=25,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.too_slow],
)
seeds = st.integers(min_value=0, max_value=2**31 - 1)
maps = st.sampled_from(MAPS)
num_targets = st.sampled_from((1, 2))
# Random primitives; long straight runs (action 1 = 3 m/s straight, 4 = 2 m/s straight) with
# a few turns, which reach the walls and so exercise the collision rule; or slow scans
# (turning in place, 9 / 11, and creeping), which find the targets and so exercise the
# Kalman update.
random_actions = st.lists(st.integers(0, 11), min_size=30, max_size=60)
straight_actions = st.lists(st.sampled_from((1, 1, 1, 4, 0, 2)), min_size=30, max_size=60)
scan_actions = st.lists(st.sampled_from((9, 9, 11, 10, 7, 6, 8)), min_size=30, max_size=60)
actions = st.one_of(random_actions, straight_actions, scan_actions)
# The default initial-pose ranges, or a near start (the target mostly in view at once, and
# close enough to the robot to block its moves, the target-margin check of `AgentSE2.update` in
# coco66/ttenv `ttenv/agent_models.py`).
NEAR = {"a2b_dist": (3.0, 8.0), "a2b_angle": (-0.8, 0.8), "b2t_dist": (0.0, 3.0)}
starts = st.sampled_from((None, NEAR))


@PROPS
@given(seed=seeds, map_name=maps, n=num_targets, acts=actions, start=starts)
def test_everything_finite(seed, map_name, n, acts, start):
    env = get_env(map_name, n)
    for obs, reward, _, _, info in rollout(env, seed, acts, start):
        assert np.isfinite(obs["maps"]).all()
        assert np.isfinite(obs["features"]).all()
        if reward is not None:
            assert np.isfinite(reward)
        for key in INFO_ARRAYS:
            assert np.isfinite(info[key]).all(), key
        assert np.isfinite(info["mean_nlogdetcov"]) and np.isfinite(info["std_nlogdetcov"])


@PROPS
@given(seed=seeds, map_name=maps, n=num_targets, acts=actions, start=starts)
def test_belief_cov_symmetric_positive_definite(seed, map_name, n, acts, start):
    env = get_env(map_name, n)
    for _, _, _, _, info in rollout(env, seed, acts, start):
        cov = info["belief_cov"]
        assert cov.shape == (n, 4, 4)
        for p in cov:
            scale = np.abs(p).max()
            assert np.abs(p - p.T).max() <= 1e-12 * scale
            np.linalg.cholesky(p)  # raises LinAlgError if not positive definite


@PROPS
@given(seed=seeds, map_name=maps, n=num_targets, acts=actions, start=starts)
def test_observation_in_space(seed, map_name, n, acts, start):
    env = get_env(map_name, n)
    for obs, _, _, _, _ in rollout(env, seed, acts, start):
        assert env.observation_space.contains(obs)
        m = obs["maps"]
        assert m.shape == (5, 25, 25) and m.dtype == np.float32
        assert m.min() >= -1.0 and m.max() <= 1.0
        assert np.isin(m[0], (-1.0, 1.0)).all()
        f = obs["features"]
        assert f.shape == (6 * n + 2,)
        assert np.isin(f[5:-2:6], (0.0, 1.0)).all()  # observed flags


@PROPS
@given(seed=seeds, map_name=maps, n=num_targets, acts=actions, start=starts)
def test_determinism(seed, map_name, n, acts, start):
    env = get_env(map_name, n)
    first = rollout(env, seed, acts, start)
    other = rollout(env, seed + 1, acts[:5], start)  # another episode in between
    second = rollout(env, seed, acts, start)
    fresh = rollout(gym.make(ENV_ID, map=map_name, num_targets=n), seed, acts, start)
    for again in (second, fresh):
        assert len(again) == len(first)
        for (o1, r1, te1, tr1, i1), (o2, r2, te2, tr2, i2) in zip(first, again, strict=True):
            assert np.array_equal(o1["maps"], o2["maps"])
            assert np.array_equal(o1["features"], o2["features"])
            assert r1 == r2 and te1 == te2 and tr1 == tr2
            assert i1.keys() == i2.keys()
            for key in i1:
                assert np.array_equal(i1[key], i2[key]), key
    # A different seed gives a different first observation (almost surely).
    assert not np.array_equal(first[0][0]["features"], other[0][0]["features"])


@PROPS
@given(seed=seeds, map_name=maps, n=num_targets, acts=actions, start=starts)
def test_no_collision_and_heading_rule(seed, map_name, n, acts, start):
    env = get_env(map_name, n)
    u = env.unwrapped
    _, info = env.reset(seed=seed, options=start)
    assert not u.is_collision(u.agent[:2])
    assert info["num_collisions"] == 0 and not info["collision"]
    count = 0
    for a in acts:
        old = u.agent.copy()
        _, reward, _, _, info = env.step(a)
        new = info["agent_pose"]
        assert np.array_equal(new, u.agent)
        assert not u.is_collision(u.agent[:2])
        # Collision or not, the heading turns by omega tau (wrapped once).
        assert abs(wrap(new[2] - old[2] - ACTION_W[a] * TAU)) < 1e-12
        assert -np.pi <= new[2] < np.pi
        if info["collision"]:
            count += 1
            assert np.array_equal(new[:2], old[:2])  # the old position is kept
            assert ACTION_V[a] > 0
            assert reward <= -u.collision_penalty
        assert info["num_collisions"] == count


@PROPS
@given(seed=seeds, map_name=maps, n=num_targets, acts=actions, start=starts)
def test_num_collisions_counts_collision_steps(seed, map_name, n, acts, start):
    env = get_env(map_name, n)
    records = rollout(env, seed, acts, start)
    flags = [info["collision"] for *_, info in records]
    assert isinstance(flags[0], bool) and not flags[0]
    assert records[-1][-1]["num_collisions"] == sum(flags)
    assert [info["num_collisions"] for *_, info in records] == list(np.cumsum(flags))


@PROPS
@given(seed=seeds, map_name=maps, n=num_targets, acts=actions, start=starts)
def test_target_speed_cap_and_bounds(seed, map_name, n, acts, start):
    env = get_env(map_name, n)
    records = rollout(env, seed, acts, start)
    nu_max = env.unwrapped.nu_max
    for *_, info in records:
        y = info["target_states"]
        assert y.shape == (n, 4)
        assert (np.hypot(y[:, 2], y[:, 3]) <= nu_max + 1e-9).all()
        assert (y[:, :2] >= 0.0).all() and (y[:, :2] <= MAP_MAX).all()
    # Targets start at rest (paper, Sec. V-B: nu_0 = 0; coco66/ttenv `ttenv/base.py`,
    # `get_init_pose_random`).
    assert np.array_equal(records[0][-1]["target_states"][:, 2:], np.zeros((n, 2)))


@PROPS
@given(seed=seeds, map_name=maps, n=num_targets, acts=actions, start=starts)
def test_belief_mean_in_clip_box(seed, map_name, n, acts, start):
    env = get_env(map_name, n)
    records = rollout(env, seed, acts, start)
    nu_max = env.unwrapped.nu_max
    for *_, info in records:
        m = info["belief_mean"]
        assert m.shape == (n, 4)
        assert (m[:, :2] >= 0.0).all() and (m[:, :2] <= MAP_MAX).all()
        assert (np.abs(m[:, 2:]) <= nu_max).all()


@PROPS
@given(seed=seeds, map_name=maps, n=num_targets, acts=actions, start=starts)
def test_predicted_cov_dominates_process_noise(seed, map_name, n, acts, start):
    env = get_env(map_name, n)
    records = rollout(env, seed, acts, start)
    w = noise_covariance(env.unwrapped.q_b)
    logdet_w = np.linalg.slogdet(w)[1]
    for *_, info in records:
        for i, p in enumerate(info["belief_cov"]):
            eig = np.linalg.eigvalsh(p - w)
            assert eig.min() >= -1e-9 * max(1.0, np.abs(p).max())
            sign, ld = np.linalg.slogdet(p)
            assert sign > 0 and ld >= logdet_w
            assert info["logdet_pred"][i] >= logdet_w
            assert info["logdet_pred"][i] == pytest.approx(ld, rel=1e-9, abs=1e-9)


@PROPS
@given(seed=seeds, map_name=maps, n=num_targets, acts=actions, start=starts)
def test_reward_and_logdet_features(seed, map_name, n, acts, start):
    """Paper Eq. (5) (log det of the predicted covariance) and `reward_fun` in coco66/ttenv
    `ttenv/base.py`: the vector carries log det of the predicted covariance; the reward is
    0.1 (-mean_i log det P_i(posterior)), min(0, r) - 1 on a collision."""
    env = get_env(map_name, n)
    for obs, reward, _, _, info in rollout(env, seed, acts, start):
        f = obs["features"]
        np.testing.assert_allclose(
            f[4:-2:6], info["logdet_pred"].astype(np.float32), rtol=1e-6, atol=1e-5
        )
        assert np.array_equal(f[5:-2:6], info["observed"].astype(np.float32))
        if reward is None:
            continue
        r = 0.1 * -float(np.mean(info["logdet_post"]))
        if info["collision"]:
            r = min(0.0, r) - 1.0
        assert reward == pytest.approx(r, rel=1e-12, abs=1e-12)
        assert info["mean_nlogdetcov"] == pytest.approx(-np.mean(info["logdet_post"]))


@pytest.mark.parametrize("n", [1, 2])
def test_truncation_at_step_100(n):
    env = get_env("dynamic", n)
    env.reset(seed=123)
    rng = np.random.default_rng(0)
    for t in range(1, 101):
        _, _, terminated, truncated, _ = env.step(int(rng.integers(12)))
        assert terminated is False
        assert truncated is (t == 100), t


def test_belief_at_robot_position_stays_finite():
    """a2b_dist = (0, 0) puts every belief exactly at the robot, where the bearing has no
    Jacobian: the update linearises at the measured position and everything stays finite."""
    env = get_env("empty", 1)
    starts = [{"a2b_dist": (0.0, 0.0), "b2t_dist": (2.0, 5.0)}] * 3
    starts.append(
        {
            "episode": {
                "agent": [36.0, 36.0, 0.0],
                "beliefs": [[36.0, 36.0]],
                "targets": [[38.0, 36.0]],
            }
        }
    )
    for seed, start in enumerate(starts):
        obs, info = env.reset(seed=seed, options=start)
        assert np.isfinite(obs["features"]).all()
        assert env.observation_space.contains(obs)
        for key in INFO_ARRAYS:
            assert np.isfinite(info[key]).all(), key
        for _ in range(5):
            obs, _, _, _, info = env.step(10)
            assert np.isfinite(obs["features"]).all()
    # The explicit episode saw its target 2 m ahead: the belief moved onto it.
    env.reset(seed=0, options=starts[-1])
    assert np.hypot(*(env.unwrapped.belief_mean[0, :2] - [38.0, 36.0])) < 0.3


# ------------------------------------------------- every accepted constructor runs cleanly

from attn_cli.env.tracking_env import (  # noqa: E402
    INIT_COV_MAX,
    MAP_DIAGONAL,
    SENSOR_SD_MIN,
    TargetTrackingEnv,
)


def _finite(lo, hi):
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False)


CONSTRUCTOR = st.fixed_dictionaries(
    {
        "map": st.sampled_from(MAPS),
        "num_targets": st.integers(1, 3),
        "q": _finite(0.0, 5.0),
        "q_b": st.one_of(st.none(), _finite(1e-3, 5.0)),
        "nu_max": _finite(0.1, 5.0),
        "frozen": st.booleans(),
        "im_size": st.integers(1, 40),
        "sensor_range": _finite(0.5, MAP_DIAGONAL),
        "fov_deg": _finite(1.0, 360.0),
        "sensor_r_sd": _finite(SENSOR_SD_MIN[0], 20.0),
        "sensor_b_sd": _finite(SENSOR_SD_MIN[1], 1.0),
        "init_cov": _finite(1e-2, INIT_COV_MAX),
        "margin": _finite(0.05, 3.0),
        "target_margin": _finite(0.0, 3.0),
        "collision_window": st.sampled_from(["reference", "disc"]),
        "visit_decay_base": _finite(1e-3, 1.0),
        "episode_length": st.integers(100, 100),
    }
)


@settings(
    max_examples=30,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.too_slow],
)
@given(kwargs=CONSTRUCTOR, seed=st.integers(0, 2**31 - 1))
def test_every_accepted_constructor_runs_100_steps_inside_its_spaces(kwargs, seed):
    if kwargs["q"] == 0.0 and kwargs["q_b"] is None:
        kwargs["q_b"] = 0.5  # q = 0 needs an explicit q_b (the constructor says so)
    env = TargetTrackingEnv(**kwargs)
    obs, info = env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    for _ in range(100):
        assert env.observation_space.contains(obs)
        obs, r, term, trunc, info = env.step(int(rng.integers(12)))
        assert np.isfinite(r)
        for k in INFO_ARRAYS:
            assert np.isfinite(info[k]).all(), k
        for cov in info["belief_cov"]:
            assert np.allclose(cov, cov.T)
            assert np.linalg.eigvalsh(cov).min() > 0
    assert env.observation_space.contains(obs)
    assert trunc
