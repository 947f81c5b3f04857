"""Evaluation tasks: the initial configuration and target model of each of the paper's tasks.

A task config (``conf/task/*.yaml``) names the task, the map and the episode parameters.
``TaskSpec`` validates it before anything runs and turns it into the environment's arguments.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from attn_cli.config import plain
from attn_cli.env.maps import BUILTIN_MAPS
from attn_cli.env.params import COLUMNS as EPISODE_COLUMNS
from attn_cli.env.params import KEYS as EPISODE_KEYS
from attn_cli.env.params import OPTIONAL as EPISODE_OPTIONAL
from attn_cli.env.params import EpisodeParams

# A task is a name, a map, a number of targets and the episode parameters; evaluation always
# freezes targets until first seen (paper Sec. V-B), so ``frozen`` is not a task key.
TASK_EPISODE_KEYS = tuple(k for k in EPISODE_KEYS if k != "frozen")
TASK_KEYS = ("name", "map", "num_targets", *TASK_EPISODE_KEYS)
PAPER_TASKS = ("in_sight", "navigation", "discovery", "two_target")
# The configuration columns of a job's record and of the result tables (TaskSpec.columns).
TASK_COLUMNS = ("task", "map", "num_targets", *EPISODE_COLUMNS)
# Environment constructor keys an evaluation task fixes: in `attn eval` the env group holds
# simulator constants only, and an env.KEY override of one of these is refused.
TASK_ENV_KEYS = (*TASK_KEYS[1:], "frozen", "episode_length")


@dataclass(frozen=True)
class TaskSpec:
    """One evaluation configuration: task name, map, number of targets and the episode
    parameters (``task.q``, ``task.nu_max``, ... read them from ``episode``)."""

    name: str
    map: str
    num_targets: int
    episode: EpisodeParams

    def __getattr__(self, key: str) -> Any:
        # task.q, task.q_b_eff, task.a2b_dist, ...: the episode parameters
        if key in TASK_EPISODE_KEYS or key == "q_b_eff":
            return getattr(self.episode, key)
        raise AttributeError(key)

    @classmethod
    def from_mapping(cls, cfg: Mapping[str, Any]) -> TaskSpec:
        """Validate a task config; every error names the key and the valid values."""
        cfg = plain(cfg)
        unknown = sorted(set(cfg) - set(TASK_KEYS))
        missing = sorted(set(TASK_KEYS) - set(cfg) - set(EPISODE_OPTIONAL))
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
        episode = EpisodeParams.from_mapping(
            {k: cfg[k] for k in TASK_EPISODE_KEYS if k in cfg} | {"frozen": True}, prefix="task."
        )
        return cls(name=name, map=map_name, num_targets=int(n), episode=episode)

    @property
    def config_id(self) -> str:
        """A file-name-safe id of what fixes the episodes (q_b does not: it only shapes the
        belief), e.g. ``in_sight-dynamic-q0.02-nu3``."""
        map_id = self.map if self.map in BUILTIN_MAPS else Path(self.map).name
        return f"{self.name}-{map_id}-q{self.q:g}-nu{self.nu_max:g}"

    def episode_params(self) -> dict[str, Any]:
        """What the episode set depends on (for the set's metadata and its fingerprint)."""
        d = {"name": self.name, "map": self.map, "num_targets": self.num_targets}
        d.update(self.episode.set_metadata())
        for k in ("q_b", "frozen"):
            d.pop(k)
        return d

    def columns(self) -> dict[str, Any]:
        """What a job records of its task, the configuration columns of the result tables:
        task, map, number of targets and the episode parameters marked ``column`` (q_b as
        its effective value)."""
        d = {"task": self.name, "map": self.map, "num_targets": self.num_targets}
        d.update({k: getattr(self, "q_b_eff" if k == "q_b" else k) for k in EPISODE_COLUMNS})
        return d

    def env_args(self) -> dict[str, Any]:
        """Constructor arguments of the environment for this task (evaluation: frozen targets
        that start moving when first observed)."""
        return dict(
            map=self.map,
            num_targets=self.num_targets,
            **(self.episode.as_dict() | {"q_b": self.q_b_eff}),
        )

    def start_options(self) -> dict[str, Any]:
        """Reset options that start an episode as this task's episodes start (its distances,
        angles and occlusion, targets frozen until first seen) and leave the target model
        (q, q_b, nu_max) to the environment: a training run's mix of task starts
        (``episode_mix``)."""
        keep = {k: v for k, v in self.episode.as_dict().items() if k not in ("q", "q_b", "nu_max")}
        return keep | {"frozen": True}

    def make_env(self, env_cfg: Mapping[str, Any] | None = None, episode_length: int | None = None):
        """The environment of this task: the simulator constants of ``env_cfg`` (an ``env``
        config; None: the defaults), the task's map, targets and episode parameters."""
        from attn_cli.env.tracking_env import TargetTrackingEnv

        return TargetTrackingEnv(**self.env_kwargs(env_cfg, episode_length))

    def env_kwargs(
        self, env_cfg: Mapping[str, Any] | None = None, episode_length: int | None = None
    ) -> dict[str, Any]:
        """The constructor arguments of :meth:`make_env` (the batched env takes them too)."""
        from attn_cli.env.factory import env_kwargs

        kwargs = env_kwargs(env_cfg) if env_cfg is not None else {}
        kwargs.update(self.env_args())
        if episode_length is not None:
            kwargs["episode_length"] = int(episode_length)
        return kwargs


def task_names() -> list[str]:
    """The tasks of ``conf/task``."""
    from attn_cli.config import config_dir

    return sorted(p.stem for p in (config_dir() / "task").glob("*.yaml"))


def load_task(name: str, overrides: Mapping[str, Any] | None = None) -> TaskSpec:
    """Load ``conf/task/<name>.yaml`` outside Hydra and apply ``{key: value}`` overrides."""
    from omegaconf import OmegaConf

    from attn_cli.config import config_dir

    path = config_dir() / "task" / f"{name}.yaml"
    if not path.is_file():
        raise ValueError(f"task={name!r} is not one of {task_names()}")
    cfg = OmegaConf.load(path)
    if "defaults" in cfg:  # the schema it pulls in under Hydra: EpisodeParams' defaults
        del cfg["defaults"]
    base = {k: v for k, v in EpisodeParams().as_dict().items() if k in TASK_EPISODE_KEYS}
    cfg = OmegaConf.merge(base, cfg)
    for key, value in (overrides or {}).items():
        if key not in TASK_KEYS:
            raise ValueError(f"unknown task key {key!r}; valid keys: {list(TASK_KEYS)}")
        cfg[key] = value
    return TaskSpec.from_mapping(cfg)
