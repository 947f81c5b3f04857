"""Aggregation of an evaluation sweep into tables and the paper's evaluation figures.

A sweep folder holds job folders at any depth, each with a ``summary.json`` and, for a finished
(``"status": "ok"``) job, an ``episodes.csv`` (one row per episode) and a ``positions.npz``.
:func:`collect` gathers them, :func:`summarize` reduces the episodes to one row per evaluated
configuration and :func:`aggregate` writes the tables, figures and an index ``README.md``.

Statistics. ``<m>_mean`` / ``<m>_std`` are over all episode × seed rows (NaN values left out);
``<m>_ci95`` is the half-width of the 95% t-interval of the mean over *episodes*: every seed
runs the same fixed episode set, so the seeds of one episode are not independent draws and the
episode (averaged across seeds) is the sampling unit.
"""

from __future__ import annotations

import io
import json
import math
import re
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from tabulate import tabulate

from attn_cli.evaluation import episode_figures, figures, report_html
from attn_cli.evaluation.blocks import fixed_level
from attn_cli.evaluation.figures import CONFIG_KEYS, level_mask, pick_level, varying_keys
from attn_cli.evaluation.metrics import mean_ci95
from attn_cli.evaluation.tasks import TASK_COLUMNS
from attn_cli.io import atomic_write_text

GROUP_KEYS = list(CONFIG_KEYS)
METRICS = (
    "j_bar",
    "eta",
    "discovered",
    "collisions",
    "steps_to_discovery",
    "sd_j_bar",
    "mean_std_nlogdetcov",
    "mean_target_distance",
    "decision_ms",
)
STATS = ("mean", "std", "ci95")
# Columns copied from summary.json when a job's episodes.csv lacks them.
_JOB_COLUMNS = ("agent", *TASK_COLUMNS, "seed", "episode_set")
# The levels of the paper's in-sight curves (Fig. 5), as its blocks fix them: the q curve at
# nu_max = 3, the nu_max curve at q = 0.2.
NU_REF = fixed_level("in_sight_q", "nu_max")
Q_REF = fixed_level("in_sight_nu", "q")
DISCOVERY_TASKS = ("navigation", "discovery")
KNOWN_TASKS = ("in_sight", *DISCOVERY_TASKS, "two_target")
LABELS = {
    "j_bar": "J̄",
    "eta": "η",
    "discovered": "discovery rate",
    "collisions": "collisions",
    "steps_to_discovery": "steps to discovery",
    "sd_j_bar": "SD(J̄)",
    # The reference code's "SD": mean over steps of -(std over targets of log det Σ_post).
    "mean_std_nlogdetcov": "ref. SD (-std log det)",
    "mean_target_distance": "target distance (m)",
    "decision_ms": "decision (ms)",
    "eta_pooled": "η pooled",
    "n": "seeds × episodes",
}
CAPTION = (
    "Cells: mean ± std over all episode × seed rows (±half-width of the 95% t confidence "
    "interval of the mean over episodes, each episode averaged across seeds); NaN values "
    "(e.g. η of a never-observed target) left out; n/a: no data. "
    "η pooled = Σ rediscoveries / Σ losses."
)
FIGURE_FILES = {
    "eval_qv": "eval_qv.png",
    "rel_target_density": "rel_target_density.png",
    "eval_discovery": "eval_discovery.png",
    "multi_target_eval": "multi_target_eval.png",
    "eval_multi_distance": "eval_multi_distance.png",
    "recovery": "recovery.png",  # from the jobs' traces (attn_cli.evaluation.episode_figures)
    "visit_freq_map": "visit_freq_map.png",
}
_RESERVED_STEMS = {
    "all_episodes",
    "summary",
    "README",
    "in_sight_q",
    "in_sight_nu",
    "discovery",
    "two_target",
    *(Path(f).stem for f in FIGURE_FILES.values()),
}


# ------------------------------------------------------------------------------ statistics


