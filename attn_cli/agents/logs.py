"""The training logs: ``progress.csv`` (one row per training episode), ``eval.csv`` (one row per
validation task and evaluation), ``updates.csv`` (PPO: one row per update), and TensorBoard
scalars under CleanRL's names when it is installed."""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from attn_cli.io import atomic_write_text

PROGRESS_FIELDS = [
    "step",
    "episode",
    "return",
    "length",
    "collisions",
    "mean_nlogdetcov",
    "loss",
    "q_mean",
    "sigma_mean",
    "epsilon",
    "sps",
    "wall_s",
]
EVAL_FIELDS = [
    "step",
    "task",
    "episodes",
    "return",
    "j_bar",
    "eta",
    "discovered",
    "collisions",
    "score",
]


UPDATE_FIELDS = [
    "step",
    "update",
    "learning_rate",
    "policy_loss",
    "value_loss",
    "entropy",
    "old_approx_kl",
    "approx_kl",
    "clipfrac",
    "explained_variance",
    "reward_scale",
    "sps",
    "wall_s",
]


def mean_of(stats: list[dict[str, float]], key: str) -> float:
    """The mean of ``key`` over the rows that have it (NaN if none)."""
    vals = [s[key] for s in stats if key in s]
    return float(np.mean(vals)) if vals else math.nan


class TrainingLogs:
    """``progress.csv`` (one row per training episode) and ``eval.csv`` (one row per task and
    evaluation), plus TensorBoard when it is installed. A resumed run first drops the rows
    written after its checkpoint, so the logs stay exactly those of one uninterrupted run."""

    def __init__(self, out_dir: Path, tensorboard: bool, step: int, updates: bool = False) -> None:
        self.files = {}
        logs = [("progress", PROGRESS_FIELDS), ("eval", EVAL_FIELDS)]
        for name, fields in logs + [("updates", UPDATE_FIELDS)] * bool(updates):
            path = out_dir / f"{name}.csv"
            kept = [",".join(fields)]
            if path.is_file() and step > 0:
                lines = path.read_text().splitlines()[1:]
                kept += [ln for ln in lines if ln and int(ln.split(",", 1)[0]) <= step]
            atomic_write_text(path, "\n".join(kept) + "\n")
            self.files[name] = (path.open("a"), fields)
        self.tb = None
        if tensorboard:
            try:
                from torch.utils.tensorboard import SummaryWriter

                self.tb = SummaryWriter(str(out_dir / "tb"), purge_step=step or None)
            except ImportError:
                pass  # TensorBoard is optional: the CSV files hold the same numbers

    def _write(self, name: str, row: Mapping[str, Any]) -> None:
        f, fields = self.files[name]
        f.write(",".join(_fmt(row.get(k)) for k in fields) + "\n")
        f.flush()

    def progress(self, row: Mapping[str, Any]) -> None:
        self._write("progress", row)
        if self.tb is not None:
            s = row["step"]
            self.tb.add_scalar("charts/episodic_return", row["return"], s)
            self.tb.add_scalar("charts/episodic_length", row["length"], s)
            if math.isfinite(row["sps"]):
                self.tb.add_scalar("charts/SPS", row["sps"], s)
            for k in ("loss", "q_mean", "sigma_mean"):
                if math.isfinite(row[k]):
                    self.tb.add_scalar(f"losses/{k}", row[k], s)

    def update(self, row: Mapping[str, Any]) -> None:
        """One PPO update: its losses under CleanRL's names (losses/value_loss, ...)."""
        self._write("updates", row)
        if self.tb is not None:
            s = row["step"]
            self.tb.add_scalar("charts/learning_rate", row["learning_rate"], s)
            self.tb.add_scalar("charts/SPS", row["sps"], s)
            for k in UPDATE_FIELDS[3:10]:
                if math.isfinite(row[k]):
                    self.tb.add_scalar(f"losses/{k}", row[k], s)
            if math.isfinite(row["reward_scale"]):
                self.tb.add_scalar("charts/reward_scale", row["reward_scale"], s)

    def evaluation(self, row: Mapping[str, Any]) -> None:
        self._write("eval", row)
        if self.tb is not None:
            for k in ("return", "j_bar", "discovered", "score"):
                v = row.get(k)
                if v is not None and math.isfinite(v):
                    self.tb.add_scalar(f"eval/{row['task']}/{k}", v, row["step"])

    def close(self) -> None:
        for f, _ in self.files.values():
            f.close()
        if self.tb is not None:
            self.tb.close()


def _fmt(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return "" if math.isnan(v) else f"{v:.6g}"
    return str(v)
