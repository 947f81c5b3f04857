"""Sweep helpers: the configurations of a preset, the stored episode sets, the end of a sweep."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from attn_cli.evaluation.tasks import TaskSpec, load_task

# The outcome of the last sweep in this process (the sweeper runs in the launching process):
# {"dir", "jobs", "failed", "aggregate"}.
LAST_SWEEP: dict[str, Any] = {}


def preset_path(name: str) -> Path:
    """``conf/sweep/<name>.yaml``; unknown names list the valid presets."""
    from attn_cli.cli import config_dir

    path = config_dir() / "sweep" / f"{name}.yaml"
    if not path.is_file():
        valid = sorted(p.stem for p in (config_dir() / "sweep").glob("*.yaml"))
        raise ValueError(f"sweep={name!r} is not one of {valid}")
    return path


def preset_jobs(name: str, arguments: list[str] | None = None) -> list[list[str]]:
    """The job overrides of a sweep preset, as the sweeper expands them."""
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from omegaconf import OmegaConf

    from hydra_plugins.attn_sweeper.attn_sweeper import expand_jobs

    cfg = OmegaConf.load(preset_path(name))
    parser = OverridesParser.create()
    return expand_jobs(list(cfg.common), [list(b) for b in cfg.blocks], arguments or [], parser)


def preset_tasks(name: str = "paper") -> list[TaskSpec]:
    """The distinct episode configurations (task, map, q, nu_max) a preset evaluates."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    parser = OverridesParser.create()
    tasks: dict[str, TaskSpec] = {}
    for job in preset_jobs(name):
        task_name, overrides = None, {}
        for o in parser.parse_overrides(job):
            key = o.get_key_element()
            if key == "task":
                task_name = o.value()
            elif key.startswith("task."):
                overrides[key[len("task.") :]] = o.value()
        if task_name is None:
            continue
        t = load_task(task_name, overrides)
        tasks.setdefault(t.config_id, t)
    return list(tasks.values())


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
