"""experiments/discovery_misses.py: the belief frame by hand on two made-up episodes, and a
real held-out folder written by `attn eval`."""

import importlib.util
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from attn_cli.cli import main

ROOT = Path(__file__).resolve().parents[1]
spec = importlib.util.spec_from_file_location(
    "discovery_misses", ROOT / "experiments/discovery_misses.py"
)
discovery_misses = importlib.util.module_from_spec(spec)
spec.loader.exec_module(discovery_misses)


def _folder(tmp_path: Path) -> Path:
    """Two episodes of 3 steps. Episode 0 (found): robot from (0, 0), belief at (10, 0),
    target at (25, 5); at t = 2 the robot is at (14, 2): 4 m past the belief, 2 m to the
    target's side. Episode 1 (missed, 12 collisions): robot from (0, 0), belief at (0, 10),
    target at (3, 27); the line points along +y, its left normal along -x, so the target
    lies at lateral -3; at t = 2 the robot is at (2, 4): 6 m back, lateral -2 (the
    target's side)."""
    pose = np.zeros((2, 3, 3))
    pose[0, 2, :2] = (14, 2)
    pose[1, 2, :2] = (2, 4)
    belief = np.zeros((2, 3, 1, 4))
    belief[0, :, 0, :2] = (10, 0)
    belief[1, :, 0, :2] = (0, 10)
    target = np.zeros((2, 3, 1, 4))
    target[0, :, 0, :2] = (25, 5)
    target[1, :, 0, :2] = (3, 27)
    np.savez(tmp_path / "positions.npz", trace_pose=pose, trace_belief=belief, trace_target=target)
    pd.DataFrame({"discovered": [True, False], "collisions": [0, 12]}).to_csv(
        tmp_path / "episodes.csv", index=False
    )
    return tmp_path


def test_belief_frame_by_hand(tmp_path):
    frames = discovery_misses.episode_frames(_folder(tmp_path), [0, 2])
    at2 = frames[frames.t == 2].set_index("found")
    assert at2.loc[True, "forward"] == pytest.approx(4.0)
    assert at2.loc[True, "to_belief"] == pytest.approx(np.hypot(4, 2))
    assert at2.loc[True, "to_target"] == pytest.approx(np.hypot(11, 3))
    assert at2.loc[True, "target_forward"] == pytest.approx(15.0)
    assert at2.loc[False, "forward"] == pytest.approx(-6.0)
    assert at2.loc[False, "target_forward"] == pytest.approx(17.0)
    assert bool(at2.loc[True, "target_side"]) and bool(at2.loc[False, "target_side"])
    at0 = frames[frames.t == 0].set_index("found")
    assert at0.loc[True, "forward"] == pytest.approx(-10.0)  # the start: 10 m before it
    table = discovery_misses.summarize(frames, stuck=10).set_index(["found", "t"])
    assert table.loc[(False, 2), "stuck"] == 1 and table.loc[(True, 2), "stuck"] == 0
    assert table.loc[(True, 2), "episodes"] == 1


def test_refuses_steps_past_the_traces(tmp_path, capsys):
    assert discovery_misses.main([str(_folder(tmp_path)), "--steps", "5"]) == 2
    assert "--steps [5]" in capsys.readouterr().err


def test_reads_an_attn_eval_folder(tmp_path):
    out = tmp_path / "eval"
    code = main(
        ["eval", "agent=random", "task=discovery", "episode_set=paper", "progress=false",
         f"hydra.run.dir={out}"]
    )  # fmt: skip
    assert code in (0, None)
    folders = [p.parent for p in out.rglob("positions.npz")]
    assert folders, "attn eval wrote no positions.npz"
    csv = tmp_path / "misses.csv"
    assert discovery_misses.main([str(folders[0]), "--steps", "0", "50", "--out", str(csv)]) == 0
    table = pd.read_csv(csv)
    eps = pd.read_csv(folders[0] / "episodes.csv")
    assert table[table.t == 0].episodes.sum() == len(eps)
    # at t = 0 the robot is a2b_dist (3-10 m) before the belief
    start = table[table.t == 0]
    assert ((start.forward <= -3 + 1e-9) & (start.forward >= -10 - 1e-9)).all()
