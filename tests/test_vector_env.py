"""The batched simulator against N single ones: environment i of
``gymnasium.make_vec(ID, num_envs=N, vectorization_mode="vector_entry_point", **kw)`` reset with
seed s reproduces ``gymnasium.make(ID, **kw)`` reset with seed s + i and given the same actions,
across autoresets; and Gymnasium's vector contract."""

from __future__ import annotations

import math
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import attn_cli  # noqa: F401  (registers the env)
from attn_cli import ENV_ID
from attn_cli.env.vector_env import INFO_KEYS, TargetTrackingVectorEnv

EXACT = ("agent_pose", "observed", "discovered", "collision", "num_collisions", "new_cells")
CLOSE = ("belief_mean", "belief_cov", "target_states", "logdet_pred", "logdet_post")
OBSTACLES = Path(__file__).resolve().parent.parent / "attn_cli" / "data" / "obstacles" / "train"

# The four tasks' episode parameters (conf/task/*.yaml).
NAVIGATION = dict(
    q=0.2, q_b=0.5, nu_max=3.0, a2b_dist=(15.0, 20.0), b2t_dist=(0.0, 3.0), blocked=True
)
DISCOVERY = dict(q=0.2, q_b=0.5, nu_max=3.0, a2b_dist=(3.0, 10.0), b2t_dist=(15.0, 20.0))
IN_SIGHT = dict(
    q=2.0, q_b=0.5, nu_max=3.5, a2b_dist=(3.0, 10.0), b2t_dist=(0.0, 3.0), blocked=False
)
TWO_TARGET = dict(q=0.02, q_b=0.5, nu_max=3.0, a2b_dist=(3.0, 10.0), b2t_dist=(0.0, 3.0))


def make_vec(n: int, **kw) -> TargetTrackingVectorEnv:
    return gym.make_vec(ENV_ID, num_envs=n, vectorization_mode="vector_entry_point", **kw)


def _single(obs, info, i):
    keys = [k for k in info if not k.startswith("_") and k not in ("final_obs", "final_info")]
    return {k: v[i] for k, v in obs.items()}, {k: info[k][i] for k in keys}


def _assert_same(where, vo, vi, vr, so, si, sr):
    assert np.array_equal(vo["maps"], so["maps"]), f"{where}: local maps differ"
    assert np.array_equal(vo["features"], so["features"]), f"{where}: features differ"
    for k in EXACT:
        assert np.array_equal(vi[k], si[k]), f"{where}: {k} {vi[k]} != {si[k]}"
    assert set(vi) == set(si), f"{where}: info keys {sorted(vi)} != {sorted(si)}"
    if "geodesic_to_belief" in si:  # geodesic_info=True
        assert vi["geodesic_to_belief"] == si["geodesic_to_belief"], f"{where}: geodesic"
    for k in CLOSE:
        np.testing.assert_allclose(vi[k], si[k], rtol=0, atol=1e-9, err_msg=f"{where}: {k}")
    assert abs(vr - sr) <= 1e-9, f"{where}: reward {vr} != {sr}"


def run_pair(n: int, episodes_per_env: int, seed: int, episode_length: int = 100, **kw) -> int:
    """Step a batch and n single envs with the same random actions until each env has
    finished ``episodes_per_env`` episodes; compare everything at every step. Returns the
    number of episodes compared."""
    kw = dict(kw, episode_length=episode_length)
    vec = make_vec(n, **kw)
    singles = [gym.make(ENV_ID, **kw) for _ in range(n)]
    vobs, vinfo = vec.reset(seed=seed)
    sres = [s.reset(seed=seed + i) for i, s in enumerate(singles)]
    for i in range(n):
        vo, vi = _single(vobs, vinfo, i)
        _assert_same(f"env {i} reset", vo, vi, 0.0, *sres[i], 0.0)
    rng = np.random.default_rng(seed)
    done = 0
    for t in range(episodes_per_env * episode_length):
        actions = rng.integers(0, 12, n)
        vobs, vrew, vterm, vtrunc, vinfo = vec.step(actions)
        for i, s in enumerate(singles):
            so, sr, st, s_tr, si = s.step(int(actions[i]))
            assert (bool(vterm[i]), bool(vtrunc[i])) == (st, s_tr)
            if s_tr:
                fo = vinfo["final_obs"][i]
                fi = {k: vinfo["final_info"][k][i] for k in vec.info_keys}
                _assert_same(f"env {i} step {t} final", fo, fi, vrew[i], so, si, sr)
                so, si = s.reset()
                sr = vrew[i] = 0.0
                done += 1
            vo, vi = _single(vobs, vinfo, i)
            _assert_same(f"env {i} step {t}", vo, vi, vrew[i], so, si, sr)
    return done


