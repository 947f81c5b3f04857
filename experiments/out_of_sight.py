"""What does a policy do before it first sees the target? Distance to the belief and actions.

Navigation puts the belief 15-20 m from the robot with the target near it, hidden behind
obstacles; discovery puts the belief 3-10 m away and the target 15-20 m beyond it. Both
measure what a policy does while the target is out of sight. This script replays the first
``--episodes`` episodes of the `large` sets (training obstacles, the evaluation's seed
rule and epsilon) with each agent and reports, up to the first sighting (or the episode's
end):

- ``discovered``: share of episodes in which the target is seen;
- ``d0``, ``d10``, ``d20``, ``d40``: mean robot-to-belief distance [m] at those steps, over
  the episodes not yet discovered at that step (the belief does not move before a sighting;
  navigation's sensor reaches 10 m, so closing the distance is what navigation needs);
- ``closest``: mean over episodes of the smallest distance to the belief before the first
  sighting;
- ``path``: mean distance driven [m] before the first sighting;
- ``still``: share of those steps with v = 0, ``top``: share of the most frequent action,
  ``top_action``: which (v, omega);
- ``collisions``: mean collision attempts per episode (the whole episode).

Agents are given as ``agent=NAME`` (random, greedy, arvi) or as a checkpoint path (ATTN).

    .venv/bin/python experiments/out_of_sight.py greedy random RUN/best.pt RUN/last.pt \
        --episodes 30 --out oos.csv
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import pandas as pd

from attn_cli.io import atomic_write_text

STEPS = (0, 10, 20, 40)


class RecordingPolicy:
    """Wraps a policy and keeps the actions it takes."""

    def __init__(self, policy):
        self.policy, self.actions = policy, []
        self.name = getattr(policy, "name", "policy")

    def reset(self, env, seed):
        self.policy.reset(env, seed)

    def act(self, obs, info):
        a = int(self.policy.act(obs, info))
        self.actions.append(a)
        return a


def make(agent: str, cfg_overrides: list[str]):
    from hydra import compose, initialize_config_dir

    from attn_cli.config import config_dir
    from attn_cli.policies.registry import make_policy

    name, ckpt = (agent, None) if not Path(agent).exists() else ("attn", agent)
    with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3"):
        cfg = compose(config_name="eval", overrides=[f"agent={name}", *cfg_overrides])
    return cfg, make_policy(cfg.agent, checkpoint=ckpt, seed=0)


def summarize(agent: str, task_name: str, episodes: int) -> dict:
    from attn_cli.env.dynamics import action_table
    from attn_cli.evaluation.episodes import resolve_set
    from attn_cli.evaluation.runner import run_episode
    from attn_cli.evaluation.tasks import TaskSpec

    cfg, policy = make(agent, [f"task={task_name}", "task.map=dynamic"])
    task = TaskSpec.from_mapping(cfg.task)
    eps, _ = resolve_set(task, "large", episodes)
    env = task.make_env(cfg.env, episode_length=eps.paths.shape[2])
    rec_policy = RecordingPolicy(policy)
    at = {t: [] for t in STEPS}
    found, closest, path, coll, before = [], [], [], [], []
    for k in range(len(eps)):
        n0 = len(rec_policy.actions)
        rec = run_episode(env, rec_policy, eps, k, task, 0)
        acts = rec_policy.actions[n0:]
        seen = rec.observed[:, 0]
        first = int(np.argmax(seen)) if seen.any() else len(seen)  # state index of the sighting
        d = np.linalg.norm(rec.agent_pose[:, :2] - rec.belief_xy[:, 0], axis=1)
        for t in STEPS:
            if t < first:
                at[t].append(d[t])
        found.append(bool(seen.any()))
        closest.append(float(d[: max(first, 1)].min()))
        steps = np.linalg.norm(np.diff(rec.agent_pose[:, :2], axis=0), axis=1)
        path.append(float(steps[: max(first - 1, 0)].sum()))
        before += acts[: max(first - 1, 0)]
        coll.append(rec.collisions)
    table = action_table()
    counts = np.bincount(before, minlength=len(table)) if before else np.zeros(len(table))
    top = int(counts.argmax())
    n = max(1, len(before))
    v, w = table[top]
    return {
        "agent": agent,
        "task": task_name,
        "episodes": len(eps),
        "discovered": float(np.mean(found)),
        **{f"d{t}": float(np.mean(at[t])) if at[t] else np.nan for t in STEPS},
        "closest": float(np.mean(closest)),
        "path": float(np.mean(path)),
        "still": float(counts[table[:, 0] == 0].sum() / n),
        "top": float(counts[top] / n),
        "top_action": f"({v:g}, {w:+.2f})",
        "collisions": float(np.mean(coll)),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("agents", nargs="+", help="agent names (random, greedy, arvi) or checkpoints")
    ap.add_argument("--tasks", nargs="+", default=["navigation", "discovery"])
    ap.add_argument("--episodes", type=int, default=30)
    ap.add_argument("--out", type=Path, required=True)
    args = ap.parse_args(argv)
    rows = [summarize(a, t, args.episodes) for t in args.tasks for a in args.agents]
    df = pd.DataFrame(rows)
    atomic_write_text(args.out, df.to_csv(index=False))
    with pd.option_context("display.width", 200, "display.max_columns", 30):
        print(df.round(2).to_string(index=False))
    return 0


if __name__ == "__main__":
    sys.exit(main())
