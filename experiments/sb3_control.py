"""An outside control: Stable-Baselines3's DQN with the ATTN network on the same environment,
training budget and evaluation as ``attn train``.

If a well-known implementation trained the same way reaches what attn's learner does not (or
fails the same way), the gap lies in the learner (or in the problem). The network is the
paper's (conv 20@4x4/3, conv 40@3x3/2, SAME padding, features concatenated, 3 x 512 ReLU),
used as SB3's features extractor, with SB3's linear Q head on top. The final weights are
evaluated, epsilon-greedy with epsilon 0.05 as the reference evaluated, on attn's 100-episode
navigation and discovery sets (training and unseen obstacles), through attn's episode runner.

Install the optional group first: ``.venv/bin/pip install -e '.[control]'``. Then:

    .venv/bin/python experiments/sb3_control.py --seeds 0 1 2 --steps 30000 \\
        --frozen-fraction 0 --out outputs/control/sb3_dqn

Writes ``OUT/seed<S>/model.zip``, ``OUT/seed<S>/heldout.json`` and ``OUT/results.csv``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch

from attn_cli.agents.network import QNetwork, feature_scale
from attn_cli.env.tracking_env import TargetTrackingEnv
from attn_cli.io import atomic_write_json, atomic_write_text
from attn_cli.policies.base import Policy

HELDOUT = (
    ("navigation", "dynamic"),
    ("navigation", "unseen"),
    ("discovery", "dynamic"),
    ("discovery", "unseen"),
)


class FrozenMix(gym.Wrapper):
    """Resets with targets frozen until first seen in a fraction of episodes (attn train's
    ``frozen_fraction``), drawn from a seeded generator."""

    def __init__(self, env: gym.Env, fraction: float, seed: int) -> None:
        super().__init__(env)
        self.fraction = float(fraction)
        self.rng = np.random.default_rng([seed, 0x5B3])

    def reset(self, *, seed=None, options=None):
        options = dict(options or {})
        options["frozen"] = bool(self.rng.random() < self.fraction)
        return self.env.reset(seed=seed, options=options)


def attn_extractor_class():
    from stable_baselines3.common.torch_layers import BaseFeaturesExtractor

    class AttnExtractor(BaseFeaturesExtractor):
        """The ATTN network up to its last hidden layer (512 features)."""

        def __init__(self, observation_space: gym.spaces.Dict) -> None:
            super().__init__(observation_space, features_dim=512)
            n_feat = int(observation_space["features"].shape[0])
            self.net = QNetwork(
                observation_space["maps"].shape,
                n_feat,
                num_actions=1,
                bayesian=False,
                feature_divisor=feature_scale((n_feat - 2) // 6),
            )

        def forward(self, obs: dict[str, torch.Tensor]) -> torch.Tensor:
            import torch.nn.functional as F

            n = self.net
            x = F.relu(n.conv1(F.pad(obs["maps"], n._pad1)))
            x = F.relu(n.conv2(F.pad(x, n._pad2)))
            f = (obs["features"] / n.feature_divisor).clamp(-n.feature_clip, n.feature_clip)
            return n.mlp(torch.cat([x.flatten(1), f], dim=1))

    return AttnExtractor


class SB3Policy(Policy):
    """An SB3 model acting epsilon-greedily on its Q-values in attn's episode runner."""

    name = "sb3_dqn"

    def __init__(self, model, test_eps: float = 0.05) -> None:
        self.model = model
        self.test_eps = float(test_eps)

    def act(self, obs, info) -> int:
        if self.test_eps > 0 and self.rng.random() < self.test_eps:
            return int(self.rng.integers(12))
        action, _ = self.model.predict(obs, deterministic=True)
        return int(action)


