"""The interface every evaluated agent implements.

A policy is reset at the start of each episode with the environment (so planners can read its
map and models) and a seed for its own random draws, then asked for one action per step:

    policy.reset(env, seed)
    action = policy.act(obs, info)

A policy that teaches a learner (``attn train teacher=NAME``) is also asked for its advice at
states the learner reached: ``policy.advise(obs, info)``.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np


class Policy:
    """Base class: ``reset(env, seed)`` at each episode start, then ``act(obs, info)``."""

    name = "policy"

    def reset(self, env: Any, seed: int) -> None:
        """Start an episode in ``env`` (the unwrapped TargetTrackingEnv); seed own draws."""
        self.env = env
        self.rng = np.random.default_rng(seed)

    def act(self, obs: Mapping[str, np.ndarray], info: Mapping[str, Any]) -> int:
        """The action index (0..11) for this step."""
        raise NotImplementedError

    def advise(self, obs: Mapping[str, np.ndarray], info: Mapping[str, Any]) -> int:
        """The action this policy advises at a state another policy reached, answered as if
        it had just arrived there: a policy that remembers its own path (the searcher's
        search goal) leaves that memory out, and keeps it for its next ``act``. A policy
        without such memory advises what it acts."""
        return self.act(obs, info)
