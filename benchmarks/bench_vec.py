"""The batched simulator's speed, as ratios measured in the same run (these machines are
shared; the load average is printed before and after).

Figures (issue: a batched simulator), each the best of 3 timed blocks (the slower blocks
measure the neighbours on a shared machine):
- steps per CPU-second of the batched env at N = 64 on one thread against the single env's,
  both with 100-step episodes and their resets (target: >= 30x);
- wall-clock steps/s at N = 256 on the machine's cores (target: >= 50,000);
- Gymnasium's SyncVectorEnv and AsyncVectorEnv of the single env beside it;
- the first use's compile time (numba, an empty cache) and the cached start;
- ``attn eval`` of the shipped ATTN on a 100-episode set, per episode and batched.

    python benchmarks/bench_vec.py [--steps 300] [--no-eval]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

import attn_cli  # noqa: F401  (registers the env)
from attn_cli import ENV_ID

ROOT = Path(__file__).resolve().parent.parent


def load() -> str:
    return (
        "load average "
        + " ".join(f"{x:.2f}" for x in os.getloadavg())
        + f" on {os.cpu_count()} cores"
    )


def best_of(blocks: int, run) -> tuple[float, float]:
    """(steps per CPU-second, per wall-second) of the fastest of ``blocks`` timed calls of
    ``run() -> steps``: on a shared machine the slow blocks measure the neighbours (as
    ``timeit`` takes its minimum)."""
    best = (0.0, 0.0)
    for _ in range(blocks):
        c0, t0 = time.process_time(), time.perf_counter()
        steps = run()
        cpu, wall = steps / (time.process_time() - c0), steps / (time.perf_counter() - t0)
        best = max(best, (cpu, wall))
    return best


def single_rate(steps: int, blocks: int = 3) -> tuple[float, float]:
    """One env, 100-step episodes with resets: the best of ``blocks`` blocks of ``steps``,
    after a warm-up of two episodes (first calls of compiled helpers, the fan's table)."""
    env = gym.make(ENV_ID)
    env.reset(seed=0)
    acts = np.random.default_rng(0).integers(0, 12, steps)

    def run() -> int:
        for a in acts:
            if env.step(int(a))[3]:
                env.reset()
        return steps

    for a in acts[:200]:
        if env.step(int(a))[3]:
            env.reset()
    return best_of(blocks, run)


def batch_rate(n: int, steps: int, threads: int = 1, blocks: int = 3) -> tuple[float, float]:
    """The batched env at N = n, 100-step episodes with autoreset: the best of ``blocks``
    blocks of ``steps`` batched steps."""
    vec = gym.make_vec(ENV_ID, num_envs=n, vectorization_mode="vector_entry_point", threads=threads)
    vec.reset(seed=0)
    acts = np.random.default_rng(0).integers(0, 12, (steps, n))

    def run() -> int:
        for a in acts:
            vec.step(a)
        return steps * n

    for a in acts[:5]:
        vec.step(a)
    return best_of(blocks, run)


def gym_vector_rate(kind: str, n: int, steps: int) -> float:
    """Wall-clock steps/s of Gymnasium's vector env of the single env."""
    from functools import partial

    from gymnasium.vector import AsyncVectorEnv, AutoresetMode, SyncVectorEnv

    fns = [partial(gym.make, ENV_ID)] * n
    cls = SyncVectorEnv if kind == "sync" else AsyncVectorEnv
    vec = cls(fns, autoreset_mode=AutoresetMode.SAME_STEP)
    vec.reset(seed=0)
    acts = np.random.default_rng(0).integers(0, 12, (steps, n))
    vec.step(acts[0])
    t0 = time.perf_counter()
    for a in acts:
        vec.step(a)
    rate = steps * n / (time.perf_counter() - t0)
    vec.close()
    return rate


def first_use_seconds(cache_dir: str | None) -> float:
    """Seconds from a fresh interpreter's import to the first batched step."""
    code = (
        "import time; t0 = time.perf_counter(); import gymnasium as gym, numpy as np, attn_cli;"
        "v = gym.make_vec('attn/TargetTracking-v0', num_envs=2, "
        "vectorization_mode='vector_entry_point'); v.reset(seed=0); v.step(np.zeros(2, int));"
        "print(time.perf_counter() - t0)"
    )
    env = dict(os.environ)
    if cache_dir is not None:
        env["NUMBA_CACHE_DIR"] = cache_dir
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    return float(out.stdout.strip().splitlines()[-1])


def eval_seconds(num_envs: int, out: Path) -> float:
    t0 = time.perf_counter()
    subprocess.run(
        [
            sys.executable,
            "-m",
            "attn_cli.cli",
            "eval",
            "agent=attn",
            "task=navigation",
            "episode_set=large",
            "progress=false",
            f"num_envs={num_envs}",
            f"hydra.run.dir={out}",
        ],
        check=True,
        capture_output=True,
    )
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=300, help="batched steps per figure")
    ap.add_argument("--no-eval", action="store_true", help="skip the attn eval timings")
    args = ap.parse_args()
    print(f"batched simulator, {load()}")
    cpu1, wall1 = single_rate(1000)
    # Steady state: the obstacle-distance pieces that each reset pastes are computed once per
    # process and library, as a long run's resets first need them (timed here).
    from attn_cli.env.maps import builtin_library
    from attn_cli.env.vector_env import fill_distance_pieces

    t0 = time.process_time()
    count = fill_distance_pieces(builtin_library("dynamic"))
    print(f"obstacle-distance pieces: {count} in {time.process_time() - t0:.2f} CPU-s, once")
    cpu64, wall64 = batch_rate(64, args.steps)
    print(f"single env:             {cpu1:9.0f} steps/CPU-s {wall1:9.0f} steps/s")
    print(
        f"batched, N=64, 1 thread:{cpu64:9.0f} steps/CPU-s {wall64:9.0f} steps/s"
        f"   ratio {cpu64 / cpu1:.1f}x per CPU-second (target >= 30x)"
    )
    for threads in (1, os.cpu_count() or 1):
        _, wall = batch_rate(256, max(args.steps // 3, 50), threads)
        print(f"batched, N=256, {threads} thread(s): {wall:9.0f} steps/s wall (target >= 50,000)")
    print(f"SyncVectorEnv, N=64:    {gym_vector_rate('sync', 64, 50):9.0f} steps/s wall")
    print(f"AsyncVectorEnv, N=8:    {gym_vector_rate('async', 8, 100):9.0f} steps/s wall")
    with tempfile.TemporaryDirectory() as cache:
        cold = first_use_seconds(cache)
        warm = first_use_seconds(cache)
    print(f"first use: {cold:.1f} s with an empty numba cache, {warm:.1f} s cached")
    if not args.no_eval:
        with tempfile.TemporaryDirectory() as tmp:
            one = eval_seconds(1, Path(tmp) / "one")
            many = eval_seconds(100, Path(tmp) / "batch")
        print(
            f"attn eval agent=attn task=navigation episode_set=large (100 episodes): "
            f"{one:.1f} s per episode, {many:.1f} s batched ({one / many:.1f}x)"
        )
    print(f"after: {load()}")


if __name__ == "__main__":
    main()