def ci95_halfwidth(values: Sequence[float] | np.ndarray | pd.Series) -> float:
    """Half-width t_{0.975, n−1} · s / √n of the 95% confidence interval of the mean of the
    finite ``values`` (s: sample std, ddof = 1); NaN with fewer than two finite values."""
    return mean_ci95(np.asarray(values, dtype=float).ravel())[1]


def _as_float(s: pd.Series) -> pd.Series:
    """Numbers as float; booleans (also read back from CSV text) as 0/1; anything else NaN."""
    if pd.api.types.is_bool_dtype(s) or pd.api.types.is_numeric_dtype(s):
        return s.astype(float)
    text = s.astype(str).str.strip().str.lower()
    as_bool = text.map({"true": 1.0, "false": 0.0})
    return as_bool.fillna(pd.to_numeric(s, errors="coerce")).astype(float)


def _summary_columns() -> list[str]:
    return [
        *GROUP_KEYS,
        "n_seeds",
        "n_episodes",
        "n_rows",
        *(f"{m}_{s}" for m in METRICS for s in STATS),
        "eta_pooled",
    ]


def summarize(df: pd.DataFrame) -> pd.DataFrame:
    """One row per (task, map, num_targets, q, q_b, nu_max, agent) of the episode table ``df``.

    Columns: the keys; ``n_seeds``; ``n_episodes`` (distinct episodes, an episode being an
    (episode_set, episode) index); ``n_rows``; for each of :data:`METRICS` ``<m>_mean``,
    ``<m>_std`` (over all rows, ddof = 1, NaN left out) and ``<m>_ci95`` (see
    :func:`ci95_halfwidth`, over the per-episode means across seeds); ``discovered`` is a rate;
    ``eta_pooled`` = Σ rediscoveries / Σ losses (NaN when there was no loss).
    """
    columns = _summary_columns()
    if df.empty:
        return pd.DataFrame(columns=columns)
    work = df.copy()
    for k in GROUP_KEYS:
        if k not in work.columns:
            work[k] = np.nan
    episode_set = work["episode_set"].astype(str) if "episode_set" in work else ""
    # The same index in two episode sets is two different episodes.
    work["_episode"] = episode_set + "#" + work["episode"].astype(str)
    records: list[dict[str, Any]] = []
    for key, g in work.groupby(GROUP_KEYS, dropna=False, sort=True):
        rec: dict[str, Any] = dict(zip(GROUP_KEYS, key, strict=True))
        rec["n_seeds"] = int(g["seed"].nunique()) if "seed" in g else 1
        rec["n_episodes"] = int(g["_episode"].nunique())
        rec["n_rows"] = len(g)
        for m in METRICS:
            v = _as_float(g[m]) if m in g else pd.Series(np.nan, index=g.index)
            # pandas' skipna reductions return NaN for empty/all-NaN input without a warning.
            rec[f"{m}_mean"] = float(v.mean())
            rec[f"{m}_std"] = float(v.std(ddof=1))
            rec[f"{m}_ci95"] = ci95_halfwidth(v.groupby(g["_episode"]).mean())
        losses = float(_as_float(g["losses"]).sum()) if "losses" in g else 0.0
        redisc = float(_as_float(g["rediscoveries"]).sum()) if "rediscoveries" in g else 0.0
        rec["eta_pooled"] = redisc / losses if losses > 0 else math.nan
        records.append(rec)
    return pd.DataFrame(records, columns=columns)


# ------------------------------------------------------------------------------ collection


def _job_summaries(sweep_dir: Path) -> list[tuple[Path, dict[str, Any]]]:
    """(job folder, summary) of every summary.json below ``sweep_dir``, not inside a folder
    named ``aggregate`` (the output of an earlier aggregation)."""
    if not sweep_dir.is_dir():
        return []
    jobs = []
    for p in sorted(sweep_dir.rglob("summary.json")):
        if "aggregate" in p.relative_to(sweep_dir).parts[:-1]:
            continue
        try:
            summary = json.loads(p.read_text(encoding="utf-8"))
        except (OSError, ValueError) as e:
            summary = {"status": "failed", "error": f"unreadable summary.json: {e}"}
        if not isinstance(summary, dict):
            summary = {"status": "failed", "error": "summary.json is not a JSON object"}
        jobs.append((p.parent, summary))
    return jobs


