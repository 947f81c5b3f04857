"""`attn train` end to end on the real environment (a short smoke run, not a full training),
resume, bad input, and `attn eval agent=attn` on trained and shipped models."""

import json

import numpy as np
import pandas as pd
import pytest
import torch

from attn_cli.agents import checkpoint as C
from attn_cli.cli import main
from attn_cli.policies.learned import MODELS_DIR, file_digest, shipped_models

SMOKE = [
    "total_steps=300",
    "eval_every=200",
    "eval_episodes=1",
    "checkpoint_every=200",
    "agent.learning_starts=100",
    "agent.target_update_freq=100",
    "agent.batch_size=8",
    "agent.hiddens=[32]",
    "progress=false",
    "tensorboard=false",
]


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("train") / "run"
    assert main(["train", *SMOKE, f"hydra.run.dir={out}"]) == 0
    return out


def test_train_writes_logs_model_and_state(run_dir):
    for name in (
        "model.pt",
        "best.pt",
        "checkpoint.pt",
        "progress.csv",
        "eval.csv",
        "summary.json",
    ):
        assert (run_dir / name).is_file(), name
    prog = pd.read_csv(run_dir / "progress.csv")
    assert list(prog["step"]) == [100, 200, 300]  # one row per 100-step episode
    ev = pd.read_csv(run_dir / "eval.csv")
    assert sorted(set(ev["task"])) == ["discovery", "in_sight", "navigation"]
    assert sorted(set(ev["step"])) == [0, 200]
    s = json.loads((run_dir / "summary.json").read_text())
    assert s["status"] == "finished" and s["steps"] == 300 and s["wall_s"] > 0
    model = C.load(run_dir / "model.pt", expect=C.MODEL_FORMAT)
    assert model["net"]["num_features"] == 8 and model["algo"] == "adfq"
    assert C.config_of(model)["agent"]["hiddens"] == [32]
    state = C.load(run_dir / "checkpoint.pt", expect=C.TRAIN_FORMAT)
    assert state["step"] == 300 and int(state["replay"]["meta"][1]) == 300


def test_eval_a_trained_checkpoint(run_dir, tmp_path):
    out = tmp_path / "eval"
    code = main(
        [
            "eval",
            "agent=attn",
            f"checkpoint={run_dir}",
            "episodes=1",
            "progress=false",
            f"hydra.run.dir={out}",
        ]
    )
    assert code == 0
    df = pd.read_csv(out / "episodes.csv")
    assert len(df) == 1 and df["decision_ms"].iloc[0] > 0
    # The summary names the model and its training config, not the eval-time agent defaults.
    model = json.loads((out / "summary.json").read_text())["model"]
    stored = C.load(run_dir / "model.pt", expect=C.MODEL_FORMAT)
    assert model["training_config"]["agent"]["hiddens"] == [32]
    assert model["step"] == stored["step"] and model["algo"] == "adfq"
    assert model["digest"] == file_digest(run_dir / "model.pt")


def test_resume_extends_a_finished_run(run_dir, tmp_path):
    import shutil

    copy = tmp_path / "copy"
    shutil.copytree(run_dir, copy)
    assert (
        main(
            [
                "train",
                f"resume={copy}",
                "total_steps=400",
                "progress=false",
                f"hydra.run.dir={tmp_path / 'h'}",
            ]
        )
        == 0
    )
    assert list(pd.read_csv(copy / "progress.csv")["step"]) == [100, 200, 300, 400]
    assert C.load(copy / "checkpoint.pt")["step"] == 400
    assert not (tmp_path / "h").exists()  # the resume command leaves no empty run folder


def test_resume_refuses_changed_settings(run_dir, tmp_path, capsys):
    code = main(
        [
            "train",
            f"resume={run_dir}",
            "agent.lr=0.01",
            "progress=false",
            f"hydra.run.dir={tmp_path / 'h'}",
        ]
    )
    assert code == 2
    err = capsys.readouterr().err
    assert "agent.lr" in err and "0.001" in err and "0.01" in err
    assert C.load(run_dir / "checkpoint.pt")["step"] == 300  # untouched


def test_a_new_run_never_overwrites_an_earlier_one(run_dir, capsys):
    before = (run_dir / "checkpoint.pt").read_bytes()
    assert main(["train", *SMOKE, f"hydra.run.dir={run_dir}"]) == 2
    assert "already holds a training run" in capsys.readouterr().err
    assert (run_dir / "checkpoint.pt").read_bytes() == before


