"""ARVI's navigation discovery rate against its node budget, with a learned agent's rate drawn
across it (the paper's ARVI figures depend on how much search ARVI got).

    .venv/bin/attn eval sweep sweep=arvi_budget n_jobs=2          # ARVI at 6 node budgets
    .venv/bin/python experiments/arvi_budget_figure.py outputs/sweeps/arvi_budget \\
        --attn 0.98 1.00 --out docs/figures/arvi_budget.png

``--attn`` gives the learned agent's rate on the training and the unseen obstacles.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from attn_cli.io import atomic_write


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("sweep")
    p.add_argument("--attn", type=float, nargs=2, default=None, metavar=("TRAIN", "UNSEEN"))
    p.add_argument("--paper", type=float, nargs=2, default=(0.40, 0.60), metavar=("TR", "UN"))
    p.add_argument("--out", default="arvi_budget.png")
    a = p.parse_args(argv)
    pts: dict[str, list[tuple[int, float]]] = {"dynamic": [], "unseen": []}
    for s in Path(a.sweep).glob("*/summary.json"):
        d = json.loads(s.read_text())
        if d.get("status") != "ok":
            continue
        nodes = d["config"]["agent"]["budget_nodes"]
        pts[d["config"]["task"]["map"]].append((int(nodes), d["metrics"]["discovered"]["mean"]))
    fig = Figure(figsize=(5.5, 3.6))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    colors = {"dynamic": "tab:orange", "unseen": "tab:green"}
    names = {"dynamic": "training obstacles", "unseen": "unseen obstacles"}
    for i, (m, xs) in enumerate(pts.items()):
        xs.sort()
        ax.plot(
            [x for x, _ in xs], [y for _, y in xs], "o-", color=colors[m], label=f"ARVI, {names[m]}"
        )
        if a.attn is not None:
            ax.axhline(
                a.attn[i], color=colors[m], ls="--", lw=1, label=f"ATTN (shipped), {names[m]}"
            )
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
