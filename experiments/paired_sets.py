"""Two sets of models on the same evaluation episodes: the paired difference, per task and map.

Seeds of a recipe differ by more than most changes to it (RESULTS.md), but models evaluated
on the same fixed episodes with the same evaluation seed can be compared episode by episode,
which removes the episodes' own difficulty from the comparison. This script takes two folders
of ``attn eval`` results laid out alike (any depth), pairs every ``episodes.csv`` under A with
the one at the same relative path under B, checks that they hold the same episodes (task,
map, episode set, evaluation seed and episode index, row by row), and reports per task and
map, pooled over the pairs:

- ``n``: paired episodes; ``a`` / ``b``: the mean of the metric under A and B;
- ``diff``: the mean of A - B over paired episodes, ``se`` its standard error (episodes as
  the unit), ``z`` = diff / se.

Metrics: ``discovered`` and ``collisions`` (``--metrics`` takes any numeric column of
``episodes.csv``, e.g. ``j_bar eta``).

    .venv/bin/python experiments/paired_sets.py NEW_ROOT OLD_ROOT [--metrics discovered collisions]
        [--out paired.csv]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import pandas as pd

KEYS = ["task", "map", "episode_set", "seed", "episode"]


def pair_files(root_a: Path, root_b: Path) -> list[tuple[Path, Path]]:
    """Every ``episodes.csv`` under ``root_a`` with its counterpart under ``root_b``."""
    pairs = []
    for fa in sorted(root_a.rglob("episodes.csv")):
        fb = root_b / fa.relative_to(root_a)
        if fb.exists():
            pairs.append((fa, fb))
    if not pairs:
        raise ValueError(
            f"no episodes.csv under {root_a} has a counterpart at the same path under {root_b}"
        )
    return pairs


def paired_frame(pairs: list[tuple[Path, Path]], metrics: list[str]) -> pd.DataFrame:
    """One row per paired episode: the keys, and ``a_<m>`` / ``b_<m>`` per metric."""
    frames = []
    for fa, fb in pairs:
        a, b = pd.read_csv(fa), pd.read_csv(fb)
        for frame, path in ((a, fa), (b, fb)):
            missing = [c for c in KEYS + metrics if c not in frame.columns]
            if missing:
                raise ValueError(
                    f"{path}: no column {missing[0]!r}; columns: {list(frame.columns)}"
                )
        if len(a) != len(b) or not a[KEYS].reset_index(drop=True).equals(
            b[KEYS].reset_index(drop=True)
        ):
            raise ValueError(f"{fa} and {fb} do not hold the same episodes ({', '.join(KEYS)})")
        row = a[KEYS].copy()
        for m in metrics:
            row[f"a_{m}"] = a[m].astype(float).to_numpy()
            row[f"b_{m}"] = b[m].astype(float).to_numpy()
        frames.append(row)
    return pd.concat(frames, ignore_index=True)


def summarize(paired: pd.DataFrame, metrics: list[str]) -> pd.DataFrame:
    """Per task and map and metric: n, the two means, the paired difference and its SE."""
    rows = []
    for (task, map_name), g in paired.groupby(["task", "map"], sort=True):
        for m in metrics:
            d = (g[f"a_{m}"] - g[f"b_{m}"]).to_numpy()
            n = len(d)
            se = float(np.std(d, ddof=1) / np.sqrt(n)) if n > 1 else float("nan")
            diff = float(d.mean())
            rows.append(
                {
                    "task": task,
                    "map": map_name,
                    "metric": m,
                    "n": n,
                    "a": float(g[f"a_{m}"].mean()),
                    "b": float(g[f"b_{m}"].mean()),
                    "diff": diff,
                    "se": se,
                    "z": diff / se if se > 0 else float("nan"),
                }
            )
    return pd.DataFrame(rows)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("a", type=Path, help="folder of attn eval results (the new models)")
    parser.add_argument("b", type=Path, help="folder laid out alike (the models compared with)")
    parser.add_argument("--metrics", nargs="+", default=["discovered", "collisions"])
    parser.add_argument("--out", type=Path, default=None, help="write the table as CSV")
    args = parser.parse_args(argv)
    try:
        for root in (args.a, args.b):
            if not root.is_dir():
                raise ValueError(f"{root}: not a folder")
        table = summarize(paired_frame(pair_files(args.a, args.b), args.metrics), args.metrics)
    except ValueError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    print(table.to_string(index=False, float_format=lambda x: f"{x:.3f}"))
    if args.out is not None:
        from attn_cli.io import atomic_write_text

        atomic_write_text(args.out, table.to_csv(index=False))
    return 0


if __name__ == "__main__":
    sys.exit(main())
