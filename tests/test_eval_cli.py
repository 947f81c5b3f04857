"""`attn eval`, `attn eval sweep` and `attn eval aggregate`: runs, sweeps, skipping, resuming,
failure isolation and bad input."""

import json
import math

import numpy as np
import pandas as pd
import pytest
from hydra import compose, initialize_config_dir

from attn_cli.cli import main
from attn_cli.config import config_dir
from attn_cli.evaluation import runner
from attn_cli.evaluation.episodes import stored_set
from attn_cli.evaluation.metrics import j_bounds
from attn_cli.evaluation.tasks import load_task


def eval_cfg(*overrides):
    with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3"):
        return compose("eval", overrides=["progress=false", *overrides])


def test_eval_writes_rows_and_summary(tmp_path, capsys):
    out = tmp_path / "run"
    code = main(
        [
            "eval",
            "agent=greedy",
            "task=navigation",
            "episodes=3",
            "progress=false",
            f"hydra.run.dir={out}",
        ]
    )
    assert code == 0
    df = pd.read_csv(out / "episodes.csv")
    s = json.loads((out / "summary.json").read_text())
    assert len(df) == 3 and list(df["episode"]) == [0, 1, 2]
    assert s["status"] == "ok" and s["episodes"] == 3 and s["episode_source"] == "stored"
    assert (s["task"], s["map"], s["q"], s["q_b"], s["nu_max"]) == (
        "navigation",
        "dynamic",
        0.2,
        0.5,
        3.0,
    )
    # The summary is the mean of the rows, and the bounds are those of q_b = 0.5.
    assert s["metrics"]["discovered"]["mean"] == pytest.approx(df["discovered"].mean())
    assert (s["j_min"], s["j_max"]) == pytest.approx(j_bounds(0.5))
    j_bar = (df["j"] - s["j_min"]) / (s["j_max"] - s["j_min"])
    np.testing.assert_allclose(df["j_bar"], j_bar)
    with np.load(out / "positions.npz") as z:
        assert z["belief"].shape == (3, 101, 1, 2)
    assert "j_bar" in capsys.readouterr().out


def test_reference_q_b_switch_uses_q_in_the_bounds(tmp_path):
    s = runner.evaluate(eval_cfg("task.q=0.02", "task.q_b=null", "episodes=1"), tmp_path)
    assert s["q_b"] == 0.02
    assert (s["j_min"], s["j_max"]) == pytest.approx(j_bounds(0.02))


def test_same_seed_same_rows(tmp_path):
    a = runner.evaluate(eval_cfg("agent=random", "episodes=2"), tmp_path / "a", quiet=True)
    b = runner.evaluate(eval_cfg("agent=random", "episodes=2"), tmp_path / "b", quiet=True)
    c = runner.evaluate(
        eval_cfg("agent=random", "episodes=2", "seed=1"), tmp_path / "c", quiet=True
    )
    ra, rb, rc = (pd.read_csv(tmp_path / d / "episodes.csv") for d in "abc")
    timing = ["decision_ms"]
    pd.testing.assert_frame_equal(ra.drop(columns=timing), rb.drop(columns=timing))
    assert not ra["return"].equals(rc["return"])  # another seed, other random actions
    assert a["fingerprint"] == b["fingerprint"] != c["fingerprint"]


def test_greedy_beats_random_on_in_sight():
    """A sanity floor: following the belief keeps the target in view far more than random
    motion (the paper set, 10 episodes each)."""
    task = load_task("in_sight")
    episodes = stored_set(task).head(10)
    j_min, j_max = j_bounds(task.q_b_eff)
    from attn_cli.env.tracking_env import TargetTrackingEnv
    from attn_cli.evaluation.metrics import episode_metrics
    from attn_cli.policies.baselines import GreedyPolicy, RandomPolicy

    env = TargetTrackingEnv(**task.env_args())
    scores = {}
    for name, pol in (("greedy", GreedyPolicy()), ("random", RandomPolicy())):
        rows = [
            episode_metrics(runner.run_episode(env, pol, episodes, k, task, 0), j_min, j_max)
            for k in range(len(episodes))
        ]
        scores[name] = np.array([r["j_bar"] for r in rows])
    assert scores["greedy"].mean() > scores["random"].mean() + 0.3
    assert np.all((scores["greedy"] >= 0) & (scores["greedy"] <= 1))


