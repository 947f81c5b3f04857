"""The environment end to end: API conformance, observation layout, reward, sensing, the
visit map, local-map geometry, reset sampling and options, replay, errors."""

import json
import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import attn_cli  # noqa: F401  (registers the env)
from attn_cli import ENV_ID
from attn_cli.env import dynamics as dyn

TAU = 0.5
STILL = 10  # v = 0, w = 0
FORWARD = 1  # v = 3, w = 0


@pytest.fixture(scope="module")
def block_library(tmp_path_factory):
    """A user obstacle library of four 5x5-cell blocks (2 m squares)."""
    folder = tmp_path_factory.mktemp("blocks")
    for i in range(4):
        (folder / f"block_{i}.json").write_text(json.dumps({"grid": [[1] * 5] * 5}))
    return str(folder)


def block_env(library, **kw):
    return gym.make(ENV_ID, map=library, **kw).unwrapped


# The block of quadrant 0 covers cells 43..47 in x and y: [17.2, 19.2] m, centred at 18.2.
BLOCK_ONLY_Q0 = {"obstacles": [0, -1, -1, -1], "rotations": [0, 0, 0, 0]}


def episode(agent, beliefs, targets, **extra):
    return {"episode": {"agent": agent, "beliefs": beliefs, "targets": targets, **extra}}


@pytest.mark.filterwarnings("ignore:.*infinity")  # r_dot, alpha_dot, log det are unbounded
@pytest.mark.parametrize("num_targets", [1, 2])
def test_check_env(num_targets):
    env = gym.make(ENV_ID, num_targets=num_targets, render_mode="rgb_array")
    check_env(env.unwrapped)
    obs, _ = env.reset(seed=0)
    assert obs["maps"].shape == (5, 25, 25) and obs["maps"].dtype == np.float32
    assert obs["features"].shape == (6 * num_targets + 2,)


def test_spaces():
    env = gym.make(ENV_ID)
    assert env.action_space == gym.spaces.Discrete(12)
    assert env.observation_space["features"].shape == (8,)
    assert 5 * 25 * 25 + 8 == 3133  # the reference's flat observation size for N = 1


def test_reward_when_uncertain_and_on_collision():
    env = gym.make(ENV_ID, map="empty").unwrapped
    # Target far behind the robot: never observed.
    env.reset(seed=0, options=episode([30.0, 30.0, 0.0], [[10.0, 30.0]], [[10.0, 30.0]]))
    _, r, *_ = env.step(STILL)
    a, w = dyn.transition_matrix(), dyn.noise_covariance(0.5)
    p1 = a @ (30.0 * np.eye(4)) @ a.T + w  # the posterior at step 1 = the predicted b_{1|0}
    expected = -0.1 * np.linalg.slogdet(p1)[1]
    assert r == pytest.approx(expected, rel=1e-12)
    assert r == pytest.approx(-1.36, abs=0.02)
    # Facing the wall at x = 0.4 m: a forward step ends within the 1 m margin.
    env.reset(seed=0, options=episode([1.8, 30.0, math.pi], [[60.0, 30.0]], [[60.0, 30.0]]))
    pose = env.agent.copy()
    _, r, _, _, info = env.step(FORWARD)
    expected = min(0.0, -0.1 * np.linalg.slogdet(p1)[1]) - 1.0
    assert r == pytest.approx(expected, rel=1e-12)
    assert r == pytest.approx(-2.36, abs=0.02)
    assert info["collision"] and info["num_collisions"] == 1
    np.testing.assert_array_equal(env.agent[:2], pose[:2])  # stays put


def test_collision_keeps_position_but_turns():
    env = gym.make(ENV_ID, map="empty").unwrapped
    env.reset(seed=0, options=episode([1.8, 30.0, math.pi], [[60.0, 30.0]], [[60.0, 30.0]]))
    _, _, _, _, info = env.step(0)  # v = 3, w = +pi/2
    assert info["collision"]
    assert env.agent[:2] == pytest.approx([1.8, 30.0])
    assert env.agent[2] == pytest.approx(-3 * math.pi / 4)


