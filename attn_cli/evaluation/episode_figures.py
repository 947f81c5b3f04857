"""The paper's two figures drawn from episodes rather than tables, rendered from the traces the
evaluation jobs store (:mod:`attn_cli.evaluation.replay`), ATTN against ARVI:

- ``recovery.png`` (paper Fig. recovery): both agents on the same in-sight episode, a few steps
  after each loses the target and ten steps later, as ``render()`` draws them;
- ``visit_freq_map.png`` (paper Fig. visit_freq_map): the density of the cells the sensor
  scanned, over one discovery episode on the empty map (with its initial robot, belief and
  target) and over all the episodes of that job (20 in ``sweep=paper``).

Which episode, and which steps, are picked by the rules stated in :data:`RECOVERY_RULE` and
:data:`VISIT_RULE`, which the aggregate's README repeats.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import LogNorm
from matplotlib.figure import Figure
from matplotlib.ticker import FuncFormatter, NullFormatter

from attn_cli.evaluation import replay
from attn_cli.io import atomic_write

AGENTS = ("attn", "arvi")  # the rows of both figures, in this order
TITLES = {"attn": "ATTN", "arvi": "ARVI"}
AFTER_LOSS = 3  # "a few steps after the robot loses the target"
LATER = 10  # "after 10 steps passed"
DPI = 150
RECOVERY_RULE = (
    "recovery.png: among the in-sight episodes both ATTN and ARVI ran (same configuration, seed "
    "and episode) in which each loses the target (in view at t-1, out of view from t to "
    f"t+{AFTER_LOSS}) with at least {AFTER_LOSS + LATER} steps left, the first, in the order q "
    "descending, ν_max descending, seed, episode, where ATTN sees the target again in the "
    f"{LATER} steps after t+{AFTER_LOSS} and ARVI does not (the paper's example); if there is "
    f"none, the first in that order. Columns: t+{AFTER_LOSS} (still lost) and t+"
    f"{AFTER_LOSS + LATER}, for each agent's own first such loss t."
)
VISIT_RULE = (
    "visit_freq_map.png: the discovery jobs on the empty map of ATTN and ARVI (lowest seed both "
    "ran); top: episode 0 (white circle: the robot's start, red dot: the target's, red ring: "
    "the belief's), bottom: all the job's episodes (white circles: the robot's starts); colour: "
    "steps the sensor scanned a cell, per episode."
)


def _save(fig: Figure, path: Path) -> Path:
    return atomic_write(path, lambda f: fig.savefig(f, format="png", dpi=DPI))


@dataclass
class _Job:
    folder: Path
    summary: dict[str, Any]
    traces: replay.StoredTraces

    @property
    def agent(self) -> str:
        return str(self.summary.get("agent"))

    def config_key(self) -> tuple:
        s = self.summary
        return tuple(
            _norm(s.get(k)) for k in ("task", "map", "num_targets", "q", "q_b", "nu_max")
        ) + (str(s.get("episode_set")),)


def _norm(v: Any) -> Any:
    try:
        return round(float(v), 9)
    except (TypeError, ValueError):
        return str(v)


def _traced_jobs(ok_jobs: Sequence[tuple[Path, dict[str, Any]]], task: str) -> list[_Job]:
    """The finished jobs of ATTN and ARVI on ``task`` whose positions.npz holds traces."""
    jobs = []
    for folder, s in ok_jobs:
        if s.get("agent") not in AGENTS or s.get("task") != task:
            continue
        try:
            jobs.append(_Job(folder, s, replay.StoredTraces(folder / "positions.npz")))
        except (ValueError, FileNotFoundError):
            continue
    return jobs


def first_loss(observed: np.ndarray, hold: int = AFTER_LOSS + 1) -> int | None:
    """The first step t with a target in view at t-1 and none from t to t+hold-1 (a loss that
    lasts ``hold`` states)."""
    seen = np.asarray(observed, dtype=bool)
    seen = seen.any(axis=-1) if seen.ndim > 1 else seen
    for t in np.flatnonzero(seen[:-1] & ~seen[1:]) + 1:
        if t + hold <= len(seen) and not seen[t : t + hold].any():
            return int(t)
    return None


@dataclass
class RecoveryPick:
    jobs: dict[str, _Job]  # agent -> job
    episode: int
    steps: dict[str, tuple[int, int]]  # agent -> (t_after_loss, t_later)
    attn_recovers: bool


def pick_recovery(ok_jobs: Sequence[tuple[Path, dict[str, Any]]]) -> RecoveryPick | None:
    """The episode and steps of ``recovery.png`` by :data:`RECOVERY_RULE`; None without one."""
    by_key: dict[tuple, dict[str, _Job]] = {}
    for job in _traced_jobs(ok_jobs, "in_sight"):
        key = (*job.config_key(), int(job.summary.get("seed", 0)))
        by_key.setdefault(key, {})[job.agent] = job
    candidates = []
    span = AFTER_LOSS + LATER
    for key, jobs in by_key.items():
        if set(jobs) != set(AGENTS):
            continue
        n = min(len(jobs[a].traces) for a in AGENTS)
        for k in range(n):
            traces = {a: jobs[a].traces.episode(k) for a in AGENTS}
            loss = {a: first_loss(traces[a].observed) for a in AGENTS}
            if any(t is None or t + span > traces[a].steps for a, t in loss.items()):
                continue
            again = {
                a: bool(traces[a].observed[loss[a] + AFTER_LOSS + 1 : loss[a] + span + 1].any())
                for a in AGENTS
            }
            paper_like = again["attn"] and not again["arvi"]
            _, map_, _, q, q_b, nu, episode_set, seed = key
            order = (not paper_like, -q, -nu, seed, k, str(map_), episode_set, str(q_b))
            steps = {a: (loss[a] + AFTER_LOSS, loss[a] + span) for a in AGENTS}
            candidates.append((order, RecoveryPick(jobs, k, steps, paper_like)))
    if not candidates:
        return None
    return min(candidates, key=lambda c: c[0])[1]


def _map_frames(job: _Job, k: int, steps: Sequence[int]) -> list[np.ndarray]:
    """The frames of episode ``k`` of ``job`` at ``steps``, cropped to the global map panel
    (its status line, axes and ticks included)."""
    trace = job.traces.episode(k)
    env = replay.replay_env(replay.run_config(job.folder), trace.steps)
    try:
        frames = list(replay.frames(env, trace, steps))
        rows, cols = env._renderer.map_box()
    finally:
        env.close()
    return [f[:, : cols.stop + 3] for f in frames]


def plot_recovery(ok_jobs: Sequence[tuple[Path, dict[str, Any]]], path: Path) -> Path | None:
    """Paper Fig. recovery (see :data:`RECOVERY_RULE`); None (nothing written) without data."""
    pick = pick_recovery(ok_jobs)
    if pick is None:
        return None
    fig = Figure(figsize=(9.0, 9.6))
    FigureCanvasAgg(fig)
    axes = fig.subplots(2, 2)
    for row, agent in enumerate(AGENTS):
        t1, t2 = pick.steps[agent]
        for col, (img, t) in enumerate(
            zip(_map_frames(pick.jobs[agent], pick.episode, (t1, t2)), (t1, t2), strict=True)
        ):
            ax = axes[row, col]
            ax.imshow(img, interpolation="nearest")
            ax.set_axis_off()
            when = f"{AFTER_LOSS} steps after the loss" if col == 0 else f"{LATER} steps later"
            ax.set_title(f"{TITLES[agent]}: {when} (t = {t})", fontsize=10)
    s = pick.jobs["attn"].summary
    fig.suptitle(
        f"In-sight tracking, q = {float(s['q']):g}, ν_max = {float(s['nu_max']):g}, map "
        f"{s['map']}, seed {s['seed']}, episode {pick.episode}"
        + ("" if pick.attn_recovers else " (no episode where only ATTN recovers)"),
        fontsize=11,
    )
    fig.subplots_adjust(left=0.01, right=0.99, bottom=0.01, top=0.93, wspace=0.03, hspace=0.08)
    return _save(fig, path)


def _visit_jobs(ok_jobs: Sequence[tuple[Path, dict[str, Any]]]) -> dict[str, _Job] | None:
    found: dict[str, dict[int, _Job]] = {}
    for job in _traced_jobs(ok_jobs, "discovery"):
        if job.summary.get("map") == "empty":
            found.setdefault(job.agent, {})[int(job.summary.get("seed", 0))] = job
    if set(found) != set(AGENTS):
        return None
    seeds = sorted(set(found["attn"]) & set(found["arvi"]))
    return {a: found[a][seeds[0]] for a in AGENTS} if seeds else None


def plot_visit_freq_map(ok_jobs: Sequence[tuple[Path, dict[str, Any]]], path: Path) -> Path | None:
    """Paper Fig. visit_freq_map (see :data:`VISIT_RULE`); None (nothing written) without
    data."""
    jobs = _visit_jobs(ok_jobs)
    if jobs is None:
        return None
    counts: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    starts: dict[str, list[replay.Trace]] = {}
    extent = None
    for agent, job in jobs.items():
        n = len(job.traces)
        first = job.traces.episode(0)
        env = replay.replay_env(replay.run_config(job.folder), first.steps, render=False)
        try:
            per = [replay.scan_counts(env, job.traces.episode(k)) for k in range(n)]
            g = env.grid
            extent = (g.mapmin[0], g.mapmax[0], g.mapmin[1], g.mapmax[1])
        finally:
            env.close()
        counts[agent] = (per[0].astype(float), np.mean(per, axis=0))
        starts[agent] = [job.traces.episode(k) for k in range(n)]
    fig = Figure(figsize=(8.6, 7.6))
    FigureCanvasAgg(fig)
    axes = fig.subplots(2, 2)
    fig.subplots_adjust(left=0.06, right=0.86, bottom=0.05, top=0.9, wspace=0.18, hspace=0.22)
    for row in range(2):
        top = max(float(counts[a][row].max()) for a in AGENTS)
        norm = LogNorm(vmin=min(0.05, top) if row else 1.0, vmax=max(top, 1.0 + 1e-9))
        for col, agent in enumerate(AGENTS):
            ax = axes[row, col]
            data = np.ma.masked_less_equal(counts[agent][row], 0.0)
            im = ax.imshow(
                data,
                origin="lower",
                extent=extent,
                cmap="inferno",
                norm=norm,
                interpolation="nearest",
            )
            ax.set_facecolor("black")
            traces = starts[agent][:1] if row == 0 else starts[agent]
            xy = np.array([t.pose[0, :2] for t in traces])
            ax.plot(xy[:, 0], xy[:, 1], "o", mfc="none", mec="white", ms=8, mew=1.5)
            if row == 0:
                t0 = traces[0]
                ax.plot(t0.target[0, :, 0], t0.target[0, :, 1], "o", color="red", ms=7)
                ax.plot(t0.belief[0, :, 0], t0.belief[0, :, 1], "o", mfc="none", mec="red", ms=9)
            n = len(traces)
            ax.set_title(
                f"{TITLES[agent]}: " + ("episode 0" if row == 0 else f"{n} episodes"), fontsize=10
            )
            ax.tick_params(labelsize=7)
        cbar = fig.colorbar(im, ax=list(axes[row]), shrink=0.9, pad=0.03)
        cbar.set_label("steps scanned" + (" per episode" if row else ""), fontsize=8)
        plain = FuncFormatter(lambda v, _: f"{v:g}")
        cbar.ax.yaxis.set_major_formatter(plain)
        cbar.ax.yaxis.set_minor_formatter(plain if top / norm.vmin < 20 else NullFormatter())
        cbar.ax.tick_params(labelsize=7, which="both")
    s = jobs["attn"].summary
    fig.suptitle(
        f"Scanned areas, discovery on the empty map (q = {float(s['q']):g}, seed {s['seed']})",
        fontsize=11,
    )
    return _save(fig, path)


def figures(ok_jobs: Sequence[tuple[Path, dict[str, Any]]], out: Path) -> list[tuple]:
    """Both figures into ``out``: [(file name, path written, description)] of those with data."""
    made = []
    for name, plot, desc in (
        ("recovery.png", plot_recovery, RECOVERY_RULE.split(": ", 1)[1]),
        ("visit_freq_map.png", plot_visit_freq_map, VISIT_RULE.split(": ", 1)[1]),
    ):
        written = plot(ok_jobs, Path(out) / name)
        if written is not None:
            title = "paper Fig. recovery" if name == "recovery.png" else "paper Fig. visit_freq_map"
            made.append((name, written, f"{title}: {desc}"))
    return made
