"""Config helpers shared by the command-line jobs."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from omegaconf import OmegaConf


def config_dir() -> Path:
    """The Hydra config folder: inside the package when installed from a wheel, else the
    repository's top-level conf/."""
    here = Path(__file__).resolve().parent
    for cand in (here / "conf", here.parent / "conf"):
        if cand.is_dir():
            return cand
    raise FileNotFoundError("cannot find the attn config folder (conf/)")


def plain(cfg: Mapping[str, Any]) -> dict[str, Any]:
    """A plain, resolved ``dict`` of an OmegaConf node or any mapping."""
    if OmegaConf.is_config(cfg):
        return dict(OmegaConf.to_container(cfg, resolve=True))
    return dict(cfg)


def override_keys(overrides) -> list[str]:
    """The keys of Hydra command-line overrides (``+k=v``, ``~k``, ``k=v`` -> ``k``)."""
    return [str(o).split("=", 1)[0].lstrip("+~") for o in overrides]


def record_job(out_dir: str | Path, cfg: Any) -> bool:
    """Write Hydra's record of this job (``.hydra/config.yaml``, ``hydra.yaml``,
    ``overrides.yaml``) into ``out_dir``, atomically, once the job has been validated and is
    about to write results.

    Hydra's own copy is switched off (``hydra.output_subdir: null`` in every config): it
    would be written before any validation, so a refused command, or a resumed or skipped
    one, would replace the record of the results already in the folder. Returns False
    outside a Hydra run.
    """
    from attn_cli.io import atomic_write_text

    try:
        from hydra.core.hydra_config import HydraConfig

        hc = HydraConfig.get()
    except (ImportError, ValueError):
        return False
    d = Path(out_dir) / ".hydra"
    atomic_write_text(d / "config.yaml", OmegaConf.to_yaml(cfg))
    atomic_write_text(d / "hydra.yaml", OmegaConf.to_yaml({"hydra": hc}))
    atomic_write_text(d / "overrides.yaml", OmegaConf.to_yaml(list(hc.overrides.task)))
    return True


def check_int(key: str, value: Any, minimum: int | None = 0) -> int:
    """``value`` as an int if it is one (not a bool, not 1.5), else a ValueError naming
    ``key``, the value and what is allowed."""
    ok = isinstance(value, int) and not isinstance(value, bool)
    if not ok or (minimum is not None and value < minimum):
        want = "an integer" + (f" >= {minimum}" if minimum is not None else "")
        raise ValueError(f"{key}={value!r}: must be {want}")
    return int(value)


def check_bool(key: str, value: Any) -> bool:
    """``value`` if it is a bool (YAML true/false), else a ValueError naming ``key``."""
    if not isinstance(value, bool):
        raise ValueError(f"{key}={value!r}: must be true or false")
    return value
