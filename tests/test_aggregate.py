"""Aggregation of an evaluation sweep: hand-computed statistics on a synthetic sweep folder,
the files written, failed/empty sweeps and the Markdown cell format."""

from __future__ import annotations

import json
import math
import statistics
from pathlib import Path

import matplotlib.image
import numpy as np
import pandas as pd
import pytest

from attn_cli.evaluation.aggregate import (
    aggregate,
    build_tables,
    ci95_halfwidth,
    collect,
    format_cell,
    summarize,
)
from attn_cli.evaluation.figures import belief_density, pick_level

# Student-t quantiles t_{0.975, dof}, from tables (not from the code under test).
T975 = {2: 4.302652729911275, 3: 3.182446305284263}
NAN = math.nan


def _rows(meta: dict, seed: int, j_bar, **cols) -> list[dict]:
    """Episode rows of one job; unspecified metrics get neutral defaults."""
    n = len(j_bar)
    rows = []
    for e in range(n):
        row = {
            **{
                k: meta[k]
                for k in (
                    "agent",
                    "task",
                    "map",
                    "num_targets",
                    "q",
                    "q_b",
                    "nu_max",
                    "episode_set",
                )
            },
            "seed": seed,
            "episode": e,
            "j": j_bar[e],
            "j_min": j_bar[e],
            "j_max": j_bar[e],
            "j_bar": j_bar[e],
            "j_bar_t0": j_bar[e],
            "sd_j_bar": NAN,
            "mean_std_nlogdetcov": 1.0,
            "eta": NAN,
            "losses": 0,
            "rediscoveries": 0,
            "discovered": True,
            "steps_to_discovery": 5.0,
            "collisions": 0,
            "return": 0.0,
            "observed_fraction": 0.5,
            "mean_target_distance": NAN,
            "decision_ms": 2.0,
        }
        row.update({k: v[e] for k, v in cols.items()})
        rows.append(row)
    return rows


def _job(
    root: Path,
    rel: str,
    rows: list[dict] | None,
    status: str = "ok",
    error: str | None = None,
    positions: np.ndarray | None = None,
    **meta,
) -> Path:
    folder = root / rel
    folder.mkdir(parents=True)
    summary = {"status": status, "episode_set": "paper", "episodes": 3, "wall_s": 1.0, **meta}
    if error is not None:
        summary["error"] = error
    (folder / "summary.json").write_text(json.dumps(summary))
    if rows is not None:
        pd.DataFrame(rows).to_csv(folder / "episodes.csv", index=False)
    if positions is not None:
        np.savez(folder / "positions.npz", belief=positions, target=positions)
    return folder


def _meta(
    agent: str,
    task: str = "in_sight",
    map_: str = "dynamic",
    n: int = 1,
    q: float = 0.2,
    nu: float = 3.0,
    seed: int = 0,
) -> dict:
    return {
        "agent": agent,
        "task": task,
        "map": map_,
        "num_targets": n,
        "q": q,
        "q_b": 0.001,
        "nu_max": nu,
        "seed": seed,
        "episode_set": "paper",
    }


# Agent A, in-sight, q = 0.2, nu_max = 3: two seeds x three episodes.
A_J = {0: [0.5, 0.6, 0.7], 1: [0.3, 0.8, 0.4]}
A_ETA = {0: [1.0, NAN, 0.5], 1: [0.0, 0.8, NAN]}
A_LOSSES = {0: [2, 0, 1], 1: [1, 1, 0]}
A_REDISC = {0: [1, 0, 1], 1: [0, 1, 0]}
A_DISC = {0: [True, False, True], 1: [True, True, False]}
A_COLL = {0: [0, 1, 0], 1: [2, 0, 0]}
B_J = {0: [0.9, 0.9, 0.9], 1: [0.7, 0.7, 0.7]}


def _positions(rng: np.random.Generator) -> np.ndarray:
    return rng.uniform(-1.0, 6.0, size=(3, 5, 1, 2)).astype(np.float32)


