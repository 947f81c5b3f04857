"""Can the ATTN network hold a better policy than training finds? A behaviour-cloning control.

Training maximizes the discounted return on the training distribution (`attn train`'s env and
map: q = 0.5, nu_max = 3.5, moving targets, random maps of the training obstacles). If a
simple baseline earns more of that return than the trained models do, and the ATTN network
can imitate that baseline from its own observations, then the observation and the network
are not what limits ATTN: the reinforcement learning is.

This script:

1. runs a teacher (``--teacher``, a registered agent: greedy by default) for ``--steps`` steps
   on the training distribution and records (observation, action);
2. fits the ATTN network (the training config's architecture, with a single Q per action) to
   the teacher's actions by cross-entropy on its outputs, ``--epochs`` passes over 90 % of the
   data, and reports the accuracy on the other 10 %;
3. saves the clone as a model file (``OUT/model.pt``; ``attn eval agent=dqn
   checkpoint=OUT/model.pt`` evaluates it like any trained model);
4. reports, on ``--episodes`` fresh episodes of the training distribution, the return, the
   share of steps with the target observed and the collisions of the teacher, the clone
   (epsilon 0.05, as models are evaluated) and each ``--compare`` model (``--score-only``:
   without steps 1-3).

It is a control, not a training method: the teacher knows the map and the belief, and the
paper's ATTN learns from the reward alone.

    .venv/bin/python experiments/imitation_control.py --out runs/bc_greedy \
        --compare runs/dueling/s0/best.pt --seed 0
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import torch
from omegaconf import OmegaConf

from attn_cli.agents import checkpoint as C
from attn_cli.io import atomic_write_text

DEMO_SEED = 70_000  # episode seeds of the demonstrations: DEMO_SEED + 10,000 seed + k
TEST_SEED = 50_000  # episode seeds of the comparison (disjoint)


def training_setup(overrides: list[str] | None = None):
    """The training env (as ``attn train`` builds it, with ``overrides`` such as
    ``env.frozen=true``) and the agent config."""
    from hydra import compose, initialize_config_dir

    from attn_cli.agents.config import AgentConfig
    from attn_cli.config import config_dir
    from attn_cli.env.factory import env_kwargs
    from attn_cli.env.tracking_env import TargetTrackingEnv

    with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3"):
        cfg = compose(config_name="train", overrides=list(overrides or []))
    env = TargetTrackingEnv(**env_kwargs(cfg.env, str(cfg.map.name)))
    return env, AgentConfig.from_mapping(cfg.agent), cfg


def make(agent: str, test_eps: float = 0.05):
    from attn_cli.policies.registry import make_policy

    if Path(agent).exists():
        return make_policy({"name": "attn", "test_eps": test_eps}, checkpoint=agent)
    return make_policy({"name": agent})


def demonstrations(env, teacher, steps: int, seed: int, actor=None, first_episode: int = 0):
    """``steps`` (observation, teacher action) pairs. With ``actor`` (DAgger, Ross et al.
    2011) the actor's actions drive the episodes and the teacher only labels the states the
    actor visits, so the data covers the actor's own mistakes (near walls, off the path)."""
    maps, feats, acts, k = [], [], [], 10_000 * seed + first_episode
    while len(acts) < steps:
        obs, info = env.reset(seed=DEMO_SEED + k)
        teacher.reset(env, DEMO_SEED + k)
        if actor is not None:
            actor.reset(env, DEMO_SEED + k)
        k += 1
        done = False
        while not done:
            a = int(teacher.act(obs, info))
            maps.append(obs["maps"].astype(np.float16))
            feats.append(obs["features"].copy())
            acts.append(a)
            if actor is not None:
                a = int(actor.act(obs, info))
            obs, _, term, trunc, info = env.step(a)
            done = term or trunc
    data = (
        torch.from_numpy(np.stack(maps)),
        torch.from_numpy(np.stack(feats)),
        torch.as_tensor(acts),
    )
    return data, k - 10_000 * seed


def clone(maps, feats, acts, agent, num_actions: int, epochs: int, seed: int):
    from dataclasses import replace

    from attn_cli.agents.network import QNetwork

    torch.manual_seed(seed)
    # The training config's network with one Q per action (as DQN's), its outputs the logits.
    net = QNetwork.for_agent(
        replace(agent, algo="dqn"), tuple(maps.shape[1:]), feats.shape[1], num_actions
    )
    opt = torch.optim.Adam(net.parameters(), lr=agent.lr)
    rng = np.random.default_rng(seed)
    n = len(acts)
    split = int(0.9 * n)
    for _ in range(epochs):
        perm = rng.permutation(split)
        for i in range(0, split, 64):
            idx = torch.from_numpy(perm[i : i + 64])
            out = net(maps[idx].float(), feats[idx])
            loss = torch.nn.functional.cross_entropy(out, acts[idx])
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
    with torch.no_grad():
        pred = net(maps[split:].float(), feats[split:]).argmax(dim=1)
    return net, float((pred == acts[split:]).float().mean())


