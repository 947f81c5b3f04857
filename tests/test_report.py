"""`attn train aggregate`'s tables against hand-computed values."""

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from attn_cli.agents.report import (
    HELDOUT_SETS,
    compare_rules,
    legend_labels,
    log_steps_axis,
    steps_label,
    summarize_heldout,
    variant_of,
)


def per_run_table(rates: dict[tuple[str, int, str], list[float]], coll: float = 1.0):
    rows = []
    for (variant, seed, rule), r in rates.items():
        row = {"variant": variant, "seed": seed, "select": rule, "test_eps": 0.05}
        for (t, m), v in zip(HELDOUT_SETS[: len(r)], r, strict=True):
            row[f"{t}.{m}.discovered"] = v
            row[f"{t}.{m}.collisions"] = coll * seed
        rows.append(row)
    return pd.DataFrame(rows)


def test_variant_ignores_seed_and_bookkeeping_keys():
    ov = {"seed": "2", "n_jobs": "2", "resume": "auto", "frozen_fraction": "1", "agent": "ddqn"}
    assert variant_of(ov) == "agent=ddqn,frozen_fraction=1"
    assert variant_of({"seed": "0"}) == "default"


def test_log_step_axis_ticks_1_2_5_per_decade_in_k_and_m():
    from matplotlib.figure import Figure

    assert [steps_label(x) for x in (500, 2e5, 1e6, 2.5e6, 1e7)] == [
        "500",
        "200K",
        "1M",
        "2.5M",
        "10M",
    ]
    ax = Figure().add_subplot()
    ax.plot([2e5, 2e6], [0, 1])
    log_steps_axis(ax)
    lo, hi = ax.get_xlim()
    ticks = [t for t in ax.get_xticks() if lo <= t <= hi]
    assert ticks == pytest.approx([2e5, 5e5, 1e6, 2e6])
    labels = [ax.xaxis.get_major_formatter()(t, 0) for t in ticks]
    assert labels == ["200K", "500K", "1M", "2M"]
    assert ax.xaxis.get_minor_formatter()(3e5, 0) == ""  # no label on minor ticks


def test_legend_labels_keep_what_tells_variants_apart():
    # The sweep's shared overrides (a list value with a comma among them) leave the legend;
    # what differs stays; a variant with only the shared settings is the base.
    shared = "env.b2t_dist=[15,20],total_steps=200"
    a, b, c = f"{shared},frozen_fraction=0", f"{shared},frozen_fraction=1", shared
    assert legend_labels([a, b, c]) == {a: "frozen_fraction=0", b: "frozen_fraction=1", c: "base"}
    assert legend_labels([a]) == {a: "all runs"}
    long = legend_labels([a, f"{shared},agent.hiddens=[{','.join(['64'] * 20)}]"], width=20)
    assert sorted(long.values()) == ["agent.hiddens=[64,6…", "frozen_fraction=0"]


def test_heldout_summary_by_hand():
    rates = {
        ("v", 0, "best"): [0.5, 0.6, 0.3, 0.4],
        ("v", 1, "best"): [0.7, 0.8, 0.5, 0.6],
        ("v", 2, "best"): [0.6, 0.7, 0.4, 0.5],
    }
    s = summarize_heldout(per_run_table(rates)).iloc[0]
    nav = np.array([0.5, 0.7, 0.6])
    assert s["navigation.dynamic.discovered"] == pytest.approx(0.6)
    half = stats.t.ppf(0.975, 2) * nav.std(ddof=1) / np.sqrt(3)
    assert s["navigation.dynamic.discovered_ci95"] == pytest.approx(half)
    assert s["worst_seed_rate"] == pytest.approx(np.mean([0.5, 0.6, 0.3, 0.4]))
    assert s["mean_rate"] == pytest.approx(np.mean([v for r in rates.values() for v in r]))
    x = np.sort([v for r in rates.values() for v in r])
    assert s["iqm"] == pytest.approx(x[3:9].mean())  # 12 scores: drop 3 at each end
    assert s["iqm_lo"] <= s["iqm"] <= s["iqm_hi"]
    assert s["mean_collisions"] == pytest.approx(1.0)  # seeds 0, 1, 2 -> 0, 1, 2


def test_novel_sets_get_columns_but_stay_out_of_the_summary_statistics():
    four = {("v", s, "best"): [0.5 + 0.1 * s, 0.6, 0.3, 0.4] for s in range(3)}
    six = {k: [*v, 0.0, 0.1 * k[1]] for k, v in four.items()}
    a = summarize_heldout(per_run_table(four)).iloc[0]
    b = summarize_heldout(per_run_table(six)).iloc[0]
    for key in ("mean_rate", "iqm", "worst_seed_rate", "mean_collisions"):
        assert a[key] == pytest.approx(b[key])
    assert b["navigation.novel.discovered"] == 0.0
    assert b["discovery.novel.discovered"] == pytest.approx(0.1)  # seeds: 0, 0.1, 0.2
    assert "discovery.novel.discovered" not in a


def test_selection_rules_are_compared_on_the_same_runs():
    rates = {}
    for seed in range(3):
        rates[("v", seed, "best")] = [0.6] * 4
        rates[("v", seed, "last")] = [0.2 + 0.1 * seed] * 4
    r = compare_rules(per_run_table(rates)).set_index("select")
    assert r.loc["best", "mean_rate"] == pytest.approx(0.6)
    assert r.loc["last", "mean_rate"] == pytest.approx(0.3)
    assert r.loc["last", "minus_best"] == pytest.approx(-0.3)
    assert r.loc["last", "minus_best_lo"] >= -0.4 - 1e-12
    assert r.loc["last", "minus_best_hi"] <= -0.2 + 1e-12
