"""Evaluation tasks: the initial configuration and target model of each of the paper's tasks.

A task config (``conf/task/*.yaml``) names the task, the map and the episode parameters.
``TaskSpec`` validates it before anything runs and turns it into the environment's arguments.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from attn_cli.config import plain
from attn_cli.env.maps import BUILTIN_MAPS

TASK_KEYS = (
    "name",
    "map",
    "num_targets",
    "q",
    "q_b",
    "nu_max",
    "a2b_dist",
    "a2b_angle",
    "b2t_dist",
    "b2t_angle",
    "blocked",
)
PAPER_TASKS = ("in_sight", "navigation", "discovery", "two_target")
# Environment constructor keys an evaluation task fixes: in `attn eval` the env group holds
# simulator constants only, and an env.KEY override of one of these is refused.
TASK_ENV_KEYS = (*TASK_KEYS[1:], "frozen", "episode_length")


def _num(key: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ValueError(f"task.{key}={value!r} must be a number")
    v = float(value)
    if not math.isfinite(v):
        raise ValueError(f"task.{key}={value!r} must be finite")
    return v


def _pair(key: str, value: Any, nonneg: bool) -> tuple[float, float]:
    if isinstance(value, str) or not hasattr(value, "__len__") or len(value) != 2:
        raise ValueError(f"task.{key}={value!r} must be a range [min, max]")
    lo, hi = _num(key, value[0]), _num(key, value[1])
    # Angle ranges may wrap (max < min means max + 2 pi, as in the environment).
    if nonneg and lo > hi:
        raise ValueError(f"task.{key}={[lo, hi]}: min {lo} > max {hi}")
    if nonneg and lo < 0:
        raise ValueError(f"task.{key}={[lo, hi]}: distances must be >= 0")
    return lo, hi


@dataclass(frozen=True)
class TaskSpec:
    """One evaluation configuration: task name, map and per-episode parameters."""

    name: str
    map: str
    num_targets: int
    q: float
    q_b: float | None
    nu_max: float
    a2b_dist: tuple[float, float]
    a2b_angle: tuple[float, float]
    b2t_dist: tuple[float, float]
    b2t_angle: tuple[float, float]
    blocked: bool | None

    @classmethod
    def from_mapping(cls, cfg: Mapping[str, Any]) -> TaskSpec:
        """Validate a task config; every error names the key and the valid values."""
        cfg = plain(cfg)
        unknown = sorted(set(cfg) - set(TASK_KEYS))
        missing = sorted(set(TASK_KEYS) - set(cfg))
        if unknown:
            raise ValueError(f"unknown task key(s) {unknown}; valid keys: {list(TASK_KEYS)}")
        if missing:
            raise ValueError(f"task config lacks key(s) {missing}")
        name = str(cfg["name"])
        if not re.fullmatch(r"[A-Za-z0-9_.-]+", name):
            raise ValueError(f"task.name={name!r} may hold only letters, digits, '_', '.', '-'")
        map_name = str(cfg["map"])
        if map_name not in BUILTIN_MAPS and not Path(map_name).expanduser().is_dir():
            raise ValueError(
                f"task.map={map_name!r} is not one of {list(BUILTIN_MAPS)} or a folder of "
                "obstacle files"
            )
        n = cfg["num_targets"]
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            raise ValueError(f"task.num_targets={n!r} must be an integer >= 1")
        q = _num("q", cfg["q"])
        if q < 0:
            raise ValueError(f"task.q={q!r} must be >= 0")
        q_b = cfg["q_b"]
        if q_b is not None:
            q_b = _num("q_b", q_b)
            if q_b <= 0:
                raise ValueError(f"task.q_b={q_b!r} must be > 0 (or null for q_b = q)")
        elif q == 0:
            raise ValueError("task.q_b=null means q_b = q, but task.q=0: give q_b > 0")
        nu = _num("nu_max", cfg["nu_max"])
        if nu <= 0:
            raise ValueError(f"task.nu_max={nu!r} must be > 0")
        blocked = cfg["blocked"]
        if not (blocked is None or isinstance(blocked, bool)):
            raise ValueError(f"task.blocked={blocked!r} is not one of [null, true, false]")
        return cls(
            name=name,
            map=map_name,
            num_targets=int(n),
            q=q,
            q_b=q_b,
            nu_max=nu,
            a2b_dist=_pair("a2b_dist", cfg["a2b_dist"], nonneg=True),
            a2b_angle=_pair("a2b_angle", cfg["a2b_angle"], nonneg=False),
            b2t_dist=_pair("b2t_dist", cfg["b2t_dist"], nonneg=True),
            b2t_angle=_pair("b2t_angle", cfg["b2t_angle"], nonneg=False),
            blocked=blocked,
        )

    @property
    def q_b_eff(self) -> float:
        """The belief's noise constant: q_b, or q when q_b is null (reference-code mode)."""
        return self.q if self.q_b is None else self.q_b

    @property
    def config_id(self) -> str:
        """A file-name-safe id of what fixes the episodes (q_b does not: it only shapes the
        belief), e.g. ``in_sight-dynamic-q0.02-nu3``."""
        map_id = self.map if self.map in BUILTIN_MAPS else Path(self.map).name
        return f"{self.name}-{map_id}-q{self.q:g}-nu{self.nu_max:g}"

    def episode_params(self) -> dict[str, Any]:
        """What the episode set depends on (for the set's metadata and its fingerprint)."""
        d = asdict(self)
        d.pop("q_b")
        return {k: list(v) if isinstance(v, tuple) else v for k, v in d.items()}

    def env_args(self) -> dict[str, Any]:
        """Constructor arguments of the environment for this task (evaluation: frozen targets
        that start moving when first observed)."""
        return dict(
            map=self.map,
            num_targets=self.num_targets,
            q=self.q,
            q_b=self.q_b_eff,
            nu_max=self.nu_max,
            a2b_dist=self.a2b_dist,
            a2b_angle=self.a2b_angle,
            b2t_dist=self.b2t_dist,
            b2t_angle=self.b2t_angle,
            blocked=self.blocked,
            frozen=True,
        )


def load_task(name: str, overrides: Mapping[str, Any] | None = None) -> TaskSpec:
    """Load ``conf/task/<name>.yaml`` outside Hydra and apply ``{key: value}`` overrides."""
    from omegaconf import OmegaConf

    from attn_cli.config import config_dir

    path = config_dir() / "task" / f"{name}.yaml"
    if not path.is_file():
        valid = sorted(p.stem for p in (config_dir() / "task").glob("*.yaml"))
        raise ValueError(f"task={name!r} is not one of {valid}")
    cfg = OmegaConf.load(path)
    for key, value in (overrides or {}).items():
        if key not in cfg:
            raise ValueError(f"unknown task key {key!r}; valid keys: {list(TASK_KEYS)}")
        cfg[key] = value
    return TaskSpec.from_mapping(cfg)
