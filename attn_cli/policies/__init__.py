"""Every agent that acts in the simulator, and the registry that names them.

- :mod:`base`: the ``Policy`` interface (``reset(env, seed)``, ``act(obs, info)``);
- :mod:`registry`: ``agent=<name>`` -> its class, ``make_policy(agent_cfg)``;
- :mod:`baselines`: uniformly random motion and the greedy belief follower;
- :mod:`arvi`: ARVI, the paper's anytime search-based planning baseline;
- :mod:`learned`: trained Q-networks (``agent=attn|dqn|ddqn``) and the shipped models.
"""

from attn_cli.policies.base import Policy
from attn_cli.policies.registry import LEARNED, agent_names, make_policy

__all__ = ["LEARNED", "Policy", "agent_names", "make_policy"]