def test_interrupted_job_resumes_with_the_same_results(tmp_path, monkeypatch):
    cfg = eval_cfg("agent=random", "episodes=3", "num_envs=1")  # the per-episode path
    full = runner.evaluate(cfg, tmp_path / "full", quiet=True)
    calls = {"n": 0}
    real = runner.run_episode

    def flaky(*args, **kwargs):
        calls["n"] += 1
        if calls["n"] == 3:
            raise KeyboardInterrupt
        return real(*args, **kwargs)

    monkeypatch.setattr(runner, "run_episode", flaky)
    with pytest.raises(KeyboardInterrupt):
        runner.evaluate(cfg, tmp_path / "cut", quiet=True)
    assert not (tmp_path / "cut" / "summary.json").exists()
    assert json.loads((tmp_path / "cut" / "partial.json").read_text())["episodes"] == 2

    ran = []
    monkeypatch.setattr(
        runner,
        "run_episode",
        lambda env, pol, eps, k, *a: ran.append(k) or real(env, pol, eps, k, *a),
    )
    resumed = runner.evaluate(cfg, tmp_path / "cut", quiet=True)
    assert ran == [2]  # only the missing episode
    a = pd.read_csv(tmp_path / "full" / "episodes.csv").drop(columns=["decision_ms"])
    b = pd.read_csv(tmp_path / "cut" / "episodes.csv").drop(columns=["decision_ms"])
    pd.testing.assert_frame_equal(a, b)
    assert resumed["metrics"]["j_bar"]["mean"] == pytest.approx(full["metrics"]["j_bar"]["mean"])
    assert not (tmp_path / "cut" / "partial.json").exists()


def _sweep(tmp_path, *extra, n_jobs=2):
    return main(
        ["eval", "sweep", "sweep=small", f"n_jobs={n_jobs}", f"hydra.sweep.dir={tmp_path}", *extra]
    )


def test_small_sweep_runs_aggregates_and_skips_finished_jobs(tmp_path, capsys):
    assert _sweep(tmp_path) == 0
    jobs = sorted(p.parent for p in tmp_path.glob("*/summary.json"))
    assert len(jobs) == 6  # (2 in-sight q + navigation) x (random, greedy)
    summaries = [json.loads((j / "summary.json").read_text()) for j in jobs]
    assert {s["status"] for s in summaries} == {"ok"}
    assert {(s["agent"], s["task"], s["q"]) for s in summaries} == {
        (a, t, q)
        for a in ("random", "greedy")
        for t, q in (("in_sight", 0.02), ("in_sight", 0.2), ("navigation", 0.2))
    }
    agg = tmp_path / "aggregate"
    table = pd.read_csv(agg / "summary.csv")
    rows = pd.concat(pd.read_csv(j / "episodes.csv") for j in jobs)
    greedy = rows[(rows["agent"] == "greedy") & (rows["task"] == "in_sight") & (rows["q"] == 0.2)]
    got = table[(table["agent"] == "greedy") & (table["task"] == "in_sight") & (table["q"] == 0.2)]
    assert got["j_bar_mean"].item() == pytest.approx(greedy["j_bar"].mean())
    for f in ("README.md", "in_sight_q.md", "discovery.md", "eval_qv.png"):
        assert (agg / f).is_file()
    assert "in_sight_q" in capsys.readouterr().out

    # Re-running skips every finished job; a job whose results are gone runs again.
    stamps = {j: (j / "episodes.csv").stat().st_mtime_ns for j in jobs}
    (jobs[0] / "summary.json").unlink()
    assert _sweep(tmp_path, n_jobs=1) == 0  # parallelism is not part of a job's identity
    for j in jobs:
        changed = (j / "episodes.csv").stat().st_mtime_ns != stamps[j]
        assert changed == (j == jobs[0]), j.name


def test_a_failed_job_does_not_spoil_the_sweep(tmp_path, capsys):
    # An episode set made for in-sight q = 0.02 fits that job only; the others fail.
    own = tmp_path / "set.npz"
    stored_set(load_task("in_sight", {"q": 0.02, "nu_max": 3.0})).head(2).save(own)
    sweep_dir = tmp_path / "sweep"
    assert _sweep(sweep_dir, f"episode_set={own}", "agent=greedy") == 1
    summaries = {p.parent.name: json.loads(p.read_text()) for p in sweep_dir.glob("*/summary.json")}
    ok = [k for k, s in summaries.items() if s["status"] == "ok"]
    failed = [k for k, s in summaries.items() if s["status"] == "failed"]
    assert len(ok) == 1 and "task.q=0.02" in ok[0]
    assert len(failed) == 2 and all("was made for" in summaries[k]["error"] for k in failed)
    out = capsys.readouterr().out
    assert out.count("FAILED job") == 2
    assert "failed" in (sweep_dir / "aggregate" / "README.md").read_text().lower()


