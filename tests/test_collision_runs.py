"""experiments/collision_runs.py: run lengths by hand, and its replay of a held-out set counts
the collisions `attn eval` counts, episode by episode."""

import importlib.util
from pathlib import Path

import numpy as np
import pandas as pd

from attn_cli.cli import main

ROOT = Path(__file__).resolve().parents[1]
spec = importlib.util.spec_from_file_location(
    "collision_runs", ROOT / "experiments/collision_runs.py"
)
collision_runs = importlib.util.module_from_spec(spec)
spec.loader.exec_module(collision_runs)


def test_run_lengths_by_hand():
    f = np.array([1, 1, 0, 0, 1, 0, 1, 1, 1], dtype=bool)
    assert collision_runs.run_lengths(f) == [2, 1, 3]
    assert collision_runs.run_lengths(np.zeros(4, dtype=bool)) == []
    row = collision_runs.summarize([(f, np.zeros(9, dtype=int))], np.array([0.0]), long=3)
    assert row["collisions"] == 6 and row["runs"] == 3 and row["longest"] == 3
    assert row["in_long_runs"] == 0.5 and row["straight"] == 1.0


def test_replay_counts_the_collisions_attn_eval_counts(tmp_path):
    # The shipped seed-1 model collides on the first navigation episodes; the replay's
    # per-step flags must sum to attn eval's count in each episode.
    model = ROOT / "attn_cli/data/models/attn_seed1.pt"
    out = tmp_path / "eval"
    args = ["eval", "agent=attn", f"checkpoint={model}", "task=navigation", "episode_set=large"]
    args += ["episodes=4", "seed=1", "progress=false", f"hydra.run.dir={out}"]
    assert main(args) == 0
    counted = pd.read_csv(out / "episodes.csv")["collisions"].to_numpy()
    eps, omegas = collision_runs.replay(str(model), "navigation", "dynamic", 1, 4)
    assert [int(flags.sum()) for flags, _ in eps] == counted.tolist()
    assert counted.sum() > 0 and len(omegas) == 12