def test_robot_cannot_drive_into_a_target():
    env = gym.make(ENV_ID, map="empty").unwrapped
    env.reset(seed=0, options=episode([30.0, 30.0, 0.0], [[32.0, 30.0]], [[32.0, 30.0]]))
    _, _, _, _, info = env.step(FORWARD)  # would end 0.5 m from the target
    assert env.agent[:2] == pytest.approx([30.0, 30.0])
    assert not info["collision"] and info["num_collisions"] == 0


def test_features_at_reset_by_hand():
    env = gym.make(ENV_ID, map="empty").unwrapped
    obs, info = env.reset(
        seed=0, options=episode([30.0, 30.0, math.pi / 2], [[27.0, 34.0]], [[60.0, 60.0]])
    )
    f = obs["features"]
    a, w = dyn.transition_matrix(), dyn.noise_covariance(0.5)
    p_pred = a @ (30.0 * np.eye(4)) @ a.T + w
    # Belief 5 m away, at (-3, 4) globally = (4, 3) in the robot frame (x fwd, y left).
    assert f[0] == pytest.approx(5.0, rel=1e-6)
    assert f[1] == pytest.approx(math.atan2(3.0, 4.0), rel=1e-6)
    assert f[2] == pytest.approx(0.0, abs=1e-6) and f[3] == pytest.approx(0.0, abs=1e-6)
    assert f[4] == pytest.approx(np.linalg.slogdet(p_pred)[1], rel=1e-6)
    assert f[5] == 0.0 and not info["observed"][0]
    assert tuple(f[6:]) == pytest.approx((10.0, math.pi))  # no obstacle within the FOV


def test_relative_velocity_features():
    env = gym.make(ENV_ID, map="empty").unwrapped
    env.reset(
        seed=0,
        options=episode([30.0, 30.0, 0.0], [[35.0, 30.0, 0.0, 2.0]], [[60.0, 60.0]]),
    )
    obs, *_ = env.step(STILL)
    # Robot still, belief 5 m ahead (after two predictions) moving left at 2 m/s.
    b = env.belief_mean[0]
    q = np.array([b[0] - 30.0, b[1] - 30.0])
    r = np.hypot(*q)
    f = obs["features"]
    assert f[2] == pytest.approx(q @ [0.0, 2.0] / r, rel=1e-5)
    assert f[3] == pytest.approx((q[0] * 2.0 - 0.0 * q[1]) / r**2, rel=1e-5)


@pytest.mark.parametrize(
    "target, seen",
    [
        ((25.0, 20.0), True),  # 5 m ahead
        ((29.8, 20.0), True),  # 9.8 m
        ((30.3, 20.0), False),  # beyond 10 m
        ((20.0 + 5 * math.cos(math.radians(59)), 20.0 + 5 * math.sin(math.radians(59))), True),
        ((20.0 + 5 * math.cos(math.radians(61)), 20.0 + 5 * math.sin(math.radians(61))), False),
        ((20.0 + 5 * math.cos(math.radians(-59)), 20.0 + 5 * math.sin(math.radians(-59))), True),
        ((15.0, 20.0), False),  # behind
    ],
)
def test_field_of_view_and_range(target, seen):
    env = gym.make(ENV_ID, map="empty").unwrapped
    _, info = env.reset(seed=1, options=episode([20.0, 20.0, 0.0], [list(target)], [list(target)]))
    assert bool(info["observed"][0]) is seen
    assert bool(info["discovered"][0])  # training episodes: targets always move


def test_occlusion(block_library):
    env = block_env(block_library)
    # Robot at x = 14, target at x = 22 on the same line, block in between.
    _, info = env.reset(
        seed=0,
        options=episode([14.0, 18.2, 0.0], [[22.0, 18.2]], [[22.0, 18.2]], **BLOCK_ONLY_Q0),
    )
    assert not info["observed"][0]
    # Same distance, line of sight clear above the block.
    _, info = env.reset(
        seed=0,
        options=episode([14.0, 21.0, 0.0], [[22.0, 21.0]], [[22.0, 21.0]], **BLOCK_ONLY_Q0),
    )
    assert info["observed"][0]


