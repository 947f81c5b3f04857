"""The agent registry: ``agent=<name>`` on the command line -> the class that acts.

Adding an agent is one entry in ``AGENTS`` (plus its module and its ``conf/agent/<name>.yaml``).
Classes are imported on first use, so that evaluating ARVI never imports torch.
"""

from __future__ import annotations

import importlib
from collections.abc import Mapping
from typing import Any

from attn_cli.config import plain
from attn_cli.policies.base import Policy

# name -> "module:Class"
AGENTS: dict[str, str] = {
    "random": "attn_cli.policies.baselines:RandomPolicy",
    "greedy": "attn_cli.policies.baselines:GreedyPolicy",
    "arvi": "attn_cli.policies.arvi:ARVIPolicy",
    "search": "attn_cli.policies.search:SearchPolicy",
    "oracle": "attn_cli.policies.search:OraclePolicy",
    "watch": "attn_cli.policies.search:WatchPolicy",
    "attn": "attn_cli.policies.learned:LearnedPolicy",
    "dqn": "attn_cli.policies.learned:LearnedPolicy",
    "ddqn": "attn_cli.policies.learned:LearnedPolicy",
    "ppo": "attn_cli.policies.learned:LearnedPolicy",
    "attn_rl": "attn_cli.policies.learned:LearnedPolicy",
}
# Agents that act with a trained network (``checkpoint=PATH``; else the shipped models).
LEARNED = ("attn", "dqn", "ddqn", "ppo", "attn_rl")


def agent_names() -> list[str]:
    """Names accepted by ``make_policy`` (and ``agent=`` on the command line)."""
    return sorted(AGENTS)


def policy_class(name: str) -> type[Policy]:
    """The class registered as ``name``; unknown names list the valid ones."""
    if name not in AGENTS:
        raise ValueError(f"agent={name!r} is not one of {agent_names()}")
    module, _, cls = AGENTS[name].partition(":")
    return getattr(importlib.import_module(module), cls)


def make_policy(
    agent_cfg: Mapping[str, Any], checkpoint: str | None = None, seed: int = 0
) -> Policy:
    """Build the policy an agent config describes; bad names or keys raise a clear error.

    ``checkpoint`` (a trained model) and ``seed`` (which shipped model) apply to the learned
    agents only."""
    cfg = plain(agent_cfg)
    name = cfg.pop("name", None)
    cls = policy_class(name)
    if name in LEARNED:
        return cls(name=name, checkpoint=checkpoint, seed=seed, **cfg)
    if checkpoint is not None:
        raise ValueError(
            f"checkpoint= applies to the learned agents {list(LEARNED)}, not agent={name!r}"
        )
    try:
        return cls(**cfg)
    except TypeError as e:
        valid = cls.settings()
        raise ValueError(f"agent {name!r}: bad key(s) in {sorted(cfg)}; valid: {valid}") from e
