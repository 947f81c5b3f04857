"""How far the learned values are from the returns that follow them, per model.

For each model (e.g. a run's ``snapshots/step_*.pt``), run fixed episodes of the training
setting (moving targets, training obstacles), acting as evaluation does (epsilon 0.05 on the
mean Q), and record at each step the greedy action, max_a mu(s, a), the gap to the second
best action and the reward. Reported per model:

- ``q_max``: mean of max_a mu(s_t, a) over the first ``--horizon`` steps of each episode;
- ``ret``: mean discounted return from those steps to the episode's end (100 steps, so the
  tail beyond it is cut; compare models with each other, not with 1);
- ``slope``: least-squares slope of max mu on that return across steps and episodes;
- ``gap``: median gap between the best and the second-best mean;
- ``top_action``: the share of the most frequent greedy action (1.0: one action everywhere).

Damped value iteration predicts the slope: a backup that moves a value a fraction alpha of
the way to its target, K times, closes 1 - (1 - alpha (1 - gamma))^K of the gap from the
initial value (about 0.18 for ADFQ's alpha = 1/3 and K = 60 target copies; 0.45 for DQN's
alpha = 1).

    .venv/bin/python experiments/value_calibration.py RUN/snapshots/step_*.pt --out calib.csv
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import torch

from attn_cli.agents import checkpoint as C
from attn_cli.agents.network import obs_tensors
from attn_cli.env.tracking_env import TargetTrackingEnv
from attn_cli.io import atomic_write_text


def calibrate(path: Path, episodes: int, horizon: int, gamma: float = 0.99) -> dict:
    ckpt = C.load(path)
    net = C.network_from(ckpt)
    net.eval()
    A = net.num_actions
    env = TargetTrackingEnv(map="dynamic")
    q_all, g_all, gaps, acts = [], [], [], []
    for ep in range(episodes):
        obs, _ = env.reset(seed=10_000 + ep)
        rng = np.random.default_rng(ep)
        qs, rs = [], []
        done = False
        while not done:
            with torch.no_grad():
                mu = net(*obs_tensors(obs))[0, :A].numpy().astype(np.float64)
            order = np.sort(mu)
            qs.append(order[-1])
            gaps.append(order[-1] - order[-2])
            a = int(np.argmax(mu))
            acts.append(a)
            if rng.random() < 0.05:
                a = int(rng.integers(A))
            obs, r, term, trunc, _ = env.step(a)
            rs.append(float(r))
            done = term or trunc
        g = np.zeros(len(rs))
        acc = 0.0
        for t in range(len(rs) - 1, -1, -1):
            acc = rs[t] + gamma * acc
            g[t] = acc
        q_all += qs[:horizon]
        g_all += list(g[:horizon])
    q, g = np.array(q_all), np.array(g_all)
    gc = g - g.mean()
    slope = float((gc * (q - q.mean())).sum() / max((gc**2).sum(), 1e-12))
    counts = np.bincount(acts, minlength=A)
    return {
        "model": str(path),
        "step": int(ckpt.get("step", -1)),
        "q_max": float(q.mean()),
        "ret": float(g.mean()),
        "slope": slope,
        "gap": float(np.median(gaps)),
        "top_action": float(counts.max() / counts.sum()),
    }


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("models", nargs="+")
    p.add_argument("--episodes", type=int, default=10)
    p.add_argument("--horizon", type=int, default=40, help="steps per episode that count")
    p.add_argument("--out", default=None, help="CSV file to write")
    a = p.parse_args(argv)
    torch.set_num_threads(1)
    rows = []
    for m in a.models:
        r = calibrate(Path(m), a.episodes, a.horizon)
        rows.append(r)
        print(
            f"{r['model']}: step {r['step']} q_max {r['q_max']:.1f} return {r['ret']:.1f} "
            f"slope {r['slope']:.3f} gap {r['gap']:.3f} top action {r['top_action']:.2f}"
        )
    if a.out:
        import pandas as pd

        atomic_write_text(a.out, pd.DataFrame(rows).to_csv(index=False))
    return 0


if __name__ == "__main__":
    sys.exit(main())
