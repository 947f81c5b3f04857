"""Paper-style figures of an evaluation sweep (the figures of Jeong et al.'s evaluation section).

Every plot function takes the tables built by :mod:`attn_cli.evaluation.aggregate` (the
``summarize`` table or the per-episode table), writes one PNG atomically and returns its path,
or returns ``None`` and writes nothing when the table holds no data for that figure.

The figures are drawn on a private ``Figure`` + ``FigureCanvasAgg`` (the Agg backend) so that no
pyplot or global backend state is touched; nothing is registered with pyplot, so a figure is
freed as soon as the function returns.
"""

from __future__ import annotations

import math
from collections.abc import Hashable, Iterator, Sequence
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.ticker import NullFormatter

from attn_cli.evaluation.tasks import TASK_COLUMNS
from attn_cli.io import atomic_write

# The columns that identify one evaluated configuration (the summarize() grouping).
CONFIG_KEYS = (*TASK_COLUMNS, "agent")
DPI = 150
# Agent-frame window of the belief-density figure, metres (x forward, y to the left).
DENSITY_X = (-2.0, 8.0)
DENSITY_Y = (-5.0, 5.0)
DENSITY_BINS = (50, 50)
MARKERS = ("o", "^", "s", "D", "v", "P", "X", "*", "<", ">")
# The obstacle sets of the discovery figure, in panel order, and their panel titles.
MAP_TITLES = {"dynamic": "Training obstacles (dynamic)", "unseen": "Unseen obstacles (unseen)"}
SYMBOL = {"q": "q", "q_b": "q_b", "nu_max": "ν_max", "num_targets": "N", "map": "map"}


# --------------------------------------------------------------------------------- helpers


def level_mask(values: pd.Series, level: float) -> pd.Series:
    """Rows of ``values`` equal to ``level`` (float tolerant; a NaN level selects NaN rows)."""
    v = pd.to_numeric(values, errors="coerce").astype(float)
    if isinstance(level, float) and math.isnan(level):
        return v.isna()
    return pd.Series(np.isclose(v.to_numpy(), level, rtol=1e-9, atol=1e-12), index=values.index)


def pick_level(df: pd.DataFrame, fixed: str, varied: str, preferred: float) -> float:
    """The value of column ``fixed`` at which to draw a curve over column ``varied``.

    ``preferred`` when some row has it (the paper's reference point, e.g. ν_max = 3 or q = 0.2);
    otherwise the value with the most distinct ``varied`` values (ties: the one closest to
    ``preferred``), so a sweep that skipped the reference point still gets its longest curve.
    NaN when the column holds no number at all.
    """
    values = pd.to_numeric(df[fixed], errors="coerce").astype(float)
    finite = values[np.isfinite(values)]
    if finite.empty:
        return math.nan
    if np.isclose(finite.to_numpy(), preferred, rtol=1e-9, atol=1e-12).any():
        return float(preferred)
    counts = df.assign(_level=values).groupby("_level")[varied].nunique(dropna=False)
    best = max(counts.index, key=lambda v: (counts[v], -abs(v - preferred)))
    return float(best)


def select_task(df: pd.DataFrame, tasks: str | Sequence[str]) -> pd.DataFrame:
    """Rows of ``df`` whose ``task`` is one of ``tasks``."""
    tasks = [tasks] if isinstance(tasks, str) else list(tasks)
    if df.empty or "task" not in df.columns:
        return df.iloc[0:0]
    return df[df["task"].isin(tasks)]


def _fmt_value(v: object) -> str:
    if isinstance(v, float | np.floating):
        return f"{float(v):g}"
    return str(v)


def varying_keys(df: pd.DataFrame, exclude: Sequence[str]) -> list[str]:
    """The configuration columns (other than ``exclude``) that take more than one value."""
    return [
        k
        for k in CONFIG_KEYS
        if k not in exclude and k in df.columns and df[k].nunique(dropna=False) > 1
    ]


def context_label(row: pd.Series | dict, keys: Sequence[str]) -> str:
    """``"map=unseen, N=2"``-style label of the ``keys`` of one configuration."""
    return ", ".join(f"{SYMBOL.get(k, k)}={_fmt_value(row[k])}" for k in keys)


def _agent_colours(agents: Sequence[str]) -> dict[str, str]:
    return {a: f"C{i % 10}" for i, a in enumerate(sorted(agents))}