def test_sweep_with_submitit_local_executor(tmp_path):
    code = main(
        [
            "eval",
            "sweep",
            "sweep=small",
            "hydra/launcher=submitit_local",
            "task=in_sight",
            "task.q=0.2",
            "agent=greedy",
            f"hydra.sweep.dir={tmp_path}",
        ]
    )
    assert code == 0
    # The command line replaces the preset's task in both of its blocks: two jobs.
    summaries = [json.loads(p.read_text()) for p in tmp_path.glob("*/summary.json")]
    assert len(summaries) == 2
    for s in summaries:
        assert s["status"] == "ok" and s["agent"] == "greedy" and s["episodes"] == 2
        assert (s["task"], s["q"]) == ("in_sight", 0.2)
    assert (tmp_path / ".submitit").is_dir()


@pytest.mark.parametrize(
    "override, words",
    [
        ("task.q=-1", ["task.q", ">= 0"]),
        ("task.a2b_dist=[10,3]", ["task.a2b_dist", "min"]),
        ("task.nu_max=0", ["task.nu_max"]),
        ("task.blocked=yes", ["task.blocked", "null, true, false"]),
        ("episode_set=nope", ["episode_set", "paper", "large"]),
        ("episodes=0", ["episodes=0"]),
    ],
)
def test_bad_values_fail_before_running(tmp_path, capsys, override, words):
    out = tmp_path / "run"
    assert main(["eval", override, "progress=false", f"hydra.run.dir={out}"]) == 2
    err = capsys.readouterr().err
    assert all(w in err for w in words), err
    assert not (out / "summary.json").exists()


@pytest.mark.parametrize(
    "args, words",
    [
        (["eval", "agent=nope"], ["agent", "greedy", "random"]),
        (["eval", "task=nope"], ["task", "in_sight", "navigation"]),
        (["eval", "sweep", "sweep=nope"], ["sweep", "default", "paper"]),
    ],
)
def test_unknown_choices_list_the_valid_ones(capsys, args, words):
    assert main(args) != 0
    err = capsys.readouterr().err
    assert all(w in err for w in words), err


def test_bad_sweep_value_fails_before_any_job(tmp_path, capsys):
    assert _sweep(tmp_path, "task.q=-1") == 2
    assert "task.q" in capsys.readouterr().err
    assert not list(tmp_path.glob("*/summary.json"))


def test_aggregate_command(tmp_path, capsys):
    assert main(["eval", "aggregate", str(tmp_path / "missing")]) == 2
    runner.evaluate(eval_cfg("agent=random", "episodes=2"), tmp_path / "job", quiet=True)
    assert main(["eval", "aggregate", str(tmp_path), "--out", str(tmp_path / "agg")]) == 0
    table = pd.read_csv(tmp_path / "agg" / "summary.csv")
    rows = pd.read_csv(tmp_path / "job" / "episodes.csv")
    assert table["j_bar_mean"].item() == pytest.approx(rows["j_bar"].mean())
    eta = rows["eta"].dropna()
    if len(eta):
        assert table["eta_mean"].item() == pytest.approx(eta.mean())
    else:
        assert math.isnan(table["eta_mean"].item())


def test_generate_check_and_out(tmp_path, capsys):
    # --check regenerates the first episodes of every stored configuration from their seeds.
    assert main(["eval", "generate", "--check", "--episodes", "2"]) == 0
    out = capsys.readouterr().out
    assert out.count("ok ") == 16 and "MISMATCH" not in out
    assert main(["eval", "generate", "--episodes", "1", "--out", str(tmp_path)]) == 0
    manifest = json.loads((tmp_path / "manifest.json").read_text())
    assert len(manifest["sets"]) == 16
    entry = manifest["sets"]["navigation-unseen-q0.2-nu3"]
    assert entry["episodes"] == 1
    own = stored_set(load_task("navigation", {"map": "unseen"}), tmp_path)
    assert own.digest() == stored_set(load_task("navigation", {"map": "unseen"})).head(1).digest()


def test_a_refused_command_leaves_a_finished_folder_untouched(tmp_path, capsys):
    out = tmp_path / "run"
    base = ["eval", "agent=greedy", "task=navigation", "episodes=1", "progress=false"]
    assert main([*base, f"hydra.run.dir={out}"]) == 0
    overrides = (out / ".hydra" / "overrides.yaml").read_text()
    assert "agent=greedy" in overrides  # the job records its own Hydra config
    before = {p.relative_to(out): p.read_bytes() for p in out.rglob("*") if p.is_file()}
    assert main([*base, "task.q=-1", f"hydra.run.dir={out}"]) == 2
    assert "q" in capsys.readouterr().err
    after = {p.relative_to(out): p.read_bytes() for p in out.rglob("*") if p.is_file()}
    assert after == before