def test_observation_updates_the_belief():
    env = gym.make(ENV_ID, map="empty").unwrapped
    _, info = env.reset(seed=0, options=episode([20.0, 20.0, 0.0], [[24.0, 22.0]], [[25.0, 20.0]]))
    assert info["observed"][0]
    # The posterior position (one EKF step from a prior 2.2 m off) is near the true target
    # and far more certain than P0.
    assert np.hypot(*(info["belief_mean"][0, :2] - [25.0, 20.0])) < 1.0
    assert info["logdet_post"][0] < np.linalg.slogdet(30.0 * np.eye(4))[1] - 5


def test_visit_frequency_decay():
    env = gym.make(ENV_ID, map="empty").unwrapped
    # Belief moving at 3 m/s, never observed: v_bar = 3 at every step.
    env.reset(
        seed=0,
        options=episode([36.0, 36.0, 0.0], [[10.0, 10.0, 3.0, 0.0]], [[60.0, 10.0]]),
    )
    lam0 = env.visit_freq.copy()
    assert set(np.unique(lam0)) == {0.0, 1.0}
    ahead = (90, 90 + 20)  # (cy, cx): 8 m straight ahead, scanned at reset
    assert lam0[ahead] == 1.0
    decay = 0.7 ** (TAU * 3.0 / 10.0)
    assert decay == pytest.approx(0.948, abs=5e-4)
    env.step(9)  # turn left by 45 degrees: the cell is at -45 degrees, rescanned (1.0)
    assert env.visit_freq[ahead] == 1.0
    env.step(9)  # at -90 degrees: outside the FOV, it decays once...
    np.testing.assert_allclose(env.visit_freq[ahead], decay, rtol=1e-12)
    env.step(9)  # ...and again
    np.testing.assert_allclose(env.visit_freq[ahead], decay**2, rtol=1e-12)
    assert env.visit_freq.max() == 1.0


def test_no_visit_decay_while_the_belief_is_at_rest():
    env = gym.make(ENV_ID, map="empty").unwrapped
    env.reset(seed=0, options=episode([36.0, 36.0, 0.0], [[10.0, 10.0]], [[60.0, 10.0]]))
    lam0 = env.visit_freq.copy()
    env.step(9)
    env.step(9)
    scanned0 = lam0 == 1.0
    assert np.all(env.visit_freq[scanned0] == 1.0)


def test_new_cells_counts_first_scans_without_a_target_in_sight():
    """info["new_cells"]: the cells whose count of target-less scans went from 0 to 1 this
    step, so over an episode it sums to the cells the count map has ever marked."""
    env = gym.make(ENV_ID, map="empty").unwrapped
    _, info = env.reset(seed=0, options=episode([36.0, 36.0, 0.0], [[10.0, 10.0]], [[60.0, 10.0]]))
    marked = np.count_nonzero(env.visit_count)
    assert info["new_cells"] == marked > 100  # the whole first fan is new
    total = info["new_cells"]
    for a in [9, 9, 9, 0, 0, 11, 9, 9]:
        before = env.visit_count.copy()
        _, _, _, _, info = env.step(a)
        after = env.visit_count
        assert info["new_cells"] == np.count_nonzero((before == 0) & (after > 0))
        total += info["new_cells"]
    assert total == np.count_nonzero(env.visit_count)
    # with a target in sight the count map, and so new_cells, stands still
    _, info = env.reset(seed=0, options=episode([36.0, 36.0, 0.0], [[40.0, 36.0]], [[40.0, 36.0]]))
    assert info["observed"].all() and info["new_cells"] == 0 == np.count_nonzero(env.visit_count)


def test_visit_decay_examples():
    assert 0.7 ** (TAU * 1.0 / 10) == pytest.approx(0.982, abs=5e-4)