CASES = [
    # (map, num_targets, episode parameters, frozen)
    ("dynamic", 1, {}, False),
    ("dynamic", 1, NAVIGATION, True),
    ("unseen", 1, DISCOVERY, True),
    ("dynamic", 1, IN_SIGHT, True),
    ("dynamic", 2, TWO_TARGET, True),
    ("empty", 1, {}, False),
    ("empty", 2, {}, True),
    (str(OBSTACLES), 2, {}, False),
]
GEODESIC = {0, 4}  # the cases also run with geodesic_info=True


def test_batch_reproduces_single_envs_over_200_episodes():
    total = 0
    for k, (map_name, n_targets, params, frozen) in enumerate(CASES):
        total += run_pair(
            5, 5, seed=100 * k, map=map_name, num_targets=n_targets, frozen=frozen, **params
        )
        if k in GEODESIC:
            kw = dict(map=map_name, num_targets=n_targets, frozen=frozen, geodesic_info=True)
            run_pair(3, 2, seed=100 * k + 1, **kw, **params)
    assert total >= 200


def test_explicit_episodes_and_target_paths_per_env():
    """Per-env options: explicit episodes (as evaluation replays them), one with target paths."""
    src = gym.make(ENV_ID)
    specs = []
    for s in range(3):
        src.reset(seed=s)
        specs.append(dict(src.unwrapped.episode_spec))
    path = np.cumsum(np.full((1, 30, 4), 0.1), axis=1) + np.array(specs[1]["targets"])[:, None, :]
    specs[1]["target_paths"] = path
    vec = make_vec(3, episode_length=20)
    singles = [gym.make(ENV_ID, episode_length=20) for _ in range(3)]
    vobs, vinfo = vec.reset(seed=[7, 8, 9], options=[{"episode": sp} for sp in specs])
    for i, s in enumerate(singles):
        so, si = s.reset(seed=7 + i, options={"episode": specs[i]})
        _assert_same(f"env {i} reset", *_single(vobs, vinfo, i), 0.0, so, si, 0.0)
    np.testing.assert_array_equal(vinfo["agent_pose"][1], specs[1]["agent"])
    rng = np.random.default_rng(0)
    for t in range(19):
        a = rng.integers(0, 12, 3)
        vobs, vrew, _, _, vinfo = vec.step(a)
        for i, s in enumerate(singles):
            so, sr, _, _, si = s.step(int(a[i]))
            _assert_same(f"env {i} step {t}", *_single(vobs, vinfo, i), vrew[i], so, si, sr)
    np.testing.assert_array_equal(vinfo["target_states"][1], path[:, 18])


def test_masked_reset_leaves_the_others_alone():
    vec = make_vec(3, episode_length=50)
    vec.reset(seed=0)
    for _ in range(5):
        vobs, *_ = vec.step(np.zeros(3, dtype=np.int64))
    before = {k: v.copy() for k, v in vobs.items()}
    pose = vec.agent.copy()
    obs, info = vec.reset(
        seed=40,
        options={"reset_mask": np.array([False, True, False]), "per_env": [None, {"q": 0.1}, None]},
    )
    for i in (0, 2):
        np.testing.assert_array_equal(obs["maps"][i], before["maps"][i])
        np.testing.assert_array_equal(info["agent_pose"][i], pose[i])
    single = gym.make(ENV_ID, episode_length=50)
    so, si = single.reset(seed=41, options={"q": 0.1})
    np.testing.assert_array_equal(obs["maps"][1], so["maps"])
    assert vec.envs[1].params.q == 0.1
    assert vec.t.tolist() == [5, 0, 5]


