"""Hydra plugin: the configuration schemas of attn (see attn_schema.py)."""
