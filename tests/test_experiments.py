"""Smoke tests of experiments/arvi_budget_figure.py, experiments/sb3_control.py,
experiments/sb3_ppo_control.py and
experiments/heldout_fit.py, end to end on tiny inputs, in seconds; the other scripts' are in
tests/test_<script>.py (experiments/README.md lists every script and its test)."""

import importlib.util
import json
import sys
from pathlib import Path

import pytest

from attn_cli.cli import main as attn

ROOT = Path(__file__).resolve().parents[1]


def _load(name: str):
    spec = importlib.util.spec_from_file_location(name, ROOT / f"experiments/{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_every_script_is_in_the_readme_with_its_test():
    readme = (ROOT / "experiments/README.md").read_text()
    tests = (ROOT / "tests").glob("test_*.py")
    tested = "".join(p.read_text() for p in tests)
    for script in sorted((ROOT / "experiments").glob("*.py")):
        assert f"`{script.name}`" in readme, script.name
        assert f"experiments/{script.name}" in tested, f"{script.name} has no test"


def test_arvi_budget_figure_draws_the_sweep_it_reads(tmp_path, capsys):
    fig = _load("arvi_budget_figure")
    sweep, nav = tmp_path / "sweep", tmp_path / "nav"
    args = ["eval", "sweep", "sweep=arvi_budget", "agent.budget_nodes=100,300", "episodes=1"]
    assert attn([*args, "n_jobs=1", f"hydra.sweep.dir={sweep}"]) == 0
    for m in ("dynamic", "unseen"):
        job = ["eval", "agent=greedy", "task=navigation", f"task.map={m}", "episodes=2"]
        assert attn([*job, "progress=false", f"hydra.run.dir={nav / m}"]) == 0
    capsys.readouterr()
    pts = fig.arvi_points(sweep)
    assert [x for x, _ in pts["dynamic"]] == [100, 300] == [x for x, _ in pts["unseen"]]
    for s in sweep.glob("*/summary.json"):  # each point is its job's navigation rate
        d = json.loads(s.read_text())
        point = (d["config"]["agent"]["budget_nodes"], d["metrics"]["discovered"]["mean"])
        assert point in pts[d["config"]["task"]["map"]]
    rates = fig.learned_rates(nav)
    for m, rate in zip(("dynamic", "unseen"), rates, strict=True):
        assert (
            rate
            == json.loads((nav / m / "summary.json").read_text())["metrics"]["discovered"]["mean"]
        )
    out = tmp_path / "f.png"
    assert fig.main([str(sweep), "--attn-from", str(nav), "--out", str(out)]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "ARVI, training obstacles: 100:" in capsys.readouterr().out
    assert fig.main([str(tmp_path / "nothing"), "--out", str(out)]) == 2
    assert fig.main([str(sweep), "--attn-from", str(tmp_path / "none"), "--out", str(out)]) == 2
    assert "holds no finished navigation job" in capsys.readouterr().err


def test_heldout_fit_runs_on_a_small_run_with_demonstrations(tmp_path, capsys):
    fit = _load("heldout_fit")
    run = tmp_path / "run"
    args = [
        "train",
        "teacher=search",
        "demo_steps=200",
        "pretrain_steps=20",
        "dagger_rounds=1",
        "dagger_steps=100",
        "agent.demo_margin=0.8",
        "agent.demo_loss=cross_entropy",
        "total_steps=10",
        "eval_episodes=0",
        "agent.batch_size=8",
        "agent.hiddens=[32]",
        "agent.learning_starts=5",
        "progress=false",
        "tensorboard=false",
    ]
    assert attn([*args, f"hydra.run.dir={run}"]) == 0
    out = tmp_path / "rows.jsonl"
    assert (
        fit.main([str(run), "--steps", "5", "--sizes", "50", "--block", "10", "--out", str(out)])
        == 0
    )
    (row,) = [json.loads(x) for x in out.read_text().splitlines()]
    assert row["states"] == 50 and 0 <= row["fitted"] <= 1 and 0 <= row["held_out"] <= 1
    assert len(row["held_out_by_part"]) == 2  # the demonstrations, then the round


def test_sb3_control_without_sb3_says_how_to_install(tmp_path, capsys, monkeypatch):
    ctl = _load("sb3_control")
    monkeypatch.setitem(sys.modules, "stable_baselines3", None)  # as if not installed
    assert ctl.main(["--steps", "10", "--out", str(tmp_path)]) == 2
    assert "pip install -e '.[control]'" in capsys.readouterr().err


def test_sb3_control_frozen_mix_and_evaluation_without_sb3():
    import gymnasium as gym
    import numpy as np

    ctl = _load("sb3_control")

    class Record(gym.Env):
        observation_space = gym.spaces.Discrete(1)
        action_space = gym.spaces.Discrete(1)

        def reset(self, *, seed=None, options=None):
            self.options = options
            return 0, {}

    for fraction, want in ((0.0, False), (1.0, True)):
        env = ctl.FrozenMix(Record(), fraction, seed=0)
        frozen = set()
        for _ in range(5):
            env.reset()
            frozen.add(env.unwrapped.options["frozen"])
        assert frozen == {want}

    class Still:  # stands where it is: a model's predict() that never moves
        calls = 0

        def predict(self, obs, deterministic=True):
            Still.calls += 1
            return np.int64(9), None  # v = 0, omega = pi/2: turns on the spot

    res = ctl.evaluate(Still(), seed=0, test_eps=0.0, episodes=1)
    assert set(res) == {
        "navigation.dynamic",
        "navigation.unseen",
        "discovery.dynamic",
        "discovery.unseen",
    }
    assert all(r["episodes"] == 1 and r["collisions"] == 0 for r in res.values())
    assert Still.calls == 4 * 100  # every step of the four episodes asked the model


def test_sb3_control_trains_and_evaluates_with_sb3(tmp_path):
    pytest.importorskip("stable_baselines3")
    ctl = _load("sb3_control")
    out = tmp_path / "ctl"
    assert ctl.main(["--seeds", "0", "--steps", "600", "--episodes", "1", "--out", str(out)]) == 0
    assert (out / "seed0" / "model.zip").is_file()
    assert len((out / "results.csv").read_text().splitlines()) == 2


def test_sb3_ppo_control_trains_resumes_and_evaluates_its_snapshots(tmp_path):
    pytest.importorskip("stable_baselines3")
    ctl = _load("sb3_ppo_control")
    out = tmp_path / "ppo"
    args = ["--seeds", "0", "--num-envs", "2", "--snapshot-every", "256", "--episodes", "1"]
    assert ctl.main([*args, "--steps", "512", "--out", str(out)]) == 0
    assert ctl.snapshots(out / "seed0") == [256, 512]
    assert ctl.main([*args, "--steps", "768", "--out", str(out)]) == 0  # resumes at 512
    assert ctl.snapshots(out / "seed0") == [256, 512, 768]
    import pandas as pd

    curves = pd.read_csv(out / "curves.csv")
    assert list(curves["step"]) == [256, 512, 768]
    assert curves.filter(like=".discovered").isin([0.0, 1.0]).all().all()
    # Another seed later: the table and the figure keep the first seed's snapshots.
    assert ctl.main([*args[:1], "1", *args[2:], "--steps", "256", "--out", str(out)]) == 0
    curves = pd.read_csv(out / "curves.csv")
    pairs = list(zip(curves["seed"], curves["step"], strict=True))
    assert pairs == [(0, 256), (0, 512), (0, 768), (1, 256)]
    assert (out / "curves.png").stat().st_size > 1000
    assert ctl.main([*args, "--steps", "0", "--out", str(out)]) == 2
