"""Learning from demonstrations: the teacher's demonstrations, DQfD's pre-training on them,
and DAgger's rounds (the learner acts, the teacher labels), for a ``Trainer`` whose run sets
``demo_steps`` (``RunConfig``: ``teacher``, ``pretrain_steps``, ``pretrain_td``,
``dagger_rounds``, ``dagger_steps``, ``teacher_memory``).

The phase runs once, at step 0, before the training loop, and resumes between its parts
(:func:`run`); its record goes to ``pretrain.json``.
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING, Any

import numpy as np
import torch

from attn_cli.agents import checkpoint as C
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
    # what follows starts a fresh episode; a checkpoint at the end of the part replays this
    tr.pretraining["reset_rng"] = C.rng_state(tr.rng)
    tr.pretraining["reset_env_rng"] = C.rng_state(tr.env.unwrapped.np_random)
    return *tr._reset(), summary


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


def parts(tr: Trainer) -> int:
    """How many parts the phase has: a recording and a fit per round (0: the teacher's)."""
    return 2 * (1 + tr.run.dagger_rounds)


def run(tr: Trainer):
    """The whole phase, in parts: recording the teacher's demonstrations, DQfD's pre-training
    on them (``run.pretrain_steps`` gradient steps, TD plus the large margin; the margin alone
    with ``run.pretrain_td`` false), then for each of ``run.dagger_rounds`` DAgger rounds its
    recording (the network acts, the teacher labels) and its refit (as many gradient steps
    again, on everything so far). Returns the first training episode's start, or None when
    Ctrl-C stopped it between two parts.

    After each part the training state goes to ``checkpoint.pt`` with the phase's progress
    (``tr.pretraining``), and a run resumed from it goes on exactly as if uninterrupted: a
    recording ends by resetting the environment for what follows, so the checkpoint keeps the
    generators' states from before that reset and the resumed run makes it again. The
    record goes to ``pretrain.json``."""
    n = parts(tr)
    st = tr.pretraining
    t0 = time.perf_counter()
    if st is None:
        obs, info = tr._reset(seed=tr.run.seed)
        st = tr.pretraining = {"done": 0, "demonstrations": None, "rounds": [], "losses": []}
        st["wall_s"] = 0.0
    else:  # resumed at the end of a part: the reset that closed the last recording, again
        C.set_rng_state(tr.rng, st["reset_rng"])
        C.set_rng_state(tr.env.unwrapped.np_random, st["reset_env_rng"])
        obs, info = tr._reset()
        C.set_rng_state(tr.rng, st["rng_after"])
    wall_before = st["wall_s"]
    for part in range(st["done"], n):
        k, fitting = divmod(part, 2)
        if not fitting:
            obs, info, summary = record(tr, obs, info, learner=k > 0)
            if k == 0:
                st["demonstrations"] = summary
            else:
                st["rounds"].append(summary)
        else:
            losses = fit(tr, tr.run.pretrain_steps)
            st["losses"] += losses
            if k > 0:  # each round: the learner's episodes and its refit's loss
                st["rounds"][-1] |= tenths(losses)
            if k > 0 and tr.run.progress:
                print(
                    f"DAgger round {k}: the learner collided "
                    f"{st['rounds'][-1]['mean_collisions']:.1f} times per episode; refit "
                    f"{tr.run.pretrain_steps} steps"
                )
        st["done"], st["wall_s"] = part + 1, wall_before + time.perf_counter() - t0
        st["rng_after"] = C.rng_state(tr.rng)
        tr.save_state(0.0)
        if tr._interrupts and part + 1 < n:
            return None
    _write_record(tr, st)
    return obs, info


def _write_record(tr: Trainer, st: dict[str, Any]) -> None:
    losses, demos = st["losses"], st["demonstrations"]
    total = len(losses)
    chunk = max(1, total // 50)  # the loss curve: the mean of each of about 50 chunks
    curve = [
        [min(k + chunk, total), float(np.mean(losses[k : k + chunk]))]
        for k in range(0, total, chunk)
    ]
    log = {
        "demonstrations": demos,
        "pretrain_steps": tr.run.pretrain_steps,
        "dagger_rounds": st["rounds"],  # each: the learner's episodes and its refit's loss
        **tenths(losses),
        "loss_curve": curve,  # [gradient steps so far, mean loss of the chunk ending there]
        "pretrain_wall_s": st["wall_s"],  # demonstrations, fits and rounds, every session
    }
    atomic_write_json(tr.out_dir / "pretrain.json", log)
    if tr.run.progress:
        print(
            f"pre-trained {total} steps on {tr.run.permanent_steps} labelled steps "
            f"(teacher return {demos['mean_return']:.1f} per episode)"
        )
