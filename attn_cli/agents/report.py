"""``attn train aggregate DIR``: tables and learning curves of a sweep of training runs.

A run is a folder holding ``eval.csv`` and ``.hydra/overrides.yaml`` (what ``attn train -m``
writes, one folder per run). Runs with the same overrides apart from ``seed`` form a variant.

Written to ``DIR/aggregate`` (or ``--out``):

- ``validation.csv``: per run, the validation metrics of the final weights and of the best
  validation score;
- ``curves_<task>.png`` and ``curves.csv``: each validation metric against training steps,
  mean over seeds with a 95 % t band, one line per variant;
- with ``--heldout``: each run's candidate models (``best.pt``: best validation score,
  ``best_online.pt``: the reference's best online return, ``last.pt``: the final weights) are
  evaluated on the 100-episode evaluation sets of navigation and discovery (training and
  unseen obstacles, and the project's novel shapes) through ``attn eval``'s job runner
  (results cached under ``RUN/heldout/``); ``heldout_runs.csv`` has one row per run and
  model, ``heldout.csv`` per variant and selection rule the mean over seeds with its 95 % t
  interval, the interquartile mean over seeds x the paper's four sets with a stratified
  bootstrap interval, and the worst seed;
- with ``--validation N``: each run's candidate models (``--select``) on the first N
  validation episodes of each validation task (the episodes validation during training
  draws its 50 or so from, disjoint from the evaluation sets; results cached under
  ``RUN/validation/``): ``validation_N_runs.csv`` per run and model, ``validation_N.csv``
  per variant the mean over seeds with its 95 % t interval. For deciding between recipes on
  more episodes than the runs validated on, keeping the evaluation sets for the report;
- ``report.md``: the same tables in Markdown.
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from attn_cli.evaluation.robust import iqm, mean_band, stratified_bootstrap_ci
from attn_cli.io import atomic_write, atomic_write_text

# Override keys that do not change what a run learns (they never split variants).
NOT_VARIANT = {
    "seed",
    "n_jobs",
    "progress",
    "threads",
    "tensorboard",
    "resume",
    "stop_at",
    "hydra/launcher",
}
CANDIDATES = {"best": "best.pt", "online": "best_online.pt", "last": "last.pt"}
HELDOUT_SETS = (
    ("navigation", "dynamic"),
    ("navigation", "unseen"),
    ("discovery", "dynamic"),
    ("discovery", "unseen"),
    # the project's own shapes, in no training library (attn_cli/data/obstacles/novel)
    ("navigation", "novel"),
    ("discovery", "novel"),
)
# The paper's four sets: the summary statistics (IQM, worst seed, collisions) are over these,
# so they compare with every earlier report; the novel sets get their own columns.
SUMMARY_SETS = HELDOUT_SETS[:4]
CURVE_METRICS = {
    "in_sight": ("j_bar", "eta", "collisions"),
    "navigation": ("discovered", "collisions"),
    "discovery": ("discovered", "collisions"),
    "two_target": ("j_bar", "collisions"),
}


def find_runs(root: Path) -> list[Path]:
    """Training run folders under ``root`` (``root`` itself may be one)."""
    runs = {p.parent for p in Path(root).rglob("eval.csv")}
    return sorted(r for r in runs if (r / ".hydra" / "overrides.yaml").is_file())


def run_overrides(run: Path) -> dict[str, str]:
    import yaml

    items = yaml.safe_load((run / ".hydra" / "overrides.yaml").read_text()) or []
    out = {}
    for item in items:
        key, _, value = str(item).partition("=")
        out[key.lstrip("+~")] = value
    return out


def variant_of(overrides: dict[str, str]) -> str:
    keys = sorted(k for k in overrides if k not in NOT_VARIANT and not k.startswith("hydra."))
    return ",".join(f"{k}={overrides[k]}" for k in keys) or "default"


def _finished(run: Path) -> bool:
    p = run / "summary.json"
    return p.is_file() and json.loads(p.read_text()).get("status") == "finished"


def run_seed(run: Path) -> int:
    cfg = _run_config(run)
    return int(cfg.get("seed", run_overrides(run).get("seed", 0)))


def _run_config(run: Path) -> dict[str, Any]:
    import yaml

    p = run / ".hydra" / "config.yaml"
    return yaml.safe_load(p.read_text()) if p.is_file() else {}


# ------------------------------------------------------------------------ validation logs


def validation_table(runs: Iterable[Path]) -> pd.DataFrame:
    """Per run: validation metrics at the last evaluation and at the best score."""
    rows = []
    for run in runs:
        ev = pd.read_csv(run / "eval.csv")
        if ev.empty:
            continue
        ov = run_overrides(run)
        base = {"variant": variant_of(ov), "seed": run_seed(run), "run": run.name}
        scores = ev.groupby("step")["score"].first()
        for which, step in (("last", int(scores.index.max())), ("best", int(scores.idxmax()))):
            row = {**base, "at": which, "step": step, "score": float(scores[step])}
            for _, r in ev[ev.step == step].iterrows():
                for m in CURVE_METRICS.get(r.task, ("j_bar",)):
                    row[f"{r.task}.{m}"] = float(r[m])
            rows.append(row)
    return pd.DataFrame(rows)


def curves_table(runs: Iterable[Path]) -> pd.DataFrame:
    """Mean and 95 % band over seeds of each validation metric at each step, per variant."""
    frames = []
    for run in runs:
        ev = pd.read_csv(run / "eval.csv")
        ev["variant"] = variant_of(run_overrides(run))
        ev["seed"] = run_seed(run)
        frames.append(ev)
    if not frames:
        return pd.DataFrame()
    ev = pd.concat(frames, ignore_index=True)
    rows = []
    for (variant, task, step), g in ev.groupby(["variant", "task", "step"]):
        metrics = (*CURVE_METRICS.get(task, ("j_bar",)), "score")
        row = {"variant": variant, "task": task, "step": int(step), "seeds": len(g)}
        for m in metrics:
            mean, half = mean_band(g[m].to_numpy(dtype=float))
            row[m], row[f"{m}_ci95"] = float(mean), float(half)
        rows.append(row)
    return pd.DataFrame(rows).sort_values(["task", "variant", "step"])


# Metrics in [0, 1] (rates and the normalised J-bar); every curve metric is >= 0.
BOUNDED_METRICS = ("discovered", "j_bar", "eta")


def legend_labels(variants: list[str], width: int = 60) -> dict[str, str]:
    """Each variant's settings that not all variants share, at most ``width`` characters (the
    legend's label; the report's tables keep the whole name): e.g. ``frozen_fraction=0``
    rather than every override of the sweep. One variant alone is ``all runs``; one with only
    the shared settings is the others' ``base``."""
    if len(variants) < 2:
        return {v: "all runs" for v in variants}
    split = {v: re.split(r",(?=[^,=\[\]]+=)", v) for v in variants}
    common = set.intersection(*(set(items) for items in split.values()))
    labels = {v: ",".join(i for i in s if i not in common) or "base" for v, s in split.items()}
    return {v: t if len(t) <= width else t[: width - 1] + "…" for v, t in labels.items()}


