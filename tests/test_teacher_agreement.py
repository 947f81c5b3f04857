"""experiments/teacher_agreement.py: its columns by hand, and its replay drives the episodes
as `attn eval` does (the same targets found, whichever policy drives)."""

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from attn_cli.cli import main

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "experiments"))
spec = importlib.util.spec_from_file_location(
    "teacher_agreement", ROOT / "experiments/teacher_agreement.py"
)
teacher_agreement = importlib.util.module_from_spec(spec)
spec.loader.exec_module(teacher_agreement)
MODEL = ROOT / "attn_cli/data/models/attn_seed1.pt"


def test_the_columns_by_hand():
    omegas = np.array([-1.0, 0.0, 1.0])
    # episode 1: sighting at step 2 of 4; episode 2: never seen (all 3 steps before)
    greedy1, advice1 = np.array([0, 1, 2, 2]), np.array([0, 2, 2, 1])
    ranks1 = np.array([[0, 1, 2], [1, 0, 2], [2, 1, 0], [2, 1, 0]])
    greedy2, advice2 = np.array([1, 1, 0]), np.array([1, 2, 2])
    ranks2 = np.array([[1, 0, 2], [1, 0, 2], [0, 2, 1]])
    eps = [(greedy1, advice1, ranks1, 2, True), (greedy2, advice2, ranks2, 3, False)]
    row = teacher_agreement.summarize(eps, omegas)
    # before: (0,0) (1,2) | (1,1) (1,2) (0,2): agree 2 of 5; after: (2,2) (2,1): 1 of 2
    assert row["agree_before"] == 2 / 5 and row["agree_after"] == 1 / 2
    # turn signs before: (-,-) (0,+) | (0,0) (0,+) (-,+): 2 of 5
    assert row["turn_before"] == 2 / 5
    # the advice's rank before: 0, 2 | 0, 2, 1
    assert row["rank_before"] == pytest.approx(1.0)
    assert row["steps_before"] == 5 and row["discovered"] == 0.5


@pytest.mark.parametrize("driver", ["clone", "teacher"])
def test_replay_finds_the_targets_attn_eval_finds(tmp_path, driver):
    agent = ["agent=attn", f"checkpoint={MODEL}"] if driver == "clone" else ["agent=search"]
    out = tmp_path / "eval"
    args = ["eval", *agent, "task=discovery", "episode_set=large", "episodes=3", "seed=1"]
    assert main([*args, "progress=false", f"hydra.run.dir={out}"]) == 0
    found = pd.read_csv(out / "episodes.csv")["discovered"].tolist()
    eps, omegas = teacher_agreement.replay(
        str(MODEL), "search", "discovery", "dynamic", 1, 3, driver=driver
    )
    assert [e[4] for e in eps] == found and len(omegas) == 12
    for greedy, advice, ranks, first, seen in eps:
        assert len(greedy) == len(advice) == len(ranks) == 100
        assert 0 <= first <= 100 and (first < 100) <= seen
        # the greedy action is the network's best-ranked one
        assert np.all(ranks[np.arange(100), greedy] == 0)


def test_a_bad_driver_is_named():
    with pytest.raises(SystemExit, match="--driver='net'"):
        teacher_agreement.replay(str(MODEL), "search", "discovery", "dynamic", 0, 1, "net")