def _read_job(folder: Path, summary: dict[str, Any]) -> pd.DataFrame:
    ep = pd.read_csv(folder / "episodes.csv")
    for k in _JOB_COLUMNS:
        if k not in ep.columns and k in summary:
            ep[k] = summary[k]
    return ep


def _collect_jobs(
    sweep_dir: Path,
) -> tuple[pd.DataFrame, list[dict[str, Any]], list[tuple[Path, dict[str, Any]]]]:
    frames, failed, ok = [], [], []
    for folder, summary in _job_summaries(sweep_dir):
        if summary.get("status") != "ok":
            error = summary.get("error", f"status {summary.get('status')!r}")
            failed.append({**summary, "error": error, "path": str(folder)})
            continue
        try:
            ep = _read_job(folder, summary)
        except (OSError, pd.errors.ParserError, pd.errors.EmptyDataError) as e:
            failed.append(
                {
                    **summary,
                    "status": "failed",
                    "path": str(folder),
                    "error": f"episodes.csv unreadable: {e}",
                }
            )
            continue
        ok.append((folder, summary))
        if len(ep):
            frames.append(ep)
    df = pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()
    return df, failed, ok


def collect(sweep_dir: str | Path) -> tuple[pd.DataFrame, list[dict[str, Any]]]:
    """All episode rows of the finished jobs below ``sweep_dir`` and the summaries of the jobs
    that failed (each with its folder under ``"path"`` and an ``"error"``). A job whose
    ``episodes.csv`` cannot be read counts as failed. Folders named ``aggregate`` are skipped."""
    df, failed, _ = _collect_jobs(Path(sweep_dir))
    return df, failed


# ------------------------------------------------------------------------------ tables


def format_cell(mean: float, std: float, ci: float, digits: int = 3) -> str:
    """``"0.612 ± 0.083 (±0.059)"``: mean ± std (95% CI half-width); the parts that are NaN are
    left out, and a NaN mean reads ``"n/a"``."""
    if mean is None or not np.isfinite(mean):
        return "n/a"
    cell = f"{mean:.{digits}f}"
    if std is not None and np.isfinite(std):
        cell += f" ± {std:.{digits}f}"
    if ci is not None and np.isfinite(ci):
        cell += f" (±{ci:.{digits}f})"
    return cell


def _fmt_key(v: Any) -> str:
    if isinstance(v, float | np.floating):
        return "n/a" if math.isnan(v) else f"{float(v):g}"
    return str(v)


def _fmt_plain(v: Any, digits: int = 3) -> str:
    return f"{v:.{digits}f}" if v is not None and np.isfinite(v) else "n/a"


def _key_columns(rows: pd.DataFrame, lead: Sequence[str], drop: Sequence[str] = ()) -> list[str]:
    """The lead columns, after the configuration columns that vary within ``rows``."""
    return [*varying_keys(rows, exclude=(*lead, *drop)), *lead]


