"""attn: a fast, faithful reimplementation of ATTN (Active Tracking Target Network).

Importing the package registers the Gymnasium environment ``attn/TargetTracking-v0``.
"""

from gymnasium.envs.registration import register, registry

__version__ = "0.1.0"

ENV_ID = "attn/TargetTracking-v0"

if ENV_ID not in registry:
    # Truncation at ``episode_length`` (default 100) is done by the env itself, so that a
    # user-set length is not cut short by a TimeLimit wrapper.
    register(id=ENV_ID, entry_point="attn_cli.env.tracking_env:TargetTrackingEnv")

__all__ = ["ENV_ID", "__version__"]
