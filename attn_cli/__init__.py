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

try:
    from omegaconf import OmegaConf

    # Job folder names come from the overrides; a path value (episode_set=/a/b.npz) must not
    # turn into nested folders.
    OmegaConf.register_new_resolver(
        "attn_dirname", lambda s: str(s).replace("/", "_"), replace=True
    )
except ImportError:  # pragma: no cover - omegaconf is a dependency
    pass

__all__ = ["ENV_ID", "__version__"]
