"""Simulator speed: steps per second (random actions, `dynamic` map, one process) and reset
time. Prints the median and the best of several rounds: these machines are shared and noisy,
so the best round is the closest to the code's own cost and the median to what a user sees.

Targets (issue: the simulator): >= 2,000 steps/s with one target, reset < 10 ms.

    python benchmarks/bench_env.py [--steps 5000] [--rounds 5]
"""

from __future__ import annotations

import argparse
import statistics
import time

import gymnasium as gym

import attn_cli  # noqa: F401  (registers the env)
from attn_cli import ENV_ID


def steps_per_second(num_targets: int, steps: int, seed: int) -> float:
    env = gym.make(ENV_ID, num_targets=num_targets, map="dynamic")
    env.reset(seed=seed)
    env.action_space.seed(seed)
    actions = [int(env.action_space.sample()) for _ in range(steps)]
    t0 = time.perf_counter()
    for a in actions:
        _, _, term, trunc, _ = env.step(a)
        if term or trunc:
            env.reset()
    return steps / (time.perf_counter() - t0)


def reset_ms(num_targets: int, resets: int, seed: int) -> float:
    env = gym.make(ENV_ID, num_targets=num_targets, map="dynamic")
    env.reset(seed=seed)
    t0 = time.perf_counter()
    for _ in range(resets):
        env.reset()
    return (time.perf_counter() - t0) / resets * 1e3


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=5000)
    ap.add_argument("--resets", type=int, default=300)
    ap.add_argument("--rounds", type=int, default=5)
    args = ap.parse_args()
    print(f"attn/TargetTracking-v0, map=dynamic, random actions, {args.rounds} rounds")
    print(f"{'figure':<32}{'median':>12}{'best':>12}")
    for n in (1, 2):
        sps = [steps_per_second(n, args.steps, seed=r) for r in range(args.rounds)]
        print(f"{f'steps/s, {n} target(s)':<32}{statistics.median(sps):>12.0f}{max(sps):>12.0f}")
    for n in (1, 2):
        ms = [reset_ms(n, args.resets, seed=r) for r in range(args.rounds)]
        print(f"{f'reset ms, {n} target(s)':<32}{statistics.median(ms):>12.2f}{min(ms):>12.2f}")


if __name__ == "__main__":
    main()