def test_autoreset_options_mix_task_starts():
    vec = make_vec(2, episode_length=3)
    vec.autoreset_options = lambda i: NAVIGATION if i == 0 else None
    vec.reset(seed=1)
    for _ in range(3):
        _, _, _, trunc, info = vec.step(np.zeros(2, dtype=np.int64))
    assert trunc.all() and info["_final_obs"].all()
    assert vec.envs[0].params.blocked is True and vec.envs[1].params.blocked is None


def test_gymnasium_contract():
    vec = make_vec(4)
    assert vec.metadata["autoreset_mode"] == AutoresetMode.SAME_STEP
    assert vec.num_envs == 4
    assert vec.single_observation_space == gym.make(ENV_ID).observation_space
    obs, info = vec.reset(seed=3)
    assert set(info) >= set(INFO_KEYS) | {f"_{k}" for k in INFO_KEYS}
    rng = np.random.default_rng(3)
    for _ in range(120):
        obs, r, term, trunc, info = vec.step(rng.integers(0, 12, 4))
        for i in range(4):
            assert vec.single_observation_space.contains({k: v[i] for k, v in obs.items()})
        assert r.shape == (4,) and term.dtype == bool and not term.any()
    assert vec.observation_space.contains(obs)


def test_same_seed_repeats_itself_exactly():
    def roll(seed):
        vec = make_vec(3)
        out = [vec.reset(seed=seed)[0]["maps"].copy()]
        rng = np.random.default_rng(0)
        for _ in range(130):
            out.append(vec.step(rng.integers(0, 12, 3))[0]["features"].copy())
        return out

    a, b = roll(11), roll(11)
    assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))
    assert not np.array_equal(a[-1], roll(12)[-1])


def test_render_one_chosen_environment():
    vec = make_vec(2, render_mode="rgb_array", render_env=1)
    vec.reset(seed=0)
    vec.step(np.array([0, 1]))
    frame = vec.render()
    single = gym.make(ENV_ID, render_mode="rgb_array")
    single.reset(seed=1)
    single.step(1)
    np.testing.assert_array_equal(frame, single.render())
    with pytest.raises(ValueError, match="render_mode='human'"):
        make_vec(2, render_mode="human")


@pytest.mark.parametrize(
    "kwargs, options, match",
    [
        (dict(num_envs=0), None, r"num_envs=0 must be an integer >= 1"),
        (dict(num_envs=2.5), None, r"num_envs=2.5 must be an integer >= 1"),
        (dict(num_envs=2), [{}, {}, {}], r"options has 3 entries; num_envs=2"),
        (dict(num_envs=2), [{}, {"qq": 1}], r"options\[1\]: unknown key\(s\) \['qq'\]"),
        (
            dict(num_envs=2),
            {"per_env": [{"bogus": 1}, None]},
            r"options\['per_env'\]\[0\]: unknown key\(s\) \['bogus'\]",
        ),
        (dict(num_envs=2), {"reset_mask": [True]}, r"options\['reset_mask'\] must be 2 booleans"),
        (dict(num_envs=2), {"nope": 1}, r"options: unknown key\(s\) \['nope'\]"),
        (dict(num_envs=2, bogus=1), None, r"unknown argument\(s\) \['bogus'\]"),
    ],
)
def test_bad_input_names_the_key(kwargs, options, match):
    with pytest.raises((ValueError, TypeError), match=match):
        n = kwargs.pop("num_envs")
        vec = make_vec(n, **kwargs)
        vec.reset(seed=0, options=options)


def test_bad_actions_are_refused():
    vec = make_vec(2)
    vec.reset(seed=0)
    with pytest.raises(ValueError, match=r"actions must be 2 integers"):
        vec.step(np.zeros(3, dtype=np.int64))
    with pytest.raises(ValueError, match=r"actions must be in \[0, 12\)"):
        vec.step(np.array([0, 12]))


