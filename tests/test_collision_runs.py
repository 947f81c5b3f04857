"""experiments/collision_runs.py: run lengths by hand, and its replay of a held-out set counts
the collisions `attn eval` counts, episode by episode."""

import importlib.util
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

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
    # depths: colliding ends 1, 1.41, 2, 1, 3, 1 cells into the margin; free ends 1, 1.41
    # and 3 cells off it (two of the three next to it)
    depth = np.array([1, 1.41, -1, -1.41, 2, -3, 1, 3, 1])
    row = collision_runs.summarize([(f, np.zeros(9, dtype=int), depth)], np.array([0.0]), long=3)
    assert row["collisions"] == 6 and row["runs"] == 3 and row["longest"] == 3
    assert row["in_long_runs"] == 0.5 and row["straight"] == 1.0
    assert row["one_cell"] == 4 / 6 and row["depth"] == pytest.approx(1.205)
    assert row["by_margin"] == 2 / 3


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
    assert [int(flags.sum()) for flags, _, _ in eps] == counted.tolist()
    assert counted.sum() > 0 and len(omegas) == 12
    # a move collides exactly when it ends in the margin (depth > 0)
    for flags, _, depth in eps:
        assert np.array_equal(flags, depth > 0)


def test_the_causes_of_run_starts_by_hand():
    # Runs start at steps 0, 3 and 6. Step 0: epsilon's action (not the greedy one); step 3:
    # greedy and advised; step 6: greedy, the advice (action 1) ranked 2nd by the network.
    flags = np.array([1, 1, 0, 1, 0, 0, 1, 1], dtype=bool)
    acts = np.array([5, 0, 0, 2, 0, 0, 3, 3])
    greedy = np.array([4, 0, 0, 2, 0, 0, 3, 3])
    advice = np.array([4, 0, 0, 2, 0, 0, 1, 1])
    ranks = np.tile(np.arange(6), (8, 1))
    ranks[6] = [3, 2, 4, 0, 5, 1]
    row = collision_runs.causes([(flags, acts, None, greedy, advice, ranks)])
    assert row["first_random"] == row["first_greedy_advised"] == row["first_greedy_other"] == 1 / 3
    assert row["advice_rank"] == 2
    # greedy steps: all but step 0; advised at 1, 2, 3, 4, 5 of 1-7
    assert row["agree"] == 5 / 7


def test_asking_the_searcher_leaves_the_replay_as_it_was():
    model = ROOT / "attn_cli/data/models/attn_seed1.pt"
    plain, _ = collision_runs.replay(str(model), "navigation", "dynamic", 1, 3)
    asked, _ = collision_runs.replay(str(model), "navigation", "dynamic", 1, 3, why=True)
    for (f0, a0, _), (f1, a1, _, greedy, advice, ranks) in zip(plain, asked, strict=True):
        assert np.array_equal(f0, f1) and np.array_equal(a0, a1)
        assert len(greedy) == len(advice) == len(ranks) == len(a1)
        # greedy steps (no epsilon draw taken) act the network's best action
        assert np.mean(a1 == greedy) > 0.8
        assert all(sorted(r) == list(range(12)) for r in ranks)


def test_the_searcher_replayed_by_name_never_collides_and_edge_cost_keeps_it_off_the_margin():
    rows = {}
    for spec in ("search", "search:edge_cost=2"):
        eps, omegas = collision_runs.replay(spec, "navigation", "dynamic", 0, 5)
        rows[spec] = collision_runs.summarize(eps, omegas, long=5)
    assert rows["search"]["collisions"] == rows["search:edge_cost=2"]["collisions"] == 0
    assert rows["search:edge_cost=2"]["by_margin"] < 0.5 * rows["search"]["by_margin"]
