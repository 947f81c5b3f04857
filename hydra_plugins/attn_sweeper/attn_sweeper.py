"""The ``attn`` sweeper: a union of Cartesian products, as the paper's sweeps are.

The paper varies q at one nu_max and nu_max at one q, and the navigation and discovery tasks
over two maps: not one grid. A sweep preset (``conf/sweep/*.yaml``, package ``hydra.sweeper``)
lists ``blocks`` of Hydra overrides, each expanded like the basic sweeper's product, plus
``common`` overrides (agents, seeds) applied to every block. Overrides on the command line
replace the preset's values for the same key in every block. Before any job runs, every job's
config is composed and its task validated, so a bad value fails the sweep up front; after the
last job, the CLI aggregates the results into tables and figures. The expansion and the
validation live in :mod:`attn_cli.evaluation.sweep`; this plugin only wires them into Hydra.
"""

# No `from __future__ import annotations`: Hydra imports plugins without registering the
# module, and dataclasses then cannot resolve string annotations.
import logging
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Optional

from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
from hydra.core.config_store import ConfigStore
from hydra.core.override_parser.overrides_parser import OverridesParser
from omegaconf import OmegaConf

log = logging.getLogger(__name__)


@dataclass
class AttnSweeperConf:
    _target_: str = "hydra_plugins.attn_sweeper.attn_sweeper.AttnSweeper"
    name: str = "custom"
    description: str = ""
    common: list[str] = field(default_factory=list)
    # each: the name of a paper block (attn_cli.evaluation.blocks) or a list of overrides
    blocks: list[Any] = field(default_factory=list)
    max_batch_size: Optional[int] = None  # noqa: UP045 - OmegaConf needs typing.Optional
    aggregate: bool = True


ConfigStore.instance().store(
    group="hydra/sweeper", name="attn", node=AttnSweeperConf, provider="attn"
)


class AttnSweeper(BasicSweeper):
    """Runs a preset's blocks of Cartesian products as one multirun (see the module doc)."""

    def __init__(
        self,
        name: str = "custom",
        description: str = "",
        common: list[str] | None = None,
        blocks: list[Any] | None = None,
        max_batch_size: int | None = None,
        aggregate: bool = True,
    ) -> None:
        super().__init__(max_batch_size=max_batch_size, params=None)
        self.name = name
        self.common = list(common or [])
        self.blocks = list(blocks or [])
        self.aggregate = aggregate

    def sweep(self, arguments: list[str]) -> Any:
        assert self.config is not None and self.launcher is not None
        from attn_cli.evaluation.blocks import expand_jobs, resolve_blocks
        from attn_cli.evaluation.sweep import LAST_SWEEP, validate_jobs

        parser = OverridesParser.create(config_loader=self.hydra_context.config_loader)
        try:
            blocks = resolve_blocks(self.blocks)
        except ValueError as e:
            import sys

            print(f"error: sweep {self.name!r}: {e}", file=sys.stderr)
            raise SystemExit(2) from e
        jobs = expand_jobs(self.common, blocks, arguments, parser)
        loader = self.hydra_context.config_loader
        validate_jobs(jobs, lambda job: loader.load_sweep_config(self.config, list(job)))
        sweep_dir = Path(self.config.hydra.sweep.dir)
        sweep_dir.mkdir(parents=True, exist_ok=True)
        OmegaConf.save(self.config, sweep_dir / "multirun.yaml")
        from attn_cli.io import atomic_write_json

        atomic_write_json(sweep_dir / "jobs.json", {"jobs": len(jobs)})
        log.info(f"sweep {self.name!r}: {len(jobs)} jobs into {sweep_dir}")
        self.overrides = list(BasicSweeper.split_overrides_to_chunks(jobs, self.max_batch_size))
        self.batch_index = 0
        returns = []
        first = 0
        while not self.is_done():
            batch = self.get_job_batch()
            returns.append(self.launcher.launch(batch, initial_job_idx=first))
            first += len(batch)
        # The CLI aggregates the sweep (attn_cli.evaluation.sweep.finish_sweep). The outcome
        # goes to a regular package module: Hydra's plugin scan may load this module a second
        # time, so a global here is not the one the CLI reads.
        LAST_SWEEP.clear()
        LAST_SWEEP.update({"dir": str(sweep_dir), "jobs": len(jobs), "aggregate": self.aggregate})
        return returns