def test_visit_frequency_view_matches_the_single_env():
    vec = make_vec(1)
    vec.reset(seed=5)
    single = gym.make(ENV_ID).unwrapped
    single.reset(seed=5)
    for a in [0, 0, 2, 2, 1, 0, 0]:
        vec.step(np.array([a]))
        single.step(a)
    np.testing.assert_array_equal(vec.visit_freq(0), single.visit_freq)
    np.testing.assert_array_equal(vec.visit_count(0), single.visit_count)
    assert math.isclose(vec.visit_freq(0).max(), 1.0)


def test_threads_give_the_same_episodes_as_one_thread():
    """threads=2 shares the envs among numba's threads (step_batch_threads); each env has its
    own state and generator, so every observation, reward and info equals the serial step's,
    across autoresets."""
    one, two = make_vec(6), make_vec(6, threads=2)
    o1, i1 = one.reset(seed=11)
    o2, i2 = two.reset(seed=11)
    rng = np.random.default_rng(3)
    ends = 0
    for t in range(230):
        a = rng.integers(0, 12, 6)
        o1, r1, _, tr1, i1 = one.step(a)
        o2, r2, _, tr2, i2 = two.step(a)
        assert np.array_equal(o1["maps"], o2["maps"]) and np.array_equal(
            o1["features"], o2["features"]
        )
        assert np.array_equal(r1, r2) and np.array_equal(tr1, tr2), f"step {t}"
        for k in INFO_KEYS:
            assert np.array_equal(i1[k], i2[k]), f"step {t}: {k}"
        ends += int(tr1.sum())
    assert ends == 12  # every env went through two autoresets


def test_longer_episodes_widen_the_grids_and_still_reproduce_the_single_env():
    """The per-cell stamps and counts take the narrowest integers that hold the episode
    length: a stamp or count that wrapped around would change the visit maps and the count
    bonus's new cells, which run_pair compares at every step."""
    for length, steps, counts in [
        (100, np.int8, np.uint8),
        (126, np.int8, np.uint8),
        (127, np.int16, np.uint8),
        (300, np.int16, np.uint16),
    ]:
        vec = make_vec(2, episode_length=length)
        assert (vec._scan.dtype, vec._count.dtype) == (steps, counts), length
    # Stamps past 127 steps would wrap in int8: the visit maps run_pair compares would differ.
    # (Each dtype compiles the kernel anew, so one long case runs: int16 and uint16.)
    assert run_pair(2, 1, seed=7, episode_length=300, map="empty") == 2


@pytest.mark.parametrize("map_name", ["dynamic", "unseen", "empty", str(OBSTACLES)])
def test_obstacle_distances_from_cached_pieces_equal_the_full_transform(map_name):
    """Each reset composes the chessboard distances (which the ray walks skip by) as the
    minimum of cached per-quadrant pieces; it must equal the transform of the whole map,
    with an empty quadrant too."""
    from attn_cli.env import kernels as K

    vec = TargetTrackingVectorEnv(num_envs=1, map=map_name)
    e = vec.envs[0]
    for t in range(12):
        e._begin_episode(t, None)
        if t % 3 == 2 and e.library is not None:
            idx, rot = list(e.obstacle_indices), list(e.obstacle_rotations)
            idx[t % 4] = -1
            e._set_map(idx, rot)
        scan = np.full(vec._free[0].shape, K.BLOCKED, dtype=np.int16)
        scan[1:-1, 1:-1] = np.where(e.grid.occ, K.BLOCKED, K.NEVER)
        full = np.full_like(vec._free[0], 77)
        K.chessboard_distance(scan, full)
        composed = np.full_like(vec._free[0], 77)
        vec._layout_free(e, composed)
        np.testing.assert_array_equal(composed, full)


def test_filled_distance_pieces_cover_every_reset():
    """fill_distance_pieces computes every piece a map of the library can need: resets after
    it add none (the benchmark fills them first to time the steady state)."""
    from attn_cli.env import vector_env as V
    from attn_cli.env.maps import builtin_library

    assert V.fill_distance_pieces(builtin_library("unseen")) == 4 * 4 * 20  # 4 obstacles
    before = len(V._FREE_PIECES)
    vec = TargetTrackingVectorEnv(num_envs=8, map="unseen")
    for seed in range(5):
        vec.reset(seed=seed)
    assert len(V._FREE_PIECES) == before
