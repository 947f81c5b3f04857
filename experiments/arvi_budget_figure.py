"""ARVI's navigation discovery rate against its node budget, with a learned agent's rate drawn
across it (the paper's ARVI figures depend on how much search ARVI got).

    .venv/bin/attn eval sweep sweep=arvi_budget n_jobs=2          # ARVI at 6 node budgets
    .venv/bin/attn eval sweep sweep=rates agent=attn               # the shipped models' rates
    .venv/bin/python experiments/arvi_budget_figure.py outputs/sweeps/arvi_budget \\
        --attn-from outputs/sweeps/rates --out docs/figures/arvi_budget.png

``--attn TRAIN UNSEEN`` gives the learned agent's navigation rates by hand instead;
``--attn-from DIR`` reads them from a folder of ``attn eval`` results (the mean over the
navigation jobs of each obstacle set, seeds pooled). Prints the points it drew.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from attn_cli.io import atomic_write

MAPS = ("dynamic", "unseen")


def _summaries(folder: str | Path):
    for s in sorted(Path(folder).rglob("summary.json")):
        d = json.loads(s.read_text())
        if d.get("status") == "ok" and d["config"]["task"]["name"] == "navigation":
            yield d


def arvi_points(sweep: str | Path) -> dict[str, list[tuple[int, float]]]:
    """(nodes per plan, navigation rate) of every finished ARVI job, per obstacle set."""
    pts: dict[str, list[tuple[int, float]]] = {m: [] for m in MAPS}
    for d in _summaries(sweep):
        nodes = d["config"]["agent"].get("budget_nodes")
        if d["config"]["agent"].get("name") == "arvi" and nodes is not None:
            pts[d["config"]["task"]["map"]].append((int(nodes), d["metrics"]["discovered"]["mean"]))
    return {m: sorted(xs) for m, xs in pts.items()}


def learned_rates(folder: str | Path) -> tuple[float, float] | None:
    """The mean navigation rate on the training and the unseen obstacles over the jobs in
    ``folder`` (each job weighted by its episodes), or None if either set has none."""
    sums = {m: [0.0, 0] for m in MAPS}
    for d in _summaries(folder):
        m, n = d["config"]["task"]["map"], int(d["metrics"]["discovered"]["n"])
        sums[m][0] += d["metrics"]["discovered"]["mean"] * n
        sums[m][1] += n
    if any(n == 0 for _, n in sums.values()):
        return None
    return tuple(s / n for s, n in sums.values())  # type: ignore[return-value]


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("sweep")
    p.add_argument("--attn", type=float, nargs=2, default=None, metavar=("TRAIN", "UNSEEN"))
    p.add_argument("--attn-from", default=None, metavar="DIR")
    p.add_argument("--paper", type=float, nargs=2, default=(0.40, 0.60), metavar=("TR", "UN"))
    p.add_argument("--out", default="arvi_budget.png")
    a = p.parse_args(argv)
    pts = arvi_points(a.sweep)
    if not any(pts.values()):
        print(
            f"error: {a.sweep} holds no finished ARVI navigation job with a node budget "
            "(attn eval sweep sweep=arvi_budget)",
            file=sys.stderr,
        )
        return 2
    attn = a.attn
    if a.attn_from is not None:
        attn = learned_rates(a.attn_from)
        if attn is None:
            print(
                f"error: {a.attn_from} holds no finished navigation job on both obstacle "
                "sets (attn eval sweep sweep=rates agent=attn)",
                file=sys.stderr,
            )
            return 2
    fig = Figure(figsize=(5.5, 3.6))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    colors = {"dynamic": "tab:orange", "unseen": "tab:green"}
    names = {"dynamic": "training obstacles", "unseen": "unseen obstacles"}
    for i, (m, xs) in enumerate(pts.items()):
        print(f"ARVI, {names[m]}: " + ", ".join(f"{x}: {y:.2f}" for x, y in xs))
        ax.plot(
            [x for x, _ in xs], [y for _, y in xs], "o-", color=colors[m], label=f"ARVI, {names[m]}"
        )
        if attn is not None:
            print(f"ATTN, {names[m]}: {attn[i]:.2f}")
            ax.axhline(attn[i], color=colors[m], ls="--", lw=1, label=f"ATTN (shipped), {names[m]}")
        ax.axhline(a.paper[i], color=colors[m], ls=":", lw=1, label=f"paper's ARVI, {names[m]}")
    ax.set_xscale("log")
    ax.set_xlabel("ARVI nodes per plan")
    ax.set_ylabel("navigation discovery rate")
    ax.set_ylim(-0.02, 1.02)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=6.5, loc="lower right")
    fig.tight_layout()
    atomic_write(a.out, lambda f: fig.savefig(f, format="png", dpi=120))
    print(f"wrote {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
