"""Validation during training: fixed episodes of each task, disjoint from the evaluation sets,
run through the evaluation code exactly as ``attn eval`` runs a model (epsilon-greedy on the
mean Q with ``agent.test_eps``), scored for model selection."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from attn_cli.policies.base import Policy

VALIDATION_SEED = 20201  # validation episodes; the evaluation sets use 20200
PRIMARY = {
    "in_sight": "j_bar",
    "two_target": "j_bar",
    "navigation": "discovered",
    "discovery": "discovered",
}


def default_eval_tasks(num_targets: int) -> list[str]:
    """The validation tasks of a training env with ``num_targets`` targets."""
    return ["in_sight", "navigation", "discovery"] if num_targets == 1 else ["two_target"]


def make_evaluator(
    task_names: list[str],
    episodes: int,
    env_cfg: Mapping[str, Any],
    collision_cost: float = 0.0,
):
    """Validation on fixed episodes of each task, generated from their own seed so that model
    selection never sees the evaluation sets. Score: the mean over tasks of J-bar (in-sight,
    two-target) or the discovery rate (navigation, discovery), minus ``collision_cost`` times
    the mean number of collisions per episode."""
    from attn_cli.evaluation.batch import batch_episode_results
    from attn_cli.evaluation.episodes import generate_set
    from attn_cli.evaluation.runner import episode_results
    from attn_cli.evaluation.tasks import load_task

    sets = []
    for name in task_names:
        task = load_task(name)
        eps = generate_set(task, episodes, set_seed=VALIDATION_SEED)
        sets.append((task, eps, task.make_env(env_cfg, episode_length=eps.paths.shape[2])))

    def evaluate(policy: Policy) -> tuple[list[dict], float]:
        rows, primaries = [], []
        for task, eps, env in sets:
            if getattr(policy, "batchable", False):  # side by side (attn_cli.evaluation.batch)
                runs = batch_episode_results(task, env_cfg, policy, eps, 0, num_envs=len(eps))
                ms = [m for _, _, m, _ in runs]
            else:
                ms = [m for _, _, m in episode_results(env, policy, eps, task, seed=0)]
            row = {"task": task.name, "episodes": len(ms)}
            for k in ("return", "j_bar", "eta", "discovered", "collisions"):
                vals = np.array([float(m[k]) for m in ms])
                row[k] = float(np.nanmean(vals)) if np.isfinite(vals).any() else math.nan
            rows.append(row)
            primaries.append(row[PRIMARY.get(task.name, "j_bar")])
        collisions = float(np.mean([r["collisions"] for r in rows]))
        return rows, float(np.mean(primaries)) - collision_cost * collisions

    return evaluate
