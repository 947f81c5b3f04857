"""``attn simulate``: roll out a simple policy in the simulator and record each episode (with
``video=K``, an MP4 of each of the first K, drawn by ``render()``)."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from omegaconf import DictConfig
from tabulate import tabulate

from attn_cli.config import check_bool, check_int, record_job
from attn_cli.env.factory import make_env
from attn_cli.evaluation.video import VideoWriter, check_video, video_suffix
from attn_cli.io import atomic_write, atomic_write_json, atomic_write_text

POLICIES = ("random", "still")
STILL_ACTION = 10  # v = 0, omega = 0


def run_simulation(cfg: DictConfig, out_dir: Path) -> dict[str, Any]:
    """Run ``cfg.episodes`` episodes of ``cfg.policy``; write episodes.csv and summary.json."""
    if cfg.policy not in POLICIES:
        raise ValueError(f"policy={cfg.policy!r} is not one of {list(POLICIES)}")
    check_int("episodes", cfg.episodes, minimum=1)
    check_int("seed", cfg.seed)
    video = check_video(cfg.get("video", 0))
    render_mode = "rgb_array" if check_bool("render", cfg.render) or video else None
    env = make_env(cfg.env, cfg.map.name, render_mode=render_mode)
    record_job(out_dir, cfg)
    env.action_space.seed(int(cfg.seed))
    rows = []
    for ep in range(int(cfg.episodes)):
        seed = int(cfg.seed) + ep
        obs, info = env.reset(seed=seed)
        ret, steps, n_obs, ever = 0.0, 0, 0, bool(info["observed"].any())
        logdets = []
        writer = VideoWriter(out_dir / f"episode_{ep:03d}{video_suffix()}") if ep < video else None
        if writer is not None:
            writer.append(env.render())
        t0, t_render = time.perf_counter(), 0.0
        done = False
        while not done:
            a = env.action_space.sample() if cfg.policy == "random" else STILL_ACTION
            obs, r, term, trunc, info = env.step(a)
            if writer is not None:  # the frames of render(), step by step (not timed)
                t1 = time.perf_counter()
                writer.append(env.render())
                t_render += time.perf_counter() - t1
            ret += r
            steps += 1
            n_obs += int(info["observed"].any())
            ever |= bool(info["observed"].any())
            logdets.append(float(info["logdet_pred"].mean()))
            done = term or trunc
        dt = time.perf_counter() - t0 - t_render
        if writer is not None:
            writer.close()
        rows.append(
            {
                "episode": ep,
                "seed": seed,
                "return": ret,
                "steps": steps,
                "collisions": int(info["num_collisions"]),
                "discovered": ever,
                "observed_fraction": n_obs / steps,
                "mean_logdet_pred": float(np.mean(logdets)),
                "steps_per_s": steps / dt,
            }
        )
        if cfg.render:
            frame = env.render()
            _save_png(out_dir / f"episode_{ep:03d}.png", frame)
    env.close()
    df = pd.DataFrame(rows)
    atomic_write_text(out_dir / "episodes.csv", df.to_csv(index=False))
    summary = {
        "map": str(cfg.map.name),
        "policy": str(cfg.policy),
        "episodes": len(df),
        "num_targets": int(cfg.env.num_targets),
        "mean_return": float(df["return"].mean()),
        "mean_collisions": float(df["collisions"].mean()),
        "discovery_rate": float(df["discovered"].mean()),
        "mean_observed_fraction": float(df["observed_fraction"].mean()),
        "steps_per_s": float(df["steps_per_s"].median()),
    }
    atomic_write_json(out_dir / "summary.json", summary)
    print(tabulate(df, headers="keys", tablefmt="github", floatfmt=".3f", showindex=False))
    print(f"\nsummary written to {out_dir / 'summary.json'}")
    return summary


def _save_png(path: Path, frame: np.ndarray) -> None:
    import matplotlib.image

    atomic_write(path, lambda f: matplotlib.image.imsave(f, frame, format="png"))
