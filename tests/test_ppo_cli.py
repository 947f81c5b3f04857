"""`attn train agent=ppo` end to end on the real environment (a smoke run, not a training):
logs, models that `attn eval agent=ppo` loads, exact resume, sweeps and their report, and bad
input."""

import json

import pandas as pd
import pytest
import torch

from attn_cli.agents import checkpoint as C
from attn_cli.cli import main

PPO_SMOKE = [
    "agent=ppo",
    "num_envs=2",
    "total_steps=400",
    "eval_every=200",
    "eval_episodes=1",
    "checkpoint_every=200",
    "agent.hiddens=[32]",
    "agent.reward_norm=true",
    "episode_mix.discovery=0.5",  # each env draws its episodes' starts
    "progress=false",
    "tensorboard=false",
]


@pytest.fixture(scope="module")
def ppo_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("ppo") / "run"
    assert main(["train", *PPO_SMOKE, f"hydra.run.dir={out}"]) == 0
    return out


def trains_alike_in_one_go_and_resumed(args: list[str], tmp_path):
    """Train ``args`` in one go (tmp_path/full), and stopped at 200 steps then resumed
    (tmp_path/part): the same final weights. Returns the full run's folder."""
    full, part = tmp_path / "full", tmp_path / "part"
    assert main(["train", *args, f"hydra.run.dir={full}"]) == 0
    assert main(["train", *args, "stop_at=200", f"hydra.run.dir={part}"]) == 0
    resume = ["train", f"resume={part}", "progress=false", f"hydra.run.dir={tmp_path / 'h'}"]
    assert main(resume) == 0
    a = C.load(full / "last.pt")["state_dict"]
    b = C.load(part / "last.pt")["state_dict"]
    assert all(torch.equal(a[k], b[k]) for k in a)
    return full


def test_a_ppo_run_writes_its_logs_models_and_state(ppo_dir):
    for name in ("model.pt", "best.pt", "last.pt", "checkpoint.pt", "summary.json"):
        assert (ppo_dir / name).is_file(), name
    upd = pd.read_csv(ppo_dir / "updates.csv")  # one row per update of 2 x 100 steps
    assert list(upd["step"]) == [200, 400] and list(upd["update"]) == [1, 2]
    assert upd[["value_loss", "policy_loss", "entropy", "approx_kl"]].notna().all().all()
    assert (upd["reward_scale"] > 1).all()  # returns of about -100 per episode: scaled down
    prog = pd.read_csv(ppo_dir / "progress.csv")  # one row per episode of each env
    assert list(prog["step"]) == [200, 200, 400, 400] and (prog["length"] == 100).all()
    assert (prog["return"] < 0).all()  # the paper's reward, not the scaled one
    ev = pd.read_csv(ppo_dir / "eval.csv")
    assert sorted(set(ev["step"])) == [0, 200, 400]
    s = json.loads((ppo_dir / "summary.json").read_text())
    assert s["status"] == "finished" and s["algo"] == "ppo" and s["num_envs"] == 2
    assert s["steps"] == 400 and s["updates"] == 2 and s["episodes"] == 4
    model = C.load(ppo_dir / "model.pt", expect=C.MODEL_FORMAT)
    assert model["algo"] == "ppo" and model["net"]["critic"] and not model["net"]["bayesian"]
    assert C.config_of(model)["agent"]["num_steps"] == 100
    state = C.load(ppo_dir / "checkpoint.pt", expect=C.TRAIN_FORMAT)
    assert state["update"] == 2 and len(state["env_rngs"]) == 2


def test_attn_eval_runs_a_ppo_model(ppo_dir, tmp_path):
    out = tmp_path / "eval"
    code = main(
        [
            "eval",
            "agent=ppo",
            f"checkpoint={ppo_dir}",
            "task=navigation",
            "episodes=1",
            "progress=false",
            f"hydra.run.dir={out}",
        ]
    )
    assert code == 0
    assert len(pd.read_csv(out / "episodes.csv")) == 1
    model = json.loads((out / "summary.json").read_text())["model"]
    assert model["algo"] == "ppo" and model["training_config"]["num_envs"] == 2


def test_a_stopped_ppo_run_resumes_bit_for_bit(ppo_dir, tmp_path):
    out = tmp_path / "part"
    assert main(["train", *PPO_SMOKE, "stop_at=200", f"hydra.run.dir={out}"]) == 0
    assert C.load(out / "checkpoint.pt")["step"] == 200
    resume = ["train", f"resume={out}", "progress=false", f"hydra.run.dir={tmp_path / 'h'}"]
    assert main(resume) == 0
    a = C.load(ppo_dir / "last.pt")["state_dict"]
    b = C.load(out / "last.pt")["state_dict"]
    assert all(torch.equal(a[k], b[k]) for k in a)
    for name in ("progress.csv", "eval.csv"):
        assert (out / name).read_text() == (ppo_dir / name).read_text(), name
    drop = lambda p: pd.read_csv(p).drop(columns=["sps", "wall_s"])  # noqa: E731
    pd.testing.assert_frame_equal(drop(out / "updates.csv"), drop(ppo_dir / "updates.csv"))


