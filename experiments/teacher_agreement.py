"""How often a clone acts as its teacher would, before and after it first sees the target.

The shipped models are the ATTN network fitted to a teacher's actions (docs/training.md).
``heldout_fit.py`` measures that fit on the training distribution; this script measures it
where the evaluation scores it. It replays a held-out set exactly as ``attn eval`` does (same
episodes, seeds and epsilon), asks at every step the network for its greedy action and the
teacher for its advice (``Policy.advise``: for the searcher, a search goal chosen afresh at
this state, the label DAgger's rounds give with ``teacher_memory: false``), and reports per
model and set:

- ``discovered``: the share of episodes in which the driver sees the target;
- ``agree_before`` / ``agree_after``: the share of steps before the first sighting / from it
  on where the network's greedy action is the teacher's advice;
- ``turn_before``: before the sighting, the share where the two turn the same way (the sign
  of omega: left, straight, right), a coarser match (which way round an obstacle);
- ``rank_before``: the mean rank of the advice among the network's values before the
  sighting (0: its best);
- ``steps_before``: the number of steps before the sighting, over the set.

``--driver clone`` (default): the network acts (epsilon 0.05, as evaluated), so the states
are the ones it meets; ``--driver teacher``: the teacher acts (with its goal memory) and the
network is only asked, so the states are the teacher's own.

    .venv/bin/python experiments/teacher_agreement.py MODEL.pt [MORE.pt ...] \\
        --teacher search:discount_dist=5,edge_cost=0.5 --task discovery --map dynamic \\
        --seed 0 [--driver teacher] [--episodes N] [--out rows.csv]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from collision_runs import Asking, agent_overrides, show_rows  # noqa: E402


def replay(
    checkpoint: str,
    teacher: str,
    task_name: str,
    map_name: str,
    seed: int,
    episodes: int | None,
    driver: str = "clone",
):
    """Per episode (greedy, advice, ranks, first), ``first`` the step of the first sighting
    (the episode's length when the target is never seen), and the actions' omegas."""
    from hydra import compose, initialize_config_dir

    from attn_cli.config import config_dir
    from attn_cli.evaluation.episodes import resolve_set
    from attn_cli.evaluation.runner import run_episode
    from attn_cli.evaluation.tasks import TaskSpec
    from attn_cli.policies import make_policy

    if driver not in ("clone", "teacher"):
        raise SystemExit(f"--driver={driver!r}: must be 'clone' or 'teacher'")
    common = [f"task={task_name}", f"task.map={map_name}", "episode_set=large", f"seed={seed}"]
    with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3"):
        net_cfg = compose(
            config_name="eval", overrides=["agent=attn", f"checkpoint='{checkpoint}'", *common]
        )
        teach_cfg = compose(config_name="eval", overrides=[*agent_overrides(teacher), *common])
    network = make_policy(net_cfg.agent, checkpoint=net_cfg.checkpoint, seed=seed)
    # the advice comes from a teacher of its own, so asking never changes how a driving
    # teacher acts
    adviser = make_policy(teach_cfg.agent, seed=seed)
    acting = network if driver == "clone" else make_policy(teach_cfg.agent, seed=seed)
    policy = Asking(network, adviser, acting)
    task = TaskSpec.from_mapping(net_cfg.task)
    eps_set, _ = resolve_set(task, "large", episodes)
    env = task.make_env(net_cfg.env, episode_length=eps_set.paths.shape[2])
    out = []
    for k in range(len(eps_set)):
        rec = run_episode(env, policy, eps_set, k, task, seed)
        # observed[t] is after t steps; the decision at step t sees the state after t steps
        seen = rec.observed[:-1, 0]
        first = int(np.argmax(seen)) if seen.any() else len(seen)
        out.append(
            (
                np.array(policy.greedy),
                np.array(policy.advice),
                np.array(policy.ranks),
                first,
                bool(rec.observed[:, 0].any()),
            )
        )
    omegas = np.asarray(env.unwrapped.actions)[:, 1]
    env.close()
    return out, omegas


def summarize(episodes, omegas) -> dict[str, float]:
    """The columns from (greedy, advice, ranks, first, found) per episode."""
    before, after, turn, rank = [], [], [], []
    for greedy, advice, ranks, first, _ in episodes:
        same = greedy == advice
        before.extend(same[:first])
        after.extend(same[first:])
        turn.extend((np.sign(omegas[greedy]) == np.sign(omegas[advice]))[:first])
        rank.extend(ranks[np.arange(len(advice)), advice][:first])

    def mean(x):
        return float(np.mean(x)) if len(x) else float("nan")

    return {
        "discovered": float(np.mean([e[4] for e in episodes])),
        "agree_before": mean(before),
        "agree_after": mean(after),
        "turn_before": mean(turn),
        "rank_before": mean(rank),
        "steps_before": len(before),
    }


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("checkpoints", nargs="+")
    p.add_argument("--teacher", default="search", help="NAME[:KEY=VALUE,...]")
    p.add_argument("--task", default="discovery")
    p.add_argument("--map", nargs="+", default=["dynamic"])
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--driver", default="clone", help="clone (the network acts) or teacher")
    p.add_argument("--episodes", type=int, default=None, help="first N of the set (all: 100)")
    p.add_argument("--out", default=None, help="CSV of the rows (default: print only)")
    a = p.parse_args(argv)
    rows = []
    for ck in a.checkpoints:
        for m in a.map:
            eps, omegas = replay(ck, a.teacher, a.task, m, a.seed, a.episodes, a.driver)
            rows.append({"checkpoint": ck, "map": m, "driver": a.driver, **summarize(eps, omegas)})
    show_rows(rows, a.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
