"""The left-right mirror (attn_cli.agents.augment): by hand, and against a mirrored world."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from attn_cli.agents.augment import Mirror, action_mirror, feature_signs, mirror_numpy
from attn_cli.env import tracking_env as te
from attn_cli.env.maps import MAP_CELLS, MAP_RES, collision_grid

SIDE = MAP_CELLS * MAP_RES  # 72.4 m: y -> SIDE - y maps cell row cy to MAP_CELLS - 1 - cy


def test_actions_swap_left_and_right_turns_at_the_same_speed():
    # a = 3 i + j, omega = (pi/2, 0, -pi/2)[j]: (3 m/s, left) <-> (3 m/s, right), straight kept.
    assert action_mirror(12).tolist() == [2, 1, 0, 5, 4, 3, 8, 7, 6, 11, 10, 9]
    with pytest.raises(ValueError, match="num_actions=10"):
        action_mirror(10)


def test_bearings_and_bearing_rates_change_sign_nothing_else():
    # One target: r, alpha, r_dot, alpha_dot, log det, observed, o_r, o_alpha.
    assert feature_signs(8).tolist() == [1, -1, 1, -1, 1, 1, 1, -1]
    assert feature_signs(9).tolist() == [1, -1, 1, -1, 1, 1, 1, -1, 1]  # + collision flag
    assert feature_signs(14).tolist() == [1, -1, 1, -1, 1, 1] * 2 + [1, -1]


def test_maps_swap_left_and_right_patches_and_reverse_laterally():
    maps = np.arange(5 * 3 * 3, dtype=np.float32).reshape(5, 3, 3)
    m, _ = mirror_numpy(maps, np.zeros(8, np.float32))
    assert m[0, 1].tolist() == maps[0, 1, ::-1].tolist()  # ahead: its own reflection
    assert m[1, 2, 0] == maps[2, 2, 2] and m[2, 0, 2] == maps[1, 0, 0]  # left <-> right
    assert m[4, 2, 1] == maps[4, 2, 1]  # the centre column of "behind" stays


def test_the_batch_mirror_flips_only_the_chosen_rows_and_is_an_involution():
    g = torch.Generator().manual_seed(0)
    maps = torch.randn(6, 5, 25, 25, generator=g)
    feats = torch.randn(6, 9, generator=g)
    actions = torch.tensor([0, 4, -1, 11, 7, 2])
    feats[5, 7] = float(np.pi)  # no obstacle in view: (sensor range, pi), kept as it is
    flip = torch.tensor([True, False, True, True, False, True])
    mirror = Mirror(9, 12)
    m, f, a = mirror(maps, feats, actions, flip)
    assert a.tolist() == [2, 4, -1, 9, 7, 0]  # -1 (no label) stays
    assert f[5, 7] == feats[5, 7] and f[3, 7] == -feats[3, 7] and f[3, 1] == -feats[3, 1]
    assert torch.equal(m[1], maps[1]) and torch.equal(f[4], feats[4])
    # by hand: left and right patches swap, each reverses laterally; 9 features = 1 target
    # (alpha, alpha_dot at 1, 3), the obstacle (o_alpha at 7), the collision flag (8, kept)
    assert torch.equal(m[3], maps[3][[0, 2, 1, 3, 4]].flip(-1))
    signs = torch.tensor([1.0, -1, 1, -1, 1, 1, 1, -1, 1])
    assert torch.equal(f[3], feats[3] * signs) and torch.equal(f[0], feats[0] * signs)
    back = mirror(m, f, a, flip)
    assert all(torch.equal(x, y) for x, y in zip(back, (maps, feats, actions), strict=True))
    share = Mirror(9, 12, share=0.3).draw(20000, np.random.default_rng(1)).float().mean()
    assert abs(float(share) - 0.3) < 0.015
    with pytest.raises(ValueError, match="share=1.5"):
        Mirror(9, 12, share=1.5)


def _mirror_state(x):
    """(x, y, ...) state rows reflected in y = SIDE / 2: y -> SIDE - y, vy -> -vy."""
    x = np.array(x, dtype=np.float64)
    x[..., 1] = SIDE - x[..., 1]
    if x.shape[-1] == 4:
        x[..., 3] = -x[..., 3]
    return x


_COMPOSE = te.compose_map


def _reflected_map(*args, **kwargs):
    return _COMPOSE(*args, **kwargs)[::-1].copy()


def _reflected_collisions(library, indices, rotations, margin, res, window):
    """The reflected world's collision grid (the env pastes it from cached pieces of the
    unreflected map otherwise)."""
    return collision_grid(_reflected_map(library, indices, rotations), margin, res, window)


def test_a_mirrored_world_gives_the_mirrored_observations(monkeypatch):
    """Two simulators, one in the reflection of the other's world (occupancy rows reversed,
    every pose and target path reflected), driven by mirrored actions: their observations
    must be each other's mirror up to the known asymmetries (the fan, the grid cells). The
    symmetric collision window is used: the reference's clears 0.8 m towards +y and 1.2 m
    towards -y, so there a reflected robot may collide where the other one does not."""
    steps, episodes = 60, 4
    rng = np.random.default_rng(3)
    cell_mismatch, feature_err, pose_err = [], [], []
    for ep in range(episodes):
        a_env = te.TargetTrackingEnv(map="dynamic", frozen=False, q=0.2, collision_window="disc")
        obs_a, _ = a_env.reset(seed=100 + ep)
        actions = rng.integers(0, 12, size=steps)
        seq_a, targets = [obs_a], []
        for act in actions:
            obs_a, *_ = a_env.step(int(act))
            seq_a.append(obs_a)
            targets.append(a_env.targets.copy())
        spec = a_env.episode_spec
        agent = np.array(spec["agent"])
        mirrored = {
            "obstacles": spec["obstacles"],
            "rotations": spec["rotations"],
            "agent": [agent[0], SIDE - agent[1], -agent[2]],
            "beliefs": _mirror_state(spec["beliefs"]).tolist(),
            "targets": _mirror_state(spec["targets"]).tolist(),
            "target_paths": _mirror_state(np.stack(targets, axis=1)).tolist(),
        }
        with monkeypatch.context() as mp:  # the mirrored world: occupancy rows reversed
            mp.setattr(te, "compose_map", _reflected_map)
            mp.setattr(te, "layout_collision_grid", _reflected_collisions)
            b_env = te.TargetTrackingEnv(
                map="dynamic", frozen=False, q=0.2, collision_window="disc"
            )
            obs_b, _ = b_env.reset(seed=0, options={"episode": mirrored})
        seq_b = [obs_b]
        flip = action_mirror(12)
        for act in actions:
            obs_b, *_ = b_env.step(int(flip[act]))
            seq_b.append(obs_b)
        pose_err.append(np.abs(_mirror_state(b_env.agent[:2]) - a_env.agent[:2]).max())
        for oa, ob in zip(seq_a, seq_b, strict=True):
            m, f = mirror_numpy(ob["maps"], ob["features"])
            cell_mismatch.append(np.mean(np.abs(m - oa["maps"]) > 0.05))
            feature_err.append(np.abs(f - oa["features"]))
    # The robot ends where the reflection of the other one does (collisions agree).
    assert max(pose_err) < 1e-6
    # Maps: a few boundary cells differ (grid cells, the fan's 2.5 degrees of asymmetry;
    # measured: 0.9 % of the cells on average, 2.4 % at most).
    assert np.mean(cell_mismatch) < 0.02 and np.max(cell_mismatch) < 0.05
    # Features (one target: r, alpha, r_dot, alpha_dot, log det, observed, o_r, o_alpha).
    median, q90, worst = np.quantile(np.array(feature_err), [0.5, 0.9, 1.0], axis=0)
    # Range, bearing, log det and the observed flag agree on 90 % of the steps; the rest
    # differ by what a boundary cell (a sighting, a KF update one step apart) moves.
    assert (q90[[0, 1, 4, 5]] < 1e-4).all()
    assert worst[0] < 0.2 and worst[1] < 0.02 and worst[4] < 0.05
    # r_dot: the reference treats right turns as straight (their chord is 0.9x the arc's at
    # pi/2 rad/s), so a left turn's mirror differs by up to 0.3 m/s; alpha_dot by less.
    assert q90[2] < 0.3 and q90[3] < 0.05
    # The closest obstacle: the fan's rays are 0.0444 rad off their mirror images.
    assert median[7] < 0.05 and q90[6] < 0.5


def test_per_action_sets_follow_the_mirrored_actions():
    sets = torch.zeros(2, 12, dtype=torch.bool)
    sets[:, [0, 3, 7]] = True  # e.g. the actions that collide: (3 m/s, left), (2 m/s, left), ...
    out = Mirror(8, 12).action_sets(sets, torch.tensor([True, False]))
    assert torch.nonzero(out[0]).flatten().tolist() == [2, 5, 7]  # ... become the right turns
    assert torch.equal(out[1], sets[1])