@pytest.fixture
def sweep(tmp_path: Path) -> Path:
    root = tmp_path / "sweep"
    rng = np.random.default_rng(0)
    for seed in (0, 1):
        m = _meta("A", seed=seed)
        _job(
            root,
            f"in_sight/A/q0.2_nu3/s{seed}",
            _rows(
                m,
                seed,
                A_J[seed],
                eta=A_ETA[seed],
                losses=A_LOSSES[seed],
                rediscoveries=A_REDISC[seed],
                discovered=A_DISC[seed],
                collisions=A_COLL[seed],
            ),
            positions=_positions(rng),
            **m,
        )
        m = _meta("B", seed=seed)
        _job(
            root,
            f"in_sight/B/q0.2_nu3/s{seed}",
            _rows(m, seed, B_J[seed]),
            positions=_positions(rng),
            **m,
        )
    m = _meta("A", q=0.5)
    _job(
        root, "in_sight/A/q0.5_nu3/s0", _rows(m, 0, [0.2, 0.4, 0.9]), positions=_positions(rng), **m
    )
    m = _meta("A", nu=1.0)
    _job(
        root, "in_sight/A/q0.2_nu1/s0", _rows(m, 0, [0.1, 0.2, 0.3]), positions=_positions(rng), **m
    )
    # A failed job: no episodes, must be reported and left out.
    _job(
        root,
        "in_sight/B/q0.5_nu3/s0",
        None,
        status="failed",
        error="CUDA out of memory",
        **_meta("B", q=0.5),
    )
    for task in ("navigation", "discovery"):
        for map_ in ("dynamic", "unseen"):
            for agent in ("A", "B"):
                m = _meta(agent, task=task, map_=map_)
                disc = [True, agent == "A", map_ == "dynamic"]
                _job(
                    root,
                    f"{task}/{map_}/{agent}",
                    _rows(m, 0, [0.0, 0.0, 0.0], discovered=disc),
                    **m,
                )
    m = _meta("A", task="two_target", n=2)
    _job(
        root,
        "two_target/A",
        _rows(
            m, 0, [0.4, 0.6, 0.5], sd_j_bar=[0.1, 0.3, 0.2], mean_target_distance=[3.0, 6.0, 9.0]
        ),
        **m,
    )
    # An earlier aggregation's folder is no job folder, whatever it holds.
    m = _meta("STALE")
    _job(root, "aggregate/old", _rows(m, 0, [1.0, 1.0, 1.0]), **m)
    return root


def _group(
    summary: pd.DataFrame, agent: str, task: str = "in_sight", q: float = 0.2, nu: float = 3.0
) -> pd.Series:
    rows = summary[
        (summary["agent"] == agent)
        & (summary["task"] == task)
        & np.isclose(summary["q"], q)
        & np.isclose(summary["nu_max"], nu)
    ]
    assert len(rows) == 1
    return rows.iloc[0]


def test_collect_skips_failed_and_aggregate_folders(sweep: Path) -> None:
    df, failed = collect(sweep)
    # In-sight: 2 agents x 2 seeds + 2 single-seed jobs; 8 navigation/discovery; 1 two-target.
    assert len(df) == 3 * (4 + 2 + 8 + 1)
    assert "STALE" not in set(df["agent"])
    assert len(failed) == 1
    assert failed[0]["error"] == "CUDA out of memory"
    assert Path(failed[0]["path"]) == sweep / "in_sight/B/q0.5_nu3/s0"
    # The failed configuration has no row at all.
    assert not ((df["agent"] == "B") & np.isclose(df["q"], 0.5)).any()


def test_summarize_matches_hand_computation(sweep: Path) -> None:
    summary = summarize(collect(sweep)[0])
    a = _group(summary, "A")
    assert a["n_seeds"] == 2 and a["n_episodes"] == 3 and a["n_rows"] == 6

    j_all = A_J[0] + A_J[1]
    assert a["j_bar_mean"] == pytest.approx(0.55)
    assert a["j_bar_std"] == pytest.approx(math.sqrt(0.175 / 5))  # sum of squares 0.175
    # Per-episode seed means 0.4, 0.7, 0.55: s = 0.15.
    assert a["j_bar_std"] == pytest.approx(statistics.stdev(j_all))
    assert a["j_bar_ci95"] == pytest.approx(T975[2] * 0.15 / math.sqrt(3))

    # eta: the two NaN episodes are left out of the mean/std; the per-episode means are
    # (1 + 0)/2, 0.8 (seed 1 only), 0.5 (seed 0 only), s = sqrt(0.03).
    assert a["eta_mean"] == pytest.approx(2.3 / 4)
    assert a["eta_std"] == pytest.approx(statistics.stdev([1.0, 0.5, 0.0, 0.8]))
    assert a["eta_ci95"] == pytest.approx(T975[2] * math.sqrt(0.03) / math.sqrt(3))
    assert a["eta_pooled"] == pytest.approx(3 / 5)

    assert a["discovered_mean"] == pytest.approx(4 / 6)
    assert a["collisions_mean"] == pytest.approx(3 / 6)
    assert a["collisions_std"] == pytest.approx(statistics.stdev([0, 1, 0, 2, 0, 0]))
    # Per-episode collisions 1, 0.5, 0: s = 0.5.
    assert a["collisions_ci95"] == pytest.approx(T975[2] * 0.5 / math.sqrt(3))
    # All-NaN metric (N = 1): NaN, not an error.
    assert math.isnan(a["sd_j_bar_mean"]) and math.isnan(a["sd_j_bar_ci95"])

    b = _group(summary, "B")
    assert b["j_bar_mean"] == pytest.approx(0.8)
    assert b["j_bar_std"] == pytest.approx(math.sqrt(6 * 0.01 / 5))
    assert b["j_bar_ci95"] == pytest.approx(0.0, abs=1e-12)  # every episode averages 0.8
    assert math.isnan(b["eta_mean"]) and math.isnan(b["eta_std"])
    assert math.isnan(b["eta_ci95"]) and math.isnan(b["eta_pooled"])  # no loss at all

    # One seed: the CI is over the three episodes themselves.
    one = _group(summary, "A", q=0.5)
    assert one["n_seeds"] == 1
    assert one["j_bar_ci95"] == pytest.approx(
        T975[2] * statistics.stdev([0.2, 0.4, 0.9]) / math.sqrt(3)
    )

    two = _group(summary, "A", task="two_target")
    assert two["sd_j_bar_mean"] == pytest.approx(0.2)
    assert two["mean_target_distance_mean"] == pytest.approx(6.0)
    assert two["mean_target_distance_std"] == pytest.approx(3.0)