def test_train_bad_input(tmp_path, capsys):
    assert main(["train", "agent=sac", f"hydra.run.dir={tmp_path}"]) != 0
    assert "attn" in capsys.readouterr().err  # Hydra lists the valid agents
    assert main(["train", "agent.algo=sarsa", f"hydra.run.dir={tmp_path}"]) == 2
    assert "agent.algo='sarsa'" in capsys.readouterr().err
    assert main(["train", "checkpoint_every=150", f"hydra.run.dir={tmp_path}"]) == 2
    assert "multiple of env.episode_length" in capsys.readouterr().err
    assert main(["train", "resume=/no/such/run", f"hydra.run.dir={tmp_path}"]) == 2
    assert "does not exist" in capsys.readouterr().err
    assert main(["train", "agent.demo_margin=0.8", f"hydra.run.dir={tmp_path}"]) == 2
    assert "agent.demo_margin=0.8: must be 0 without a teacher" in capsys.readouterr().err
    assert main(["train", "demo_steps=2000", f"hydra.run.dir={tmp_path}"]) == 2
    assert "demo_steps=2000: must be 0 without a teacher" in capsys.readouterr().err
    assert main(["train", "teacher=search", "demo_steps=1.5", f"hydra.run.dir={tmp_path}"]) == 2
    assert "demo_steps=1.5: must be an integer" in capsys.readouterr().err
    bad = ["train", "teacher=search", "demo_steps=100", "dagger_rounds=1"]
    assert main([*bad, f"hydra.run.dir={tmp_path}"]) == 2
    assert "dagger_rounds=1: must be 0 without pre-training" in capsys.readouterr().err
    assert main(["train", "teacher_memory=maybe", f"hydra.run.dir={tmp_path}"]) == 2
    assert "teacher_memory='maybe': must be true or false" in capsys.readouterr().err
    bad = ["train", "teacher=search", "demo_steps=100", "+teacher_options.discount=5"]
    assert main([*bad, f"hydra.run.dir={tmp_path}"]) == 2
    assert "teacher_options.discount=5: must be a setting of teacher=search" in (
        capsys.readouterr().err
    )
    assert main(["train", "dagger_steps=0", f"hydra.run.dir={tmp_path}"]) == 2
    assert "dagger_steps=0: must be null (demo_steps) or an integer >= 1" in (
        capsys.readouterr().err
    )


def test_eval_bad_checkpoint(tmp_path, capsys):
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"\x00" * 64)
    assert (
        main(
            [
                "eval",
                "agent=attn",
                f"checkpoint={bad}",
                "progress=false",
                f"hydra.run.dir={tmp_path / 'e'}",
            ]
        )
        == 2
    )
    assert "cannot be loaded safely" in capsys.readouterr().err
    assert not (tmp_path / "e" / "summary.json").exists()
    assert (
        main(
            [
                "eval",
                "agent=greedy",
                f"checkpoint={bad}",
                "progress=false",
                f"hydra.run.dir={tmp_path / 'g'}",
            ]
        )
        == 2
    )
    assert "applies to the learned agents" in capsys.readouterr().err


def test_shipped_rl_only_models_learned_from_the_reward_alone():
    """agent=attn_rl: 3 PPO models whose yaml shows no demonstrations, teacher labels or
    teacher actions anywhere in their training."""
    import yaml

    files = shipped_models()["attn_rl"]["1"]
    assert len(files) == 3
    for f in files:
        info = yaml.safe_load((MODELS_DIR / f).with_suffix(".yaml").read_text())
        cfg = info["config"]
        assert cfg["agent"]["algo"] == "ppo" and info["summary"]["status"] == "finished"
        assert cfg["teacher"] is None and cfg["teacher_fraction"] == 0.0
        assert cfg["demo_steps"] == cfg["pretrain_steps"] == cfg["dagger_rounds"] == 0
        assert cfg["teacher_labels"] is False and cfg["teacher_options"] == {}
        assert all("teacher" not in c and "demo" not in c for c in info["commands"])
        assert C.load(MODELS_DIR / f, expect=C.MODEL_FORMAT)["algo"] == "ppo"


def test_shipped_models_load_and_fit_their_tasks():
    from attn_cli.env.tracking_env import TargetTrackingEnv

    models = shipped_models()
    assert len(models["attn"]["1"]) == 3 and len(models["attn"]["2"]) == 1
    for n, files in [*models["attn"].items(), *models["attn_rl"].items()]:
        env = TargetTrackingEnv(num_targets=int(n))
        for f in files:
            ck = C.load(MODELS_DIR / f, expect=C.MODEL_FORMAT)
            C.check_spaces(
                ck,
                env.observation_space["maps"].shape,
                env.observation_space["features"].shape[0],
                env.action_space.n,
            )
            net = C.network_from(ck)
            assert all(torch.isfinite(p).all() for p in net.parameters())