def _series(
    df: pd.DataFrame, x: str, exclude: Sequence[str] = ()
) -> Iterator[tuple[str, str, pd.DataFrame]]:
    """One curve per agent (and per value of any other varying configuration column), sorted by
    ``x``: yields (label, agent, rows)."""
    context = varying_keys(df, exclude=("agent", x, *exclude))
    keys = ["agent", *context]
    for _, rows in df.groupby(keys, dropna=False, sort=True):
        first = rows.iloc[0]
        label = str(first["agent"])
        if context:
            label += f" ({context_label(first, context)})"
        yield label, str(first["agent"]), rows.sort_values(x)


def _err(values: pd.Series) -> np.ndarray:
    # Matplotlib draws no bar for a NaN error but NaN (one seed, one episode) reads as "none".
    return np.nan_to_num(pd.to_numeric(values, errors="coerce").to_numpy(float), nan=0.0)


def _new_figure(width: float, height: float) -> Figure:
    # Constrained layout also makes room for a colour bar shared by a grid of panels.
    fig = Figure(figsize=(width, height), layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _save(fig: Figure, path: str | Path) -> Path:
    return atomic_write(path, lambda f: fig.savefig(f, format="png", dpi=DPI))


def _log_x_if_positive(ax: Axes, x: pd.Series) -> None:
    """Log x axis (q spans decades) with the swept values as plain tick labels."""
    x = pd.to_numeric(x, errors="coerce").dropna()
    if not x.empty and (x > 0).all() and x.nunique() > 1:
        ax.set_xscale("log")
        ticks = sorted(x.unique())
        ax.set_xticks(ticks, [f"{v:g}" for v in ticks])
        ax.xaxis.set_minor_formatter(NullFormatter())


# --------------------------------------------------------------------------------- figures


def plot_eval_qv(
    summary_df: pd.DataFrame,
    path: str | Path,
    task: str = "in_sight",
    nu_ref: float = 3.0,
    q_ref: float = 0.2,
) -> Path | None:
    """Paper Fig. "eval_qv": J̄ (solid) and η (dotted) of the in-sight task, left vs q at
    ν_max = ``nu_ref``, right vs ν_max at q = ``q_ref`` (see :func:`pick_level` when the
    reference value is absent). One colour per agent; error bars are the std over episodes."""
    df = select_task(summary_df, task)
    if df.empty:
        return None
    colours = _agent_colours(df["agent"].astype(str).unique())
    nu_level = pick_level(df, "nu_max", "q", nu_ref)
    q_level = pick_level(df, "q", "nu_max", q_ref)
    panels = (
        ("q", df[level_mask(df["nu_max"], nu_level)], f"ν_max = {nu_level:g}", "q"),
        ("nu_max", df[level_mask(df["q"], q_level)], f"q = {q_level:g}", "ν_max"),
    )
    fig = _new_figure(11.0, 4.3)
    axes = fig.subplots(1, 2)
    for ax, (x, rows, title, xlabel) in zip(axes, panels, strict=True):
        for label, agent, s in _series(rows, x, exclude=("nu_max", "q")):
            c = colours[agent]
            # J̄ solid with circles, η dotted with squares, as in the paper's figure.
            for m, ls, marker, name in (("j_bar", "-", "o", "J̄"), ("eta", ":", "s", "η")):
                if not np.isfinite(s[f"{m}_mean"].to_numpy(float)).any():
                    continue
                ax.errorbar(
                    s[x],
                    s[f"{m}_mean"],
                    yerr=_err(s[f"{m}_std"]),
                    color=c,
                    ls=ls,
                    marker=marker,
                    capsize=3,
                    label=f"{label}: {name}",
                )
        if x == "q":
            _log_x_if_positive(ax, rows[x])
        ax.set_xlabel(xlabel)
        ax.set_ylabel("J̄ (solid), η (dotted)")
        ax.set_title(f"In-sight, {title}")
        ax.grid(alpha=0.3)
        if ax.has_data():
            ax.legend(fontsize=7)
    return _save(fig, path)


def plot_eval_discovery(
    summary_df: pd.DataFrame,
    path: str | Path,
    tasks: Sequence[str] = ("navigation", "discovery"),
) -> Path | None:
    """Paper Fig. "eval_discovery": one panel per obstacle set (training "dynamic", "unseen",
    then any other map), grouped bars of the discovery rate per task and agent with 95% CI error
    bars; each bar is labelled with the agent's mean collisions per episode."""
    df = select_task(summary_df, tasks)
    if df.empty:
        return None
    maps = [m for m in MAP_TITLES if m in set(df["map"])]
    maps += sorted(set(df["map"].astype(str)) - set(maps))
    agents = sorted(df["agent"].astype(str).unique())
    colours = _agent_colours(agents)
    context = varying_keys(df, exclude=("task", "map", "agent"))
    task_order = {t: i for i, t in enumerate(tasks)}
    fig = _new_figure(max(5.5 * len(maps), 6.0), 4.3)
    axes = np.atleast_1d(fig.subplots(1, len(maps)))
    width = 0.8 / len(agents)
    for ax, m in zip(axes, maps, strict=True):
        rows = df[df["map"].astype(str) == m]
        cats = rows.drop_duplicates(["task", *context])
        cats = cats.sort_values(
            ["task", *context], key=lambda c: c.map(task_order) if c.name == "task" else c
        )
        cat_keys = [tuple(r[k] for k in ["task", *context]) for _, r in cats.iterrows()]
        labels = [
            str(r["task"]) + (f"\n{context_label(r, context)}" if context else "")
            for _, r in cats.iterrows()
        ]
        for i, agent in enumerate(agents):
            a_rows = rows[rows["agent"].astype(str) == agent]
            heights, errs, colls = [], [], []
            for key in cat_keys:
                hit = a_rows
                for k, v in zip(["task", *context], key, strict=True):
                    hit = hit[(hit[k] == v) | (hit[k].isna() & pd.isna(v))]
                heights.append(hit["discovered_mean"].iloc[0] if len(hit) else np.nan)
                errs.append(hit["discovered_ci95"].iloc[0] if len(hit) else np.nan)
                colls.append(hit["collisions_mean"].iloc[0] if len(hit) else np.nan)
            xs = np.arange(len(cat_keys)) + (i - (len(agents) - 1) / 2) * width
            h = np.nan_to_num(np.asarray(heights, float))
            e = _err(pd.Series(errs))
            # A rate lies in [0, 1]: the t-interval is clipped there (few episodes make it wide).
            yerr = np.vstack([np.minimum(e, h), np.minimum(e, np.maximum(1.0 - h, 0.0))])
            bars = ax.bar(xs, h, width, yerr=yerr, capsize=3, color=colours[agent], label=agent)
            ax.bar_label(
                bars,
                labels=["" if math.isnan(c) else f"coll. {c:.2g}" for c in colls],
                fontsize=6,
                padding=2,
            )
        ax.set_xticks(np.arange(len(cat_keys)), labels)
        ax.set_ylim(0.0, 1.15)
        ax.set_ylabel("discovery rate")
        ax.set_title(MAP_TITLES.get(m, f"map: {m}"))
        ax.grid(axis="y", alpha=0.3)
        ax.legend(fontsize=7, loc="lower right")
    return _save(fig, path)


def plot_multi_target_eval(
    summary_df: pd.DataFrame, path: str | Path, task: str = "two_target"
) -> Path | None:
    """Paper Fig. "multi_target_eval": two-target J̄ (left) and SD of the per-target J̄ (right)
    vs q, one colour per agent, error bars = std over episodes."""
    df = select_task(summary_df, task)
    if df.empty:
        return None
    colours = _agent_colours(df["agent"].astype(str).unique())
    fig = _new_figure(11.0, 4.3)
    axes = fig.subplots(1, 2)
    for ax, metric, ylabel in zip(
        axes, ("j_bar", "sd_j_bar"), ("J̄", "SD of per-target J̄"), strict=True
    ):
        for label, agent, s in _series(df, "q"):
            ax.errorbar(
                s["q"],
                s[f"{metric}_mean"],
                yerr=_err(s[f"{metric}_std"]),
                color=colours[agent],
                marker="o",
                capsize=3,
                label=label,
            )
        _log_x_if_positive(ax, df["q"])
        ax.set_xlabel("q")
        ax.set_ylabel(ylabel)
        ax.set_title(f"Two targets: {ylabel}")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    return _save(fig, path)


def plot_eval_multi_distance(episodes_df: pd.DataFrame, path: str | Path) -> Path | None:
    """Paper Fig. "eval_multi_distance": per-episode J̄ vs the mean distance between the
    targets, one marker (and colour) per agent. Episodes without a distance (N = 1) are left
    out; None when none is left."""
    if episodes_df.empty or "mean_target_distance" not in episodes_df.columns:
        return None
    d = pd.to_numeric(episodes_df["mean_target_distance"], errors="coerce")
    j = pd.to_numeric(episodes_df["j_bar"], errors="coerce")
    keep = np.isfinite(d) & np.isfinite(j)
    if not keep.any():
        return None
    df = pd.DataFrame({"agent": episodes_df["agent"].astype(str), "d": d, "j": j})[keep]
    agents = sorted(df["agent"].unique())
    colours = _agent_colours(agents)
    fig = _new_figure(6.5, 4.8)
    ax = fig.subplots()
    for i, agent in enumerate(agents):
        rows = df[df["agent"] == agent]
        ax.scatter(
            rows["d"],
            rows["j"],
            marker=MARKERS[i % len(MARKERS)],
            s=18,
            alpha=0.6,
            color=colours[agent],
            label=agent,
        )
    ax.set_xlabel("mean distance between targets (m)")
    ax.set_ylabel("J̄ (per episode)")
    ax.set_title("Two targets: J̄ vs target separation")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return _save(fig, path)


def belief_density(
    xy: np.ndarray,
    bins: tuple[int, int] = DENSITY_BINS,
    x_range: tuple[float, float] = DENSITY_X,
    y_range: tuple[float, float] = DENSITY_Y,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """2D histogram of agent-frame positions ``xy`` (M, 2) as a density per m², indexed
    [x bin, y bin], with its x and y bin edges.

    Normalised by *all* finite points, so the mass outside the window is missing from the
    integral rather than spread over it (a belief often far away reads as a faint window).
    Non-finite rows are dropped; no points gives zeros.
    """
    xy = np.asarray(xy, dtype=float).reshape(-1, 2)
    xy = xy[np.isfinite(xy).all(axis=1)]
    counts, xe, ye = np.histogram2d(xy[:, 0], xy[:, 1], bins=bins, range=[x_range, y_range])
    if len(xy) == 0:
        return counts, xe, ye
    area = (xe[1] - xe[0]) * (ye[1] - ye[0])
    return counts / (len(xy) * area), xe, ye


def plot_rel_target_density(
    positions: Sequence[tuple[Hashable | tuple[str, str], np.ndarray]],
    path: str | Path,
) -> Path | None:
    """Paper Fig. "rel_target_density": density of belief positions in the agent frame.

    ``positions`` is a list of (label, belief_xy (M, 2)). A label ``(row, column)`` places the
    panel in a grid (the aggregate uses row = agent, column = "(q, ν_max)" configuration) with
    rows and columns in order of first appearance; a plain label is a row of its own. All
    panels share one colour scale; the agent is the red triangle at the origin, heading +x.
    """
    if not positions:
        return None
    cells: dict[tuple[str, str], np.ndarray] = {}
    rows: list[str] = []
    cols: list[str] = []
    for label, xy in positions:
        r, c = label if isinstance(label, tuple) and len(label) == 2 else (label, "")
        r, c = str(r), str(c)
        if r not in rows:
            rows.append(r)
        if c not in cols:
            cols.append(c)
        arr = np.asarray(xy, dtype=float).reshape(-1, 2)
        cells[(r, c)] = np.concatenate([cells[(r, c)], arr]) if (r, c) in cells else arr
    dens = {k: belief_density(v)[0] for k, v in cells.items()}
    # The 99th percentile of the nonzero cells: a robot that stops pins its belief to one
    # cell, and that spike would otherwise wash out every other panel.
    nonzero = np.concatenate([d[d > 0].ravel() for d in dens.values()] + [np.zeros(1)])
    vmax = float(np.percentile(nonzero, 99))
    vmax = vmax if vmax > 0 else 1.0
    fig = _new_figure(2.6 * len(cols) + 1.2, 2.5 * len(rows) + 0.4)
    axes = np.atleast_2d(fig.subplots(len(rows), len(cols), squeeze=False))
    image = None
    extent = (*DENSITY_X, *DENSITY_Y)
    for i, r in enumerate(rows):
        for j, c in enumerate(cols):
            ax = axes[i, j]
            if (r, c) in dens:
                image = ax.imshow(
                    dens[(r, c)].T,
                    origin="lower",
                    extent=extent,
                    vmin=0.0,
                    vmax=vmax,
                    cmap="viridis",
                    aspect="equal",
                    interpolation="nearest",
                )
            else:
                ax.text(0.5, 0.5, "no data", ha="center", va="center", transform=ax.transAxes)
            ax.axhline(0.0, color="red", ls=":", lw=0.8)
            ax.axvline(0.0, color="red", ls=":", lw=0.8)
            ax.plot([0.0], [0.0], marker=">", color="red", markersize=7, ls="none")
            ax.set_xlim(*DENSITY_X)
            ax.set_ylim(*DENSITY_Y)
            ax.tick_params(labelsize=7)
            if i == 0 and c:
                ax.set_title(c, fontsize=8)
            if j == 0:
                ax.set_ylabel(f"{r}\ny (m)", fontsize=8)
            if i == len(rows) - 1:
                ax.set_xlabel("x (m)", fontsize=8)
    if image is not None:
        fig.colorbar(image, ax=axes.ravel().tolist(), shrink=0.8, label="belief density (1/m²)")
    return _save(fig, path)
