"""experiments/paired_sets.py: the paired differences by hand, and the pairing checks."""

import importlib.util
import math
from pathlib import Path

import pandas as pd
import pytest

ROOT = Path(__file__).resolve().parents[1]
spec = importlib.util.spec_from_file_location("paired_sets", ROOT / "experiments/paired_sets.py")
paired_sets = importlib.util.module_from_spec(spec)
spec.loader.exec_module(paired_sets)


def _write(path: Path, task: str, map_name: str, seed: int, discovered, collisions) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    n = len(discovered)
    pd.DataFrame(
        {
            "agent": "attn",
            "task": task,
            "map": map_name,
            "episode_set": "large",
            "seed": seed,
            "episode": range(n),
            "discovered": discovered,
            "collisions": collisions,
        }
    ).to_csv(path, index=False)


def test_paired_difference_by_hand(tmp_path, capsys):
    a, b = tmp_path / "a", tmp_path / "b"
    # two seeds of navigation on the training obstacles, one of discovery
    _write(a / "s0/ev/nav/episodes.csv", "navigation", "dynamic", 0, [True, True, False], [0, 2, 1])
    _write(
        b / "s0/ev/nav/episodes.csv", "navigation", "dynamic", 0, [True, False, False], [1, 0, 1]
    )
    _write(a / "s1/ev/nav/episodes.csv", "navigation", "dynamic", 1, [True, True], [3, 0])
    _write(b / "s1/ev/nav/episodes.csv", "navigation", "dynamic", 1, [False, True], [0, 0])
    _write(a / "s0/ev/disc/episodes.csv", "discovery", "unseen", 0, [True, False], [0, 0])
    _write(b / "s0/ev/disc/episodes.csv", "discovery", "unseen", 0, [False, False], [0, 0])
    # only under A: not paired, not counted
    _write(a / "s2/ev/nav/episodes.csv", "navigation", "dynamic", 2, [False], [9])
    assert paired_sets.main([str(a), str(b), "--out", str(tmp_path / "t.csv")]) == 0
    assert "navigation" in capsys.readouterr().out
    t = pd.read_csv(tmp_path / "t.csv").set_index(["task", "map", "metric"])
    nav = t.loc[("navigation", "dynamic", "discovered")]
    # differences over the 5 paired episodes: 0, 1, 0, 1, 0
    d = [0, 1, 0, 1, 0]
    mean = sum(d) / 5
    sd = math.sqrt(sum((x - mean) ** 2 for x in d) / 4)
    assert nav["n"] == 5 and nav["a"] == pytest.approx(4 / 5) and nav["b"] == pytest.approx(2 / 5)
    assert nav["diff"] == pytest.approx(0.4) and nav["se"] == pytest.approx(sd / math.sqrt(5))
    assert nav["z"] == pytest.approx(0.4 / (sd / math.sqrt(5)))
    coll = t.loc[("navigation", "dynamic", "collisions")]
    # differences: -1, 2, 0, 3, 0 -> mean 0.8
    assert coll["diff"] == pytest.approx(0.8) and coll["a"] == pytest.approx(6 / 5)
    disc = t.loc[("discovery", "unseen", "discovered")]
    assert disc["n"] == 2 and disc["diff"] == pytest.approx(0.5)
    # no difference at all: SE 0, z undefined (not infinite)
    assert math.isnan(t.loc[("discovery", "unseen", "collisions")]["z"])


def test_unpaired_episodes_are_refused(tmp_path, capsys):
    a, b = tmp_path / "a", tmp_path / "b"
    _write(a / "x/episodes.csv", "navigation", "dynamic", 0, [True, True], [0, 0])
    _write(b / "x/episodes.csv", "navigation", "dynamic", 1, [True, True], [0, 0])  # other seed
    assert paired_sets.main([str(a), str(b)]) == 2
    assert "do not hold the same episodes" in capsys.readouterr().err
    assert paired_sets.main([str(a), str(tmp_path / "nowhere")]) == 2
    assert "not a folder" in capsys.readouterr().err
    assert paired_sets.main([str(a), str(a), "--metrics", "j_bar"]) == 2
    assert "no column 'j_bar'" in capsys.readouterr().err
    (tmp_path / "c").mkdir()
    assert paired_sets.main([str(a), str(tmp_path / "c")]) == 2
    assert "no episodes.csv" in capsys.readouterr().err
