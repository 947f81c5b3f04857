"""Rendering of ``attn/TargetTracking-v0``: frames, covariance ellipses, obstacles, modes."""

from __future__ import annotations

import math
import os
import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest

import attn_cli  # noqa: F401  (registers the environment)
from attn_cli.env.render import covariance_ellipse, patch_polygons

C95 = math.sqrt(-2.0 * math.log(0.05))  # 2.4477


def _frame(env: gym.Env) -> np.ndarray:
    frame = env.render()
    assert isinstance(frame, np.ndarray)
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    return frame


@pytest.mark.parametrize("num_targets", [1, 2])
def test_rgb_array_frame(num_targets: int) -> None:
    env = gym.make("attn/TargetTracking-v0", render_mode="rgb_array", num_targets=num_targets)
    try:
        env.reset(seed=0)
        first = _frame(env)
        for a in (0, 1, 2, 4):
            env.step(a)
        frame = _frame(env)
        assert frame.shape == first.shape  # the figure is reused at a fixed size
        assert frame.min() < frame.max()  # not a constant image
        assert not np.array_equal(frame, first)  # the robot moved, t changed
    finally:
        env.close()


def test_covariance_ellipse_axis_aligned() -> None:
    w, h, ang = covariance_ellipse(np.zeros(2), np.diag([4.0, 1.0]))
    assert w == pytest.approx(2 * 2 * C95)
    assert h == pytest.approx(2 * 1 * C95)
    assert ang == pytest.approx(0.0, abs=1e-9)
    # Major axis along y: the width still is the major axis, now at 90 degrees.
    w, h, ang = covariance_ellipse(np.ones(2), np.diag([1.0, 9.0]))
    assert (w, h) == (pytest.approx(2 * 3 * C95), pytest.approx(2 * 1 * C95))
    assert ang == pytest.approx(90.0)


@pytest.mark.parametrize("deg", [30.0, -45.0, 120.0])
def test_covariance_ellipse_rotated(deg: float) -> None:
    a = math.radians(deg)
    rot = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
    cov = rot @ np.diag([16.0, 0.25]) @ rot.T
    w, h, ang = covariance_ellipse(np.array([3.0, -1.0]), cov, confidence=0.95)
    assert w == pytest.approx(2 * 4 * C95)
    assert h == pytest.approx(2 * 0.5 * C95)
    expected = (deg + 90.0) % 180.0 - 90.0  # the same ellipse, folded into (-90, 90]
    assert ang == pytest.approx(expected)


def test_covariance_ellipse_confidence_and_errors() -> None:
    w, _, _ = covariance_ellipse(np.zeros(2), np.eye(2), confidence=0.5)
    assert w == pytest.approx(2 * math.sqrt(-2 * math.log(0.5)))
    with pytest.raises(ValueError):
        covariance_ellipse(np.zeros(2), np.eye(2), confidence=1.0)
    with pytest.raises(ValueError):
        covariance_ellipse(np.eye(2), np.zeros(2))  # swapped arguments


def test_patch_polygons_heading_up() -> None:
    # Facing +y, the robot's right is +x: the front patch spans x in [-W/2, W/2], y in [0, W].
    side = 10.0
    poly = patch_polygons(np.array([0.0, 0.0, math.pi / 2]), side)
    assert poly.shape == (5, 4, 2)
    boxes = [(p[:, 0].min(), p[:, 0].max(), p[:, 1].min(), p[:, 1].max()) for p in poly]
    expected = [(-5, 5, 0, 10), (-15, -5, 0, 10), (5, 15, 0, 10), (-5, 5, 10, 20), (-5, 5, -10, 0)]
    np.testing.assert_allclose(boxes, expected, atol=1e-9)


def test_obstacles_are_drawn() -> None:
    # Same poses and seed on two maps: only the obstacles (and what they occlude) differ.
    poses = {"agent": [8.0, 8.0, 0.0], "beliefs": [[14.0, 8.0]], "targets": [[15.0, 9.0]]}
    env = gym.make("attn/TargetTracking-v0", render_mode="rgb_array")
    try:
        dark = []
        for obstacles in ([0, 1, 2, 3], [-1, -1, -1, -1]):
            episode = {"obstacles": obstacles, "rotations": [0, 0, 0, 0], **poses}
            env.reset(seed=0, options={"episode": episode})
            frame = _frame(env)
            dark.append(frame)
        with_obs, without = dark
        assert not np.array_equal(with_obs, without)
        # Obstacles are black cells: many more near-black pixels with them than without.
        n_dark = [int((f.max(axis=2) < 40).sum()) for f in (with_obs, without)]
        assert n_dark[0] > n_dark[1] + 5000
    finally:
        env.close()


def test_render_mode_none_warns() -> None:
    env = gym.make("attn/TargetTracking-v0")
    try:
        env.reset(seed=0)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            assert env.render() is None
        assert caught, "render() without a render_mode should warn"
    finally:
        env.close()


def test_human_mode_headless() -> None:
    # In a subprocess with the Agg backend, so that pyplot's global state stays out of this one.
    code = (
        "import gymnasium as gym, attn_cli, matplotlib.pyplot as plt\n"
        "env = gym.make('attn/TargetTracking-v0', render_mode='human')\n"
        "env.reset(seed=0)\n"
        "env.step(0)\n"
        "assert env.render() is None\n"
        "assert len(plt.get_fignums()) == 1\n"
        "env.close()\n"
        "assert plt.get_fignums() == []\n"
    )
    env = {**os.environ, "MPLBACKEND": "Agg"}
    res = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=60
    )
    assert res.returncode == 0, res.stderr


def test_a_frame_depends_on_the_state_only() -> None:
    # Two runs of the same episode, one rendered at every step and one only at the end: the
    # last frames are the same pixels (the renderer keeps no trace of earlier frames), and a
    # frame drawn again without a step is unchanged.
    actions = [0, 4, 7, 1, 10, 2]
    frames = []
    for every_step in (True, False):
        env = gym.make("attn/TargetTracking-v0", render_mode="rgb_array")
        try:
            env.reset(seed=3)
            for a in actions:
                env.step(a)
                if every_step:
                    _frame(env)
            frames.append(_frame(env))
            np.testing.assert_array_equal(_frame(env), frames[-1])
        finally:
            env.close()
    np.testing.assert_array_equal(frames[0], frames[1])


def test_status_line_names_step_reward_discovery_and_collisions() -> None:
    from attn_cli.env.render import status_line

    env = gym.make("attn/TargetTracking-v0", render_mode="rgb_array", num_targets=2)
    try:
        env.reset(seed=0)
        _, r, *_ = env.step(3)
        e = env.unwrapped
        line = status_line(e)
        assert line.startswith(f"step 1/{e.episode_length} ")
        assert f"reward {r:.3f}" in line
        assert f"discovered {int(e.discovered.sum())}/2" in line
        assert f"collisions {e.num_collisions}" in line
    finally:
        env.close()