def test_local_map_obstacle_ahead_in_channel_0(block_library):
    env = block_env(block_library)
    # Robot at (12, 18.2) facing +x: the block is 5.2-7.2 m ahead, lateral -1..+1 m.
    obs, _ = env.reset(
        seed=0,
        options=episode([12.0, 18.2, 0.0], [[60.0, 60.0]], [[60.0, 60.0]], **BLOCK_ONLY_Q0),
    )
    occ = obs["maps"][0]
    assert set(np.unique(occ)) == {-1.0, 1.0}
    i, j = np.nonzero(occ == 1.0)
    # Forward index i = floor(fwd / 0.4), lateral j = floor((lat + 5) / 0.4), lat to the right.
    assert set(i) == set(range(13, 18)) and set(j) == set(range(10, 15))
    assert len(i) == 25  # the whole 5x5 block, nothing else (walls are out of range)


def test_local_map_obstacle_left_in_channel_1(block_library):
    env = block_env(block_library)
    # Robot at (26.2, 14.0) facing +y: the block lies 7-9 m to its left, 3.2-5.2 m ahead.
    obs, _ = env.reset(
        seed=0,
        options=episode([26.2, 14.0, math.pi / 2], [[60.0, 60.0]], [[60.0, 60.0]], **BLOCK_ONLY_Q0),
    )
    left = obs["maps"][1]
    i, j = np.nonzero(left == 1.0)
    # Left patch: lateral [-15, -5] -> j = floor((lat + 15) / 0.4); the block at lat -9..-7.
    assert set(i) == set(range(8, 13)) and set(j) == set(range(15, 20))
    assert np.all(obs["maps"][0] == -1.0)  # nothing ahead
    assert np.all(obs["maps"][2] != 1.0)  # nothing to the right


def test_local_map_visit_channels_read_lambda_minus_one():
    env = gym.make(ENV_ID, map="empty").unwrapped
    obs, _ = env.reset(seed=0, options=episode([36.0, 36.0, 0.0], [[10.0, 10.0]], [[60.0, 10.0]]))
    # Nothing scanned behind or far ahead beyond 10 m at reset: never-visited cells read -1.
    assert np.all(obs["maps"][4] == -1.0)
    assert np.all(obs["maps"][3] == -1.0)
    # Turn around: the area scanned at reset is now behind and reads lambda - 1 = 0.
    for _ in range(4):
        obs, *_ = env.step(9)
    back = obs["maps"][4]
    assert (back == 0.0).sum() > 100


def test_sampling_respects_the_ranges():
    env = gym.make(ENV_ID).unwrapped
    for seed in range(30):
        env.reset(seed=seed)
        spec = env.episode_spec
        agent = np.array(spec["agent"])
        belief, target = np.array(spec["beliefs"][0][:2]), np.array(spec["targets"][0][:2])
        d_ab = np.hypot(*(belief - agent[:2]))
        d_bt = np.hypot(*(target - belief))
        assert 5.0 <= d_ab <= 20.0 and 0.0 <= d_bt <= 20.0
        # The target lies in the far half-disc beyond the belief.
        assert np.dot(target - belief, belief - agent[:2]) >= -1e-9
        assert not env.is_collision(agent[:2]) and not env.is_collision(target)


@pytest.mark.parametrize("blocked", [True, False])
def test_sampling_blocked_flag(blocked):
    env = gym.make(ENV_ID).unwrapped
    for seed in range(10):
        env.reset(
            seed=seed, options={"blocked": blocked, "a2b_dist": (3.0, 10.0), "b2t_dist": (0.0, 3.0)}
        )
        a = env.agent[:2]
        pts = np.array([env.episode_spec["beliefs"][0][:2], env.episode_spec["targets"][0][:2]])
        assert np.all(env.grid.line_of_sight_blocked(a, pts) == blocked)


