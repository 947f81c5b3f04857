"""PPO's end-to-end speed on the batched simulator, beside SB3's PPO on the same env, network and
rollout sizes, and the fraction of the machine's matmul rate each reaches.

Target (issue: learning from the reward): attn's PPO >= 1,500 env steps/s at N = 64 on the
machine's cores. The FLOP floor of an env step is the network's forward pass for acting plus
``update_epochs`` forward and backward passes (about 3 forwards each) for learning; the
fraction is that floor times the measured steps/s over a large float32 matmul's FLOP/s,
measured in the same run. The load average is printed before and after.

    python benchmarks/bench_ppo.py [--num-envs 64] [--updates 3] [--threads 2] [--no-sb3]

Both learners and the matmul run on ``--threads`` torch threads (default: every core).
"""

from __future__ import annotations

import argparse
import csv
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import torch

NUM_STEPS, MINIBATCHES, EPOCHS = 100, 4, 4  # attn's PPO defaults (conf/agent/ppo.yaml)


def load() -> str:
    return "load average " + " ".join(f"{x:.2f}" for x in os.getloadavg())


def forward_flops() -> float:
    """Multiply-adds x 2 of one forward pass of the ATTN network (one observation)."""
    from attn_cli.agents.network import QNetwork

    net = QNetwork((5, 25, 25), 8, num_actions=12, bayesian=False, critic=True)
    flops = 0.0
    x = torch.zeros(1, 5, 25, 25)

    def conv_hook(m, inp, out):
        nonlocal flops
        k = m.kernel_size[0] * m.kernel_size[1] * m.in_channels
        flops += 2.0 * k * out.numel()

    def lin_hook(m, inp, out):
        nonlocal flops
        flops += 2.0 * m.in_features * m.out_features

    hooks = [
        m.register_forward_hook(conv_hook if isinstance(m, torch.nn.Conv2d) else lin_hook)
        for m in net.modules()
        if isinstance(m, torch.nn.Conv2d | torch.nn.Linear)
    ]
    with torch.no_grad():
        net(x, torch.zeros(1, 8))
    for h in hooks:
        h.remove()
    return flops


def matmul_rate() -> float:
    """FLOP/s of a 1024 x 1024 float32 matmul on this process's torch threads."""
    a, b = torch.randn(1024, 1024), torch.randn(1024, 1024)
    a @ b
    t0, n = time.perf_counter(), 0
    while time.perf_counter() - t0 < 1.0:
        a @ b
        n += 1
    return n * 2 * 1024**3 / (time.perf_counter() - t0)


def attn_ppo_rate(num_envs: int, updates: int, threads: int) -> float:
    """Env steps/s of ``attn train agent=ppo`` after its first update (validation off)."""
    with tempfile.TemporaryDirectory() as tmp:
        subprocess.run(
            [
                sys.executable,
                "-m",
                "attn_cli.cli",
                "train",
                "agent=ppo",
                f"num_envs={num_envs}",
                f"threads={threads}",
                f"total_steps={num_envs * NUM_STEPS * updates}",
                "eval_every=1000000000",
                "progress=false",
                "tensorboard=false",
                f"hydra.run.dir={tmp}/run",
            ],
            check=True,
            capture_output=True,
        )
        rows = list(csv.DictReader(open(Path(tmp) / "run" / "updates.csv")))
    first, last = rows[0], rows[-1]
    return (int(last["step"]) - int(first["step"])) / (
        float(last["wall_s"]) - float(first["wall_s"])
    )


def sb3_ppo_rate(num_envs: int, updates: int) -> float:
    """Env steps/s of SB3's PPO on the batched env with the ATTN torso (shared by policy and
    value) and the same rollout, minibatch and epoch sizes."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize

    sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "experiments"))
    from sb3_control import attn_extractor_class

    from attn_cli.env.sb3 import make_sb3_vec_env

    venv = VecNormalize(make_sb3_vec_env(num_envs=num_envs), norm_obs=False)
    model = PPO(
        "MultiInputPolicy",
        venv,
        n_steps=NUM_STEPS,
        n_epochs=EPOCHS,
        batch_size=num_envs * NUM_STEPS // MINIBATCHES,
        seed=0,
        device="cpu",
        policy_kwargs={
            "features_extractor_class": attn_extractor_class(),
            "net_arch": [],
            "share_features_extractor": True,
        },
    )
    model.learn(num_envs * NUM_STEPS)  # the first update (warm-up)
    t0 = time.perf_counter()
    model.learn(num_envs * NUM_STEPS * (updates - 1), reset_num_timesteps=False)
    return num_envs * NUM_STEPS * (updates - 1) / (time.perf_counter() - t0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--num-envs", type=int, default=64)
    ap.add_argument("--updates", type=int, default=3)
    ap.add_argument("--threads", type=int, default=os.cpu_count())
    ap.add_argument("--no-sb3", action="store_true")
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    print(
        f"PPO end to end, N = {args.num_envs}, {args.threads} torch threads, {load()} on "
        f"{os.cpu_count()} cores"
    )
    floor = forward_flops() * (1 + 3 * EPOCHS)
    peak = matmul_rate()
    print(
        f"network: {forward_flops() / 1e6:.1f} MFLOP per forward; floor {floor / 1e6:.0f} "
        f"MFLOP per env step; matmul {peak / 1e9:.1f} GFLOP/s"
    )
    rate = attn_ppo_rate(args.num_envs, args.updates, args.threads)
    print(
        f"attn PPO: {rate:7.0f} env steps/s ({rate * floor / peak:.0%} of the matmul rate; "
        "target >= 1,500 steps/s)"
    )
    if not args.no_sb3:
        sb3 = sb3_ppo_rate(args.num_envs, args.updates)
        print(f"SB3 PPO:  {sb3:7.0f} env steps/s ({sb3 * floor / peak:.0%} of the matmul rate)")
    print(f"after: {load()}")


if __name__ == "__main__":
    main()
