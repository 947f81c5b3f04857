"""Learning from demonstrations: the teacher's demonstrations, DQfD's pre-training on them,
and DAgger's rounds (the learner acts, the teacher labels), for a ``Trainer`` whose run sets
``demo_steps`` (``RunConfig``: ``teacher``, ``pretrain_steps``, ``pretrain_td``,
``dagger_rounds``, ``dagger_steps``, ``teacher_memory``).

The phase runs once, at step 0, before the training loop; its record goes to ``pretrain.json``.
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING, Any

import numpy as np
import torch

from attn_cli.io import atomic_write_json
from attn_cli.policies.learned import epsilon_greedy_action

if TYPE_CHECKING:
    from attn_cli.agents.train import Trainer


def tenths(losses: list[float]) -> dict[str, float | None]:
    """The mean loss of the first and of the last tenth of a fit (None without steps)."""
    tenth = max(1, len(losses) // 10)
    first = float(np.mean(losses[:tenth])) if losses else None
    last = float(np.mean(losses[-tenth:])) if losses else None
    return {"loss_first_tenth": first, "loss_last_tenth": last}


def record(tr: Trainer, obs, info, learner: bool = False):
    """DQfD's demonstrations: the teacher acts for ``run.demo_steps`` steps from ``obs``
    (whole episodes of the training distribution, the last one cut short), stored as
    expert transitions in the replay's permanent part. With ``learner`` (a DAgger round,
    ``run.round_steps`` steps) the online network acts instead, epsilon-greedily with
    ``agent.test_eps`` as it is evaluated, and the teacher labels every state. Returns the
    next training episode's start and a record of the episodes."""
    n = tr.run.round_steps if learner else tr.run.demo_steps
    rets, ret, collisions = [], 0.0, []
    t0 = time.perf_counter()
    who = "the learner, labelled by " if learner else ""
    if tr.run.progress:
        print(f"recording {n} steps of {who}{tr.run.teacher} ...")
    tr.teacher_acts = not learner
    for k in range(n):
        advice = tr._label(obs, info) if learner else int(tr.teacher.act(obs, info))
        if learner:
            with torch.no_grad():
                action = epsilon_greedy_action(tr.online, obs, tr.rng, tr.agent.test_eps)
        else:
            action = advice
        blocked = tr._blocked()
        obs2, reward, terminated, truncated, info = tr.env.step(action)
        end = terminated or truncated or k == n - 1
        tr.store(obs, action, reward, obs2, terminated, end, label=advice, blocked=blocked)
        obs, ret = obs2, ret + float(reward)
        if end:
            rets.append(ret)
            collisions.append(int(info.get("num_collisions", 0)))
            ret = 0.0
            obs, info = tr._reset()
            tr.teacher_acts = not learner
    summary = {
        "actor": "learner" if learner else tr.run.teacher,
        "teacher": tr.run.teacher,
        "steps": n,
        "episodes": len(rets),
        "mean_return": float(np.mean(rets)),
        "mean_collisions": float(np.mean(collisions)),
        "wall_s": time.perf_counter() - t0,
    }
    return *tr._reset(), summary  # the next episode starts fresh


def fit(tr: Trainer, steps: int) -> list[float]:
    """``steps`` gradient steps on the replay so far (the pre-training's loss), the target
    network copied on its usual period and once at the end; returns the losses."""
    losses = []
    for k in range(steps):
        losses.append(tr.learn(0, td=tr.run.pretrain_td)["loss"])
        if tr.target_due(k + 1):
            tr.update_target()
    if steps:
        tr.update_target()  # what follows starts from the pre-trained targets
    return losses


def pretrain(tr: Trainer, obs, info, demos: dict[str, Any]):
    """DQfD's pre-training: ``run.pretrain_steps`` gradient steps on the demonstrations
    alone (the same loss as later, TD plus the large margin; without TD with
    ``run.pretrain_td`` false), then ``run.dagger_rounds`` DAgger rounds (the network
    acts, the teacher labels, as many gradient steps again on everything so far). The
    record, with ``demos``, goes to ``pretrain.json``; returns the next episode's start."""
    steps = tr.run.pretrain_steps
    t0 = time.perf_counter()
    losses = fit(tr, steps)
    rounds = []
    for _ in range(tr.run.dagger_rounds):
        obs, info, labelled = record(tr, obs, info, learner=True)
        refit = fit(tr, steps)
        rounds.append(labelled | tenths(refit))
        losses += refit
        if tr.run.progress:
            print(
                f"DAgger round {len(rounds)}: the learner collided "
                f"{labelled['mean_collisions']:.1f} times per episode; refit {steps} steps"
            )
    total = len(losses)
    chunk = max(1, total // 50)  # the loss curve: the mean of each of about 50 chunks
    curve = [
        [min(k + chunk, total), float(np.mean(losses[k : k + chunk]))]
        for k in range(0, total, chunk)
    ]
    log = {
        "demonstrations": demos,
        "pretrain_steps": steps,
        "dagger_rounds": rounds,  # each: the learner's episodes and its refit's loss
        **tenths(losses),
        "loss_curve": curve,  # [gradient steps so far, mean loss of the chunk ending there]
        "pretrain_wall_s": time.perf_counter() - t0,
    }
    atomic_write_json(tr.out_dir / "pretrain.json", log)
    if tr.run.progress:
        print(
            f"pre-trained {total} steps on {tr.run.permanent_steps} labelled steps "
            f"(teacher return {demos['mean_return']:.1f} per episode)"
        )
    return obs, info
