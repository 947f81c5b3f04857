"""On-policy rollouts: the storage of one rollout of N envs and T steps, and GAE.

:func:`gae` is the generalized advantage estimate (Schulman et al. 2016) as CleanRL and SB3
compute it, written with the flag of the episode ending *after* step t: the advantage does
not look past an episode's end. A truncated episode (a time limit) is not terminal: its
step's reward already holds gamma V(final obs) (the trainer adds it, as SB3 does), so the
estimate bootstraps there as if the episode went on.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch


def gae(
    rewards: torch.Tensor,
    values: torch.Tensor,
    ended: torch.Tensor,
    last_values: torch.Tensor,
    gamma: float,
    lam: float,
) -> tuple[torch.Tensor, torch.Tensor]:
    """Advantages and returns (advantages + values) of a (T, N) rollout.

    Args:
        rewards, values: (T, N) rewards of step t and V(s_t).
        ended: (T, N) 1 where the episode ended at step t (nothing flows back across it).
        last_values: (N,) V of the observation after the last step.
        gamma, lam: the discount and GAE's lambda.
    """
    T = rewards.shape[0]
    adv = torch.zeros_like(rewards)
    last = torch.zeros_like(last_values)
    for t in reversed(range(T)):
        next_values = last_values if t == T - 1 else values[t + 1]
        going_on = 1.0 - ended[t]
        delta = rewards[t] + gamma * next_values * going_on - values[t]
        last = delta + gamma * lam * going_on * last
        adv[t] = last
    return adv, adv + values


class Rollout:
    """T steps of N envs: observations, actions, their log-probabilities, values, rewards (as
    the learner sees them), episode ends and starts (1 where step t's observation is the first
    of an episode: where a recurrent policy's state was zeroed) and that policy's state, as
    tensors on ``device``."""

    def __init__(
        self,
        num_steps: int,
        num_envs: int,
        map_shape: Sequence[int],
        num_features: int,
        device: torch.device,
        state_size: int = 0,
    ) -> None:
        T, N = int(num_steps), int(num_envs)
        z = lambda *shape: torch.zeros(shape, dtype=torch.float32, device=device)  # noqa: E731
        self.maps = z(T, N, *map_shape)
        self.features = z(T, N, num_features)
        self.actions = torch.zeros((T, N), dtype=torch.long, device=device)
        self.logprobs = z(T, N)
        self.values = z(T, N)
        self.rewards = z(T, N)
        self.ended = z(T, N)
        self.starts = z(T, N)
        # a recurrent policy's (h, c) before step t (before the zeroing at a start)
        self.h = z(T, N, state_size) if state_size else None
        self.c = z(T, N, state_size) if state_size else None

    def add(
        self,
        t: int,
        maps,
        features,
        actions,
        logprobs,
        values,
        rewards,
        ended,
        starts=0.0,
        state=None,
    ) -> None:
        self.maps[t] = maps
        self.features[t] = features
        self.actions[t] = actions
        self.logprobs[t] = logprobs
        self.values[t] = values
        self.rewards[t] = rewards
        self.ended[t] = ended
        self.starts[t] = starts
        if state is not None:
            self.h[t], self.c[t] = state
