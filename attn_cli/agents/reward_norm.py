"""The return's scale: training rewards divided by the running SD of the discounted return.

What Stable-Baselines3's ``VecNormalize(norm_obs=False, norm_reward=True)`` does (and CleanRL's
``NormalizeReward`` wrapper): each environment keeps its discounted return
``R <- gamma R + r``, reset to 0 when its episode ends; a running mean and variance of those
returns over all environments and steps (Chan et al.'s parallel update, seeded with a
pseudo-count of 1e-4 at mean 0 and variance 1, as SB3's ``RunningMeanStd``); and the reward
the learner sees is ``clip(r / sqrt(var + 1e-8), -clip, clip)``. The mean is tracked, not
subtracted. The return resets on every episode end, truncation included (SB3's rule; CleanRL's
and Gymnasium's wrapper reset it on termination only, and episodes here end by truncation).

Training only: the evaluation, the validation and the logged returns stay the paper's reward.
The statistics are part of a training checkpoint, so a resumed run scales exactly as an
uninterrupted one.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

EPSILON = 1e-8  # added to the variance before the square root (SB3's VecNormalize.epsilon)
PRIOR_COUNT = 1e-4  # the running statistics' pseudo-count at mean 0, variance 1 (SB3's)


class RunningMeanStd:
    """The running mean and (population) variance of a stream of batches."""

    def __init__(self) -> None:
        self.mean = 0.0
        self.var = 1.0
        self.count = PRIOR_COUNT

    def update(self, x: np.ndarray) -> None:
        x = np.asarray(x, dtype=np.float64).ravel()
        n = len(x)
        if n == 0:
            return
        b_mean, b_var = float(x.mean()), float(x.var())
        delta = b_mean - self.mean
        total = self.count + n
        m2 = self.var * self.count + b_var * n + delta * delta * self.count * n / total
        self.mean = self.mean + delta * n / total
        self.var = m2 / total
        self.count = total


class ReturnNormalizer:
    """Scales the rewards of ``num_envs`` environments by the running SD of their discounted
    return.

    Args:
        num_envs: environments stepped together (1 for the value learners).
        gamma: the discount of the return (the learner's).
        clip: scaled rewards are clipped to [-clip, clip] (None: no clip).
    """

    def __init__(self, num_envs: int, gamma: float, clip: float | None = 10.0) -> None:
        self.gamma = float(gamma)
        self.clip = None if clip is None else float(clip)
        self.returns = np.zeros(int(num_envs), dtype=np.float64)
        self.stats = RunningMeanStd()

    @property
    def scale(self) -> float:
        """The divisor of the rewards now: sqrt(var + 1e-8)."""
        return float(np.sqrt(self.stats.var + EPSILON))

    def update(self, rewards, ended) -> None:
        """One step of every environment: its reward and whether its episode ended there."""
        self.returns = self.returns * self.gamma + np.asarray(rewards, dtype=np.float64)
        self.stats.update(self.returns)
        self.returns[np.asarray(ended, dtype=bool)] = 0.0

    def normalize(self, rewards, bound: float | np.ndarray = 1.0) -> np.ndarray:
        """``rewards`` divided by the current scale, clipped to ``clip * bound`` (``bound``:
        how many rewards each one sums, e.g. sum_k gamma^k for an n-step reward)."""
        r = np.asarray(rewards, dtype=np.float64) / self.scale
        if self.clip is not None:
            lim = self.clip * np.asarray(bound, dtype=np.float64)
            r = np.clip(r, -lim, lim)
        return r

    def __call__(self, rewards, ended) -> np.ndarray:
        """Update with this step, then scale its rewards (VecNormalize.step_wait's order)."""
        self.update(rewards, ended)
        return self.normalize(rewards)

    def state_dict(self) -> dict[str, Any]:
        import torch

        return {
            "mean": float(self.stats.mean),
            "var": float(self.stats.var),
            "count": float(self.stats.count),
            "returns": torch.from_numpy(self.returns.copy()),
        }

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        returns = np.asarray(state["returns"], dtype=np.float64)
        if returns.shape != self.returns.shape:
            raise ValueError(
                f"the checkpoint's return normalizer holds {returns.shape[0]} environments, "
                f"this run has {self.returns.shape[0]}"
            )
        self.stats.mean = float(state["mean"])
        self.stats.var = float(state["var"])
        self.stats.count = float(state["count"])
        self.returns = returns.copy()
