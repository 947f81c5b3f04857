"""What varies from one episode to the next: ``EpisodeParams``, their one home.

The target model (noise constant q, speed cap ν_max; paper Sec. III, the target model's
equation), the belief's model (q_b), the initial configuration (the agent -> belief and
belief -> target distances and angles, and whether the belief and the target start occluded;
paper Sec. V-A "Initialization" and the reference code's evaluation sets, coco66/ttenv
`ttenv/metadata.py`), and whether targets stand still until first seen (paper Sec. V-D).

The environment's constructor takes these as its per-episode defaults and ``reset(options=)``
overrides them; evaluation tasks, episode sets, job records, tables and figures read the same
definition. Adding an episode parameter is one field here (with its check), plus its use in
the simulator.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np


# The simulator's constructor arguments (TargetTrackingEnv).
def _as_number(value: Any) -> float:
    """``value`` as a float, NaN for anything that is not a number (bools included)."""
    if isinstance(value, bool):
        return math.nan
    try:
        return float(value)
    except (TypeError, ValueError):
        return math.nan


def check_positive(name: str, value: float, allow_zero: bool = False) -> float:
    """A finite number > 0 (>= 0 with ``allow_zero``), else a ValueError naming it."""
    v = _as_number(value)
    if not np.isfinite(v) or v < 0 or (v == 0 and not allow_zero):
        bound = ">= 0" if allow_zero else "> 0"
        raise ValueError(f"{name}={value!r} must be a finite number {bound}")
    return v


def check_in_range(name: str, value: float, lo: float, hi: float, lo_open: bool = False) -> float:
    """A number in [lo, hi] ((lo, hi] with ``lo_open``), else a ValueError naming it."""
    v = _as_number(value)
    if not np.isfinite(v) or not (lo < v if lo_open else lo <= v) or v > hi:
        left = "(" if lo_open else "["
        raise ValueError(f"{name}={value!r} must be in {left}{lo:g}, {hi:g}]")
    return v


def check_integer(name: str, value: Any, minimum: int) -> int:
    """An integer >= minimum (not a bool), else a ValueError naming it."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < minimum:
        raise ValueError(f"{name}={value!r} must be an integer >= {minimum}")
    return int(value)


# The episode parameters.
def _number(key: str, value: Any) -> float:
    if isinstance(value, bool | np.bool_) or not isinstance(value, int | float | np.number):
        raise ValueError(f"{key}={value!r} must be a number")
    v = float(value)
    if not math.isfinite(v):
        raise ValueError(f"{key}={value!r} must be finite")
    return v


def _noise(key: str, value: Any) -> float:
    v = _number(key, value)
    if v < 0:
        raise ValueError(f"{key}={value!r} must be a finite number >= 0")
    return v


def _belief_noise(key: str, value: Any) -> float | None:
    if value is None:
        return None
    v = _number(key, value)
    if v <= 0:
        raise ValueError(f"{key}={value!r} must be > 0 (or null for q_b = q)")
    return v


def _speed(key: str, value: Any) -> float:
    v = _number(key, value)
    if v <= 0:
        raise ValueError(f"{key}={value!r} must be a finite number > 0")
    return v


def _flag(key: str, value: Any) -> bool:
    if not isinstance(value, bool | np.bool_):
        raise ValueError(f"{key}={value!r} must be true or false")
    return bool(value)


def _pair(key: str, value: Any) -> tuple[float, float]:
    if isinstance(value, str) or not hasattr(value, "__len__") or len(value) != 2:
        raise ValueError(f"{key}={value!r} must be a range [min, max]")
    return _number(key, value[0]), _number(key, value[1])


def _distances(key: str, value: Any) -> tuple[float, float]:
    lo, hi = _pair(key, value)
    if lo < 0:
        raise ValueError(f"{key}={[lo, hi]}: distances must be >= 0")
    if lo > hi:
        raise ValueError(f"{key}={[lo, hi]}: min > max")
    return lo, hi


def _angles(key: str, value: Any) -> tuple[float, float]:
    return _pair(key, value)  # may wrap: max < min means max + 2 pi, as in the simulator


def _blocked(key: str, value: Any) -> bool | None:
    if not (value is None or isinstance(value, bool | np.bool_)):
        raise ValueError(f"{key}={value!r} is not one of [null, true, false]")
    return None if value is None else bool(value)


