"""An outside control for attn's PPO: Stable-Baselines3's PPO with the ATTN network as the
shared torso, on the batched simulator, with the PPO baseline's recipe.

If SB3's PPO, trained the same way, learns what attn's PPO does not (or stalls where it
stalls), the gap lies in attn's learner (or in the problem). The same as ``attn train
agent=ppo num_envs=16 agent.reward_norm=true episode_mix.navigation=0.33
episode_mix.discovery=0.33 agent.num_steps=128 agent.num_minibatches=8``:

- 16 batched envs (``attn_cli.env.sb3``), each episode's start drawn as attn's trainer draws
  it (a third navigation starts, a third discovery starts, a third default ones);
- the reward divided by the running SD of the discounted return (``VecNormalize``,
  observations untouched, clipped at 10);
- the ATTN network up to its last hidden layer as SB3's shared features extractor, linear
  policy and value heads, orthogonal initialization;
- rollouts of 128 steps per env, 4 epochs of 8 minibatches, lr 2.5e-4 annealed linearly to 0
  over ``--steps``, gamma 0.99, lambda 0.95, clip 0.2 (the value loss clipped too), entropy
  0.01, value coefficient 0.5, gradient norm 0.5, Adam eps 1e-5.

A model (with its ``VecNormalize`` statistics) is saved every ``--snapshot-every`` steps; a
rerun resumes from the last one (not bit for bit: the episode starts' generator restarts).
Each snapshot is then evaluated, epsilon-greedy (0.05) on the argmax of the policy, on attn's
100-episode navigation and discovery sets (training and unseen obstacles):

    .venv/bin/python experiments/sb3_ppo_control.py --seeds 0 1 2 --steps 1000000 \\
        --snapshot-every 200000 --out outputs/control/sb3_ppo

Writes ``OUT/seed<S>/step<K>.zip``, ``step<K>.vecnormalize.pkl``, ``heldout_<K>.json``,
``OUT/curves.csv`` (one row per seed and snapshot, every seed under OUT) and
``OUT/curves.png`` (the held-out rates against env steps, log axis).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))
from sb3_control import attn_extractor_class, evaluate  # noqa: E402

from attn_cli.io import atomic_write, atomic_write_json, atomic_write_text  # noqa: E402

MIX = {"navigation": 0.33, "discovery": 0.33}


def make_env(num_envs: int, seed: int):
    """The batched simulator as an SB3 VecEnv, episode starts mixed, the reward scaled."""
    from stable_baselines3.common.vec_env import VecNormalize

    from attn_cli.agents.envs import EpisodeStarts
    from attn_cli.env.sb3 import SB3VecEnv
    from attn_cli.env.vector_env import TargetTrackingVectorEnv

    venv = TargetTrackingVectorEnv(num_envs=num_envs, map="dynamic")
    starts, rng = EpisodeStarts(MIX, None), np.random.default_rng([seed, 0x99])
    venv.autoreset_options = lambda i: starts.draw(rng)
    env = SB3VecEnv(venv)
    env.seed(seed)
    return VecNormalize(env, norm_obs=False, norm_reward=True, clip_reward=10.0, gamma=0.99)


def snapshots(out: Path) -> list[int]:
    return sorted(int(p.stem[4:]) for p in out.glob("step*.zip"))


def train_one(args: argparse.Namespace, seed: int) -> Path:
    """Train seed ``seed`` to ``args.steps``, a snapshot every ``args.snapshot_every``."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize

    out = Path(args.out) / f"seed{seed}"
    out.mkdir(parents=True, exist_ok=True)
    torch.set_num_threads(args.threads)
    total = int(args.steps)
    clock = {"model": None}

    def lr(_progress: float) -> float:  # over the whole run, across resumed learn() calls
        done = 0 if clock["model"] is None else clock["model"].num_timesteps
        return args.lr * max(0.0, 1.0 - done / total)

    env = make_env(args.num_envs, seed)
    have = snapshots(out)
    if have:
        last = have[-1]
        env = VecNormalize.load(str(out / f"step{last}.vecnormalize.pkl"), env.venv)
        model = PPO.load(
            out / f"step{last}.zip", env=env, device="cpu", custom_objects={"learning_rate": lr}
        )
        model.lr_schedule = lr
    else:
        model = PPO(
            "MultiInputPolicy",
            env,
            learning_rate=lr,
            n_steps=128,
            batch_size=args.num_envs * 128 // 8,
            n_epochs=4,
            gamma=0.99,
            gae_lambda=0.95,
            clip_range=0.2,
            clip_range_vf=0.2,
            ent_coef=0.01,
            vf_coef=0.5,
            max_grad_norm=0.5,
            policy_kwargs={
                "features_extractor_class": attn_extractor_class(),
                "net_arch": [],
                "optimizer_kwargs": {"eps": 1e-5},
            },
            seed=seed,
            device="cpu",
            verbose=0,
        )
    clock["model"] = model
    while model.num_timesteps < total:
        t0 = time.perf_counter()
        chunk = min(args.snapshot_every, total - model.num_timesteps)
        model.learn(total_timesteps=chunk, reset_num_timesteps=False, progress_bar=False)
        k = int(model.num_timesteps)
        model.save(out / f"step{k}.zip")
        env.save(str(out / f"step{k}.vecnormalize.pkl"))
        print(f"seed {seed}: {k} steps ({chunk / (time.perf_counter() - t0):.0f} steps/s)")
    return out