def test_impossible_ranges_fail_clearly():
    env = gym.make(ENV_ID, map="empty").unwrapped
    with pytest.raises(RuntimeError, match="could not sample initial poses.*blocked=True"):
        env.reset(seed=0, options={"blocked": True})
    with pytest.raises(ValueError, match="a2b_dist.*min > max"):
        env.reset(seed=0, options={"a2b_dist": (20.0, 5.0)})


def test_bad_options_and_arguments_are_named():
    env = gym.make(ENV_ID).unwrapped
    with pytest.raises(ValueError, match="unknown reset option.*'speed'.*valid options"):
        env.reset(options={"speed": 1})
    with pytest.raises(ValueError, match="q=-0.1 must be"):
        env.reset(options={"q": -0.1})
    with pytest.raises(ValueError, match="blocked=2"):
        env.reset(options={"blocked": 2})
    with pytest.raises(ValueError, match="unknown episode key.*'agnt'"):
        env.reset(options={"episode": {"agnt": [1, 2, 3]}})
    with pytest.raises(ValueError, match="episode\\['targets'\\] must have shape"):
        env.reset(options=episode([30, 30, 0], [[1, 2]], [[1, 2, 3]]))
    with pytest.raises(ValueError, match="num_targets"):
        gym.make(ENV_ID, num_targets=0)
    with pytest.raises(ValueError, match="map='nowhere'.*built-in map"):
        gym.make(ENV_ID, map="nowhere")
    with pytest.raises(ValueError, match="collision_window"):
        gym.make(ENV_ID, collision_window="square")
    with pytest.raises(ValueError, match="action"):
        env.reset(seed=0)
        env.step(12)


def test_user_library_validation(tmp_path):
    (tmp_path / "big.json").write_text(json.dumps({"grid": [[1] * 51] * 3}))
    with pytest.raises(ValueError, match="at most 50x50"):
        gym.make(ENV_ID, map=str(tmp_path))
    (tmp_path / "big.json").write_text(json.dumps({"cells": []}))
    with pytest.raises(ValueError, match="no 'grid' key"):
        gym.make(ENV_ID, map=str(tmp_path))
    (tmp_path / "big.json").write_text(json.dumps({"grid": [[1]]}))
    with pytest.raises(ValueError, match="4 distinct obstacles"):
        gym.make(ENV_ID, map=str(tmp_path))


def test_per_episode_q_nu_max_and_q_b():
    env = gym.make(ENV_ID).unwrapped
    env.reset(seed=0, options={"q": 0.02, "nu_max": 1.0})
    assert env.q == 0.02 and env.q_b == 0.02 and env.nu_max == 1.0  # q_b follows q by default
    env.reset(seed=0, options={"q": 2.0, "q_b": 0.5})
    assert env.q == 2.0 and env.q_b == 0.5
    np.testing.assert_allclose(env.W_b, dyn.noise_covariance(0.5))
    env.reset(seed=0)
    assert env.q == 0.5 and env.nu_max == 3.5  # options do not leak into later episodes
    env = gym.make(ENV_ID, q=0.2, q_b=0.5).unwrapped
    env.reset(seed=0, options={"q": 1.0})
    assert env.q == 1.0 and env.q_b == 0.5


def test_same_seed_same_episode():
    def rollout(seed):
        env = gym.make(ENV_ID, num_targets=2)
        obs, _ = env.reset(seed=seed)
        env.action_space.seed(seed)
        out = [obs["features"].copy(), obs["maps"].copy()]
        for _ in range(40):
            obs, r, *_ = env.step(env.action_space.sample())
            out += [obs["features"].copy(), obs["maps"].copy(), np.array([r])]
        return out

    a, b, c = rollout(7), rollout(7), rollout(8)
    assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))
    assert not np.array_equal(a[0], c[0])


def test_explicit_episode_replays_exactly():
    env = gym.make(ENV_ID).unwrapped
    env.reset(seed=3)
    ep = env.episode_spec
    occ = env.grid.occ.copy()
    obs1, _ = env.reset(seed=11, options={"episode": ep})
    obs2, _ = env.reset(seed=11, options={"episode": ep})
    np.testing.assert_array_equal(env.grid.occ, occ)
    np.testing.assert_array_equal(obs1["features"], obs2["features"])
    np.testing.assert_array_equal(obs1["maps"], obs2["maps"])


