"""The interface every evaluated agent implements.

A policy is reset at the start of each episode with the environment (so planners can read its
map and models) and a seed for its own random draws, then asked for one action per step:

    policy.reset(env, seed)
    action = policy.act(obs, info)

A policy that teaches a learner (``attn train teacher=NAME``) is also asked for its advice at
states the learner reached: ``policy.advise(obs, info)``.
"""

from __future__ import annotations

import inspect
from collections.abc import Mapping
from typing import Any

import numpy as np


class Policy:
    """Base class: ``reset(env, seed)`` at each episode start, then ``act(obs, info)``."""

    name = "policy"

    @classmethod
    def settings(cls) -> list[str]:
        """The keyword settings the constructor accepts (``agent.KEY=VALUE``; a bad key's
        error lists them): its own and, where an ``__init__`` passes ``**kwargs`` on to the
        class above, that class's. A policy whose ``**kwargs`` go elsewhere says so by
        overriding this."""
        names: list[str] = []
        for klass in cls.__mro__:
            if "__init__" not in vars(klass) or klass is object:
                continue
            params = list(inspect.signature(klass.__init__).parameters.values())[1:]
            names += [
                p.name
                for p in params
                if p.kind not in (p.VAR_POSITIONAL, p.VAR_KEYWORD) and p.name not in names
            ]
            if not any(p.kind == p.VAR_KEYWORD for p in params):
                break
        return names

    def reset(self, env: Any, seed: int) -> None:
        """Start an episode in ``env`` (the unwrapped TargetTrackingEnv); seed own draws."""
        self.env = env
        self.rng = np.random.default_rng(seed)

    def act(self, obs: Mapping[str, np.ndarray], info: Mapping[str, Any]) -> int:
        """The action index (0..11) for this step."""
        raise NotImplementedError

    # A policy whose episodes can run side by side on the batched simulator: one copy per
    # episode (``copy.copy``, each reset with its own environment and seed), asked for all
    # their actions at once by ``act_batch``. Planners that keep large per-episode state (ARVI,
    # the searcher) stay on the per-episode path.
    batchable = False

    @classmethod
    def act_batch(
        cls, policies: list[Policy], obs: Mapping[str, np.ndarray], info: Mapping[str, Any]
    ) -> np.ndarray:
        """The actions of ``policies[i]`` at observation i of a batch (obs and info with a
        leading batch axis): the same actions, and the same draws, as ``act`` one by one."""
        return np.array(
            [
                p.act({k: v[i] for k, v in obs.items()}, {k: v[i] for k, v in info.items()})
                for i, p in enumerate(policies)
            ],
            dtype=np.int64,
        )

    def advise(self, obs: Mapping[str, np.ndarray], info: Mapping[str, Any]) -> int:
        """The action this policy advises at a state another policy reached, answered as if
        it had just arrived there: a policy that remembers its own path (the searcher's
        search goal) leaves that memory out, and keeps it for its next ``act``. A policy
        without such memory advises what it acts."""
        return self.act(obs, info)
