"""The target-tracking simulator."""

from attn_cli.env.tracking_env import TargetTrackingEnv

__all__ = ["TargetTrackingEnv"]
