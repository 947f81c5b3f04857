"""The paper's evaluation configurations, defined once as named blocks of Hydra overrides.

The paper varies q at one ν_max and ν_max at one q (Sec. V-D, Fig. 5), the navigation and
discovery tasks over the training and the unseen obstacles (Fig. 8), and q for two targets
(Sec. V-E, Fig. 9): not one grid but a union of Cartesian products. Each block is one product;
together they are the paper's 16 configurations. The sweep presets (``conf/sweep/*.yaml``)
name these blocks, ``attn eval generate`` stores an episode set for each of their
configurations, every evaluation job records the blocks it belongs to, and the aggregation
draws its curves at the levels the blocks fix.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from functools import cache
from typing import Any

from attn_cli.evaluation.tasks import TaskSpec, load_task

PAPER_BLOCKS: dict[str, tuple[str, ...]] = {
    # In-sight tracking: q at nu_max = 3 (Fig. 5 left), nu_max at q = 0.2 (Fig. 5 right).
    "in_sight_q": ("task=in_sight", "task.q=0.02,0.1,0.2,1.0,2.0", "task.nu_max=3.0"),
    "in_sight_nu": ("task=in_sight", "task.q=0.2", "task.nu_max=2.5,2.75,3.0,3.25,3.5"),
    # Navigation and discovery on the training and the unseen obstacles (Fig. 8).
    "rates": ("task=navigation,discovery", "task.map=dynamic,unseen"),
    # Two targets at nu_max = 1 (Figs. 9 and 10).
    "two_target": ("task=two_target", "task.q=0.002,0.02,0.2"),
}


def expand_jobs(
    common: Sequence[str], blocks: Sequence[Sequence[str]], arguments: Sequence[str], parser
) -> list[list[str]]:
    """Every job's overrides: per block, the product of (common + block) with the command line
    replacing same-key entries; duplicates across blocks run once."""
    from hydra._internal.core_plugins.basic_sweeper import BasicSweeper

    cli = parser.parse_overrides(list(arguments))
    cli_keys = {o.get_key_element() for o in cli}
    jobs: list[list[str]] = []
    seen: set[tuple[str, ...]] = set()
    for block in blocks or [[]]:
        preset = parser.parse_overrides([*common, *block])
        merged = [o for o in preset if o.get_key_element() not in cli_keys] + cli
        for job in BasicSweeper.split_arguments(merged, None)[0]:
            key = tuple(sorted(job))
            if key not in seen:
                seen.add(key)
                jobs.append(job)
    return jobs


def resolve_blocks(blocks: Iterable[Any]) -> list[list[str]]:
    """A preset's ``blocks``: the name of a paper block, or a literal list of overrides."""
    out = []
    for b in blocks:
        if isinstance(b, str):
            if b not in PAPER_BLOCKS:
                raise ValueError(f"block {b!r} is not one of {list(PAPER_BLOCKS)}")
            out.append(list(PAPER_BLOCKS[b]))
        else:
            out.append([str(o) for o in b])
    return out


def tasks_of_jobs(jobs: Iterable[Sequence[str]]) -> list[TaskSpec]:
    """The distinct episode configurations (by ``config_id``) of jobs' task overrides."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    parser = OverridesParser.create()
    tasks: dict[str, TaskSpec] = {}
    for job in jobs:
        name, overrides = None, {}
        for o in parser.parse_overrides(list(job)):
            key = o.get_key_element()
            if key == "task":
                name = o.value()
            elif key.startswith("task."):
                overrides[key[len("task.") :]] = o.value()
        if name is not None:
            t = load_task(name, overrides)
            tasks.setdefault(t.config_id, t)
    return list(tasks.values())


def block_tasks(names: Iterable[str] = tuple(PAPER_BLOCKS)) -> list[TaskSpec]:
    """The configurations of the named paper blocks (all of them: the paper's 16)."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    blocks = resolve_blocks(list(names))
    return tasks_of_jobs(expand_jobs([], blocks, [], OverridesParser.create()))


def blocks_of(task: TaskSpec) -> list[str]:
    """The paper blocks whose configurations include ``task`` (by ``config_id``)."""
    return [n for n in PAPER_BLOCKS if task.config_id in {t.config_id for t in _tasks(n)}]


def fixed_level(name: str, key: str) -> float:
    """The one value block ``name`` fixes for ``key`` (e.g. ν_max of the q curve)."""
    values = {float(getattr(t, key)) for t in _tasks(name)}
    if len(values) != 1:
        raise ValueError(f"block {name!r} does not fix {key}: {sorted(values)}")
    return values.pop()


@cache
def _tasks(name: str) -> tuple[TaskSpec, ...]:
    return tuple(block_tasks([name]))
