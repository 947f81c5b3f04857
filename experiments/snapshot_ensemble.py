"""Does averaging the values of a run's best snapshots act better than its best snapshot alone?

The validation curves swing from one evaluation to the next, and the snapshots that score
well are scattered over the run. A snapshot ensemble (Huang et al. 2017, "Snapshot
Ensembles") acts on the mean over K networks of their mean Q; if the swings are noise around
a common good policy, the average should be steadier than any one of its members.

For each run: the K snapshots with the highest validation score (``eval.csv``), evaluated as
``attn train aggregate --heldout`` evaluates a model (the `large` navigation and discovery
sets, training and unseen obstacles, the run's seed, epsilon-greedy with epsilon 0.05), once
as the ensemble of K and, for reference, once as the best snapshot alone (K = 1 reproduces
the held-out figures of ``best.pt``).

    .venv/bin/python experiments/snapshot_ensemble.py RUN [RUN ...] --k 1 3 5 --out ens.csv
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import torch

from attn_cli.agents import checkpoint as C
from attn_cli.agents.report import HELDOUT_SETS as SETS
from attn_cli.agents.report import run_seed
from attn_cli.io import atomic_write_text
from attn_cli.policies.learned import LearnedPolicy


class MeanQ(torch.nn.Module):
    """The mean output of ``nets``: its mean Q is the mean of theirs, so the project's own
    evaluated policy (``LearnedPolicy.from_network``) acts on it as it acts on one network."""

    def __init__(self, nets):
        super().__init__()
        self.nets = torch.nn.ModuleList(nets)
        self.num_actions = nets[0].num_actions

    def forward(self, maps, features):
        return torch.stack([n(maps, features) for n in self.nets]).mean(dim=0)


def top_snapshots(run: Path, k: int) -> list[tuple[int, float, Path]]:
    ev = pd.read_csv(run / "eval.csv").groupby("step")["score"].first()
    ev = ev.sort_values(ascending=False, kind="stable")
    out = []
    for step, score in ev.items():
        p = run / "snapshots" / f"step_{int(step):06d}.pt"
        if p.is_file():
            out.append((int(step), float(score), p))
        if len(out) == k:
            break
    return out


def evaluate_sets(policy, seed: int, episodes: int | None) -> dict[str, float]:
    from hydra import compose, initialize_config_dir

    from attn_cli.config import config_dir
    from attn_cli.evaluation.episodes import resolve_set
    from attn_cli.evaluation.runner import episode_results
    from attn_cli.evaluation.tasks import TaskSpec

    row = {}
    for task_name, map_name in SETS:
        with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3"):
            cfg = compose(
                config_name="eval", overrides=[f"task={task_name}", f"task.map={map_name}"]
            )
        task = TaskSpec.from_mapping(cfg.task)
        eps, _ = resolve_set(task, "large", episodes)
        env = task.make_env(cfg.env, episode_length=eps.paths.shape[2])
        found, coll = [], []
        for _, _, m in episode_results(env, policy, eps, task, seed):
            found.append(float(m["discovered"]))
            coll.append(float(m["collisions"]))
        env.close()
        row[f"{task_name}.{map_name}.discovered"] = float(np.mean(found))
        row[f"{task_name}.{map_name}.collisions"] = float(np.mean(coll))
    return row


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("runs", nargs="+", type=Path)
    ap.add_argument("--k", type=int, nargs="+", default=[1, 3])
    ap.add_argument("--eps", type=float, default=0.05)
    ap.add_argument("--episodes", type=int, default=None, help="first N of each set (all: 100)")
    ap.add_argument("--out", type=Path, required=True)
    args = ap.parse_args(argv)
    torch.set_num_threads(1)
    rows = []
    for run in args.runs:
        seed = run_seed(run)
        for k in args.k:
            snaps = top_snapshots(run, k)
            nets = [C.network_from(C.load(p)) for _, _, p in snaps]
            policy = LearnedPolicy.from_network(MeanQ(nets).eval(), args.eps)
            row = {
                "run": str(run),
                "seed": seed,
                "k": k,
                "steps": " ".join(str(s) for s, _, _ in snaps),
                **evaluate_sets(policy, seed, args.episodes),
            }
            rates = [row[f"{t}.{m}.discovered"] for t, m in SETS]
            row["mean_rate"] = float(np.mean(rates))
            rows.append(row)
            print({k_: (round(v, 3) if isinstance(v, float) else v) for k_, v in row.items()})
            atomic_write_text(args.out, pd.DataFrame(rows).to_csv(index=False))
    return 0


if __name__ == "__main__":
    sys.exit(main())