def _param(
    default: Any,
    check: Callable[[str, Any], Any],
    doc: str,
    column: bool = False,
    omit_default: bool = False,
) -> Any:
    """A field with its check. ``column``: recorded with every evaluation job and a
    configuration column of the result tables and figures (what the paper sweeps).
    ``omit_default``: left out of an episode set's metadata while at its default, so that the
    sets stored before the parameter existed (made with its default behaviour) keep their
    digests; give it to every parameter added after the stored sets."""
    meta = {"check": check, "doc": doc, "column": column, "omit_default": omit_default}
    return field(default=default, metadata=meta)


@dataclass(frozen=True)
class EpisodeParams:
    """The per-episode parameters, validated on construction (errors name the key).

    Defaults: the paper's single-target training setting (Sec. V-A).
    """

    q: float = _param(0.5, _noise, "true target noise constant", column=True)
    q_b: float | None = _param(None, _belief_noise, "belief noise constant; null: q", column=True)
    nu_max: float = _param(3.5, _speed, "target speed cap [m/s]", column=True)
    frozen: bool = _param(False, _flag, "targets stand still until first observed")
    a2b_dist: tuple[float, float] = _param((5.0, 20.0), _distances, "agent -> belief [m]")
    a2b_angle: tuple[float, float] = _param(
        (-math.pi, math.pi), _angles, "bearing of the belief from the agent [rad]"
    )
    b2t_dist: tuple[float, float] = _param((0.0, 20.0), _distances, "belief -> target [m]")
    b2t_angle: tuple[float, float] = _param(
        (-math.pi / 2, math.pi / 2), _angles, "target about the agent->belief bearing [rad]"
    )
    blocked: bool | None = _param(
        None, _blocked, "null: any; true: belief and target occluded; false: both in sight"
    )

    def __post_init__(self) -> None:
        self._check("")

    def _check(self, prefix: str) -> None:
        for f in fields(self):
            object.__setattr__(
                self, f.name, f.metadata["check"](prefix + f.name, getattr(self, f.name))
            )
        if self.q_b is None and self.q == 0:
            raise ValueError(f"{prefix}q_b=null means q_b = q, but {prefix}q=0: give q_b > 0")

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any], prefix: str = "") -> EpisodeParams:
        """Validate ``{key: value}`` (missing keys take the defaults); every error names the
        key with ``prefix`` (e.g. ``task.``) and what is allowed."""
        values = dict(values)
        unknown = sorted(set(values) - set(KEYS))
        if unknown:
            raise ValueError(f"unknown episode parameter(s) {unknown}; valid: {list(KEYS)}")
        obj = object.__new__(cls)
        for f in fields(cls):
            object.__setattr__(obj, f.name, values.get(f.name, f.default))
        obj._check(prefix)
        return obj

    def updated(self, values: Mapping[str, Any], prefix: str = "") -> EpisodeParams:
        """A copy with ``values`` replacing these ones (validated)."""
        return EpisodeParams.from_mapping({**self.as_dict(), **dict(values)}, prefix)

    @property
    def q_b_eff(self) -> float:
        """The belief's noise constant: q_b, or q when q_b is null (the reference code's
        evaluation rebuilt the belief with the true q)."""
        return self.q if self.q_b is None else self.q_b

    def set_metadata(self) -> dict[str, Any]:
        """What an episode set records of these parameters (``as_dict`` without the
        ``omit_default`` parameters that are at their defaults)."""
        d = self.as_dict()
        for f in fields(self):
            if f.metadata["omit_default"] and getattr(self, f.name) == f.default:
                d.pop(f.name)
        return d

    def as_dict(self) -> dict[str, Any]:
        """Plain values (ranges as lists), in field order."""
        out = {}
        for k in KEYS:
            v = getattr(self, k)
            out[k] = list(v) if isinstance(v, tuple) else v
        return out


KEYS: tuple[str, ...] = tuple(f.name for f in fields(EpisodeParams))
# Parameters a config may leave out (added later, with their defaults' behaviour before).
OPTIONAL: tuple[str, ...] = tuple(
    f.name for f in fields(EpisodeParams) if f.metadata["omit_default"]
)
# The parameters recorded with each evaluation job and shown as table/figure columns
# (q_b as its effective value).
COLUMNS: tuple[str, ...] = tuple(f.name for f in fields(EpisodeParams) if f.metadata["column"])