def score(env, policy, episodes: int, gamma: float = 0.99) -> dict[str, float]:
    ret, disc, seen, found, coll = [], [], [], [], []
    for k in range(episodes):
        obs, info = env.reset(seed=TEST_SEED + k)
        policy.reset(env, TEST_SEED + k)
        done, r_sum, d_sum, w, o = False, 0.0, 0.0, 1.0, []
        while not done:
            obs, r, term, trunc, info = env.step(int(policy.act(obs, info)))
            r_sum += float(r)
            d_sum += w * float(r)
            w *= gamma
            o.append(bool(np.all(info["observed"])))
            done = term or trunc
        ret.append(r_sum)
        disc.append(d_sum)
        seen.append(float(np.mean(o)))
        found.append(float(any(o)))
        coll.append(int(info["num_collisions"]))
    half = 1.96 * float(np.std(ret, ddof=1)) / np.sqrt(episodes)
    return {
        "return": float(np.mean(ret)),
        "return_ci": half,
        "discounted": float(np.mean(disc)),
        "observed": float(np.mean(seen)),
        "found": float(np.mean(found)),
        "collisions": float(np.mean(coll)),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--teacher", default="greedy")
    ap.add_argument("--steps", type=int, default=20_000)
    ap.add_argument("--epochs", type=int, default=8)
    ap.add_argument("--episodes", type=int, default=40)
    ap.add_argument(
        "--dagger",
        type=int,
        default=0,
        help="DAgger rounds after the first fit: the clone acts, the teacher labels, refit",
    )
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--compare", nargs="*", default=[], help="model files to score alongside")
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument(
        "--override",
        nargs="*",
        default=[],
        help="overrides of the training config, e.g. env.frozen=true 'env.b2t_dist=[15,20]'",
    )
    ap.add_argument(
        "--score-only", action="store_true", help="no cloning: score the teacher and --compare"
    )
    args = ap.parse_args(argv)
    from attn_cli.policies.learned import LearnedPolicy

    torch.set_num_threads(1)
    env, agent, cfg = training_setup(args.override)
    gamma = float(agent.gamma)
    args.out.mkdir(parents=True, exist_ok=True)
    rows = [
        {
            "policy": f"teacher: {args.teacher}",
            **score(env, make(args.teacher), args.episodes, gamma),
        }
    ]
    extra = {}
    if not args.score_only:
        t0 = time.perf_counter()
        teacher = make(args.teacher)
        (maps, feats, acts), used = demonstrations(env, teacher, args.steps, args.seed)
        n_act = int(env.action_space.n)
        net, acc = clone(maps, feats, acts, agent, n_act, args.epochs, args.seed)
        for r in range(args.dagger):
            actor = LearnedPolicy.from_network(net, test_eps=0.05)
            (m2, f2, a2), n = demonstrations(
                env, teacher, args.steps, args.seed, actor=actor, first_episode=used
            )
            used += n
            maps, feats, acts = torch.cat([maps, m2]), torch.cat([feats, f2]), torch.cat([acts, a2])
            # clone() holds out the last 10 %: shuffle so that it mixes both sources (each
            # round fits a fresh network, so earlier fits never saw the held-out part).
            perm = torch.from_numpy(np.random.default_rng(args.seed + r).permutation(len(acts)))
            maps, feats, acts = maps[perm], feats[perm], acts[perm]
            net, acc = clone(maps, feats, acts, agent, n_act, args.epochs, args.seed)
            print(f"DAgger round {r + 1}: {len(acts)} labelled steps, accuracy {acc:.3f}")
        config = {
            "imitation_of": args.teacher,
            "steps": args.steps,
            "epochs": args.epochs,
            "dagger_rounds": args.dagger,
            "seed": args.seed,
            "agent": OmegaConf.to_container(cfg.agent, resolve=True),
        }
        C.save(args.out / "model.pt", C.model_entries("dqn", net, config, step=0))
        took = time.perf_counter() - t0
        print(f"{len(acts)} teacher steps, clone accuracy {acc:.3f} ({took:.0f} s)")
        clone_policy = LearnedPolicy.from_network(net, test_eps=0.05)
        rows.append(
            {
                "policy": f"clone (seed {args.seed})",
                **score(env, clone_policy, args.episodes, gamma),
            }
        )
        extra = {"clone_accuracy": acc, "seed": args.seed}
    rows += [{"policy": p, **score(env, make(p), args.episodes, gamma)} for p in args.compare]
    df = pd.DataFrame(rows).assign(**extra)
    atomic_write_text(args.out / "returns.csv", df.to_csv(index=False))
    print(df.round(3).to_string(index=False))
    return 0


if __name__ == "__main__":
    sys.exit(main())
