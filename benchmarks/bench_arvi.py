"""ARVI speed: nodes generated and expanded per second, and how far the anytime search gets in
its 0.5 s budget: passes completed, the last δ and its crossing radius (the spacing of the
open nodes), and the deepest depth refined beyond the greedy pass.

Scenarios: open space with one target 8 m ahead, and the starts of the first in-sight and
two-target evaluation episodes on the obstacle maps.

    python benchmarks/bench_arvi.py [--budget 0.5] [--repeats 5]
"""

from __future__ import annotations

import argparse
import math
import statistics

from attn_cli.env.tracking_env import TargetTrackingEnv
from attn_cli.evaluation.episodes import stored_set
from attn_cli.evaluation.tasks import load_task
from attn_cli.policies.arvi import ARVIConfig, ARVIPlanner


def scenarios():
    env = TargetTrackingEnv(map="empty", frozen=True)
    _, info = env.reset(
        seed=0,
        options={"episode": {"agent": [30.0, 36.2, 0.0], "beliefs": [[38.0, 36.2]],
                             "targets": [[38.0, 36.2]]}},
    )  # fmt: skip
    yield "open space, target 8 m ahead", env, info
    for name in ("in_sight", "two_target"):
        task = load_task(name)
        env = task.make_env()
        _, info = env.reset(seed=0, options={"episode": stored_set(task).episode(0)})
        yield f"{name} episode 0", env, info


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--budget", type=float, default=0.5)
    p.add_argument("--repeats", type=int, default=5)
    a = p.parse_args()
    print(
        f"{'scenario':<30}{'nodes/s':>10}{'expanded/s':>12}{'nodes':>9}{'passes':>8}"
        f"{'delta':>7}{'spacing m':>11}{'depth':>7}{'greedy ms':>11}{'plan s':>8}"
    )
    for name, env, info in scenarios():
        cfg = ARVIConfig(budget_s=a.budget)
        planner = ARVIPlanner(cfg, env.grid, env.is_collision, env.q_b, env.sensor_range, env.fov)
        runs = []
        for _ in range(a.repeats):
            r = planner.plan(info["agent_pose"], info["belief_mean"], info["belief_cov"])
            runs.append(r)
        med = statistics.median
        nodes = med(r.nodes for r in runs)
        expanded = med(r.expanded for r in runs)
        elapsed = med(r.elapsed_s for r in runs)
        delta = med(r.delta for r in runs)
        spacing = math.sqrt(max(delta * delta - 1.0, 0.0))
        depth = med(
            max((t for t, k in enumerate(r.opened_per_depth) if k > 1), default=0) for r in runs
        )
        print(
            f"{name:<30}{nodes / elapsed:>10,.0f}{expanded / elapsed:>12,.0f}{nodes:>9,.0f}"
            f"{med(r.passes for r in runs):>8.0f}{delta:>7.2f}{spacing:>11.2f}{depth:>7.0f}"
            f"{1e3 * med(r.greedy_s for r in runs):>11.1f}{elapsed:>8.3f}"
        )


if __name__ == "__main__":
    main()