def _table(
    rows: pd.DataFrame, lead: Sequence[str], metrics: Sequence[str], pooled: bool
) -> tuple[pd.DataFrame, str]:
    """(CSV frame, Markdown) of summary ``rows``: one row per configuration, key columns, then
    a mean ± std (CI) cell per metric."""
    keys = _key_columns(rows, lead)
    rows = rows.sort_values(keys, na_position="last")
    numeric = ["n_seeds", "n_episodes", *(f"{m}_{s}" for m in metrics for s in STATS)]
    csv = rows[[*keys, *numeric, *(["eta_pooled"] if pooled else [])]].reset_index(drop=True)
    headers = [
        *keys,
        *(LABELS[m] for m in metrics),
        *([LABELS["eta_pooled"]] if pooled else []),
        LABELS["n"],
    ]
    body = []
    for _, r in rows.iterrows():
        line = [_fmt_key(r[k]) for k in keys]
        line += [format_cell(r[f"{m}_mean"], r[f"{m}_std"], r[f"{m}_ci95"]) for m in metrics]
        if pooled:
            line.append(_fmt_plain(r["eta_pooled"]))
        line.append(f"{int(r['n_seeds'])} × {int(r['n_episodes'])}")
        body.append(line)
    return csv, _markdown(headers, body)


def _markdown(headers: Sequence[str], body: Sequence[Sequence[str]]) -> str:
    # disable_numparse keeps the preformatted cells (and key values) exactly as written.
    table = tabulate(body, headers=list(headers), tablefmt="github", disable_numparse=True)
    return f"{table}\n\n{CAPTION}\n"


def _discovery_table(rows: pd.DataFrame) -> tuple[pd.DataFrame, str]:
    """Navigation/discovery table: one row per task × agent (× varying config), one column
    group per obstacle set."""
    metrics = ("discovered", "steps_to_discovery", "collisions")
    maps = [m for m in figures.MAP_TITLES if m in set(rows["map"])]
    maps += sorted(set(rows["map"].astype(str)) - set(maps))
    task_rank = {t: i for i, t in enumerate(DISCOVERY_TASKS)}
    keys = _key_columns(rows, ("task", "agent"), drop=("map",))
    keys = ["task", *[k for k in keys if k != "task"]]
    by_row: dict[tuple[str, ...], dict[str, pd.Series]] = {}
    order: dict[tuple[str, ...], tuple] = {}
    for _, r in rows.iterrows():
        rk = tuple(_fmt_key(r[k]) for k in keys)
        by_row.setdefault(rk, {})[str(r["map"])] = r
        order[rk] = (task_rank.get(r["task"], len(task_rank)), *rk)
    csv_rows, body = [], []
    for rk in sorted(by_row, key=order.__getitem__):
        cells = by_row[rk]
        first = next(iter(cells.values()))
        csv_row: dict[str, Any] = {k: first[k] for k in keys}
        line = list(rk)
        for m in maps:
            r = cells.get(m)
            for name in ("n_seeds", "n_episodes"):
                csv_row[f"{m}_{name}"] = r[name] if r is not None else np.nan
            for metric in metrics:
                for s in STATS:
                    csv_row[f"{m}_{metric}_{s}"] = r[f"{metric}_{s}"] if r is not None else np.nan
                line.append(
                    "n/a"
                    if r is None
                    else format_cell(r[f"{metric}_mean"], r[f"{metric}_std"], r[f"{metric}_ci95"])
                )
        csv_rows.append(csv_row)
        body.append(line)
    headers = [*keys, *(f"{m}: {LABELS[metric]}" for m in maps for metric in metrics)]
    return pd.DataFrame(csv_rows), _markdown(headers, body)


def _in_sight_lines(summary: pd.DataFrame) -> tuple[pd.DataFrame, pd.DataFrame, float, float]:
    """The in-sight rows of the q curve (at ν_max = 3, or the ν_max with most q values) and of
    the ν_max curve (at q = 0.2, likewise), with the two levels."""
    rows = summary[summary["task"] == "in_sight"]
    if rows.empty:
        return rows, rows, math.nan, math.nan
    nu_level = pick_level(rows, "nu_max", "q", NU_REF)
    q_level = pick_level(rows, "q", "nu_max", Q_REF)
    return (
        rows[level_mask(rows["nu_max"], nu_level)],
        rows[level_mask(rows["q"], q_level)],
        nu_level,
        q_level,
    )


def _task_stem(task: str) -> str:
    stem = re.sub(r"[^A-Za-z0-9_.-]", "_", str(task)) or "task"
    return f"task_{stem}" if stem in _RESERVED_STEMS else stem


