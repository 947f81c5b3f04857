"""Evaluation on the batched simulator: a fixed set's episodes side by side.

For agents that act on a batch (``Policy.batchable``: random, greedy, the learned networks with
one forward pass), ``attn eval`` runs up to ``num_envs`` episodes of the set at once on
:class:`attn_cli.env.vector_env.TargetTrackingVectorEnv`. Episode k gets the environment and
policy seed of the per-episode path (``episodes.policy_seed``), its explicit start, and one copy
of the policy; the batched simulator reproduces the single one and ``act_batch`` the actions
of ``act``, so each episode's record, metrics and trace are those of the per-episode path
(only the decision times differ).
"""

from __future__ import annotations

import copy
import time
from collections.abc import Iterator, Mapping
from typing import Any

import numpy as np

from attn_cli.evaluation.episodes import EpisodeSet, policy_seed
from attn_cli.evaluation.metrics import EpisodeRecord, episode_metrics, j_bounds
from attn_cli.evaluation.replay import Trace
from attn_cli.evaluation.tasks import TaskSpec
from attn_cli.policies import Policy

# What the records and traces keep of each step's batched info.
_KEPT = (
    "observed",
    "logdet_pred",
    "std_nlogdetcov",
    "agent_pose",
    "target_states",
    "belief_mean",
    "belief_cov",
    "num_collisions",
    "discovered",
)


def batch_episode_results(
    task: TaskSpec,
    env_cfg: Mapping[str, Any] | None,
    policy: Policy,
    episodes: EpisodeSet,
    seed: int,
    first: int = 0,
    num_envs: int = 100,
) -> Iterator[tuple[int, EpisodeRecord, dict[str, Any], Trace]]:
    """Episodes ``first``.. of the set, ``num_envs`` at a time; yields, in episode order,
    (k, its EpisodeRecord, its metrics, its Trace) as ``runner.episode_results`` and the
    trace recorder would."""
    from attn_cli.env.vector_env import TargetTrackingVectorEnv

    length = episodes.paths.shape[2]
    kwargs = task.env_kwargs(env_cfg, episode_length=length)
    ks = list(range(first, len(episodes)))
    for start in range(0, len(ks), num_envs):
        chunk = ks[start : start + num_envs]
        vec = TargetTrackingVectorEnv(num_envs=len(chunk), autoreset_mode="disabled", **kwargs)
        e0 = vec.envs[0]
        j_min, j_max = j_bounds(task.q_b_eff, e0.episode_length, e0.init_cov, e0.tau)
        seeds = [policy_seed(seed, k) for k in chunk]
        obs, info = vec.reset(seed=seeds, options=[{"episode": episodes.episode(k)} for k in chunk])
        policies = [copy.copy(policy) for _ in chunk]
        for p, env, s in zip(policies, vec.envs, seeds, strict=True):
            p.reset(env, s)
        steps = [{k: info[k] for k in _KEPT}]
        rewards = [vec._reward.copy()]  # the reset's, as the trace recorder keeps
        visit_log = [vec._lhist[np.arange(len(chunk)), vec.t].copy()]
        decide = []
        for _ in range(length):
            t0 = time.perf_counter()
            actions = type(policy).act_batch(policies, obs, info)
            decide.append((time.perf_counter() - t0) / len(chunk))
            obs, reward, _, _, info = vec.step(actions)
            steps.append({k: info[k] for k in _KEPT})
            rewards.append(reward)
            visit_log.append(vec._lhist[np.arange(len(chunk)), vec.t].copy())
        hist = {k: np.stack([s[k] for s in steps]) for k in _KEPT}
        rew = np.stack(rewards)
        vlog = np.stack(visit_log)
        for i, k in enumerate(chunk):
            ret = 0.0
            for r in rew[1:, i]:  # summed in step order, as run_episode does
                ret += float(r)
            rec = EpisodeRecord(
                observed=hist["observed"][:, i].astype(bool),
                logdet_pred=hist["logdet_pred"][:, i],
                std_nlogdetcov=hist["std_nlogdetcov"][:, i],
                agent_pose=hist["agent_pose"][:, i],
                target_xy=hist["target_states"][:, i, :, :2],
                belief_xy=hist["belief_mean"][:, i, :, :2],
                collisions=int(hist["num_collisions"][-1, i]),
                ret=ret,
                decision_s=np.array(decide),
            )
            cov = hist["belief_cov"][:, i]
            trace = Trace(
                obstacles=np.array(vec.envs[i].obstacle_indices, dtype=np.int64),
                rotations=np.array(vec.envs[i].obstacle_rotations, dtype=np.float64),
                pose=hist["agent_pose"][:, i].astype(np.float64),
                target=hist["target_states"][:, i].astype(np.float64),
                belief=hist["belief_mean"][:, i].astype(np.float64),
                cov=np.stack([cov[..., :2, :2], cov[..., 2:, 2:]], axis=2),
                reward=rew[:, i].astype(np.float64),
                collisions=hist["num_collisions"][:, i].astype(np.int32),
                discovered=hist["discovered"][:, i].astype(bool),
                observed=hist["observed"][:, i].astype(bool),
                visit_log=vlog[:, i].astype(np.float64),
            )
            yield k, rec, episode_metrics(rec, j_min, j_max), trace
        vec.close()