def evaluate(model, seed: int, test_eps: float, episodes: int | None) -> dict[str, dict]:
    """Discovery rate and collisions on the 100-episode sets, as `attn eval` computes them."""
    from attn_cli.evaluation.episodes import resolve_set
    from attn_cli.evaluation.metrics import episode_metrics, j_bounds
    from attn_cli.evaluation.runner import run_episode
    from attn_cli.evaluation.tasks import load_task

    policy = SB3Policy(model, test_eps)
    out = {}
    for name, map_name in HELDOUT:
        task = load_task(name, {"map": map_name})
        eps, _ = resolve_set(task, "large", episodes)
        env = task.make_env(episode_length=eps.paths.shape[2])
        j_min, j_max = j_bounds(task.q_b_eff, env.episode_length, env.init_cov, env.tau)
        ms = [
            episode_metrics(run_episode(env, policy, eps, k, task, seed), j_min, j_max)
            for k in range(len(eps))
        ]
        out[f"{name}.{map_name}"] = {
            "discovered": float(np.mean([m["discovered"] for m in ms])),
            "collisions": float(np.mean([m["collisions"] for m in ms])),
            "episodes": len(ms),
        }
    return out


def train_one(args: argparse.Namespace, seed: int) -> dict:
    from stable_baselines3 import DQN

    out = Path(args.out) / f"seed{seed}"
    out.mkdir(parents=True, exist_ok=True)
    done = out / "heldout.json"
    if done.is_file():
        return json.loads(done.read_text())
    torch.set_num_threads(1)
    env = FrozenMix(TargetTrackingEnv(map="dynamic"), args.frozen_fraction, seed)
    model = DQN(
        "MultiInputPolicy",
        env,
        learning_rate=args.lr,
        buffer_size=args.buffer,
        learning_starts=500,
        batch_size=args.batch,
        gamma=0.99,
        train_freq=args.train_freq,
        gradient_steps=1,
        target_update_interval=args.target_update,
        exploration_fraction=0.1,
        exploration_final_eps=0.02,
        policy_kwargs={"features_extractor_class": attn_extractor_class(), "net_arch": []},
        seed=seed,
        device="cpu",
        verbose=0,
    )
    t0 = time.perf_counter()
    model.learn(total_timesteps=args.steps, progress_bar=False)
    wall = time.perf_counter() - t0
    model.save(out / "model.zip")
    result = {
        "seed": seed,
        "steps": args.steps,
        "frozen_fraction": args.frozen_fraction,
        "wall_s": wall,
        "hyperparameters": {
            "lr": args.lr,
            "buffer": args.buffer,
            "batch": args.batch,
            "train_freq": args.train_freq,
            "target_update": args.target_update,
        },
        "heldout": evaluate(model, seed, 0.05, args.episodes),
    }
    atomic_write_json(done, result)
    return result


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    p.add_argument("--steps", type=int, default=30000)
    p.add_argument("--frozen-fraction", type=float, default=0.0)
    p.add_argument("--lr", type=float, default=1e-4)
    p.add_argument("--buffer", type=int, default=50000)
    p.add_argument("--batch", type=int, default=32)
    p.add_argument("--train-freq", type=int, default=4)
    p.add_argument("--target-update", type=int, default=1000)
    p.add_argument("--episodes", type=int, default=None, help="first N episodes of each set")
    p.add_argument("--out", default="outputs/control/sb3_dqn")
    args = p.parse_args(argv)
    try:
        import stable_baselines3  # noqa: F401
    except ImportError:
        print("error: install the control group: pip install -e '.[control]'", file=sys.stderr)
        return 2
    if not 0 <= args.frozen_fraction <= 1:
        print(
            f"error: --frozen-fraction={args.frozen_fraction}: must be in [0, 1]", file=sys.stderr
        )
        return 2
    rows = []
    for seed in args.seeds:
        r = train_one(args, seed)
        row = {"seed": seed, "frozen_fraction": r["frozen_fraction"], "steps": r["steps"]}
        for k, v in r["heldout"].items():
            row[f"{k}.discovered"] = v["discovered"]
            row[f"{k}.collisions"] = v["collisions"]
        rows.append(row)
        print(json.dumps(row))
    import pandas as pd

    atomic_write_text(Path(args.out) / "results.csv", pd.DataFrame(rows).to_csv(index=False))
    return 0


if __name__ == "__main__":
    sys.exit(main())
