"""The attn command line: help, not-yet-built commands, the simulate job and bad input."""

import json
import subprocess
import sys

import pandas as pd

from attn_cli.cli import main


def test_help_lists_the_commands(capsys):
    assert main(["--help"]) == 0
    out = capsys.readouterr().out
    for cmd in ("simulate", "train", "eval"):
        assert cmd in out
    assert main([]) == 2  # no command: usage, non-zero


def test_unknown_command(capsys):
    assert main(["fly"]) == 2
    assert "valid commands" in capsys.readouterr().err


def test_simulate_writes_results(tmp_path, capsys):
    out = tmp_path / "run"
    code = main(
        [
            "simulate",
            "episodes=2",
            "map=unseen",
            "env.num_targets=2",
            f"hydra.run.dir={out}",
            "render=true",
        ]
    )
    assert code == 0
    df = pd.read_csv(out / "episodes.csv")
    assert len(df) == 2 and (df["steps"] == 100).all()
    summary = json.loads((out / "summary.json").read_text())
    assert summary["episodes"] == 2 and summary["map"] == "unseen"
    assert summary["num_targets"] == 2
    assert (out / "episode_000.png").stat().st_size > 1000
    assert not list(out.glob(".*.tmp"))  # atomic writes leave no temporaries


def test_simulate_is_deterministic(tmp_path):
    for name in ("a", "b"):
        assert main(["simulate", "episodes=2", "seed=5", f"hydra.run.dir={tmp_path / name}"]) == 0
    a = pd.read_csv(tmp_path / "a" / "episodes.csv").drop(columns="steps_per_s")
    b = pd.read_csv(tmp_path / "b" / "episodes.csv").drop(columns="steps_per_s")
    pd.testing.assert_frame_equal(a, b)


def test_bad_value_fails_cleanly_and_keeps_earlier_results(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["simulate", "episodes=1", f"hydra.run.dir={out}"]) == 0
    before = (out / "summary.json").read_text()
    assert main(["simulate", "episodes=1", "env.q=-1", f"hydra.run.dir={out}"]) == 2
    assert "q=-1" in capsys.readouterr().err
    assert (out / "summary.json").read_text() == before
    assert main(["simulate", "policy=clever", f"hydra.run.dir={out}"]) == 2
    assert "one of ['random', 'still']" in capsys.readouterr().err
    assert main(["simulate", "env.speed=3", f"hydra.run.dir={out}"]) != 0
    assert main(["simulate", "map=custom", f"hydra.run.dir={out}"]) == 2
    assert "Missing mandatory value: map.name" in capsys.readouterr().err


def test_console_script_and_unknown_map():
    res = subprocess.run(
        [sys.executable, "-m", "attn_cli.cli", "simulate", "map=nowhere"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert res.returncode != 0
    assert "Available options in 'map'" in res.stderr and "dynamic" in res.stderr


def test_simulate_with_a_user_obstacle_library(tmp_path):
    from importlib import resources

    folder = resources.files("attn_cli") / "data" / "obstacles" / "unseen"
    out = tmp_path / "run"
    code = main(
        ["simulate", "episodes=1", "map=custom", f"map.name={folder}", f"hydra.run.dir={out}"]
    )
    assert code == 0
    assert json.loads((out / "summary.json").read_text())["map"] == str(folder)


def test_multirun_and_cfg_together_fail_cleanly(capsys):
    # Hydra refuses the pair with a ValueError and a traceback; attn names both and exits 2
    assert main(["train", "-m", "seed=0,1", "--cfg", "job"]) == 2
    err = capsys.readouterr().err
    assert "--cfg and --multirun cannot be combined" in err and "Traceback" not in err
    # one of them alone still works: the job's configuration is printed
    assert main(["train", "seed=3", "--cfg", "job"]) == 0
    assert "seed: 3" in capsys.readouterr().out
