"""Checkpoint files: writing them atomically, loading them safely, checking they fit.

Two kinds, both plain ``torch.save`` dicts of tensors, numbers and strings, loaded with
``torch.load(weights_only=True)`` (no pickled code runs):

- a model (``model.pt``, ``best.pt``, the shipped ``attn_cli/data/models/*.pt``):
  ``{"format": "attn-model", "algo", "net": network spec, "state_dict", "config": JSON of the
  run's config, "step", "score"}``;
- a training state (``checkpoint.pt``): the model entries plus the target network, the
  optimizer, the replay buffer, the RNG states and the logs' position, so that
  ``attn train resume=RUN_DIR`` continues exactly.
"""

from __future__ import annotations

import io
import json
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import torch

from attn_cli.agents.network import QNetwork
from attn_cli.io import atomic_write

MODEL_FORMAT = "attn-model"
TRAIN_FORMAT = "attn-train"
VERSION = 1


def save(path: str | Path, obj: Mapping[str, Any]) -> Path:
    """``torch.save`` into a temporary file, then rename over ``path``."""
    buf = io.BytesIO()
    torch.save(dict(obj), buf)
    data = buf.getvalue()
    return atomic_write(path, lambda f: f.write(data))


def rng_state(g: np.random.Generator) -> str:
    """A numpy generator's state as a string a checkpoint can hold."""
    return json.dumps(g.bit_generator.state)


def set_rng_state(g: np.random.Generator, state: str) -> None:
    g.bit_generator.state = json.loads(state)


def model_entries(
    algo: str, net: QNetwork, config: Mapping[str, Any], step: int, score: float | None = None
) -> dict[str, Any]:
    """The entries of a model file (the format above) for ``net``; a non-finite score is
    stored as None."""
    return {
        "format": MODEL_FORMAT,
        "version": VERSION,
        "algo": algo,
        "net": net.spec(),
        "state_dict": net.state_dict(),
        "config": json.dumps(dict(config), sort_keys=True),
        "step": int(step),
        "score": float(score) if score is not None and math.isfinite(score) else None,
    }


def load(path: str | Path, expect: str | None = None) -> dict[str, Any]:
    """Load a checkpoint safely; errors name the file and what is wrong with it."""
    p = Path(path)
    if p.is_dir():
        p = p / ("checkpoint.pt" if expect == TRAIN_FORMAT else "model.pt")
    if not p.is_file():
        raise FileNotFoundError(f"checkpoint {str(p)!r} does not exist")
    try:
        obj = torch.load(p, map_location="cpu", weights_only=True)
    except Exception as e:  # corrupt, truncated, or holding objects weights_only refuses
        raise ValueError(f"checkpoint {str(p)!r} cannot be loaded safely: {e}") from None
    if not isinstance(obj, dict) or obj.get("format") not in (MODEL_FORMAT, TRAIN_FORMAT):
        raise ValueError(
            f"{str(p)!r} is not an attn checkpoint (no 'format' of {MODEL_FORMAT!r} or "
            f"{TRAIN_FORMAT!r})"
        )
    if expect is not None and obj["format"] != expect:
        raise ValueError(f"{str(p)!r} is a {obj['format']!r} file, expected {expect!r}")
    if int(obj.get("version", -1)) != VERSION:
        raise ValueError(
            f"{str(p)!r} has checkpoint version {obj.get('version')}, "
            f"this attn reads version {VERSION}"
        )
    obj["path"] = str(p)
    return obj


def build_network(net_spec: Mapping[str, Any]) -> QNetwork:
    """A QNetwork with the architecture a checkpoint's ``net`` entry records."""
    return QNetwork(
        map_shape=net_spec["map_shape"],
        num_features=int(net_spec["num_features"]),
        num_actions=int(net_spec["num_actions"]),
        bayesian=bool(net_spec["bayesian"]),
        hiddens=list(net_spec["hiddens"]),
        feature_divisor=[1.0] * int(net_spec["num_features"])
        if net_spec.get("normalized")
        else None,
        feature_clip=float(net_spec.get("feature_clip", 10.0)),
        dueling=bool(net_spec.get("dueling", False)),
        collision_input=bool(net_spec.get("collision_input", False)),
        critic=bool(net_spec.get("critic", False)),
        layer_norm=bool(net_spec.get("layer_norm", False)),
        lstm=int(net_spec.get("lstm", 0)),
    )


def network_from(ckpt: Mapping[str, Any], key: str = "state_dict") -> QNetwork:
    net = build_network(ckpt["net"])
    try:
        net.load_state_dict(ckpt[key])
    except (RuntimeError, KeyError) as e:
        raise ValueError(
            f"checkpoint {ckpt.get('path')!r}: weights do not fit its network "
            f"spec: {str(e).splitlines()[0]}"
        ) from None
    net.eval()
    return net


def check_spaces(ckpt: Mapping[str, Any], map_shape, num_features: int, num_actions: int) -> None:
    """Raise if the checkpoint's network does not take this environment's observations."""
    net = ckpt["net"]
    want = {
        "map_shape": list(map_shape),
        # a network that takes the collision flag appends it to the environment's features
        "num_features": int(num_features) + bool(net.get("collision_input", False)),
        "num_actions": int(num_actions),
    }
    bad = {k: (net[k], v) for k, v in want.items() if list(np_list(net[k])) != list(np_list(v))}
    if bad:
        what = "; ".join(f"{k}: checkpoint {a}, environment {b}" for k, (a, b) in bad.items())
        hint = ""
        if "num_features" in bad:
            n_ck = (int(net["num_features"]) - 2) // 6
            hint = f" (the checkpoint was trained with {n_ck} target(s))"
        raise ValueError(
            f"checkpoint {ckpt.get('path')!r} does not match the environment: {what}{hint}"
        )


def np_list(x) -> list:
    return list(x) if isinstance(x, (list, tuple)) else [x]


# Agent keys added after checkpoints were written, per algorithm, with the value those runs had.
_VALUE_KEYS_ADDED = {"dueling": False, "collision_input": False}
_KEYS_ADDED = {
    "adfq": _VALUE_KEYS_ADDED,
    "dqn": _VALUE_KEYS_ADDED,
    "ddqn": _VALUE_KEYS_ADDED,
    "ppo": {"collision_input": False},
}


def config_of(ckpt: Mapping[str, Any]) -> dict[str, Any]:
    """The run configuration stored in a checkpoint (a run saved before an agent key existed
    gets the value it ran with, so that resuming it rebuilds the same network)."""
    cfg = json.loads(ckpt["config"])
    agent = cfg.get("agent")
    if isinstance(agent, dict):
        for key, value in _KEYS_ADDED.get(agent.get("algo"), {}).items():
            agent.setdefault(key, value)
    return cfg