def steps_label(x: float) -> str:
    """A step count as a tick label: 200K, 1M, 2.5M."""
    if x >= 1e6:
        return f"{x / 1e6:g}M"
    return f"{x / 1e3:g}K" if x >= 1e3 else f"{x:g}"


def log_steps_axis(ax) -> None:
    """A log x axis of env steps, ticked at 1, 2 and 5 per decade as 200K, 1M (matplotlib's
    default labels every minor tick in powers of ten, and they overlap)."""
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

    ax.set_xscale("log")
    ax.xaxis.set_major_locator(LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
    ax.xaxis.set_major_formatter(FuncFormatter(lambda x, _pos: steps_label(x)))
    ax.xaxis.set_minor_formatter(NullFormatter())


def plot_curves(curves: pd.DataFrame, out: Path, log_x: bool = False) -> list[Path]:
    """One PNG per task: a panel per metric, a line per variant with its 95 % band; with
    ``log_x``, training steps on a log axis (the validations at step 0 left out)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    paths = []
    labels = legend_labels(sorted(curves["variant"].unique()))
    for task, g in curves.groupby("task"):
        metrics = CURVE_METRICS.get(task, ("j_bar",))
        fig = Figure(figsize=(4.2 * len(metrics), 3.4), layout="constrained")
        FigureCanvasAgg(fig)
        for i, m in enumerate(metrics):
            ax = fig.add_subplot(1, len(metrics), i + 1)
            for variant, v in g.groupby("variant"):
                if log_x:
                    v = v[v["step"] > 0]
                x, y, h = v["step"], v[m], v[f"{m}_ci95"]
                ax.plot(x, y, label=f"{labels[variant]} ({int(v['seeds'].max())} seeds)")
                # The band is a t interval over seeds: clip it to the metric's range.
                hi = 1.0 if m in BOUNDED_METRICS else np.inf
                ax.fill_between(x, np.clip(y - h, 0, hi), np.clip(y + h, 0, hi), alpha=0.2)
            ax.set_title(f"{task}: {m}")
            ax.set_xlabel("training step (env steps)")
            if log_x:
                log_steps_axis(ax)
            ax.grid(alpha=0.3)
        fig.axes[0].legend(fontsize=7)
        p = out / f"curves_{task}.png"
        atomic_write(p, lambda f, fig=fig: fig.savefig(f, format="png", dpi=110))
        paths.append(p)
    return paths


# ------------------------------------------------------------------------- held-out sets


def heldout_job(
    run: Path, model: Path, task: str, map_name: str, test_eps: float, episodes: int | None = None
):
    """Evaluate ``model`` on the 100-episode set of (task, map) with the run's seed, through
    ``attn eval``'s job runner (skipped when its folder already holds the finished job)."""
    from hydra import compose, initialize_config_dir

    from attn_cli.config import config_dir
    from attn_cli.evaluation.runner import evaluate

    seed = run_seed(run)
    tag = "eps" if test_eps > 0 else "greedy"
    out = run / "heldout" / f"{model.stem}_{tag}" / f"{task}_{map_name}"
    overrides = [
        "agent=attn",
        f"checkpoint='{model}'",  # quoted: sweep folders hold '=' and ','
        f"task={task}",
        f"task.map={map_name}",
        "episode_set=large",
        f"seed={seed}",
        f"agent.test_eps={test_eps}",
        "progress=false",
    ]
    if episodes is not None:
        overrides.append(f"episodes={int(episodes)}")
    with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3"):
        cfg = compose(config_name="eval", overrides=overrides)
    return evaluate(cfg, out, quiet=True)


def heldout_table(
    runs: Iterable[Path],
    test_eps: float = 0.05,
    select: Iterable[str] = tuple(CANDIDATES),
    episodes: int | None = None,
    cached: bool = False,
) -> pd.DataFrame:
    """One row per run and candidate model: discovery rate and collisions on each set.
    With ``cached``, only results already in ``RUN/heldout/`` are read (whatever code made
    them); a model missing any of the paper's four sets is left out."""
    rows = []
    for run in runs:
        ov = run_overrides(run)
        for rule in select:
            model = run / CANDIDATES[rule]
            if not model.is_file():
                continue
            from attn_cli.agents import checkpoint as C

            step = int(C.load(model)["step"])
            row = {
                "variant": variant_of(ov),
                "seed": run_seed(run),
                "select": rule,
                "model_step": step,
                "test_eps": test_eps,
            }
            complete = True
            for task, map_name in HELDOUT_SETS:
                if cached:
                    tag = "eps" if test_eps > 0 else "greedy"
                    p = run / "heldout" / f"{model.stem}_{tag}" / f"{task}_{map_name}"
                    p = p / "summary.json"
                    s = json.loads(p.read_text()) if p.is_file() else {}
                    if s.get("status") != "ok":
                        if (task, map_name) not in SUMMARY_SETS:
                            continue  # made before the novel sets: their columns stay empty
                        complete = False
                        break
                else:
                    s = heldout_job(run, model, task, map_name, test_eps, episodes)
                m = s["metrics"]
                row[f"{task}.{map_name}.discovered"] = float(m["discovered"]["mean"])
                row[f"{task}.{map_name}.collisions"] = float(m["collisions"]["mean"])
            if complete:
                rows.append(row)
    return pd.DataFrame(rows)


def summarize_heldout(per_run: pd.DataFrame) -> pd.DataFrame:
    """Per variant and selection rule: mean over seeds (95 % t interval) of each set's
    discovery rate, the IQM over seeds x sets with a stratified bootstrap interval, the worst
    seed's mean rate, and the mean collisions per episode."""
    rate_cols = [f"{t}.{m}.discovered" for t, m in SUMMARY_SETS]
    coll_cols = [f"{t}.{m}.collisions" for t, m in SUMMARY_SETS]
    extra = [
        f"{t}.{m}.{k}"
        for t, m in HELDOUT_SETS[len(SUMMARY_SETS) :]
        for k in ("discovered", "collisions")
        if f"{t}.{m}.{k}" in per_run.columns
    ]
    rows = []
    for (variant, rule, eps), g in per_run.groupby(["variant", "select", "test_eps"]):
        row: dict[str, Any] = {
            "variant": variant,
            "select": rule,
            "test_eps": eps,
            "seeds": len(g),
        }
        for c in rate_cols + coll_cols + extra:
            mean, half = mean_band(g[c].to_numpy(dtype=float))
            row[c], row[f"{c}_ci95"] = float(mean), float(half)
        scores = g[rate_cols].to_numpy(dtype=float)
        est, lo, hi = stratified_bootstrap_ci(scores, iqm)
        row["iqm"], row["iqm_lo"], row["iqm_hi"] = est, lo, hi
        row["mean_rate"] = float(scores.mean())
        row["worst_seed_rate"] = float(scores.mean(axis=1).min())
        row["mean_collisions"] = float(g[coll_cols].to_numpy(dtype=float).mean())
        rows.append(row)
    return pd.DataFrame(rows)


def compare_rules(per_run: pd.DataFrame) -> pd.DataFrame:
    """Model selection rules on the same runs: per rule, the held-out mean discovery rate and
    collisions over all runs, and its paired difference from ``best`` (validation score) with
    a bootstrap interval over runs."""
    rate_cols = [f"{t}.{m}.discovered" for t, m in SUMMARY_SETS]
    coll_cols = [f"{t}.{m}.collisions" for t, m in SUMMARY_SETS]
    d = per_run[per_run.test_eps > 0].copy()
    d["rate"] = d[rate_cols].mean(axis=1)
    d["coll"] = d[coll_cols].mean(axis=1)
    wide = d.pivot_table(index=["variant", "seed"], columns="select", values="rate")
    rows = []
    for rule in [r for r in CANDIDATES if r in wide.columns]:
        g = d[d["select"] == rule]
        row = {
            "select": rule,
            "runs": len(g),
            "mean_rate": g.rate.mean(),
            "collisions": g.coll.mean(),
        }
        if rule != "best" and "best" in wide.columns:
            diff = (wide[rule] - wide["best"]).dropna().to_numpy()
            est, lo, hi = stratified_bootstrap_ci(diff, np.mean)
            row.update({"minus_best": est, "minus_best_lo": lo, "minus_best_hi": hi})
        rows.append(row)
    return pd.DataFrame(rows)


# ------------------------------------------------------------------ larger validation sets
VALIDATION_METRICS = ("discovered", "j_bar", "collisions")


def validation_job(run: Path, model: Path, episodes: int, test_eps: float = 0.05) -> dict:
    """``model`` on the first ``episodes`` validation episodes of each of the run's validation
    tasks (``attn_cli.agents.validation``: generated from their own seed, disjoint from the
    evaluation sets), with the run's env config, as validation during training runs them.
    Cached in ``RUN/validation/<model>_<eps|greedy>_<episodes>.json`` with the model file's
    digest; a changed model file is evaluated again."""
    from attn_cli.agents.validation import default_eval_tasks, make_evaluator
    from attn_cli.policies.learned import LearnedPolicy, file_digest

    tag = "eps" if test_eps > 0 else "greedy"
    path = run / "validation" / f"{model.stem}_{tag}_{int(episodes)}.json"
    digest = file_digest(model)
    if path.is_file():
        cached = json.loads(path.read_text())
        if cached.get("model_digest") == digest:
            return cached
    env_cfg = _run_config(run).get("env") or {}
    num_targets = int(env_cfg.get("num_targets", 1))
    evaluate = make_evaluator(default_eval_tasks(num_targets), int(episodes), env_cfg)
    policy = LearnedPolicy(checkpoint=str(model), test_eps=test_eps)
    rows, _ = evaluate(policy)
    out = {
        "model": model.name,
        "model_digest": digest,
        "model_step": int(policy.model_info(num_targets)["step"]),  # loaded once, for acting
        "episodes": int(episodes),
        "test_eps": float(test_eps),
        "tasks": rows,
    }
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(path, json.dumps(out, indent=2) + "\n")
    return out


def large_validation_table(
    runs: Iterable[Path],
    episodes: int,
    select: Iterable[str] = ("last",),
    test_eps: float = 0.05,
) -> pd.DataFrame:
    """One row per run and candidate model: each validation task's discovery rate, J-bar and
    collisions per episode on ``episodes`` validation episodes (``validation_job``)."""
    rows = []
    for run in runs:
        for rule in select:
            model = run / CANDIDATES[rule]
            if not model.is_file():
                continue
            res = validation_job(run, model, episodes, test_eps)
            row = {
                "variant": variant_of(run_overrides(run)),
                "seed": run_seed(run),
                "select": rule,
                "model_step": res["model_step"],
                "episodes": res["episodes"],
            }
            for t in res["tasks"]:
                for k in VALIDATION_METRICS:
                    row[f"{t['task']}.{k}"] = float(t[k])
            rows.append(row)
    return pd.DataFrame(rows)


def summarize_large_validation(per_run: pd.DataFrame) -> pd.DataFrame:
    """Per variant and selection rule: each metric's mean over seeds and its 95 % t
    half-width (NaN below 2 seeds)."""
    cols = [c for c in per_run.columns if "." in c]
    rows = []
    for (variant, rule), g in per_run.groupby(["variant", "select"]):
        row: dict[str, Any] = {"variant": variant, "select": rule, "seeds": len(g)}
        for c in cols:
            vals = g[c].to_numpy(dtype=float)
            vals = vals[np.isfinite(vals)]
            mean, half = mean_band(vals) if len(vals) else (math.nan, math.nan)
            row[c], row[f"{c}_ci95"] = float(mean), float(half)
        rows.append(row)
    return pd.DataFrame(rows)


# ----------------------------------------------------------------------------- the report


def _md(df: pd.DataFrame, cols: list[str], digits: int = 2) -> str:
    def fmt(v):
        if isinstance(v, float):
            return "" if math.isnan(v) else f"{v:.{digits}f}"
        return str(v)

    cols = [c for c in cols if c in df.columns]  # e.g. the novel sets of older cached runs
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for _, r in df.iterrows():
        lines.append("| " + " | ".join(fmt(r[c]) for c in cols) + " |")
    return "\n".join(lines)


def aggregate(
    root: Path | list[Path],
    out: Path | None = None,
    heldout: bool = False,
    greedy: bool = False,
    episodes: int | None = None,
    jobs: int = 1,
    select: tuple[str, ...] = tuple(CANDIDATES),
    cached: bool = False,
    log_x: bool = False,
    validation: int | None = None,
    validation_select: tuple[str, ...] = ("last",),
) -> Path:
    """Write the tables and figures of the training runs under ``root`` (a folder, or several
    whose runs are compared together: ``out`` is then required); returns ``out``."""
    roots = [Path(r) for r in root] if isinstance(root, list | tuple) else [Path(root)]
    if len(roots) > 1 and out is None:
        raise ValueError(f"{len(roots)} folders given: name the output folder (--out)")
    runs = sorted({r for d in roots for r in find_runs(d)})
    root = roots[0] if len(roots) == 1 else ", ".join(str(d) for d in roots)
    empty = [str(d) for d in roots if not find_runs(d)]
    if empty:
        raise ValueError(
            f"{empty[0]!r} holds no training run (a folder with eval.csv and "
            ".hydra/overrides.yaml, as `attn train -m` writes)"
        )
    finished = [r for r in runs if _finished(r)]  # a run in progress has no final models
    if heldout and not finished:
        raise ValueError(
            f"--heldout: none of the {len(runs)} run(s) under {str(root)!r} has finished "
            "(no summary.json with status finished: stopped or still running); resume them "
            "(attn train resume=RUN), leave out --heldout for the validation tables, or "
            "evaluate a model so far with attn eval agent=attn checkpoint=RUN/best.pt"
        )
    if validation is not None and not finished:
        raise ValueError(
            f"--validation: none of the {len(runs)} run(s) under {str(root)!r} has finished "
            "(no summary.json with status finished); resume them, or leave out --validation"
        )
    out = Path(out) if out is not None else Path(root) / "aggregate"
    out.mkdir(parents=True, exist_ok=True)
    md = [f"# Training runs under {root}", "", f"{len(runs)} run(s)."]
    val = validation_table(runs)
    atomic_write_text(out / "validation.csv", val.to_csv(index=False))
    curves = curves_table(runs)
    atomic_write_text(out / "curves.csv", curves.to_csv(index=False))
    plot_curves(curves, out, log_x)
    metric_cols = [c for c in val.columns if "." in c]
    md += ["", "## Validation (per run)", "", _md(val, ["variant", "seed", "at", "step", "score"])]
    md += ["", _md(val, ["variant", "seed", "at", *metric_cols])]
    if heldout:
        from joblib import Parallel, delayed

        todo = [(r, 0.05) for r in finished] + ([(r, 0.0) for r in finished] if greedy else [])
        print(f"held-out evaluation: {len(todo)} run(s) x models x {len(HELDOUT_SETS)} sets")
        frames = Parallel(n_jobs=jobs)(
            delayed(heldout_table)([run], eps, select if eps > 0 else ("best",), episodes, cached)
            for run, eps in todo
        )
        per_run = pd.concat(frames, ignore_index=True)
        atomic_write_text(out / "heldout_runs.csv", per_run.to_csv(index=False))
        summary = summarize_heldout(per_run)
        atomic_write_text(out / "heldout.csv", summary.to_csv(index=False))
        short = {f"{t}.{m}.discovered": f"{t[:3]}/{m[:3]}" for t, m in HELDOUT_SETS}
        per = per_run.rename(columns=short)
        n_eps = episodes or "100"
        md += ["", f"## Held-out evaluation sets ({n_eps} episodes each), per run", ""]
        md += [
            _md(per, ["variant", "seed", "select", "test_eps", "model_step", *short.values()]),
        ]
        rules = compare_rules(per_run)
        atomic_write_text(out / "selection.csv", rules.to_csv(index=False))
        md += ["", "## Selection rules on the same runs (held-out mean of the four rates)", ""]
        cols = ["select", "runs", "mean_rate", "collisions"]
        cols += [c for c in ("minus_best", "minus_best_lo", "minus_best_hi") if c in rules]
        md += [_md(rules, cols, 3)]
        sm = summary.rename(columns=short)
        md += ["", "## Held-out, per variant and selection rule (mean over seeds)", ""]
        md += [
            _md(
                sm,
                [
                    "variant",
                    "select",
                    "test_eps",
                    "seeds",
                    *short.values(),
                    "mean_collisions",
                    "iqm",
                    "iqm_lo",
                    "iqm_hi",
                    "worst_seed_rate",
                ],
            )
        ]
    if validation is not None:
        from joblib import Parallel, delayed

        frames = Parallel(n_jobs=jobs)(
            delayed(large_validation_table)([run], validation, validation_select)
            for run in finished
        )
        per_run = pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()
        if per_run.empty:
            raise ValueError(
                f"--validation: no finished run under {str(root)!r} has any of the models "
                f"{[CANDIDATES[r] for r in validation_select]}"
            )
        stem = f"validation_{validation}"
        atomic_write_text(out / f"{stem}_runs.csv", per_run.to_csv(index=False))
        summary = summarize_large_validation(per_run)
        atomic_write_text(out / f"{stem}.csv", summary.to_csv(index=False))
        cols = [c for c in per_run.columns if "." in c]
        md += ["", f"## Validation, {validation} episodes per task, per run", ""]
        md += [_md(per_run, ["variant", "seed", "select", "model_step", *cols], 3)]
        md += ["", f"## Validation, {validation} episodes per task (mean over seeds)", ""]
        md += [_md(summary, ["variant", "select", "seeds", *cols], 3)]
    atomic_write_text(out / "report.md", "\n".join(md) + "\n")
    atomic_write_text(out / "runs.json", json.dumps([str(r) for r in runs], indent=2) + "\n")
    return out
