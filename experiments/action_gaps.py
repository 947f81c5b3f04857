"""How far apart are the action values, next to how much they move between snapshots, with the
target in sight and out of it?

While the target is out of sight the reward (minus the belief's log-determinant) does not
depend on the action, so actions differ only through when the target will be seen again.
If that difference is small next to how much the values move from one snapshot to the next,
the greedy action out of sight is decided by noise and changes from snapshot to snapshot, as
the validation curves do. This script measures it: fixed states (``--episodes`` episodes of
the training setting, acted by one model epsilon-greedily with ``--eps``), then for every
snapshot of the run, separately for states with the target observed and not:

- ``gap``: median gap between the best and the second-best mean Q;
- ``drift``: median |max_a mu_k(s, a) - max_a mu_{k-1}(s, a)| from the previous snapshot;
- ``adv_drift``: median over states of max_a |A_k(s, a) - A_{k-1}(s, a)|, A being mu minus its
  mean over actions (what decides the greedy action, unlike ``drift``);
- ``flip``: share of states whose greedy action differs from the previous snapshot's;
- ``top_action``: share of the most frequent greedy action.

    .venv/bin/python experiments/action_gaps.py RUN --out gaps.csv
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import torch

from attn_cli.agents import checkpoint as C
from attn_cli.env.tracking_env import TargetTrackingEnv
from attn_cli.io import atomic_write_text
from attn_cli.policies.learned import epsilon_greedy_action


def collect_states(net, episodes: int, eps: float, seed: int = 10_000):
    """Observations of ``episodes`` training-setting episodes acted by ``net``
    epsilon-greedily, and whether the target was observed at each."""
    env = TargetTrackingEnv(map="dynamic")
    maps, feats, seen = [], [], []
    rng = np.random.default_rng(seed)
    for ep in range(episodes):
        obs, info = env.reset(seed=seed + ep)
        done = False
        while not done:
            maps.append(obs["maps"].copy())
            feats.append(obs["features"].copy())
            seen.append(bool(np.all(info.get("observed", [False]))))
            a = epsilon_greedy_action(net, obs, rng, eps)
            obs, _, term, trunc, info = env.step(a)
            done = term or trunc
    env.close()
    return (
        torch.as_tensor(np.stack(maps), dtype=torch.float32),
        torch.as_tensor(np.stack(feats), dtype=torch.float32),
        np.array(seen),
    )


@torch.no_grad()
def values(net, maps, feats, batch: int = 500) -> np.ndarray:
    out = [net(maps[i : i + batch], feats[i : i + batch]) for i in range(0, len(maps), batch)]
    return torch.cat(out)[:, : net.num_actions].numpy().astype(np.float64)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("run", type=Path)
    ap.add_argument("--episodes", type=int, default=20)
    ap.add_argument("--eps", type=float, default=0.2)
    ap.add_argument("--out", type=Path, required=True)
    args = ap.parse_args(argv)
    torch.set_num_threads(1)
    snaps = sorted((args.run / "snapshots").glob("step_*.pt"))
    behaviour = C.network_from(C.load(args.run / "model.pt"))
    maps, feats, seen = collect_states(behaviour, args.episodes, args.eps)
    rows, prev = [], None
    for path in snaps:
        ckpt = C.load(path)
        mu = values(C.network_from(ckpt), maps, feats)
        top = np.sort(mu, axis=1)
        adv = mu - mu.mean(axis=1, keepdims=True)
        greedy = mu.argmax(axis=1)
        for group, mask in (("seen", seen), ("unseen", ~seen)):
            if not mask.any():
                continue
            row = {
                "step": int(ckpt.get("step", -1)),
                "states": group,
                "n": int(mask.sum()),
                "gap": float(np.median(top[mask, -1] - top[mask, -2])),
                "top_action": float(np.bincount(greedy[mask]).max() / mask.sum()),
            }
            if prev is not None:
                row["drift"] = float(np.median(np.abs(top[mask, -1] - prev[0][mask])))
                row["adv_drift"] = float(np.median(np.abs(adv[mask] - prev[2][mask]).max(axis=1)))
                row["flip"] = float(np.mean(greedy[mask] != prev[1][mask]))
            rows.append(row)
        prev = (top[:, -1], greedy, adv)
    df = pd.DataFrame(rows)
    atomic_write_text(args.out, df.to_csv(index=False))
    print(df.round(3).to_string(index=False))
    return 0


if __name__ == "__main__":
    sys.exit(main())
