"""How much the searcher's labels depend on its remembered search goal, on its own episodes
and on a learned model's.

The ``search`` baseline keeps a search goal until it is scanned (``policies/search.py``). On
its own trajectories the robot heads for that goal, so the goal shows in what the robot has
done; on a learner's trajectories (DAgger's rounds, ``teacher_labels``) the goal was picked
from the learner's history, which the network sees only through the visit map's local patch.
At every step this script asks the searcher twice: with its goal memory (the label it gives)
and with a fresh goal chosen at this state, and reports how often the two differ among the
steps where it searches (it holds a goal).

    .venv/bin/python experiments/label_memory.py MODEL.pt --episodes 30

Episodes: the training distribution (``attn train``'s env), seeds 90,000 + k; learned models
act epsilon-greedily with epsilon 0.05, as they are evaluated.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from imitation_control import make, training_setup  # noqa: E402

SEED = 90_000


def label_memory(env, actor, episodes: int, seed: int = SEED) -> dict[str, float]:
    """Drive ``episodes`` episodes with ``actor`` (None: the searcher itself) and count, per
    step, whether the searcher is searching and whether a fresh goal changes its label."""
    teacher = make("search")
    steps = searching = differ = 0
    for k in range(episodes):
        obs, info = env.reset(seed=seed + k)
        teacher.reset(env, seed + k)
        if actor is not None:
            actor.reset(env, seed + k)
        done = False
        while not done:
            fresh = teacher.advise(obs, info)  # the label it gives had it just arrived here
            label = teacher.act(obs, info)
            steps += 1
            if teacher._goal is not None:
                searching += 1
                differ += int(fresh != label)
            action = label if actor is None else int(actor.act(obs, info))
            obs, _, term, trunc, info = env.step(action)
            done = term or trunc
    return {
        "steps": steps,
        "search_share": searching / steps,
        "differ_share": differ / max(searching, 1),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("models", nargs="*", help="model files to drive the episodes")
    ap.add_argument("--episodes", type=int, default=30)
    args = ap.parse_args(argv)
    import torch

    torch.set_num_threads(1)
    env, _, _ = training_setup([])
    for name, actor in [("searcher", None), *[(m, make(m)) for m in args.models]]:
        r = label_memory(env, actor, args.episodes)
        print(
            f"{name}: {r['steps']} steps, searching on {r['search_share']:.2f}, "
            f"a fresh goal changes the label on {r['differ_share']:.2f} of those"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
