"""Where do a model's discovery misses go: do they search where the target can be?

On the discovery sets the target starts 15-20 m beyond the initial belief, within 90 degrees
of the line from the robot to the belief (conf/task/discovery.yaml: ``b2t_dist``,
``b2t_angle``), so it always lies in the half-plane past the belief. This script reads the
held-out traces that ``attn eval`` writes (``positions.npz`` and ``episodes.csv`` of one task
and map) and splits the episodes into found and missed. Per group and step t it reports, as
medians over the episodes:

- ``to_belief``: the robot's distance from the initial belief [m] (not the current one, which
  moves to the target once it is seen);
- ``forward``: the robot's coordinate along the robot-to-belief line, from the initial belief
  [m] (positive: past the belief, where the target is; negative: back where it came from);
- ``target_side``: the share of episodes with the robot on the target's side of that line;
- ``to_target``: its distance from the target [m].

Per group it also gives the episodes, those with at least ``--stuck`` collisions, and the
target's own ``forward`` coordinate.

    .venv/bin/python experiments/discovery_misses.py EVAL_DIR [EVAL_DIR ...] \\
        [--steps 10 25 50 100] [--out misses.csv]

EVAL_DIR: a folder holding positions.npz and episodes.csv, such as a training run's
``heldout/best_eps/discovery_dynamic``; several folders are pooled (seeds, maps).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import pandas as pd

from attn_cli.io import atomic_write_text


def episode_frames(folder: Path, steps: list[int]) -> pd.DataFrame:
    """One row per episode and step: its group and the robot's place in the belief frame."""
    z = np.load(folder / "positions.npz")
    eps = pd.read_csv(folder / "episodes.csv")
    pose, belief, target = z["trace_pose"], z["trace_belief"], z["trace_target"]
    if pose.shape[0] != len(eps):
        raise ValueError(
            f"{folder}: positions.npz holds {pose.shape[0]} episodes, episodes.csv {len(eps)}"
        )
    last = pose.shape[1] - 1
    bad = [t for t in steps if not 0 <= t <= last]
    if bad:
        raise ValueError(f"--steps {bad}: the traces hold steps 0..{last}")
    b0 = belief[:, 0, 0, :2]  # the first target's initial belief
    axis = b0 - pose[:, 0, :2]
    axis /= np.maximum(np.linalg.norm(axis, axis=1, keepdims=True), 1e-12)
    normal = np.stack([-axis[:, 1], axis[:, 0]], axis=1)

    def frame(p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        rel = p - b0
        return (rel * axis).sum(1), (rel * normal).sum(1)

    t_fwd, t_lat = frame(target[:, 0, 0, :2])
    rows = []
    for t in steps:
        fwd, lat = frame(pose[:, t, :2])
        rows.append(
            pd.DataFrame(
                {
                    "found": eps["discovered"].astype(bool).to_numpy(),
                    "collisions": eps["collisions"].to_numpy(),
                    "t": t,
                    "to_belief": np.hypot(fwd, lat),
                    "forward": fwd,
                    "target_side": np.sign(lat) == np.sign(t_lat),
                    "to_target": np.linalg.norm(pose[:, t, :2] - target[:, t, 0, :2], axis=1),
                    "target_forward": t_fwd,
                }
            )
        )
    return pd.concat(rows, ignore_index=True)


def summarize(frames: pd.DataFrame, stuck: int) -> pd.DataFrame:
    """Medians per (found, t), with the group's episode and stuck counts."""
    g = frames.groupby(["found", "t"])
    out = g[["to_belief", "forward", "to_target", "target_forward"]].median()
    out["target_side"] = g["target_side"].mean()
    out["episodes"] = g.size()
    out["stuck"] = g["collisions"].apply(lambda c: int((c >= stuck).sum()))
    return out.reset_index()


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folders", nargs="+", type=Path, help="attn eval result folders")
    ap.add_argument("--steps", nargs="+", type=int, default=[10, 25, 50, 100])
    ap.add_argument("--stuck", type=int, default=10, help="collisions that make a stuck episode")
    ap.add_argument("--out", type=Path, help="write the table as CSV here too")
    args = ap.parse_args(argv)
    try:
        frames = pd.concat([episode_frames(f, args.steps) for f in args.folders])
    except (OSError, ValueError, KeyError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    table = summarize(frames, args.stuck)
    print(table.to_string(index=False, float_format=lambda x: f"{x:.2f}"))
    if args.out is not None:
        atomic_write_text(args.out, table.to_csv(index=False))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