def build_tables(summary: pd.DataFrame) -> dict[str, tuple[pd.DataFrame, str, str]]:
    """The per-task tables of a ``summarize`` table: {file stem: (CSV frame, Markdown,
    description)}; a table without data is left out."""
    tables: dict[str, tuple[pd.DataFrame, str, str]] = {}
    if summary.empty:
        return tables
    q_rows, nu_rows, nu_level, q_level = _in_sight_lines(summary)
    in_sight = ("j_bar", "eta", "discovered", "collisions", "decision_ms")
    if not q_rows.empty:
        tables["in_sight_q"] = (
            *_table(q_rows, ("q", "agent"), in_sight, pooled=True),
            f"In-sight J̄ and η vs q at ν_max = {nu_level:g} (paper Fig. eval_qv, left panel)",
        )
    if not nu_rows.empty:
        tables["in_sight_nu"] = (
            *_table(nu_rows, ("nu_max", "agent"), in_sight, pooled=True),
            f"In-sight J̄ and η vs ν_max at q = {q_level:g} (paper Fig. eval_qv, right panel)",
        )
    disc = summary[summary["task"].isin(DISCOVERY_TASKS)]
    if not disc.empty:
        tables["discovery"] = (
            *_discovery_table(disc),
            "Navigation and discovery rates, steps to discovery and "
            "collisions per obstacle set (paper Fig. eval_discovery)",
        )
    two = summary[summary["task"] == "two_target"]
    if not two.empty:
        metrics = (
            "j_bar",
            "sd_j_bar",
            "mean_std_nlogdetcov",
            "mean_target_distance",
            "eta",
            "discovered",
            "collisions",
        )
        tables["two_target"] = (
            *_table(two, ("q", "agent"), metrics, pooled=True),
            "Two-target J̄ and SD of the per-target J̄ (paper Fig. multi_target_eval)",
        )
    others = sorted(set(summary["task"].astype(str)) - set(KNOWN_TASKS))
    for task in others:
        rows = summary[summary["task"].astype(str) == task]
        metrics = (
            "j_bar",
            "eta",
            "discovered",
            "steps_to_discovery",
            "collisions",
            "sd_j_bar",
            "decision_ms",
        )
        tables[_task_stem(task)] = (
            *_table(rows, ("agent",), metrics, pooled=True),
            f"Task {task!r} (no paper counterpart)",
        )
    return tables


# ------------------------------------------------------------------------------ figures


def _norm_key(v: Any) -> Any:
    """Configuration values comparable between summary.json and the CSV read back."""
    if isinstance(v, bool | str) or v is None:
        return str(v)
    try:
        f = float(v)
    except (TypeError, ValueError):
        return str(v)
    return "nan" if math.isnan(f) else round(f, 9)


def _density_inputs(
    summary: pd.DataFrame, ok_jobs: Sequence[tuple[Path, dict[str, Any]]]
) -> tuple[list[tuple[tuple[str, str], np.ndarray]], int]:
    """Belief positions of the in-sight configurations on the two eval_qv curves, pooled over
    seeds, episodes, steps and targets: ([((agent, config label), xy)], unreadable files)."""
    q_rows, nu_rows, _, _ = _in_sight_lines(summary)
    selected = pd.concat([q_rows, nu_rows]).drop_duplicates(GROUP_KEYS)
    if selected.empty:
        return [], 0
    context = varying_keys(selected, exclude=("agent", "q", "nu_max"))
    wanted: dict[tuple, tuple[tuple, str, str]] = {}
    for _, r in selected.iterrows():
        col = f"q={_fmt_key(r['q'])}, ν_max={_fmt_key(r['nu_max'])}"
        if context:
            col += "\n" + figures.context_label(r, context)
        # Columns ordered by context, then q, then ν_max.
        sort = (*(_fmt_key(r[k]) for k in context), _norm_key(r["q"]), _norm_key(r["nu_max"]))
        wanted[tuple(_norm_key(r[k]) for k in GROUP_KEYS)] = (sort, str(r["agent"]), col)
    pooled: dict[tuple[str, str], list[np.ndarray]] = {}
    sort_of: dict[tuple[str, str], tuple] = {}
    bad = 0
    for folder, s in ok_jobs:
        hit = wanted.get(tuple(_norm_key(s.get(k)) for k in GROUP_KEYS))
        if hit is None:
            continue
        sort, agent, col = hit
        try:
            with np.load(folder / "positions.npz", allow_pickle=False) as npz:
                xy = np.asarray(npz["belief"], dtype=np.float32).reshape(-1, 2)
        except (OSError, KeyError, ValueError):
            bad += 1
            continue
        pooled.setdefault((agent, col), []).append(xy)
        sort_of[(agent, col)] = (sort, agent)
    order = sorted(pooled, key=sort_of.__getitem__)
    return [(k, np.concatenate(pooled[k])) for k in order], bad


