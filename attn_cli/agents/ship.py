"""Copy a finished training run's model into the package's shipped models.

    python -m attn_cli.agents.ship RUN_DIR NAME [--agent attn]

writes ``attn_cli/data/models/NAME.pt`` (the run's ``model.pt``), ``NAME.yaml`` (the exact
command, the run's full config, its summary and the model's validation score) and adds the
file to ``manifest.json`` under the agent and the model's number of targets. Evaluation then
uses it when no ``checkpoint=`` is given (``attn_cli.policies.learned.shipped_model``).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import yaml

from attn_cli.agents import checkpoint as C
from attn_cli.io import atomic_write_json, atomic_write_text
from attn_cli.policies.learned import MODELS_DIR


def portable(value: Any, root: Path) -> Any:
    """``value`` with every absolute path under ``root`` made relative to it and any other
    absolute path cut to its name: a shipped file names no folder of the machine it was
    trained on."""
    if isinstance(value, dict):
        return {k: portable(v, root) for k, v in value.items()}
    if isinstance(value, list):
        return [portable(v, root) for v in value]
    if isinstance(value, str) and Path(value).is_absolute():
        p = Path(value)
        return str(p.relative_to(root)) if p.is_relative_to(root) else p.name
    return value


def ship(
    run_dir: Path,
    name: str,
    agent: str,
    models_dir: Path = MODELS_DIR,
    commands: list[str] | None = None,
    model_file: str = "model.pt",
    summary_file: str = "summary.json",
) -> Path:
    """Copy ``run_dir/model.pt`` to ``models_dir/NAME.pt`` with its provenance; ``commands``
    (default: the run's first command, from Hydra's overrides) are the exact commands that
    produced it, e.g. a training command followed by a ``resume=`` command."""
    run_dir = Path(run_dir)
    model = C.load(run_dir / model_file, expect=C.MODEL_FORMAT)
    summary = json.loads((run_dir / summary_file).read_text())
    if summary.get("status") != "finished":
        raise ValueError(f"{run_dir} is not a finished run")
    overrides = yaml.safe_load((run_dir / ".hydra" / "overrides.yaml").read_text()) or []
    overrides = [o for o in overrides if not o.startswith(("hydra.", "progress"))]
    num_targets = (int(model["net"]["num_features"]) - 2) // 6
    models_dir.mkdir(parents=True, exist_ok=True)
    dest = models_dir / f"{name}.pt"
    root = Path.cwd().resolve()
    config = portable(C.config_of(model), root)
    named = {k: portable(v, root) for k, v in model.items() if isinstance(v, str)}
    C.save(dest, {**model, **named, "config": json.dumps(config)})
    info = {
        "commands": commands or [" ".join(["attn train", *overrides])],
        "num_targets": num_targets,
        "model_step": int(model["step"]),
        "validation_score": model.get("score"),
        # the shipped file's own step and name: with --model last.pt, not the run's
        # selected model.pt
        "summary": portable(summary, root)
        | {
            "model": f"{name}.pt",
            "model_step": int(model["step"]),
            "shipped_from": model_file,
        },
        "config": config,
    }
    atomic_write_text(models_dir / f"{name}.yaml", yaml.safe_dump(info, sort_keys=False))
    manifest_path = models_dir / "manifest.json"
    manifest = json.loads(manifest_path.read_text()) if manifest_path.is_file() else {}
    files = manifest.setdefault("agents", {}).setdefault(agent, {"files": {}})["files"]
    entry = files.setdefault(str(num_targets), [])
    if dest.name not in entry:
        entry.append(dest.name)
        entry.sort()
    atomic_write_json(manifest_path, manifest)
    return dest


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("run_dir")
    p.add_argument("name")
    p.add_argument("--agent", default="attn")
    p.add_argument(
        "--command",
        action="append",
        default=None,
        help="an exact command that produced the run (repeat for several)",
    )
    p.add_argument("--model", default="model.pt", help="the model file in RUN_DIR")
    p.add_argument("--summary", default="summary.json", help="the summary file in RUN_DIR")
    a = p.parse_args()
    print(
        ship(
            Path(a.run_dir),
            a.name,
            a.agent,
            commands=a.command,
            model_file=a.model,
            summary_file=a.summary,
        )
    )


if __name__ == "__main__":
    main()
