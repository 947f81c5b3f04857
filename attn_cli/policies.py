"""The policy interface every evaluated agent implements, and the agent registry.

A policy is reset at the start of each episode with the environment (so planners can read its
map and models) and a seed for its own random draws, then asked for one action per step:

    policy.reset(env, seed)
    action = policy.act(obs, info)

``make_policy(agent_cfg)`` builds one from a ``conf/agent/*.yaml`` config.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from attn_cli.config import plain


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


def _registry() -> dict[str, Callable[..., Policy]]:
    from attn_cli.agents.policy import LearnedPolicy
    from attn_cli.planners.arvi import ARVIPolicy
    from attn_cli.planners.heuristics import GreedyPolicy, RandomPolicy

    reg: dict[str, Callable[..., Policy]] = {
        "random": RandomPolicy,
        "greedy": GreedyPolicy,
        "arvi": ARVIPolicy,
    }
    reg.update({name: LearnedPolicy for name in LEARNED})
    return reg


LEARNED = ("attn", "dqn", "ddqn")  # agents that act with a trained network (checkpoint=PATH)


def agent_names() -> list[str]:
    """Names accepted by ``make_policy`` (and ``agent=`` on the command line)."""
    return sorted(_registry())


def make_policy(
    agent_cfg: Mapping[str, Any], checkpoint: str | None = None, seed: int = 0
) -> Policy:
    """Build the policy an agent config describes; bad names or keys raise a clear error.

    ``checkpoint`` (a trained model) and ``seed`` (which shipped model) apply to the learned
    agents only."""
    cfg = plain(agent_cfg)
    name = cfg.pop("name", None)
    reg = _registry()
    if name not in reg:
        raise ValueError(f"agent={name!r} is not one of {sorted(reg)}")
    if name in LEARNED:
        return reg[name](name=name, checkpoint=checkpoint, seed=seed, **cfg)
    if checkpoint is not None:
        raise ValueError(
            f"checkpoint= applies to the learned agents {list(LEARNED)}, not agent={name!r}"
        )
    try:
        return reg[name](**cfg)
    except TypeError as e:
        import inspect

        valid = [p for p in inspect.signature(reg[name]).parameters]
        raise ValueError(f"agent {name!r}: bad key(s) in {sorted(cfg)}; valid: {valid}") from e