def test_geodesic_shaping_changes_the_learning_and_resumes_bit_for_bit(ppo_dir, tmp_path):
    """agent.geodesic_shaping builds the envs with geodesic_info=True and takes each episode's
    first potential from its reset, so a resumed run (every env between episodes) continues
    exactly; the shaped run learns something else than ppo_dir's, on the same episodes."""
    full = trains_alike_in_one_go_and_resumed([*PPO_SMOKE, "agent.geodesic_shaping=0.5"], tmp_path)
    a = C.load(full / "last.pt")["state_dict"]
    plain = C.load(ppo_dir / "last.pt")["state_dict"]
    assert not all(torch.equal(a[k], plain[k]) for k in a)
    # the logged returns stay the paper's reward: the same episodes' returns as unshaped
    first = lambda d: pd.read_csv(d / "progress.csv")["return"].iloc[:2]  # noqa: E731
    pd.testing.assert_series_equal(first(full), first(ppo_dir))


def test_a_ppo_sweep_and_its_report(tmp_path):
    sweep = tmp_path / "sweep"
    args = [
        "train",
        "-m",
        *[a for a in PPO_SMOKE if not a.startswith("total_steps")],
        "total_steps=200",
        "resume=auto",
        "seed=0,1",
        f"hydra.sweep.dir={sweep}",
    ]
    assert main(args) == 0
    runs = sorted(p.parent.name for p in sweep.glob("*/summary.json"))
    assert len(runs) == 2 and all("agent=ppo" in r for r in runs)
    assert main(["train", "aggregate", str(sweep)]) == 0
    curves = pd.read_csv(sweep / "aggregate" / "curves.csv")
    assert set(curves["seeds"]) == {2} and set(curves["step"]) == {0, 200}

    # --validation N: each run's final model on N validation episodes per task, the numbers
    # validation during training would give on those episodes, computed here independently.
    from attn_cli.agents.validation import make_evaluator
    from attn_cli.policies.learned import LearnedPolicy

    assert main(["train", "aggregate", str(sweep), "--validation", "3"]) == 0
    per_run = pd.read_csv(sweep / "aggregate" / "validation_3_runs.csv")
    assert len(per_run) == 2 and set(per_run["select"]) == {"last"}
    assert set(per_run["model_step"]) == {200} and set(per_run["episodes"]) == {3}
    evaluate = make_evaluator(["in_sight", "navigation", "discovery"], 3, {})
    for _, row in per_run.iterrows():
        run = next(p.parent for p in sweep.glob(f"*seed={row['seed']}*/last.pt"))
        rows, _ = evaluate(LearnedPolicy(checkpoint=str(run / "last.pt"), test_eps=0.05))
        for r in rows:
            assert row[f"{r['task']}.discovered"] == pytest.approx(r["discovered"])
            assert row[f"{r['task']}.collisions"] == pytest.approx(r["collisions"])
        assert row["in_sight.j_bar"] == pytest.approx(rows[0]["j_bar"])
    summary = pd.read_csv(sweep / "aggregate" / "validation_3.csv")
    assert summary["seeds"].tolist() == [2]
    assert summary["navigation.discovered"].iloc[0] == pytest.approx(
        per_run["navigation.discovered"].mean()
    )
    # cached per model file: a second call evaluates nothing again
    cache = sorted(sweep.glob("*/validation/last_eps_3.json"))
    stamps = [c.stat().st_mtime_ns for c in cache]
    assert len(cache) == 2
    assert main(["train", "aggregate", str(sweep), "--validation", "3"]) == 0
    assert stamps == [c.stat().st_mtime_ns for c in cache]
    assert main(["train", "aggregate", str(sweep), "--validation", "0"]) == 2