def test_ci95_halfwidth() -> None:
    values = [1.0, 2.0, 3.0, 4.0, NAN]
    assert ci95_halfwidth(values) == pytest.approx(T975[3] * statistics.stdev([1, 2, 3, 4]) / 2.0)
    assert math.isnan(ci95_halfwidth([1.0, NAN]))
    assert math.isnan(ci95_halfwidth([]))


def test_format_cell() -> None:
    assert format_cell(0.6123, 0.0834, 0.0591) == "0.612 ± 0.083 (±0.059)"
    assert format_cell(0.6123, 0.0834, NAN) == "0.612 ± 0.083"
    assert format_cell(0.5, NAN, NAN) == "0.500"
    assert format_cell(NAN, NAN, NAN) == "n/a"


def test_aggregate_writes_tables_figures_and_readme(sweep: Path) -> None:
    result = aggregate(sweep)
    out = sweep / "aggregate"
    expected = [
        "all_episodes.csv",
        "summary.csv",
        "README.md",
        "index.html",
        *(
            f"{t}.{ext}"
            for t in ("in_sight_q", "in_sight_nu", "discovery", "two_target")
            for ext in ("csv", "md")
        ),
        *(
            f"{f}.png"
            for f in (
                "eval_qv",
                "rel_target_density",
                "eval_discovery",
                "multi_target_eval",
                "eval_multi_distance",
            )
        ),
    ]
    assert sorted(p.name for p in result["files"]) == sorted(expected)
    for name in expected:
        assert (out / name).stat().st_size > 0
    for name in expected:
        if name.endswith(".png"):
            img = matplotlib.image.imread(out / name)
            assert img.ndim == 3 and img.shape[0] > 100 and img.shape[1] > 100
            assert img[..., :3].std() > 0  # something was drawn

    readme = (out / "README.md").read_text()
    for name in expected:
        if name != "README.md":
            assert f"`{name}`" in readme
    for fig in (
        "eval_qv",
        "rel_target_density",
        "eval_discovery",
        "multi_target_eval",
        "eval_multi_distance",
    ):
        assert f"Fig. {fig}" in readme
    assert "CUDA out of memory" in readme and "in_sight/B/q0.5_nu3/s0" in readme
    assert len(result["failed"]) == 1

    # The stale folder under aggregate/ was not read.
    episodes = pd.read_csv(out / "all_episodes.csv")
    assert len(episodes) == 45 and "STALE" not in set(episodes["agent"])

    # in_sight_q: nu_max = 3 only (q 0.2 for A and B, q 0.5 for A); in_sight_nu: q = 0.2 only.
    q_tab = pd.read_csv(out / "in_sight_q.csv")
    assert sorted(zip(q_tab["q"], q_tab["agent"], strict=True)) == [
        (0.2, "A"),
        (0.2, "B"),
        (0.5, "A"),
    ]
    nu_tab = pd.read_csv(out / "in_sight_nu.csv")
    assert sorted(zip(nu_tab["nu_max"], nu_tab["agent"], strict=True)) == [
        (1.0, "A"),
        (3.0, "A"),
        (3.0, "B"),
    ]
    a = q_tab[(q_tab["agent"] == "A") & np.isclose(q_tab["q"], 0.2)].iloc[0]
    assert a["j_bar_mean"] == pytest.approx(0.55)
    assert a["eta_pooled"] == pytest.approx(0.6)

    md = result["tables"]["in_sight_q"]
    ci = T975[2] * 0.15 / math.sqrt(3)
    assert f"0.550 ± {math.sqrt(0.035):.3f} (±{ci:.3f})" in md  # "0.550 ± 0.187 (±0.373)"
    assert "mean ± std" in md and "95%" in md
    assert (out / "in_sight_q.md").read_text().count("0.550 ± 0.187 (±0.373)") == 1

    # Discovery: one row per task x agent, a column group per map.
    disc = pd.read_csv(out / "discovery.csv")
    assert len(disc) == 4
    row = disc[(disc["task"] == "navigation") & (disc["agent"] == "B")].iloc[0]
    # B: [True, False, True] on dynamic, [True, False, False] on unseen.
    assert row["dynamic_discovered_mean"] == pytest.approx(2 / 3)
    assert row["unseen_discovered_mean"] == pytest.approx(1 / 3)
    assert row["unseen_discovered_ci95"] == pytest.approx(
        T975[2] * statistics.stdev([1, 0, 0]) / math.sqrt(3)
    )
    assert "dynamic: discovery rate" in result["tables"]["discovery"]
    assert "unseen: discovery rate" in result["tables"]["discovery"]

    # Rerunning overwrites in place and still ignores its own output folder.
    again = aggregate(sweep)
    assert len(pd.read_csv(out / "all_episodes.csv")) == 45
    assert sorted(p.name for p in again["files"]) == sorted(expected)


