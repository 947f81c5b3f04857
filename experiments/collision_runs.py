"""Where a model's collisions happen: long runs against one wall, or single scrapes?

A colliding move leaves the robot where it was (it only turns), so a policy that pushes
straight into a wall sees nearly the same state again and may push again until an
epsilon-random action gets it out. This script replays a held-out set exactly as
``attn eval`` does (same episodes, seeds and epsilon) and records every step's collision,
then reports per model:

- ``collisions``: collision attempts per episode (``attn eval``'s number);
- ``runs``: runs of consecutive colliding steps per episode, and ``mean_run`` their length;
- ``in_long_runs``: the share of collisions in runs of at least ``--long`` steps;
- ``longest``: the longest run in the set;
- ``straight``: the share of colliding steps whose action turns not at all (omega = 0);
- ``one_cell``: the share of collisions whose move ends in a margin cell that touches a free
  cell (a diagonal neighbour included): a near miss, not a drive into a wall; ``depth`` the
  median distance, in cells, from such an end to the nearest free cell;
- ``by_margin``: the share of the other steps that end in a free cell next to the margin,
  how closely the policy skims the walls (a policy that does so often collides once in a
  while when it misjudges a move by a cell).

Besides checkpoints it replays the map-aware baselines by name, with settings after a
colon (``search``, ``search:edge_cost=0.5,discount_dist=5``): a teacher's ``by_margin`` is what
a network imitating it learns to skim.

With ``--why``, the searcher (``agent=search``) is asked at every step what it advises there
(``Policy.advise``: as if it had just arrived), and the first step of each run is sorted by
cause:

- ``first_random``: the share of runs begun by epsilon's random action (the action is not
  the network's greedy one);
- ``first_greedy_advised``: begun by a greedy action the searcher advises too (the teacher
  would have hit the same wall);
- ``first_greedy_other``: begun by a greedy action the searcher does not advise (the network
  departs from its teacher there); ``advice_rank`` is the mean rank of the searcher's action
  among the network's values at those steps (0: its best);
- ``agree``: for comparison, the share of all greedy steps whose action is the searcher's.

    .venv/bin/python experiments/collision_runs.py RUN/best.pt [MORE.pt ...] \\
        [search:edge_cost=0.5] --task navigation --map dynamic --seed 0 --out runs.csv [--why]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pandas as pd


def run_lengths(flags: np.ndarray) -> list[int]:
    """Lengths of the runs of True in a boolean sequence."""
    runs, n = [], 0
    for f in flags:
        if f:
            n += 1
        elif n:
            runs.append(n)
            n = 0
    if n:
        runs.append(n)
    return runs


def show_rows(rows: list[dict], out: str | None) -> pd.DataFrame:
    """Print the rows as a table and, with ``out``, write them as CSV (atomically)."""
    df = pd.DataFrame(rows)
    print(df.to_string(index=False, float_format=lambda x: f"{x:.2f}"))
    if out:
        from attn_cli.io import atomic_write_text

        atomic_write_text(Path(out), df.to_csv(index=False))
    return df


def agent_overrides(spec: str) -> list[str]:
    """A baseline by name with settings, ``NAME[:KEY=VALUE,...]``, as Hydra overrides of the
    eval config's agent."""
    name, _, settings = spec.partition(":")
    return [f"agent={name}"] + [f"agent.{kv}" for kv in settings.split(",") if kv]


class _CollisionRecorder(gym.Wrapper):
    """Records, per step of the current episode, the action, whether it collided, and how
    far the move's end lies from the collision margin: for a collision, the distance in
    cells to the nearest free cell; otherwise minus the distance to the nearest margin cell."""

    def reset(self, **kwargs):
        from scipy.ndimage import distance_transform_edt

        out = self.env.reset(**kwargs)
        e = self.env.unwrapped
        margin = e.is_collision(e.grid.centres())  # [cy, cx]
        self._depth = distance_transform_edt(margin) - distance_transform_edt(~margin)
        self.flags, self.actions, self.depths, self._before = [], [], [], 0
        return out

    def step(self, action):
        from attn_cli.env.dynamics import se2_step

        e = self.env.unwrapped
        v, w = e.actions[int(action)]
        end = se2_step(e.agent, v, w, e.tau)[:2]
        c = e.grid.cell_of(end)
        ny, nx = self._depth.shape
        self.depths.append(float(self._depth[np.clip(c[1], 0, ny - 1), np.clip(c[0], 0, nx - 1)]))
        obs, reward, terminated, truncated, info = self.env.step(action)
        n = int(info["num_collisions"])
        self.flags.append(n > self._before)
        self.actions.append(int(action))
        self._before = n
        return obs, reward, terminated, truncated, info


class Asking:
    """Lets ``driver`` act (by default the network; the same draws as alone) and records, per
    step, the network's greedy action, the rank of each action in its values and the
    adviser's advice (``Policy.advise``)."""

    def __init__(self, network, adviser, driver=None):
        self.network, self.adviser = network, adviser
        self.driver = network if driver is None else driver

    def reset(self, env, seed: int) -> None:
        self.network.reset(env, seed)
        self.adviser.reset(env, seed)
        if self.driver is not self.network:
            self.driver.reset(env, seed)
        self.greedy, self.advice, self.ranks = [], [], []

    def act(self, obs, info) -> int:
        from attn_cli.policies.learned import mean_q

        q = np.asarray(mean_q(self.network.net, self.network.network_input(obs, info)))
        self.greedy.append(int(np.argmax(q)))
        self.ranks.append(np.argsort(np.argsort(-q)))
        self.advice.append(int(self.adviser.advise(obs, info)))
        return int(self.driver.act(obs, info))