def _multi_distance_rows(df: pd.DataFrame) -> pd.DataFrame:
    """The episodes of the two-target task (or, without it, of any multi-target task)."""
    if df.empty or "task" not in df.columns:
        return df.iloc[0:0]
    rows = df[df["task"] == "two_target"]
    if rows.empty and "num_targets" in df.columns:
        rows = df[pd.to_numeric(df["num_targets"], errors="coerce") >= 2]
    return rows


# ------------------------------------------------------------------------------ aggregate


def _csv_text(df: pd.DataFrame) -> str:
    buf = io.StringIO()
    df.to_csv(buf, index=False)
    return buf.getvalue()


def _readme(
    sweep_dir: Path,
    n_ok: int,
    n_rows: int,
    listing: Sequence[tuple[str, str]],
    failed: Sequence[dict[str, Any]],
    notes: Sequence[str],
) -> str:
    lines = ["# Evaluation aggregate", "", f"Sweep: `{sweep_dir}`", ""]
    if n_rows == 0:
        found = "No finished jobs" if n_ok == 0 else f"{n_ok} finished job(s) but no episodes"
        lines += [f"{found}: nothing to aggregate.", ""]
    else:
        lines += [
            f"{n_ok} finished job(s), {n_rows} episode row(s), {len(failed)} failed job(s).",
            "",
            "## Files",
            "",
        ]
        lines += [f"- `{name}`: {desc}" for name, desc in listing]
        lines += ["", CAPTION, ""]
    if notes:
        lines += ["## Notes", "", *(f"- {n}" for n in notes), ""]
    if failed:
        lines += ["## Failed jobs", ""]
        for f in failed:
            try:
                where = Path(f["path"]).relative_to(sweep_dir)
            except ValueError:
                where = Path(f["path"])
            error = str(f.get("error", "")).strip().replace("\n", " ")
            lines.append(f"- `{where}`: {error}")
        lines.append("")
    return "\n".join(lines)


def _index(out, sweep_dir, ok_jobs, n_rows, listing, md_tables, notes, failed) -> Path:
    """index.html: the README's content, the tables, the figures and the jobs' videos."""
    videos = report_html.link_videos(ok_jobs, sweep_dir, out)
    intro = [
        f"Sweep: `{sweep_dir}`",
        f"{len(ok_jobs)} finished job(s), {n_rows} episode row(s), {len(failed)} failed job(s).",
    ]
    bad = [f"`{f.get('path', '?')}`: {f.get('error', '?')}" for f in failed]
    listing = [*listing, ("README.md", "the index of these files in Markdown")]
    return report_html.write_index(
        out, "Evaluation aggregate", intro, listing, md_tables, videos, notes, bad
    )


