"""Evaluation speed: episodes per second of `attn eval` jobs (replay, policy, metrics), the
baselines' decision time per step, and the wall time of the default sweep (the main job).

    python benchmarks/bench_eval.py [--episodes 10] [--no-sweep]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from attn_cli.evaluation.episodes import stored_set
from attn_cli.evaluation.metrics import episode_metrics, j_bounds
from attn_cli.evaluation.runner import run_episode
from attn_cli.evaluation.tasks import load_task
from attn_cli.policies.baselines import GreedyPolicy, RandomPolicy


def job_speed(task_name: str, policy, episodes: int) -> tuple[float, float]:
    """(episodes/s, median decision ms) of one agent on a task's stored episodes."""
    task = load_task(task_name)
    eps = stored_set(task).head(episodes)
    env = task.make_env()
    j_min, j_max = j_bounds(task.q_b_eff)
    t0 = time.perf_counter()
    decide = []
    for k in range(episodes):
        rec = run_episode(env, policy, eps, k, task, 0)
        episode_metrics(rec, j_min, j_max)
        decide.extend(rec.decision_s)
    return episodes / (time.perf_counter() - t0), float(np.median(decide) * 1e3)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--episodes", type=int, default=10)
    p.add_argument("--no-sweep", action="store_true", help="skip the default sweep's timing")
    a = p.parse_args()
    rows = []
    for task in ("in_sight", "navigation", "two_target"):
        for name, pol in (("random", RandomPolicy()), ("greedy", GreedyPolicy())):
            eps_s, ms = job_speed(task, pol, a.episodes)
            rows.append((task, name, eps_s, eps_s * 100, ms))
    print(f"{'task':<12}{'agent':<8}{'episodes/s':>12}{'steps/s':>10}{'decide ms':>11}")
    for task, name, eps_s, steps_s, ms in rows:
        print(f"{task:<12}{name:<8}{eps_s:>12.1f}{steps_s:>10.0f}{ms:>11.3f}")
    if a.no_sweep:
        return
    with tempfile.TemporaryDirectory() as d:
        attn = Path(sys.executable).with_name("attn")
        t0 = time.perf_counter()
        subprocess.run(
            [str(attn), "eval", "sweep", f"hydra.sweep.dir={d}"],
            check=True,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        wall = time.perf_counter() - t0
    print(f"\ndefault sweep (`attn eval sweep`, 48 jobs, 480 episodes): {wall:.1f} s wall")


if __name__ == "__main__":
    main()