def evaluate_snapshots(args: argparse.Namespace, seed: int, out: Path) -> None:
    """Hold out each snapshot of ``out`` not held out yet (``heldout_<K>.json``)."""
    from stable_baselines3 import PPO

    for k in snapshots(out):
        done = out / f"heldout_{k}.json"
        if not done.is_file():
            model = PPO.load(out / f"step{k}.zip", device="cpu")
            atomic_write_json(done, evaluate(model, seed, 0.05, args.episodes))


def heldout_rows(root: Path) -> list[dict]:
    """One row per seed folder under ``root`` and held-out snapshot, in seed and step order."""
    seeds = sorted(int(d.name[4:]) for d in root.glob("seed*") if d.name[4:].isdigit())
    rows = []
    for seed in seeds:
        out = root / f"seed{seed}"
        for k in snapshots(out):
            done = out / f"heldout_{k}.json"
            if not done.is_file():
                continue
            row = {"seed": seed, "step": k}
            for name, v in json.loads(done.read_text()).items():
                row[f"{name}.discovered"] = v["discovered"]
                row[f"{name}.collisions"] = v["collisions"]
            rows.append(row)
    return rows


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    p.add_argument("--steps", type=int, default=1_000_000)
    p.add_argument("--snapshot-every", type=int, default=200_000)
    p.add_argument("--num-envs", type=int, default=16)
    p.add_argument("--lr", type=float, default=2.5e-4)
    p.add_argument("--threads", type=int, default=1, help="torch threads")
    p.add_argument("--episodes", type=int, default=None, help="first N episodes of each set")
    p.add_argument("--out", default="outputs/control/sb3_ppo")
    args = p.parse_args(argv)
    try:
        import stable_baselines3  # noqa: F401
    except ImportError:
        print("error: install the control group: pip install -e '.[control]'", file=sys.stderr)
        return 2
    for key in ("steps", "snapshot_every", "num_envs", "threads"):
        if getattr(args, key) < 1:
            print(f"error: --{key.replace('_', '-')}={getattr(args, key)}: must be >= 1",
                  file=sys.stderr)  # fmt: skip
            return 2
    import pandas as pd

    for seed in args.seeds:
        evaluate_snapshots(args, seed, train_one(args, seed))
    # The table and the figure hold every seed held out under OUT, not only this call's.
    curves = pd.DataFrame(heldout_rows(Path(args.out)))
    atomic_write_text(Path(args.out) / "curves.csv", curves.to_csv(index=False))
    plot_curves(curves, Path(args.out) / "curves.png")
    print(curves.to_string(index=False))
    return 0


def plot_curves(curves, path: Path) -> None:
    """Held-out navigation and discovery rates and collisions against env steps (log axis):
    the mean over seeds with a 95 % t band, training obstacles solid, unseen dashed."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from attn_cli.agents.report import log_steps_axis
    from attn_cli.evaluation.robust import mean_band

    fig = Figure(figsize=(12.6, 3.4), layout="constrained")
    FigureCanvasAgg(fig)
    panels = [
        ("navigation", "discovered"),
        ("discovery", "discovered"),
        ("navigation", "collisions"),
    ]
    for i, (task, metric) in enumerate(panels):
        ax = fig.add_subplot(1, len(panels), i + 1)
        for m, style in (("dynamic", "-"), ("unseen", "--")):
            by_step = curves.groupby("step")[f"{task}.{m}.{metric}"]
            steps = np.array(list(by_step.groups))
            mean, half = np.array([mean_band(g.to_numpy(dtype=float)) for _, g in by_step]).T
            seeds = int(by_step.count().max())
            ax.plot(steps, mean, style, label=f"{m} ({seeds} seeds)")
            hi = 1.0 if metric == "discovered" else np.inf
            ax.fill_between(
                steps, np.clip(mean - half, 0, hi), np.clip(mean + half, 0, hi), alpha=0.2
            )
        ax.set_title(f"SB3 PPO, {task}: {metric}")
        ax.set_xlabel("training step (env steps)")
        log_steps_axis(ax)
        ax.grid(alpha=0.3)
    fig.axes[0].legend(fontsize=7)
    atomic_write(path, lambda f: fig.savefig(f, format="png", dpi=110))


if __name__ == "__main__":
    sys.exit(main())
