"""Training speed of ATTN (Deep ADFQ) on the CPU, and the trained policy's decision time.

Prints training steps per second once learning has started (acting, env step, replay, one
gradient step with the ADFQ targets; evaluation off), the cost of each part, and the
decision time of a trained network on one observation (the paper reports 0.12 s).

    python benchmarks/bench_train.py [--steps 600] [--threads 1 2]
"""

from __future__ import annotations

import argparse
import tempfile
import time

import numpy as np
import torch

from attn_cli.agents.adfq import posterior_adfq
from attn_cli.agents.config import AgentConfig, RunConfig
from attn_cli.agents.train import Trainer
from attn_cli.env.tracking_env import TargetTrackingEnv
from attn_cli.policies.learned import LearnedPolicy, shipped_models


def _median_ms(fn, n: int) -> float:
    ts = []
    for _ in range(n):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return float(np.median(ts) * 1e3)


def training_speed(threads: int, steps: int, num_targets: int, batch: int) -> dict[str, float]:
    warm = 500
    agent = AgentConfig(learning_starts=warm, batch_size=batch)
    run = RunConfig(
        total_steps=warm + steps,
        eval_episodes=0,
        checkpoint_every=100000,
        threads=threads,
        progress=False,
        tensorboard=False,
    )
    env = TargetTrackingEnv(num_targets=num_targets)
    with tempfile.TemporaryDirectory() as d:
        tr = Trainer(agent, run, env, d)
        tr.train()
        import pandas as pd

        prog = pd.read_csv(f"{d}/progress.csv")
    # Steps per second between the first episode end after learning starts and the last.
    after = prog[prog["step"] > warm + 100]
    first = prog[prog["step"] == after["step"].iloc[0] - 100]
    sps = (after["step"].iloc[-1] - first["step"].iloc[0]) / (
        after["wall_s"].iloc[-1] - first["wall_s"].iloc[0]
    )
    obs, _ = env.reset(seed=1)
    parts = {
        "steps/s": sps,
        "learn ms": _median_ms(lambda: tr.learn(warm + 1), 50),
        "act ms": _median_ms(lambda: tr.act(obs, 0), 200),
        "env step ms": _median_ms(lambda: env.step(int(env.action_space.sample())), 200),
    }
    return parts


def adfq_ms(batch: int) -> float:
    rng = np.random.default_rng(0)
    args = (
        rng.normal(size=batch),
        rng.uniform(0.1, 10, batch),
        rng.normal(size=(batch, 12)),
        rng.uniform(0.1, 10, (batch, 12)),
        rng.normal(size=batch),
    )
    return _median_ms(lambda: posterior_adfq(*args, 0.99), 200)


def decision_ms(threads: int) -> tuple[float, float]:
    """(median, 99th percentile) ms of the shipped ATTN model acting on one observation."""
    torch.set_num_threads(threads)
    env = TargetTrackingEnv()
    pol = LearnedPolicy(name="attn")
    obs, info = env.reset(seed=0)
    pol.reset(env, 0)
    ts = []
    for _ in range(1000):
        t0 = time.perf_counter()
        a = pol.act(obs, info)
        ts.append(time.perf_counter() - t0)
        obs, _, _, trunc, info = env.step(a)
        if trunc:
            obs, info = env.reset()
    return float(np.median(ts) * 1e3), float(np.percentile(ts, 99) * 1e3)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=600, help="training steps timed after warm-up")
    p.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    a = p.parse_args()
    print(f"ADFQ posterior, batch 32: {adfq_ms(32):.2f} ms; batch 64: {adfq_ms(64):.2f} ms")
    print(f"\n{'setting':34s} {'steps/s':>8s} {'learn ms':>9s} {'act ms':>7s} {'env ms':>7s}")
    for n in (1, 2):
        for threads in a.threads:
            r = training_speed(threads, a.steps, n, 32)
            name = f"{n} target(s), batch 32, {threads} thread(s)"
            print(
                f"{name:34s} {r['steps/s']:8.1f} {r['learn ms']:9.2f} {r['act ms']:7.2f} "
                f"{r['env step ms']:7.2f}"
            )
    if shipped_models().get("attn"):
        print("\ntrained ATTN, one observation (1,000 steps of an episode):")
        for threads in a.threads:
            med, p99 = decision_ms(threads)
            print(f"  {threads} thread(s): median {med:.3f} ms, 99th percentile {p99:.3f} ms")


if __name__ == "__main__":
    main()
