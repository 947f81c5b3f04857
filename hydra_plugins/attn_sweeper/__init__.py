"""Hydra sweeper plugin for `attn eval sweep` (Hydra finds plugins in `hydra_plugins`)."""