def test_ppo_bad_input_is_a_clear_error(tmp_path, capsys):
    out = tmp_path / "refused"
    cases = [
        (["agent.num_steps=0"], "agent.num_steps=0: must be an integer >= 1"),
        (["agent.num_minibatches=3"], "agent.num_minibatches=3: must be a divisor of"),
        (["num_envs=0"], "num_envs=0: must be null or an integer >= 1"),
        (["agent.clip_coef=-0.2"], "agent.clip_coef=-0.2: must be > 0"),
        (["+agent.n_steps=128"], "unknown agent key(s) ['n_steps']"),
        (["teacher=search"], "teacher='search': must be null with agent=ppo"),
        (["device=tpu"], "device='tpu': must be cpu, cuda, cuda:N or auto"),
    ]
    if not torch.cuda.is_available():
        cases.append((["device=cuda"], "device='cuda': no CUDA device is available"))
    for extra, message in cases:
        args = [a for a in PPO_SMOKE if a.split("=")[0] not in {e.split("=")[0] for e in extra}]
        assert main(["train", *args, *extra, f"hydra.run.dir={out}"]) == 2, extra
        err = capsys.readouterr().err
        assert message in err and "Traceback" not in err, (extra, err)
        assert not out.exists() or not any(out.iterdir()), extra  # nothing written
    # the value learners take more envs (tests/test_vector_value_learners.py), on the CPU
    assert main(["train", "num_envs=2", "device=auto", f"hydra.run.dir={out}"]) == 2
    assert "device='auto': must be cpu for agent.algo=adfq" in capsys.readouterr().err


def test_ctrl_c_saves_at_an_update_between_episodes_and_resumes(tmp_path):
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "run"
    args = [a for a in PPO_SMOKE if not a.startswith(("total_steps", "eval_episodes"))]
    args += ["total_steps=1000000", "eval_episodes=0"]
    cmd = [sys.executable, "-m", "attn_cli.cli", "train", *args, f"hydra.run.dir={out}"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    upd = out / "updates.csv"
    deadline = time.time() + 120
    while time.time() < deadline and (not upd.is_file() or len(upd.read_text().splitlines()) < 3):
        time.sleep(0.2)
    proc.send_signal(signal.SIGINT)
    text, _ = proc.communicate(timeout=120)
    assert proc.returncode == 130, text
    assert "next update that ends between episodes" in text and "resume=" in text
    state = C.load(out / "checkpoint.pt", expect=C.TRAIN_FORMAT)
    assert state["step"] % 200 == 0 and state["step"] >= 400 and not state["mid_episode"]
    assert pd.read_csv(upd)["step"].iloc[-1] == state["step"]  # the log ends at the state
    resume = [f"resume={out}", f"total_steps={state['step'] + 200}", "progress=false"]
    assert main(["train", *resume, f"hydra.run.dir={tmp_path / 'h'}"]) == 0
    assert C.load(out / "checkpoint.pt")["step"] == state["step"] + 200


def test_shipping_a_run_keeps_its_weights_and_names_no_folder_of_the_machine(ppo_dir, tmp_path):
    import yaml

    from attn_cli.agents.ship import ship

    models = tmp_path / "models"
    dest = ship(ppo_dir, "rl_seed0", "attn_rl", models_dir=models)
    assert str(ppo_dir) not in dest.read_bytes().decode("latin-1")
    text = (models / "rl_seed0.yaml").read_text()
    assert str(ppo_dir) not in text and str(tmp_path) not in text
    info = yaml.safe_load(text)
    assert info["summary"]["model"] == "rl_seed0.pt" and info["config"]["agent"]["algo"] == "ppo"
    a, b = C.load(ppo_dir / "model.pt"), C.load(dest, expect=C.MODEL_FORMAT)
    assert all(torch.equal(a["state_dict"][k], b["state_dict"][k]) for k in a["state_dict"])
    manifest = json.loads((models / "manifest.json").read_text())
    assert manifest["agents"]["attn_rl"]["files"]["1"] == ["rl_seed0.pt"]
    # another of the run's models: its yaml names the file and that model's step
    ship(ppo_dir, "rl_last", "attn_rl", models_dir=models, model_file="last.pt")
    info = yaml.safe_load((models / "rl_last.yaml").read_text())
    assert info["summary"]["shipped_from"] == "last.pt"
    assert (
        info["summary"]["model_step"] == info["model_step"] == C.load(ppo_dir / "last.pt")["step"]
    )


def test_an_lstm_ppo_run_trains_resumes_and_evaluates_alike_alone_and_batched(tmp_path):
    """agent.lstm end to end on the real environment: the run resumes bit for bit, and attn
    eval gives the same episodes one at a time and side by side (each carries its state)."""
    lstm = [*PPO_SMOKE, "agent.lstm=16", "agent.num_minibatches=2"]
    full = trains_alike_in_one_go_and_resumed(lstm, tmp_path)
    assert C.load(full / "model.pt")["net"]["lstm"] == 16
    runs = {}
    for n in (1, 3):
        out = tmp_path / f"eval{n}"
        args = ["eval", "agent=ppo", f"checkpoint={full}", "task=discovery", "episodes=3"]
        assert main([*args, f"num_envs={n}", "progress=false", f"hydra.run.dir={out}"]) == 0
        runs[n] = pd.read_csv(out / "episodes.csv").drop(columns=["decision_ms"])
    assert len(runs[1]) == 3
    pd.testing.assert_frame_equal(runs[1], runs[3])
