"""Bad input: a named error, exit status 2, no traceback, and no folder left behind."""

import json

import pytest

from attn_cli.cli import main


@pytest.mark.parametrize(
    "args, message",
    [
        (["train", "agent.lr=abc"], "agent.lr='abc': must be a number"),
        (["train", "agent.batch_size=1.5"], "agent.batch_size=1.5: must be an integer"),
        (["train", "agent.hiddens=[a]"], "agent.hiddens=['a']: must be a list of integers"),
        (["train", "agent=random"], "agent='random' is not a learning agent"),
        (["train", "seed=1.5"], "seed=1.5: must be an integer"),
        (["train", "frozen_fraction=2"], "frozen_fraction=2: must be null or a number in [0, 1]"),
        (["train", "episode_mix.discovery=1.5"], "episode_mix.discovery=1.5: must be a number in"),
        (["train", "+episode_mix.search=0.1"], "episode_mix.search: 'search' is not a task"),
        (
            ["train", "episode_mix.discovery=0.6", "episode_mix.navigation=0.5"],
            "shares that sum to at most 1 (they sum to 1.1)",
        ),
        (["train", "+episode_mix.two_target=0.2"], "task 'two_target' has 2 target(s)"),
        (["eval", "seed=1.5"], "seed=1.5: must be an integer >= 0"),
        (["eval", "seed=-1"], "seed=-1: must be an integer >= 0"),
        (["eval", "env.q=2"], "env.q is set by the task in attn eval: give task.q"),
        (["eval", "env.nu_max=2"], "give task.nu_max"),
        (["eval", "env.num_targets=2"], "give task.num_targets"),
        (["eval", "env.episode_length=50"], "env.episode_length"),
        (["eval", "env.frozen=false"], "env.frozen"),
        (["simulate", "render=maybe"], "render='maybe': must be true or false"),
        (["simulate", "seed=1.5"], "seed=1.5: must be an integer >= 0"),
    ],
)
def test_bad_values_are_named_and_leave_no_folder(args, message, tmp_path, capsys):
    out = tmp_path / "run"
    assert main([*args, f"hydra.run.dir={out}"]) == 2
    err = capsys.readouterr().err
    assert message in err
    assert "Traceback" not in err
    assert not out.exists()  # Hydra's fresh folder is removed again


def _tree(d):
    """Every file and folder under ``d`` (``d`` included): name, bytes and modification time."""
    return {
        str(p.relative_to(d)): (p.read_bytes() if p.is_file() else None, p.stat().st_mtime_ns)
        for p in [d, *d.rglob("*")]
    }


@pytest.mark.parametrize(
    "args",
    [
        ["train", "total_steps=10"],  # refused: the folder holds results
        ["train", "agent.lr=abc"],
        ["eval", "seed=1.5"],
        ["simulate", "render=maybe"],
    ],
)
def test_a_refused_command_leaves_an_existing_folder_as_it_was(args, tmp_path, capsys):
    out = tmp_path / "eval"
    job = ["eval", "agent=greedy", "task=navigation", "episodes=1", "progress=false"]
    assert main([*job, f"hydra.run.dir={out}"]) == 0
    before = _tree(out)
    assert main([*args, f"hydra.run.dir={out}"]) == 2
    assert "error:" in capsys.readouterr().err
    assert _tree(out) == before  # no train.log, eval.log or .hydra/ record added or replaced


def test_eval_aggregate_refuses_a_folder_without_jobs(tmp_path, capsys):
    assert main(["eval", "aggregate", str(tmp_path)]) == 2
    assert "holds no evaluation job" in capsys.readouterr().err


@pytest.mark.parametrize(
    "grid, message",
    [
        ([[0, 1], [1]], "rows of equal length"),
        ("abc", "rows of equal length"),
        ([["a", "b"], ["c", "d"]], "values must be 0 or 1"),
    ],
)
def test_a_bad_obstacle_file_is_named(grid, message, tmp_path):
    from attn_cli.env.maps import ObstacleLibrary

    (tmp_path / "bad.json").write_text(json.dumps({"grid": grid}))
    with pytest.raises(ValueError) as e:
        ObstacleLibrary.from_folder(tmp_path)
    assert str(tmp_path / "bad.json") in str(e.value) and message in str(e.value)


def test_result_files_follow_the_umask(tmp_path):
    import os
    import stat

    from attn_cli.io import atomic_write_text

    old = os.umask(0o022)
    try:
        p = atomic_write_text(tmp_path / "a.json", "{}")
        assert stat.S_IMODE(p.stat().st_mode) == 0o644  # mkstemp alone gives 0600
        os.umask(0o077)
        p = atomic_write_text(tmp_path / "b.json", "{}")
        assert stat.S_IMODE(p.stat().st_mode) == 0o600
    finally:
        os.umask(old)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"margin": 0}, "margin=0 must be a finite number > 0"),
        ({"sensor_range": 200}, "sensor_range=200 must be in (0, 102.389]"),
        ({"fov_deg": 400}, "fov_deg=400 must be in (0, 360]"),
        ({"visit_decay_base": 2}, "visit_decay_base=2 must be in (0, 1]"),
        ({"sensor_b_sd": 1e-9}, "sensor_b_sd=1e-09 must be in [0.0001, 3.14159]"),
        ({"init_cov": 1e6}, "init_cov=1000000.0 must be in (0, 10000]"),
        ({"im_size": 2.5}, "im_size=2.5 must be an integer >= 1"),
        ({"num_targets": True}, "num_targets=True must be an integer >= 1"),
        ({"reward_c_mean": "x"}, "reward_c_mean='x' must be in [-1000, 1000]"),
    ],
)
def test_the_constructor_names_a_value_outside_its_range(kwargs, message):
    from attn_cli.env.tracking_env import TargetTrackingEnv

    with pytest.raises(ValueError) as e:
        TargetTrackingEnv(map="empty", **kwargs)
    assert message in str(e.value)


def test_long_sensors_and_large_local_maps_run(tmp_path):
    from attn_cli.env.tracking_env import MAP_DIAGONAL, TargetTrackingEnv

    for kw in ({"sensor_range": MAP_DIAGONAL}, {"im_size": 60}):
        env = TargetTrackingEnv(**kw)  # the padding grows with the reach (an IndexError before)
        obs, _ = env.reset(seed=1)
        for a in range(12):
            obs, *_ = env.step(a)
            assert env.observation_space.contains(obs)


def test_each_finished_sweep_job_prints_a_progress_line(tmp_path, capsys):
    from attn_cli.evaluation.runner import _progress_line

    (tmp_path / "jobs.json").write_text(json.dumps({"jobs": 3}))
    for name, status in (("a", "ok"), ("b", "failed")):
        (tmp_path / name).mkdir()
        (tmp_path / name / "summary.json").write_text(json.dumps({"status": status}))
    _progress_line(tmp_path / "b", {"status": "failed"}, 4.2)
    assert capsys.readouterr().out.strip() == "[2/3 jobs, 1 failed] b: failed in 4 s"
