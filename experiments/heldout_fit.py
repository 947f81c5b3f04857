"""How far does the pre-training's fit to its teacher carry to states it was not fitted on?

A training run's replay keeps its labelled states for good (the demonstrations, then the
DAgger rounds' learner states with the teacher's labels). This script holds out every tenth
block of ``--block`` consecutive steps (whole episodes of 100 steps when ``--block`` is a
multiple of 100), fits a fresh network of the run's config with the run's demonstration loss
(``agent.demo_loss`` with ``agent.demo_margin``; Adam at ``agent.lr``, batch
``agent.batch_size``) to a random subset of ``--sizes`` of the rest, and reports the share
of states whose label is the network's argmax, on the fitted states and on the held-out ones
(per part: demonstrations, then each round).

    .venv/bin/python experiments/heldout_fit.py RUN --steps 6000 --sizes 13500 27000 \\
        [--weight-decay 0.05] [--mirror 0.5] [--out rows.jsonl]

RUN is a finished run folder (its ``checkpoint.pt``, which holds the replay and the run's
config). It is a measurement, not a training method.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
import torch


def held_out(n: int, block: int, every: int = 10) -> np.ndarray:
    """True for the states of every ``every``-th block of ``block`` consecutive ones."""
    return (np.arange(n) // block) % every == every - 1


def agreement(net, maps, feats, labels, idx: np.ndarray, num_actions: int) -> np.ndarray:
    """Per state of ``idx``: whether the label is the network's argmax."""
    out = []
    with torch.no_grad():
        for i in range(0, len(idx), 1000):
            j = torch.from_numpy(idx[i : i + 1000])
            q = net(maps[j].float(), feats[j])[:, :num_actions]
            out.append((q.argmax(1) == labels[j]).numpy())
    return np.concatenate(out) if out else np.zeros(0, dtype=bool)


def main(argv: list[str] | None = None) -> int:
    from attn_cli.agents import checkpoint as C
    from attn_cli.agents.augment import Mirror
    from attn_cli.agents.config import AgentConfig, RunConfig
    from attn_cli.agents.losses import DEMO_LOSSES
    from attn_cli.agents.network import QNetwork
    from attn_cli.io import atomic_write_text

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("run")
    p.add_argument("--steps", type=int, default=6000, help="gradient steps per fit")
    p.add_argument("--sizes", type=int, nargs="+", default=[13500, 27000, 54000])
    p.add_argument("--weight-decay", type=float, default=0.0, help="> 0: AdamW")
    p.add_argument(
        "--mirror", type=float, default=0.0, help="share of each batch mirrored left-right"
    )
    p.add_argument("--block", type=int, default=1000)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", default=None, help="the rows as JSON lines")
    a = p.parse_args(argv)
    torch.set_num_threads(1)
    run = Path(a.run)
    ckpt = C.load(run / "checkpoint.pt", expect=C.TRAIN_FORMAT)
    cfg = C.config_of(ckpt)  # the run's own config, as resuming it reads it
    agent = AgentConfig.from_mapping(cfg["agent"])
    rc = RunConfig.from_mapping({k: cfg[k] for k in RunConfig.__dataclass_fields__ if k in cfg})
    n = rc.permanent_steps
    r = ckpt["replay"]
    maps, feats, labels = r["maps"][:n], r["features"][:n], r["labels"][:n]
    num_actions = int(ckpt["net"]["num_actions"])
    part = np.zeros(n, dtype=int)  # 0: demonstrations, k: round k
    for k in range(rc.dagger_rounds):
        part[rc.demo_steps + k * rc.round_steps :] = k + 1
    held = held_out(n, a.block)
    pool, test = np.flatnonzero(~held), np.flatnonzero(held)
    loss_fn = DEMO_LOSSES[agent.demo_loss]
    mirror = Mirror(feats.shape[1], num_actions, a.mirror) if a.mirror > 0 else None
    rows: list[dict] = []
    for size in a.sizes:
        rng = np.random.default_rng(a.seed)
        torch.manual_seed(a.seed)
        sub = rng.choice(pool, size=min(size, len(pool)), replace=False)
        net = QNetwork.for_agent(agent, tuple(maps.shape[1:]), feats.shape[1], num_actions)
        opt_cls = torch.optim.AdamW if a.weight_decay > 0 else torch.optim.Adam
        opt = opt_cls(net.parameters(), lr=agent.lr, weight_decay=a.weight_decay)
        t0 = time.perf_counter()
        for _ in range(a.steps):
            j = torch.from_numpy(rng.choice(sub, agent.batch_size))
            m, f, y = maps[j].float(), feats[j], labels[j]
            if mirror is not None:
                m, f, y = mirror(m, f, y, mirror.draw(len(j), rng))
            q = net(m, f)[:, :num_actions]
            loss = loss_fn(q, y, agent.demo_margin).mean()
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
        on_test = agreement(net, maps, feats, labels, test, num_actions)
        row = {
            "run": str(run),
            "states": int(len(sub)),
            "steps": a.steps,
            "weight_decay": a.weight_decay,
            "mirror": a.mirror,
            "fitted": float(agreement(net, maps, feats, labels, sub[:6000], num_actions).mean()),
            "held_out": float(on_test.mean()),
            "held_out_by_part": [
                float(on_test[part[test] == k].mean()) for k in range(rc.dagger_rounds + 1)
            ],
            "wall_s": time.perf_counter() - t0,
        }
        print(json.dumps(row), flush=True)
        rows.append(row)
        if a.out:  # rewritten whole after each fit: a killed run keeps the rows so far
            atomic_write_text(Path(a.out), "".join(json.dumps(x) + "\n" for x in rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
