"""EpisodeParams: the one definition of the per-episode parameters, used by the env, the
tasks, the episode sets and the job records."""

import math

import pytest

from attn_cli.env.params import COLUMNS, KEYS, OPTIONAL, EpisodeParams
from attn_cli.env.tracking_env import RESET_OPTION_KEYS, TargetTrackingEnv
from attn_cli.evaluation.tasks import TASK_COLUMNS, TASK_KEYS, load_task


def test_defaults_are_the_papers_single_target_training_setting():
    # Paper Sec. V-A: q = q_b = 0.5, nu_max = 3.5, belief 5-20 m from the agent, target
    # 0-20 m from the belief; the target on the far half-disc as the reference code draws it.
    p = EpisodeParams()
    assert (p.q, p.q_b, p.q_b_eff, p.nu_max, p.frozen) == (0.5, None, 0.5, 3.5, False)
    assert p.a2b_dist == (5.0, 20.0) and p.b2t_dist == (0.0, 20.0)
    assert p.a2b_angle == (-math.pi, math.pi) and p.b2t_angle == (-math.pi / 2, math.pi / 2)
    assert p.blocked is None
    env = TargetTrackingEnv()
    assert env.defaults == p


@pytest.mark.parametrize(
    "key, value, words",
    [
        ("q", -1, "q=-1 must be a finite number >= 0"),
        ("q", "0.5", "must be a number"),
        ("q_b", 0.0, "q_b=0.0 must be > 0"),
        ("nu_max", 0, "nu_max=0 must be a finite number > 0"),
        ("nu_max", math.inf, "must be finite"),
        ("frozen", 1, "frozen=1 must be true or false"),
        ("a2b_dist", [10.0, 3.0], "min > max"),
        ("b2t_dist", [-1.0, 3.0], "distances must be >= 0"),
        ("a2b_angle", [1.0], "must be a range [min, max]"),
        ("blocked", 2, "blocked=2 is not one of [null, true, false]"),
    ],
)
def test_every_field_is_checked_and_the_error_names_the_key(key, value, words):
    with pytest.raises(ValueError) as e:
        EpisodeParams.from_mapping({key: value}, prefix="task.")
    assert str(e.value).startswith(f"task.{key}=") and words in str(e.value)
    with pytest.raises(ValueError, match=key):  # the env refuses it too, as a reset option
        TargetTrackingEnv().reset(seed=0, options={key: value})


def test_q_b_null_means_q_and_needs_q_above_zero():
    assert EpisodeParams(q=0.02).q_b_eff == 0.02
    assert EpisodeParams(q=0.02, q_b=0.5).q_b_eff == 0.5
    with pytest.raises(ValueError, match="q_b=null means q_b = q"):
        EpisodeParams(q=0.0)
    assert EpisodeParams(q=0.0, q_b=0.5).q_b_eff == 0.5


def test_updated_validates_and_leaves_the_original():
    p = EpisodeParams()
    r = p.updated({"q": 2.0, "a2b_dist": [1, 2]})
    assert (r.q, r.a2b_dist, p.q) == (2.0, (1.0, 2.0), 0.5)
    with pytest.raises(ValueError, match="unknown episode parameter"):
        p.updated({"colour": 1})


def test_the_env_tasks_and_records_read_the_same_keys():
    assert RESET_OPTION_KEYS == (*KEYS, "episode")
    assert set(TASK_KEYS) == {"name", "map", "num_targets", *KEYS} - {"frozen"}
    assert TASK_COLUMNS == ("task", "map", "num_targets", *COLUMNS)
    task = load_task("in_sight", {"q": 0.02})
    assert task.columns() == {
        "task": "in_sight",
        "map": "dynamic",
        "num_targets": 1,
        "q": 0.02,
        "q_b": 0.5,
        "nu_max": 3.0,
    }
    env = task.make_env(episode_length=7)
    assert env.episode_length == 7 and env.defaults.frozen is True
    assert env.defaults == task.episode.updated({"q_b": 0.5})
    with pytest.raises(TypeError, match="sensor_rnge"):
        TargetTrackingEnv(sensor_rnge=3.0)


def test_episode_set_metadata_leaves_out_later_parameters_at_their_default():
    # The set metadata is every parameter but the optional ones at their defaults...
    p = EpisodeParams()
    assert p.set_metadata() == {k: v for k, v in p.as_dict().items() if k not in OPTIONAL}
    # ... and a parameter that does is left out only while at its default.
    import dataclasses

    f = dataclasses.fields(EpisodeParams)[0]
    saved = f.metadata
    try:
        f.metadata = {**saved, "omit_default": True}
        assert "q" not in p.set_metadata()
        assert p.updated({"q": 1.0}).set_metadata()["q"] == 1.0
    finally:
        f.metadata = saved