def test_skipped_tables_and_figures_are_not_listed(tmp_path: Path) -> None:
    m = _meta("A", task="patrol")
    _job(tmp_path, "job", _rows(m, 0, [0.1, 0.3]), **m)
    result = aggregate(tmp_path, tmp_path / "out")
    names = sorted(p.name for p in result["files"])
    assert names == [
        "README.md",
        "all_episodes.csv",
        "index.html",
        "patrol.csv",
        "patrol.md",
        "summary.csv",
    ]
    readme = (tmp_path / "out" / "README.md").read_text()
    assert "eval_qv" not in readme and "in_sight_q" not in readme
    assert "0.200 ± 0.141" in result["tables"]["patrol"]


def test_empty_and_failed_only_sweeps(tmp_path: Path) -> None:
    empty = tmp_path / "empty"
    empty.mkdir()
    result = aggregate(empty)
    assert [p.name for p in result["files"]] == ["README.md", "index.html"]
    assert result["tables"] == {} and result["failed"] == []
    assert "No finished jobs" in (empty / "aggregate" / "README.md").read_text()

    bad = tmp_path / "bad"
    _job(bad, "j1", None, status="failed", error="boom: exploded", **_meta("A"))
    result = aggregate(bad)
    readme = (bad / "aggregate" / "README.md").read_text()
    assert "No finished jobs" in readme and "boom: exploded" in readme
    assert [p.name for p in result["files"]] == ["README.md", "index.html"]
    assert summarize(collect(bad)[0]).empty


def test_pick_level_falls_back_to_longest_curve() -> None:
    df = pd.DataFrame({"q": [0.1, 0.2, 0.5, 0.2, 0.3], "nu_max": [2.0, 2.0, 2.0, 1.0, 4.0]})
    assert pick_level(df, "nu_max", "q", 3.0) == 2.0  # three q values at nu_max = 2
    assert pick_level(df, "q", "nu_max", 0.2) == 0.2

    rows = []
    for q in (0.1, 0.2):
        m = _meta("A", q=q, nu=2.0)
        rows += _rows(m, 0, [0.5, 0.5])
    tables = build_tables(summarize(pd.DataFrame(rows)))
    csv, _, desc = tables["in_sight_q"]
    assert list(csv["q"]) == [0.1, 0.2] and "ν_max = 2" in desc


def test_belief_density_normalisation() -> None:
    # Two points in one bin, one outside the window: the window holds 2/3 of the mass.
    xy = np.array([[0.1, 0.1], [0.1, 0.1], [100.0, 0.0], [NAN, 0.0]])
    dens, xe, ye = belief_density(xy, bins=(10, 10))
    area = (xe[1] - xe[0]) * (ye[1] - ye[0])
    assert area == pytest.approx(1.0)  # 10 m x 10 m window in 10 x 10 bins
    assert dens.sum() * area == pytest.approx(2 / 3)
    ix = np.searchsorted(xe, 0.1) - 1
    iy = np.searchsorted(ye, 0.1) - 1
    assert dens[ix, iy] == pytest.approx(2 / 3)
    assert not belief_density(np.empty((0, 2)))[0].any()