def aggregate(sweep_dir: str | Path, out_dir: str | Path | None = None) -> dict[str, Any]:
    """Aggregate the sweep below ``sweep_dir`` into ``out_dir`` (default
    ``sweep_dir/aggregate``): ``all_episodes.csv``, ``summary.csv``, the per-task tables
    (CSV + Markdown), the evaluation figures (PNG), a ``README.md`` indexing them and listing
    the failed jobs, and ``index.html``, all of it (and the jobs' episode videos) on one page.
    Tables and figures without data are skipped; an empty sweep only gets the README and the
    page. Every file is written atomically.

    Returns {"tables": {name: Markdown}, "files": [paths written], "failed": [failed job
    summaries], "summary": the summarize() table, "out_dir": out_dir}.
    """
    sweep_dir = Path(sweep_dir)
    out = Path(out_dir) if out_dir is not None else sweep_dir / "aggregate"
    df, failed, ok_jobs = _collect_jobs(sweep_dir)
    files: list[Path] = []
    listing: list[tuple[str, str]] = []
    notes: list[str] = []
    md_tables: dict[str, str] = {}
    summary = summarize(df)

    def put(name: str, text: str, desc: str) -> None:
        files.append(atomic_write_text(out / name, text))
        listing.append((name, desc))

    if not df.empty:
        put("all_episodes.csv", _csv_text(df), "every episode row of the finished jobs")
        put(
            "summary.csv",
            _csv_text(summary),
            "one row per (task, map, num_targets, q, q_b, nu_max, agent): n_seeds, n_episodes, "
            "<metric>_mean/_std/_ci95 and eta_pooled",
        )
        for stem, (csv, md, desc) in build_tables(summary).items():
            put(f"{stem}.csv", _csv_text(csv), f"{desc}; numbers")
            put(f"{stem}.md", f"{desc}\n\n{md}", f"{desc}; Markdown")
            md_tables[stem] = md

        density, bad = _density_inputs(summary, ok_jobs)
        if bad:
            notes.append(
                f"{bad} in-sight job(s) without a readable positions.npz were left out "
                "of rel_target_density.png"
            )
        plots = (
            (
                "eval_qv",
                lambda p: figures.plot_eval_qv(summary, p),
                "paper Fig. eval_qv: in-sight J̄ (solid) and η (dotted) vs q and ν_max, "
                "error bars = std",
            ),
            (
                "rel_target_density",
                lambda p: figures.plot_rel_target_density(density, p),
                "paper Fig. rel_target_density: in-sight belief density in the agent frame, "
                "rows = agents, columns = (q, ν_max)",
            ),
            (
                "eval_discovery",
                lambda p: figures.plot_eval_discovery(summary, p),
                "paper Fig. eval_discovery: navigation/discovery rates on training (dynamic) and "
                "unseen obstacles, error bars = 95% CI, bar labels = mean collisions",
            ),
            (
                "multi_target_eval",
                lambda p: figures.plot_multi_target_eval(summary, p),
                "paper Fig. multi_target_eval: two-target J̄ and SD of per-target J̄ vs q, "
                "error bars = std",
            ),
            (
                "eval_multi_distance",
                lambda p: figures.plot_eval_multi_distance(_multi_distance_rows(df), p),
                "paper Fig. eval_multi_distance: per-episode two-target J̄ vs mean target distance",
            ),
        )
        for name, plot, desc in plots:
            written = plot(out / FIGURE_FILES[name])
            if written is not None:
                files.append(written)
                listing.append((FIGURE_FILES[name], desc))
        for name, written, desc in episode_figures.figures(ok_jobs, out):
            files.append(written)
            listing.append((name, desc))

    listing.append(("index.html", "all of it on one page, with the jobs' episode videos"))
    readme = _readme(sweep_dir, len(ok_jobs), len(df), listing, failed, notes)
    files.append(atomic_write_text(out / "README.md", readme))
    files.append(_index(out, sweep_dir, ok_jobs, len(df), listing, md_tables, notes, failed))
    return {
        "tables": md_tables,
        "files": files,
        "failed": failed,
        "summary": summary,
        "out_dir": out,
    }
