"""Rendering speed and what episode videos cost an evaluation.

- frames/s of ``render()`` at the default size (800 x 448), one target, random actions: the
  render alone and with the step (target: >= 30 frames/s);
- frames/s of a replay from a stored trace (what ``video=K`` and ``attn eval replay`` do) and of
  the MP4 encoding;
- the cost of recording the traces that every evaluation job now stores: episodes/s of the same
  episodes run bare and through ``TraceRecorder`` with the per-episode partial file (without
  ``video=`` nothing is rendered; this is all that is added).

Medians and bests of several rounds: these machines are shared and noisy.

    python benchmarks/bench_render.py [--frames 200] [--rounds 3] [--episodes 5]
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from attn_cli.env.tracking_env import TargetTrackingEnv
from attn_cli.evaluation import replay
from attn_cli.evaluation.episodes import stored_set
from attn_cli.evaluation.runner import run_episode
from attn_cli.evaluation.tasks import load_task
from attn_cli.evaluation.video import VideoWriter, video_suffix
from attn_cli.policies.baselines import GreedyPolicy, RandomPolicy


def render_fps(frames: int, seed: int) -> tuple[float, float, replay.Trace]:
    """(frames/s of render() alone, frames/s of step + render, the episode's trace)."""
    env = TargetTrackingEnv(episode_length=frames, render_mode="rgb_array")
    rec = replay.TraceRecorder(env)
    rng = np.random.default_rng(seed)
    rec.reset(seed=seed)
    env.render()  # the first frame builds the figure: not timed
    t_render = 0.0
    t0 = time.perf_counter()
    for _ in range(frames):
        rec.step(int(rng.integers(12)))
        t1 = time.perf_counter()
        env.render()
        t_render += time.perf_counter() - t1
    total = time.perf_counter() - t0
    env.close()
    return frames / t_render, frames / total, rec.pop()


def replay_fps(trace: replay.Trace) -> float:
    env = TargetTrackingEnv(episode_length=trace.steps, render_mode="rgb_array")
    t0 = time.perf_counter()
    n = sum(1 for _ in replay.frames(env, trace))
    return n / (time.perf_counter() - t0)


def encode_fps(trace: replay.Trace) -> float:
    env = TargetTrackingEnv(episode_length=trace.steps, render_mode="rgb_array")
    frames = list(replay.frames(env, trace))
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        with VideoWriter(Path(d) / f"ep{video_suffix()}") as w:
            for f in frames:
                w.append(f)
        return len(frames) / (time.perf_counter() - t0)


def eval_speed(task_name: str, policy, episodes: int, traced: bool) -> float:
    """Episodes/s of a job's episode loop, bare or recording and keeping the traces."""
    task = load_task(task_name)
    eps = stored_set(task).head(episodes)
    env = task.make_env()
    run_env = replay.TraceRecorder(env) if traced else env
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        for k in range(episodes):
            run_episode(run_env, policy, eps, k, task, 0)
            if traced:
                replay.save_partial(Path(d), k, run_env.pop())
        return episodes / (time.perf_counter() - t0)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--frames", type=int, default=200)
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--episodes", type=int, default=5)
    a = p.parse_args()
    runs = [render_fps(a.frames, seed=r) for r in range(a.rounds)]
    alone, with_step = [r[0] for r in runs], [r[1] for r in runs]
    replays = [replay_fps(runs[0][2]) for _ in range(a.rounds)]
    encodes = [encode_fps(runs[0][2]) for _ in range(a.rounds)]
    print(f"render() at 800 x 448, one target, {a.rounds} rounds of {a.frames} frames")
    print(f"{'figure':<40}{'median':>10}{'best':>10}")
    for name, xs in (
        ("frames/s, render() alone", alone),
        ("frames/s, step + render()", with_step),
        ("frames/s, replay from a trace", replays),
        (f"frames/s, {video_suffix()[1:].upper()} encoding", encodes),
    ):
        print(f"{name:<40}{statistics.median(xs):>10.1f}{max(xs):>10.1f}")
    print(
        f"\nevaluation episodes/s without video= ({a.episodes} episodes, {a.rounds} rounds; "
        "traced = TraceRecorder + the partial trace file)"
    )
    print(f"{'task / agent':<24}{'bare':>10}{'traced':>10}{'cost':>9}")
    for task, name, pol in (
        ("in_sight", "random", RandomPolicy()),
        ("in_sight", "greedy", GreedyPolicy()),
        ("navigation", "greedy", GreedyPolicy()),
    ):
        bare, traced = [], []
        for _ in range(a.rounds):  # interleaved, so that load drifts hit both alike
            bare.append(eval_speed(task, pol, a.episodes, traced=False))
            traced.append(eval_speed(task, pol, a.episodes, traced=True))
        b, t = max(bare), max(traced)
        print(f"{f'{task} / {name}':<24}{b:>10.1f}{t:>10.1f}{(b / t - 1) * 100:>8.1f}%")


if __name__ == "__main__":
    main()