def test_ctrl_c_saves_at_the_episode_end_and_resumes(tmp_path):
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "run"
    args = [a for a in SMOKE if not a.startswith("total_steps")] + ["total_steps=100000"]
    cmd = [sys.executable, "-m", "attn_cli.cli", "train", *args, f"hydra.run.dir={out}"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    prog = out / "progress.csv"
    deadline = time.time() + 120
    while time.time() < deadline and (not prog.is_file() or len(prog.read_text().splitlines()) < 3):
        time.sleep(0.2)
    proc.send_signal(signal.SIGINT)
    text, _ = proc.communicate(timeout=120)
    assert proc.returncode == 130, text
    assert "finishing this episode" in text and "resume=" in text
    state = C.load(out / "checkpoint.pt", expect=C.TRAIN_FORMAT)
    assert state["step"] % 100 == 0 and state["step"] >= 200 and not state["mid_episode"]
    rows = pd.read_csv(prog)
    assert rows["step"].iloc[-1] == state["step"]  # the log ends where the state was saved
    code = main(
        [
            "train",
            f"resume={out}",
            f"total_steps={state['step'] + 100}",
            "progress=false",
            f"hydra.run.dir={tmp_path / 'h'}",
        ]
    )
    assert code == 0
    assert C.load(out / "checkpoint.pt")["step"] == state["step"] + 100


def test_a_training_sweep_through_the_local_launcher_and_its_report(tmp_path, capsys):
    sweep = tmp_path / "sweep"
    args = [
        "train",
        "-m",
        "hydra/launcher=local",
        "n_jobs=2",
        "resume=auto",
        *[a for a in SMOKE if not a.startswith("total_steps")],
        "total_steps=200",
        "seed=0,1",
        "frozen_fraction=0,1",
        f"hydra.sweep.dir={sweep}",
    ]
    assert main(args) == 0
    runs = {}
    for p in sweep.glob("*/summary.json"):
        parts = dict(kv.split("=", 1) for kv in p.parent.name.split(",") if "=" in kv)
        runs[(parts["frozen_fraction"], parts["seed"])] = p.parent
        assert json.loads(p.read_text())["status"] == "finished"
    assert sorted(runs) == [(f, s) for f in "01" for s in "01"]  # one folder per run
    # Re-running the same sweep skips the finished runs (resume=auto): nothing is rewritten.
    stamps = {k: (d / "checkpoint.pt").stat().st_mtime_ns for k, d in runs.items()}
    assert main(args) == 0
    assert stamps == {k: (d / "checkpoint.pt").stat().st_mtime_ns for k, d in runs.items()}

    assert main(["train", "aggregate", str(sweep), "--heldout", "--episodes", "2"]) == 0
    out = sweep / "aggregate"
    curves = pd.read_csv(out / "curves.csv")
    variants = sorted(set(curves["variant"]))
    assert len(variants) == 2 and "seed=" not in "".join(variants)
    frozen = [v for v in variants if "frozen_fraction=1" in v]
    assert len(frozen) == 1
    assert set(curves["seeds"]) == {2}
    # The curve is the mean over the seeds' own validation logs.
    logs = [pd.read_csv(runs[("1", s)] / "eval.csv") for s in "01"]
    nav = [lg[(lg.task == "navigation") & (lg.step == 200)].discovered.iloc[0] for lg in logs]
    c = curves[(curves.variant == frozen[0]) & (curves.task == "navigation") & (curves.step == 200)]
    assert c.discovered.iloc[0] == pytest.approx(np.mean(nav))
    for task in ("in_sight", "navigation", "discovery"):
        assert (out / f"curves_{task}.png").stat().st_size > 1000
    per_run = pd.read_csv(out / "heldout_runs.csv")
    assert len(per_run) == 4 * 2  # best and last for each run (too short for 10 episodes)
    assert set(per_run["select"]) == {"best", "last"}
    held = pd.read_csv(out / "heldout.csv")
    assert set(held["seeds"]) == {2}
    assert frozen[0] in (out / "report.md").read_text()


def test_train_aggregate_refuses_a_folder_without_runs(tmp_path, capsys):
    assert main(["train", "aggregate", str(tmp_path)]) == 2
    assert "holds no training run" in capsys.readouterr().err


def test_train_aggregate_heldout_names_runs_that_have_not_finished(tmp_path, capsys):
    # A run stopped at step 100 has validation logs but no final models: --heldout says so
    # and what to do, exits 2 and writes nothing; without --heldout its tables are written.
    run = tmp_path / "runs" / "stopped"
    assert main(["train", *SMOKE, "stop_at=100", f"hydra.run.dir={run}"]) == 0
    assert main(["train", "aggregate", str(tmp_path / "runs"), "--heldout"]) == 2
    err = capsys.readouterr().err
    assert "none of the 1 run(s)" in err and "has finished" in err and "Traceback" not in err
    assert not (tmp_path / "runs" / "aggregate").exists()
    assert main(["train", "aggregate", str(tmp_path / "runs"), "--validation", "5"]) == 2
    err = capsys.readouterr().err
    assert "--validation: none of the 1 run(s)" in err and "Traceback" not in err
    assert not (tmp_path / "runs" / "aggregate").exists()
    assert main(["train", "aggregate", str(tmp_path / "runs")]) == 0
    assert (tmp_path / "runs" / "aggregate" / "validation.csv").is_file()

    # Runs of two folders compared together: the output folder must be named.
    other = tmp_path / "more" / "seed1"
    assert main(["train", *SMOKE, "seed=1", "stop_at=200", f"hydra.run.dir={other}"]) == 0
    both = [str(tmp_path / "runs"), str(tmp_path / "more")]
    assert main(["train", "aggregate", *both]) == 2
    assert "--out" in capsys.readouterr().err
    out = tmp_path / "compared"
    assert main(["train", "aggregate", *both, "--out", str(out), "--log-x"]) == 0
    val = pd.read_csv(out / "validation.csv")
    assert sorted(set(val["seed"])) == [0, 1]
    assert (out / "curves_navigation.png").stat().st_size > 1000


def test_evaluation_is_epsilon_greedy_on_one_thread_by_default():
    from omegaconf import OmegaConf

    from attn_cli.config import config_dir
    from attn_cli.env.tracking_env import TargetTrackingEnv
    from attn_cli.policies.learned import LearnedPolicy

    cfg = OmegaConf.load(config_dir() / "agent" / "attn.yaml")
    assert cfg.test_eps == 0.05  # the reference evaluated epsilon-greedy with 0.05
    torch.set_num_threads(2)
    env = TargetTrackingEnv(map="empty")
    obs, info = env.reset(seed=0)
    greedy = LearnedPolicy("attn", seed=0, test_eps=0.0)
    greedy.reset(env, 0)
    assert torch.get_num_threads() == 1  # one observation per decision
    eps = LearnedPolicy("attn", seed=0, test_eps=0.05)
    eps.reset(env, 1)
    best = greedy.act(obs, info)
    n = 4000
    other = sum(eps.act(obs, info) != best for _ in range(n)) / n
    # a random action differs from the greedy one with probability 0.05 * 11/12
    want = 0.05 * 11 / 12
    assert abs(other - want) < 4 * np.sqrt(want * (1 - want) / n)


def test_train_refuses_a_folder_holding_an_evaluation_result(tmp_path, capsys):
    out = tmp_path / "eval"
    args = ["eval", "agent=greedy", "task=navigation", "episodes=1", "progress=false"]
    assert main([*args, f"hydra.run.dir={out}"]) == 0
    before = (out / "summary.json").read_bytes()
    assert main(["train", *SMOKE, f"hydra.run.dir={out}"]) == 2
    assert "already holds results (summary.json, episodes.csv)" in capsys.readouterr().err
    assert (out / "summary.json").read_bytes() == before


def test_train_says_where_and_what_at_once_and_its_bar_shows_the_saved_step(tmp_path, capsys):
    out = tmp_path / "run"
    args = [a for a in SMOKE if not a.startswith(("progress", "total_steps"))]
    assert main(["train", *args, "total_steps=300", "stop_at=200", f"hydra.run.dir={out}"]) == 0
    cap = capsys.readouterr()
    assert f"run folder: {out}" in cap.out
    assert "validation at step 0" in cap.out
    assert cap.out.index("run folder") < cap.out.index("validation at step 0")
    assert "200/300" in cap.err  # the bar stops where the state was saved (it read 199)
    assert "stopped at step 200" in cap.out


def test_sweep_folder_names_stay_short_and_stable():
    # make train-models' recipe has 14 overrides: Hydra's override_dirname for one job is
    # about 290 bytes, over the 255 file systems allow (OSError: File name too long).
    from omegaconf import OmegaConf

    from attn_cli import MAX_DIRNAME, job_dirname

    assert job_dirname("episode_set=/a/b.npz,seed=1") == "episode_set=_a_b.npz,seed=1"
    long = ",".join(f"agent.option_{k}=value_{k}" for k in range(14)) + ",seed=2"
    other = long.replace("seed=2", "seed=1")
    name = job_dirname(long)
    assert len(name.encode()) <= MAX_DIRNAME < 255
    assert name == job_dirname(long) != job_dirname(other)  # resume=auto finds it again
    assert name.startswith("agent.option_0=value_0,") and name.endswith(",seed=2")
    assert "/" not in job_dirname("x=/" * 200)
    cfg = OmegaConf.create({"d": long, "sub": "${attn_dirname:${d}}"})
    assert cfg.sub == name  # the resolver the sweep configs name
