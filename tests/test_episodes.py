"""Fixed evaluation episodes (as coco66/ttenv `pub/gen_trajectory.py`, branch dev; paper
Sec. V-C): seeds, deterministic generation, the stored sets of the paper's sweeps
(reproducible, checked against the manifest, true to their task), exact replay with frozen
targets, saving/loading/resolving sets, and task-config validation."""

import json
import math
import shutil

import numpy as np
import pytest

from attn_cli.env.tracking_env import TargetTrackingEnv
from attn_cli.evaluation.episodes import (
    DATA_DIR,
    LARGE_EPISODES,
    PAPER_EPISODES,
    SET_SEED,
    EpisodeSet,
    episode_seed,
    generate_episode,
    generate_set,
    read_manifest,
    resolve_set,
    stored_set,
)
from attn_cli.evaluation.sweep import preset_tasks
from attn_cli.evaluation.tasks import PAPER_TASKS, TaskSpec, load_task

TOL = 1e-9
TURN_LEFT = 9  # v = 0, w = +pi/2: 45 degrees a step
PAPER_CONFIGS = preset_tasks("paper")
BY_ID = {t.config_id: t for t in PAPER_CONFIGS}


def paper_task(config_id):
    return BY_ID[config_id]


def test_the_paper_preset_has_16_configurations():
    assert len(PAPER_CONFIGS) == 16
    assert {t.name for t in PAPER_CONFIGS} == set(PAPER_TASKS)
    in_sight = [t for t in PAPER_CONFIGS if t.name == "in_sight"]
    # The q sweep at nu 3 and the nu sweep at q 0.2 (paper, Sec. V-D and the caption of Fig. 5).
    assert {t.q for t in in_sight if t.nu_max == 3.0} == {0.02, 0.1, 0.2, 1.0, 2.0}
    assert {t.nu_max for t in in_sight if t.q == 0.2} == {2.5, 2.75, 3.0, 3.25, 3.5}
    assert {t.q for t in PAPER_CONFIGS if t.name == "two_target"} == {0.002, 0.02, 0.2}


# ---------------------------------------------------------------------------- seeds ---------
def test_episode_seed_is_deterministic_and_distinct():
    assert episode_seed(SET_SEED, "in_sight-dynamic-q0.2-nu3", 4) == episode_seed(
        SET_SEED, "in_sight-dynamic-q0.2-nu3", 4
    )
    seeds = {episode_seed(SET_SEED, cid, k) for cid in BY_ID for k in range(20)}
    assert len(seeds) == 16 * 20
    assert all(0 <= s < 2**32 for s in seeds)
    assert episode_seed(SET_SEED, "a", 0) != episode_seed(SET_SEED + 1, "a", 0)


# ---------------------------------------------------------------------------- generation ----
@pytest.fixture(scope="module")
def in_sight():
    return paper_task("in_sight-dynamic-q0.2-nu3")


def test_generate_set_is_deterministic_and_prefix_stable(in_sight):
    three = generate_set(in_sight, 3)
    again = generate_set(in_sight, 3)
    five = generate_set(in_sight, 5)
    assert len(three) == 3 and len(five) == 5
    assert three.digest() == again.digest()
    assert five.head(3).digest() == three.digest()
    assert five.digest() != three.digest()
    other = generate_set(in_sight, 3, set_seed=SET_SEED + 1)
    assert not np.array_equal(other.agent, three.agent)
    # An episode generated alone in a fresh environment is the set's episode: nothing
    # carries over from one episode to the next.
    env = TargetTrackingEnv(map=in_sight.map, num_targets=1, episode_length=100)
    ep = generate_episode(env, in_sight, episode_seed(SET_SEED, in_sight.config_id, 4))
    np.testing.assert_array_equal(five.agent[4], ep["agent"])
    np.testing.assert_array_equal(five.targets[4], ep["targets"])
    np.testing.assert_array_equal(five.beliefs[4], ep["beliefs"])
    np.testing.assert_array_equal(five.obstacles[4], ep["obstacles"])
    np.testing.assert_array_equal(five.paths[4], np.asarray(ep["paths"], dtype=np.float32))
    assert five.params == in_sight.episode_params()


# ---------------------------------------------------------------------------- stored sets ---
@pytest.mark.parametrize("config_id", sorted(BY_ID))
def test_stored_set_reproduces(config_id):
    task = paper_task(config_id)
    s = stored_set(task)  # raises if the file does not match the manifest's digest
    assert s is not None, f"no stored set for {config_id}"
    assert len(s) == LARGE_EPISODES
    assert s.config_id == config_id and s.set_seed == SET_SEED
    assert s.params == task.episode_params()
    assert s.paths.shape == (LARGE_EPISODES, task.num_targets, 100, 4)
    assert s.paths.dtype == np.float32
    assert s.head(3).digest() == generate_set(task, 3).digest()