def test_frozen_targets_wait_until_first_seen():
    env = gym.make(ENV_ID, map="empty", frozen=True).unwrapped
    # Target behind the robot: frozen until the robot turns to see it.
    _, info = env.reset(seed=0, options=episode([30.0, 30.0, 0.0], [[25.0, 30.0]], [[25.0, 30.0]]))
    assert not info["discovered"][0]
    for _ in range(2):
        _, _, _, _, info = env.step(STILL)
        np.testing.assert_array_equal(info["target_states"][0], [25.0, 30.0, 0.0, 0.0])
    for _ in range(4):  # turn around (45 degrees a step)
        _, _, _, _, info = env.step(9)
    assert info["discovered"][0]
    before = info["target_states"][0].copy()
    _, _, _, _, info = env.step(STILL)
    assert not np.array_equal(info["target_states"][0], before)  # it moves now


def test_target_paths_replay():
    env = gym.make(ENV_ID, map="empty").unwrapped
    rng = np.random.default_rng(0)
    path = np.cumsum(rng.normal(0, 0.2, (1, 100, 4)), axis=1) + [50.0, 50.0, 0.0, 0.0]
    opts = episode([30.0, 30.0, 0.0], [[50.0, 50.0]], [[50.0, 50.0]], target_paths=path)
    env.reset(seed=0, options=opts)
    for t in range(100):
        _, _, _, trunc, info = env.step(env.action_space.sample())
        np.testing.assert_array_equal(info["target_states"][0], path[0, t])
    assert trunc


def test_frozen_replay_starts_at_first_detection():
    env = gym.make(ENV_ID, map="empty", frozen=True).unwrapped
    path = np.zeros((1, 100, 4)) + np.arange(100)[None, :, None] * [0.01, 0, 0, 0] + [25, 30, 0, 0]
    opts = episode([30.0, 30.0, 0.0], [[25.0, 30.0]], [[25.0, 30.0]], target_paths=path)
    env.reset(seed=0, options=opts)
    info = {"observed": [False]}
    turns = 0
    while not info["observed"][0]:
        _, _, _, _, info = env.step(9)  # turn until it is seen
        np.testing.assert_array_equal(info["target_states"][0], [25.0, 30.0, 0.0, 0.0])
        turns += 1
    assert turns == 3  # 135 degrees: the target at 180 degrees is then 45 degrees off
    _, _, _, _, info = env.step(STILL)
    np.testing.assert_array_equal(info["target_states"][0], path[0, 0])
    _, _, _, _, info = env.step(STILL)
    np.testing.assert_array_equal(info["target_states"][0], path[0, 1])


def test_targets_never_enter_obstacles():
    env = gym.make(ENV_ID).unwrapped
    for seed in range(5):
        env.reset(seed=seed)
        for _ in range(100):
            env.step(STILL)
            for y in env.targets:
                assert not env.is_collision(y[:2])
                assert np.hypot(*y[2:]) <= env.nu_max + 1e-9


def test_two_targets_info_shapes():
    env = gym.make(ENV_ID, num_targets=2, q=0.2, nu_max=1.0, a2b_dist=(5, 10), b2t_dist=(0, 10))
    obs, info = env.reset(seed=0)
    assert obs["features"].shape == (14,)
    for key in ("observed", "discovered", "logdet_pred", "logdet_post"):
        assert info[key].shape == (2,)
    assert info["belief_cov"].shape == (2, 4, 4) and info["target_states"].shape == (2, 4)
    _, r, *_ = env.step(STILL)
    ld = env.unwrapped.logdet_post
    assert r == pytest.approx(-0.1 * ld.mean())
    assert info["std_nlogdetcov"] == pytest.approx(-np.std(info["logdet_post"]))