def replay(
    checkpoint: str,
    task_name: str,
    map_name: str,
    seed: int,
    episodes: int | None,
    why: bool = False,
):
    """Per-step collision flags, actions and move ends' depths in the collision margin
    (``_CollisionRecorder``) of the held-out set, each episode run by ``attn eval``'s own
    ``run_episode`` (same episodes, seeds and epsilon); with ``why`` also the greedy actions,
    the searcher's advice and the rank of the advice in the values."""
    from hydra import compose, initialize_config_dir

    from attn_cli.config import config_dir
    from attn_cli.evaluation.episodes import resolve_set
    from attn_cli.evaluation.runner import run_episode
    from attn_cli.evaluation.tasks import TaskSpec
    from attn_cli.policies import make_policy

    if checkpoint.endswith(".pt") or "/" in checkpoint:
        agent = ["agent=attn", f"checkpoint='{checkpoint}'"]
    else:  # a baseline by name, "NAME[:KEY=VALUE,...]"
        if why:
            raise SystemExit(f"--why asks a network for its values; {checkpoint!r} is not one")
        agent = agent_overrides(checkpoint)
    overrides = [
        *agent,
        f"task={task_name}",
        f"task.map={map_name}",
        "episode_set=large",
        f"seed={seed}",
    ]
    with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3"):
        cfg = compose(config_name="eval", overrides=overrides)
    task = TaskSpec.from_mapping(cfg.task)
    policy = make_policy(cfg.agent, checkpoint=cfg.get("checkpoint"), seed=seed)
    if why:
        from attn_cli.policies.search import SearchPolicy

        policy = Asking(policy, SearchPolicy())
    eps_set, _ = resolve_set(task, "large", episodes)
    env = _CollisionRecorder(task.make_env(cfg.env, episode_length=eps_set.paths.shape[2]))
    out = []
    for k in range(len(eps_set)):
        run_episode(env, policy, eps_set, k, task, seed)
        row = (np.array(env.flags, dtype=bool), np.array(env.actions), np.array(env.depths))
        if why:
            row += (np.array(policy.greedy), np.array(policy.advice), np.array(policy.ranks))
        out.append(row)
    omegas = np.asarray(env.unwrapped.actions)[:, 1]  # (v, omega) of each action
    env.close()
    return out, omegas


def run_starts(flags: np.ndarray) -> np.ndarray:
    """The steps at which a run of True begins."""
    f = np.asarray(flags, dtype=bool)
    return np.flatnonzero(f & ~np.concatenate([[False], f[:-1]]))


def causes(episodes) -> dict[str, float]:
    """``--why``'s columns from (flags, actions, depths, greedy, advice, ranks) per episode."""
    kinds, ranks, agree = [], [], []
    for flags, acts, _, greedy, advice, rank in episodes:
        took_greedy = acts == greedy
        agree.extend((greedy == advice)[took_greedy])
        for t in run_starts(flags):
            if not took_greedy[t]:
                kinds.append("random")
            elif acts[t] == advice[t]:
                kinds.append("greedy_advised")
            else:
                kinds.append("greedy_other")
                ranks.append(rank[t][advice[t]])
    n = max(1, len(kinds))
    row = {f"first_{k}": kinds.count(k) / n for k in ("random", "greedy_advised", "greedy_other")}
    row["advice_rank"] = float(np.mean(ranks)) if ranks else float("nan")
    row["agree"] = float(np.mean(agree)) if agree else float("nan")
    return row


def summarize(episodes, omegas, long: int) -> dict[str, float]:
    runs = [r for e in episodes for r in run_lengths(e[0])]
    hits = [a for e in episodes for a in e[1][e[0]]]
    total = max(1, sum(runs))
    row = {
        "collisions": sum(runs) / len(episodes),
        "runs": len(runs) / len(episodes),
        "mean_run": float(np.mean(runs)) if runs else 0.0,
        "in_long_runs": sum(r for r in runs if r >= long) / total,
        "longest": max(runs, default=0),
    }
    if hits:
        row["straight"] = float(np.mean(np.isclose(omegas[np.array(hits)], 0.0)))
        depth = np.concatenate([e[2][e[0]] for e in episodes])
        row["one_cell"] = float(np.mean(depth <= 1.5))
        row["depth"] = float(np.median(depth))
    free = np.concatenate([e[2][~e[0]] for e in episodes])
    row["by_margin"] = float(np.mean((free < 0) & (free >= -1.5)))
    if len(episodes[0]) > 3:
        row |= causes(episodes)
    return row


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("checkpoints", nargs="+")
    p.add_argument("--task", default="navigation")
    p.add_argument("--map", default="dynamic")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--episodes", type=int, default=None, help="first N of the set (all: 100)")
    p.add_argument("--long", type=int, default=5, help="a long run has at least this many")
    p.add_argument("--out", default=None, help="CSV of the rows (default: print only)")
    p.add_argument("--why", action="store_true", help="sort the runs' first steps by cause")
    a = p.parse_args(argv)
    rows = []
    for ck in a.checkpoints:
        eps, omegas = replay(ck, a.task, a.map, a.seed, a.episodes, why=a.why)
        rows.append({"checkpoint": ck, **summarize(eps, omegas, a.long)})
    show_rows(rows, a.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