def test_manifest_matches_the_stored_files():
    manifest = read_manifest()
    assert set(manifest["sets"]) == set(BY_ID)
    for cid, entry in manifest["sets"].items():
        s = EpisodeSet.load(DATA_DIR / entry["file"])
        assert entry["digest"] == s.digest(), cid
        assert entry["episodes"] == len(s) == LARGE_EPISODES
        assert entry["params"] == BY_ID[cid].episode_params()


def test_stored_set_rejects_a_tampered_manifest(tmp_path, in_sight):
    entry = read_manifest()["sets"][in_sight.config_id]
    shutil.copy(DATA_DIR / entry["file"], tmp_path / entry["file"])
    manifest = read_manifest()
    manifest["sets"] = {in_sight.config_id: {**entry, "digest": "0" * 64}}
    (tmp_path / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(ValueError, match="digest"):
        stored_set(in_sight, tmp_path)
    # Other parameters than the stored ones: no stored set.
    manifest["sets"][in_sight.config_id]["digest"] = entry["digest"]
    (tmp_path / "manifest.json").write_text(json.dumps(manifest))
    assert stored_set(in_sight, tmp_path).digest() == entry["digest"]
    wider = load_task("in_sight", {"b2t_dist": [0.0, 5.0]})
    assert wider.config_id == in_sight.config_id
    assert stored_set(wider, tmp_path) is None
    assert stored_set(in_sight, tmp_path / "nowhere") is None


def dist(a, b):
    return np.linalg.norm(np.asarray(a)[..., :2] - np.asarray(b)[..., :2], axis=-1)


@pytest.mark.parametrize("config_id", sorted(BY_ID))
def test_stored_episodes_respect_their_task(config_id):
    task = paper_task(config_id)
    s = stored_set(task)
    n = task.num_targets
    assert s.beliefs.shape == s.targets.shape == (len(s), n, 4)
    agent = s.agent[:, None, :]
    a2b = dist(s.beliefs, agent)
    b2t = dist(s.targets, s.beliefs)
    assert (a2b >= task.a2b_dist[0] - TOL).all() and (a2b <= task.a2b_dist[1] + TOL).all()
    assert (b2t >= task.b2t_dist[0] - TOL).all() and (b2t <= task.b2t_dist[1] + TOL).all()
    # b2t angle in (-pi/2, pi/2) of the belief's bearing: the half-disc beyond the belief.
    assert task.b2t_angle == pytest.approx((-math.pi / 2, math.pi / 2))
    out = s.beliefs[..., :2] - agent[..., :2]
    beyond = s.targets[..., :2] - s.beliefs[..., :2]
    assert ((out * beyond).sum(-1) >= -TOL).all()
    # Targets and beliefs start at rest; the paths keep the speed cap.
    assert (s.targets[..., 2:] == 0).all() and (s.beliefs[..., 2:] == 0).all()
    speed = np.hypot(s.paths[..., 2].astype(np.float64), s.paths[..., 3].astype(np.float64))
    assert speed.max() <= task.nu_max * (1 + 1e-6)

    env = TargetTrackingEnv(**task.env_args())
    for k in range(len(s)):
        _, info = env.reset(seed=0, options={"episode": s.episode(k)})
        assert not env.is_collision(s.paths[k, ..., :2].astype(np.float64)).any()
        if task.blocked is not None:
            points = np.concatenate([s.beliefs[k, :, :2], s.targets[k, :, :2]])
            blocked = env.grid.line_of_sight_blocked(s.agent[k, :2], points)
            assert (blocked == task.blocked).all(), k
        if task.name in ("navigation", "discovery"):
            assert not info["observed"].any(), k  # the target cannot be seen at the start
    if task.name == "in_sight":
        assert (task.a2b_dist, task.b2t_dist, task.blocked) == ((3.0, 10.0), (0.0, 3.0), False)
    elif task.name == "navigation":
        assert (task.a2b_dist, task.b2t_dist, task.blocked) == ((15.0, 20.0), (0.0, 3.0), True)
    elif task.name == "discovery":
        assert task.b2t_dist == (15.0, 20.0) and task.blocked is None
        assert (dist(s.targets, agent) >= 15.0 - TOL).all()
    else:
        assert n == 2 and task.blocked is None


# ---------------------------------------------------------------------------- replay --------
def replay(task, s, k, actions, seed=0):
    env = TargetTrackingEnv(**task.env_args())
    _, info = env.reset(seed=seed, options={"episode": s.episode(k)})
    infos = [info]
    for a in actions:
        *_, info = env.step(int(a))
        infos.append(info)
    return env, infos


def check_replay(s, k, infos):
    """Each target stays put until first observed (state index t_d), then the state after
    step t_d + j + 1 is path[j]; returns the first-observation indices."""
    observed = np.array([i["observed"] for i in infos])
    states = np.array([i["target_states"] for i in infos])
    first = []
    for i in range(observed.shape[1]):
        hits = np.flatnonzero(observed[:, i])
        t_d = int(hits[0]) if hits.size else len(infos)
        first.append(t_d)
        for t in range(len(infos)):
            expected = s.targets[k, i] if t <= t_d else s.paths[k, i, t - t_d - 1]
            np.testing.assert_array_equal(states[t, i], np.asarray(expected, dtype=np.float64))
    return first


def test_replay_is_exact(in_sight):
    s = stored_set(in_sight)
    env = TargetTrackingEnv(**in_sight.env_args())
    # The first stored episode whose target is out of view at the start and comes into view
    # while the robot turns in place.
    chosen = None
    for k in range(len(s)):
        _, info = env.reset(seed=0, options={"episode": s.episode(k)})
        if info["observed"][0]:
            continue
        for t in range(1, 9):
            *_, info = env.step(TURN_LEFT)
            if info["observed"][0]:
                chosen = (k, t)
                break
        if chosen:
            break
    assert chosen is not None
    k, t_d = chosen
    rng = np.random.default_rng(1)
    actions = [TURN_LEFT] * t_d + list(rng.integers(0, 12, 100 - t_d))
    env, infos = replay(in_sight, s, k, actions, seed=5)
    # The reset state is the stored one.
    info = infos[0]
    np.testing.assert_array_equal(info["agent_pose"], s.agent[k])
    np.testing.assert_array_equal(info["target_states"], s.targets[k])
    # Unobserved at reset: the prediction of a belief at rest leaves its mean in place.
    np.testing.assert_array_equal(info["belief_mean"], s.beliefs[k])
    assert env.obstacle_indices == s.obstacles[k].tolist()
    assert env.obstacle_rotations == s.rotations[k].tolist()
    assert len(infos) == 101
    assert check_replay(s, k, infos) == [t_d]
    # The target moved along its path after discovery.
    assert not np.array_equal(infos[-1]["target_states"], s.targets[k])
    # Same seeds, same actions: identical info sequences.
    _, again = replay(in_sight, s, k, actions, seed=5)
    for a, b in zip(infos, again, strict=True):
        assert a.keys() == b.keys()
        for key in a:
            np.testing.assert_array_equal(a[key], b[key], err_msg=key)
    # Another seed and other actions see the same target motion once discovered.
    other = [TURN_LEFT] * 8 + [10] * 92
    _, infos2 = replay(in_sight, s, k, other, seed=99)
    assert check_replay(s, k, infos2) == [t_d]


def test_two_target_replay_moves_each_target_from_its_own_discovery():
    task = paper_task("two_target-dynamic-q0.2-nu1")
    s = stored_set(task)
    rng = np.random.default_rng(2)
    seen_late = 0
    for k in range(5):
        _, infos = replay(task, s, k, rng.integers(0, 12, 100), seed=k)
        first = check_replay(s, k, infos)
        seen_late += sum(0 < t < 100 for t in first)
    assert seen_late > 0  # some target was discovered after the start


# ---------------------------------------------------------------------------- save / resolve
def test_save_load_round_trip(tmp_path, in_sight):
    s = stored_set(in_sight).head(2)
    path = s.save(tmp_path / "two.npz")
    back = EpisodeSet.load(path)
    assert back.digest() == s.digest()
    assert (back.config_id, back.params, back.set_seed) == (s.config_id, s.params, s.set_seed)
    assert back.paths.dtype == np.float32 and back.obstacles.dtype == s.obstacles.dtype
    with pytest.raises(ValueError, match="episodes"):
        s.head(3)


def test_load_rejects_files_that_are_not_sets(tmp_path):
    plain = tmp_path / "plain.npz"
    np.savez(plain, a=np.zeros(3))
    with pytest.raises(ValueError, match="plain.npz"):
        EpisodeSet.load(plain)
    text = tmp_path / "text.npz"
    text.write_text("not an archive")
    with pytest.raises(ValueError, match="text.npz"):
        EpisodeSet.load(text)
    with pytest.raises(FileNotFoundError, match="missing.npz"):
        EpisodeSet.load(tmp_path / "missing.npz")


def test_resolve_set(tmp_path, in_sight):
    stored = stored_set(in_sight)
    paper, source = resolve_set(in_sight, "paper")
    assert len(paper) == PAPER_EPISODES == 10 and source == "stored"
    assert paper.digest() == stored.head(10).digest()
    large, _ = resolve_set(in_sight, "large")
    assert len(large) == LARGE_EPISODES == 100 and large.digest() == stored.digest()
    assert len(resolve_set(in_sight, "large", episodes=4)[0]) == 4
    # A saved set of this configuration is accepted by path; one of another is refused.
    own = stored.head(2).save(tmp_path / "own.npz")
    s, source = resolve_set(in_sight, str(own))
    assert source == str(own) and s.digest() == stored.head(2).digest()
    other = stored_set(paper_task("navigation-dynamic-q0.2-nu3")).head(2)
    path = other.save(tmp_path / "nav.npz")
    with pytest.raises(ValueError, match="navigation-dynamic-q0.2-nu3"):
        resolve_set(in_sight, str(path))
    with pytest.raises(ValueError, match="episode_set"):
        resolve_set(in_sight, "medium")


def test_unstored_configuration_is_generated_reproducibly():
    task = load_task("in_sight", {"q": 0.5})
    assert task.config_id not in BY_ID
    assert stored_set(task) is None
    a, source = resolve_set(task, "paper")
    b, source_b = resolve_set(task, "paper")
    assert source == source_b == "generated"
    assert len(a) == PAPER_EPISODES
    assert a.digest() == b.digest()
    assert a.params == task.episode_params() and a.params["q"] == 0.5
    # A head of it is generated alone (each episode has its own seed), as the same episodes.
    head, _ = resolve_set(task, "paper", episodes=3)
    assert len(head) == 3 and head.digest() == a.head(3).digest()
    with pytest.raises(ValueError, match="between 1 and"):
        resolve_set(task, "paper", episodes=0)


# ---------------------------------------------------------------------------- task configs --
BASE = {
    "name": "in_sight",
    "map": "dynamic",
    "num_targets": 1,
    "q": 0.2,
    "q_b": 0.5,
    "nu_max": 3.0,
    "a2b_dist": [3.0, 10.0],
    "a2b_angle": [-math.pi, math.pi],
    "b2t_dist": [0.0, 3.0],
    "b2t_angle": [-math.pi / 2, math.pi / 2],
    "blocked": False,
}


def test_base_task_equals_the_shipped_config():
    spec = TaskSpec.from_mapping(BASE)
    assert spec == load_task("in_sight")
    assert spec.config_id == "in_sight-dynamic-q0.2-nu3"
    assert spec.q_b_eff == 0.5
    assert TaskSpec.from_mapping({**BASE, "q_b": None}).q_b_eff == 0.2
    args = spec.env_args()
    assert args["frozen"] is True and args["q_b"] == 0.5 and args["q"] == 0.2


@pytest.mark.parametrize(
    "key, value",
    [
        ("q", -0.1),
        ("a2b_dist", [10.0, 3.0]),
        ("b2t_dist", [-1.0, 3.0]),
        ("a2b_dist", [3.0]),
        ("map", "nowhere"),
        ("blocked", "yes"),
        ("q_b", 0),
        ("q_b", -1.0),
        ("nu_max", 0.0),
        ("num_targets", 0),
        ("q", True),
        ("q", float("nan")),
        ("name", "a b"),
    ],
)
def test_task_errors_name_the_key(key, value):
    with pytest.raises(ValueError, match=f"task.{key}"):
        TaskSpec.from_mapping({**BASE, key: value})


def test_task_unknown_and_missing_keys():
    with pytest.raises(ValueError, match="colour"):
        TaskSpec.from_mapping({**BASE, "colour": "red"})
    partial = dict(BASE)
    del partial["nu_max"]
    with pytest.raises(ValueError, match="nu_max"):
        TaskSpec.from_mapping(partial)
    with pytest.raises(ValueError, match="q_b"):
        TaskSpec.from_mapping({**BASE, "q": 0.0, "q_b": None})
    with pytest.raises(ValueError, match="colour"):
        load_task("in_sight", {"colour": "red"})
    with pytest.raises(ValueError, match="task.q"):
        load_task("in_sight", {"q": -1.0})


def test_load_task_lists_the_valid_tasks():
    with pytest.raises(ValueError, match="nope") as e:
        load_task("nope")
    for name in PAPER_TASKS:
        assert name in str(e.value)
