"""Sweeps of `attn eval`: expanding a preset's blocks into jobs, validating every job before
any runs, the configurations of a preset, and the end of a sweep (aggregation).

The Hydra sweeper plugin (``hydra_plugins/attn_sweeper``) calls ``expand_jobs`` (of
:mod:`attn_cli.evaluation.blocks`, where the paper's blocks are defined) and
``validate_jobs`` and records the outcome in ``LAST_SWEEP``; the CLI then calls
``finish_sweep``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from attn_cli.evaluation.blocks import expand_jobs, resolve_blocks, tasks_of_jobs
from attn_cli.evaluation.tasks import TaskSpec

# The outcome of the last sweep in this process (the sweeper runs in the launching process):
# {"dir", "jobs", "failed", "aggregate"}.
LAST_SWEEP: dict[str, Any] = {}


def preset_path(name: str) -> Path:
    """``conf/sweep/<name>.yaml``; unknown names list the valid presets."""
    from attn_cli.config import config_dir

    path = config_dir() / "sweep" / f"{name}.yaml"
    if not path.is_file():
        valid = sorted(p.stem for p in (config_dir() / "sweep").glob("*.yaml"))
        raise ValueError(f"sweep={name!r} is not one of {valid}")
    return path


def validate_jobs(jobs: list[list[str]], compose) -> None:
    """Compose (``compose(job)`` -> config) and check every job before any runs: a bad value
    is a one-line error naming the job and a non-zero exit."""
    import sys

    from attn_cli.evaluation.runner import check_env_overrides
    from attn_cli.evaluation.video import check_video
    from attn_cli.policies import agent_names

    agents = agent_names()
    for job in jobs:
        try:
            check_env_overrides(list(job))
            cfg = compose(job)
            TaskSpec.from_mapping(cfg.task)
            check_video(cfg.get("video", 0))
            if cfg.agent.name not in agents:
                raise ValueError(f"agent={cfg.agent.name!r} is not one of {agents}")
        except Exception as e:
            msg = str(e).strip() or type(e).__name__
            print(f"error: sweep job [{' '.join(job)}]: {msg}", file=sys.stderr)
            raise SystemExit(2) from e


def preset_jobs(name: str, arguments: list[str] | None = None) -> list[list[str]]:
    """The job overrides of a sweep preset, as the sweeper expands them."""
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from omegaconf import OmegaConf

    cfg = OmegaConf.load(preset_path(name))
    parser = OverridesParser.create()
    blocks = resolve_blocks(OmegaConf.to_container(cfg.blocks))
    return expand_jobs(list(cfg.common), blocks, arguments or [], parser)


def preset_tasks(name: str = "paper") -> list[TaskSpec]:
    """The distinct episode configurations (task, map, q, nu_max) a preset evaluates."""
    return tasks_of_jobs(preset_jobs(name))


def finish_sweep(sweep_dir: Path, out_dir: Path | None = None) -> dict[str, Any]:
    """Aggregate a sweep folder (into ``out_dir``, default ``sweep_dir/aggregate``), print its
    tables and report failed jobs; used at the end of a sweep and by `attn eval aggregate`."""
    from attn_cli.evaluation.aggregate import aggregate

    result = aggregate(Path(sweep_dir), out_dir)
    for name, table in result.get("tables", {}).items():
        print(f"\n## {name}\n\n{table}")
    failed = result.get("failed", [])
    for f in failed:
        print(f"FAILED job {f.get('path', '?')}: {f.get('error', '?')}")
    out = Path(out_dir) if out_dir is not None else Path(sweep_dir) / "aggregate"
    print(f"\ntables and figures written to {out}")
    if failed:
        print(f"{len(failed)} job(s) failed; re-run the same command to retry only those")
    return {"failed": len(failed), "aggregate": str(out)}
