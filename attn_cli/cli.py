"""The ``attn`` command line: ``attn <command> [hydra overrides]``."""

from __future__ import annotations

import sys
from pathlib import Path

from attn_cli.config import config_dir

COMMANDS = {
    "simulate": "roll out a policy in the simulator (Hydra config: conf/simulate.yaml)",
    "train": "train ATTN with Deep ADFQ, DQN or Double DQN (Hydra config: conf/train.yaml);\n"
    + " " * 13
    + "`attn train -m seed=0,1,2 ...` (a sweep), `attn train aggregate DIR`",
    "eval": "evaluate an agent on fixed episodes (Hydra config: conf/eval.yaml); also\n"
    + " " * 13
    + "`attn eval sweep`, `attn eval aggregate DIR`, `attn eval replay RUN`,\n"
    + " " * 13
    + "`attn eval generate`",
}
EVAL_USAGE = """usage:
  attn eval [key=value ...]          one agent on one task (conf/eval.yaml), e.g.
                                     attn eval agent=greedy task=navigation task.map=unseen
  attn eval sweep [key=value ...]    a multirun over a preset (conf/sweep/), then aggregate;
                                     sweep=default|paper|large|small, n_jobs=N,
                                     hydra/launcher=local|slurm|submitit_local
  attn eval --cfg job                the whole evaluation configuration (Hydra)
  attn eval ... video=K              also MP4s of the first K episodes, next to episodes.csv
  attn eval aggregate DIR [--out D]  tables, figures and index.html of a sweep folder
  attn eval replay RUN [--episode k] [--out FILE]
                                     a job's episode k again as a video, from its stored trace
  attn eval generate [--check] [--out D]
                                     rebuild (or check) the stored evaluation episodes"""


def usage() -> str:
    lines = ["usage: attn <command> [key=value ...]", "", "commands:"]
    lines += [f"  {name:<10} {text}" for name, text in COMMANDS.items()]
    lines += [
        "",
        "Each command takes Hydra overrides, e.g. `attn simulate map=unseen env.num_targets=2`;",
        "`attn <command> --help` shows its configuration.",
    ]
    return "\n".join(lines)


# Hydra's mutually exclusive modes, by each of their spellings
_MODES = {
    **dict.fromkeys(("-m", "--multirun"), "--multirun"),
    **dict.fromkeys(("-c", "--cfg"), "--cfg"),
    **dict.fromkeys(("-i", "--info"), "--info"),
    **dict.fromkeys(("-sc", "--shell-completion"), "--shell-completion"),
}


def _run_hydra(config_name: str, task, argv: list[str]) -> int:
    modes = sorted({_MODES[a] for a in argv if a in _MODES})
    if len(modes) > 1:  # Hydra would raise a ValueError with a traceback
        print(
            f"error: attn {config_name.replace('_', ' ')}: {' and '.join(modes)} cannot be "
            "combined; to see one job's configuration drop --multirun and give one value per key",
            file=sys.stderr,
        )
        return 2
    import hydra
    from omegaconf import DictConfig
    from omegaconf.errors import OmegaConfBaseException

    status = {"code": 0}

    @hydra.main(version_base="1.3", config_path=str(config_dir()), config_name=config_name)
    def _main(cfg: DictConfig) -> None:
        from hydra.core.hydra_config import HydraConfig

        out_dir = Path(HydraConfig.get().runtime.output_dir)
        try:
            task(cfg, out_dir)
        except (ValueError, RuntimeError, FileNotFoundError, OmegaConfBaseException) as e:
            msg = str(e).splitlines()[0]
            print(f"error: {msg}", file=sys.stderr)
            status["code"] = 2
            _drop_if_empty(out_dir)

    saved = sys.argv
    sys.argv = [f"attn {config_name}", *argv]
    try:
        _main()
    except SystemExit as e:  # Hydra exits on config errors (unknown key or group option)
        return e.code if isinstance(e.code, int) else 1
    finally:
        sys.argv = saved
    return status["code"]


def _drop_if_empty(d: Path) -> None:
    """Remove the folder Hydra made for a refused job: it holds nothing but an empty log."""
    import shutil

    try:
        files = [p for p in d.rglob("*") if p.is_file()]
        if all(p.suffix == ".log" and p.stat().st_size == 0 for p in files):
            shutil.rmtree(d)
    except OSError:
        pass


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help", "help"):
        print(usage())
        return 0 if argv else 2
    if argv[0] in ("-V", "--version"):
        from attn_cli import __version__

        print(f"attn {__version__}")
        return 0
    cmd, rest = argv[0], argv[1:]
    if cmd not in COMMANDS:
        print(f"error: unknown command {cmd!r}; valid commands: {list(COMMANDS)}", file=sys.stderr)
        return 2
    if cmd == "simulate":
        from attn_cli.simulate import run_simulation

        return _run_hydra("simulate", run_simulation, rest)
    if cmd == "train":
        if rest and rest[0] == "aggregate":
            return _train_aggregate_main(rest[1:])
        from attn_cli.agents.run import run_training

        return _run_hydra("train", run_training, rest)
    if cmd == "eval":
        return eval_main(rest)
    raise AssertionError(cmd)  # pragma: no cover


def eval_main(rest: list[str]) -> int:
    """``attn eval``, ``attn eval sweep``, ``attn eval aggregate``, ``attn eval replay``,
    ``attn eval generate``."""
    sub = rest[0] if rest else None
    if sub in ("-h", "--help", "help") and len(rest) == 1:
        print(EVAL_USAGE)
        return 0
    if sub == "sweep":
        from attn_cli.evaluation.runner import evaluate_safely
        from attn_cli.evaluation.sweep import LAST_SWEEP

        LAST_SWEEP.clear()
        args = rest[1:]
        # --cfg/--info/--help inspect the sweep's config instead of running it.
        inspect = any(a in ("--cfg", "-c", "--info", "-i", "--help", "-h") for a in args)
        code = _run_hydra("eval_sweep", evaluate_safely, args if inspect else ["--multirun", *args])
        if code == 0 and LAST_SWEEP.get("dir") and LAST_SWEEP.get("aggregate", True):
            from attn_cli.evaluation.sweep import finish_sweep

            LAST_SWEEP.update(finish_sweep(Path(LAST_SWEEP["dir"])))
        if code == 0 and LAST_SWEEP.get("failed"):
            return 1
        return code
    if sub == "aggregate":
        return _aggregate_main(rest[1:])
    if sub == "generate":
        return _generate_main(rest[1:])
    if sub == "replay":
        from attn_cli.evaluation.replay import main as replay_main

        return replay_main(rest[1:])
    from attn_cli.evaluation.runner import evaluate

    return _run_hydra("eval", evaluate, rest)


def _aggregate_main(args: list[str]) -> int:
    import argparse

    p = argparse.ArgumentParser(prog="attn eval aggregate")
    p.add_argument("dir", help="a sweep folder (or any folder holding eval job folders)")
    p.add_argument("--out", default=None, help="output folder (default: DIR/aggregate)")
    a = p.parse_args(args)
    d = Path(a.dir)
    if not d.is_dir():
        print(f"error: {str(d)!r} is not a folder", file=sys.stderr)
        return 2
    if not any(d.rglob("summary.json")) and not any(d.rglob("partial.json")):
        print(f"error: {str(d)!r} holds no evaluation job (no summary.json)", file=sys.stderr)
        return 2
    from attn_cli.evaluation.sweep import finish_sweep

    finish_sweep(d, Path(a.out) if a.out else None)
    return 0


def _train_aggregate_main(args: list[str]) -> int:
    import argparse

    p = argparse.ArgumentParser(
        prog="attn train aggregate",
        description="Tables and learning curves of the training runs under DIR (e.g. an "
        "`attn train -m` sweep folder); variants are the runs' overrides apart from seed.",
    )
    p.add_argument(
        "dir", nargs="+", help="a folder holding training runs (several: compared together)"
    )
    p.add_argument(
        "--out", default=None, help="output folder (default: DIR/aggregate; several DIRs: needed)"
    )
    p.add_argument("--log-x", action="store_true", help="learning curves on a log step axis")
    p.add_argument(
        "--heldout",
        action="store_true",
        help="also evaluate each run's best, best-online and last models on the 100-episode "
        "navigation and discovery sets (cached in each run's heldout/ folder)",
    )
    p.add_argument("--greedy", action="store_true", help="with --heldout: also greedy (eps 0)")
    p.add_argument(
        "--episodes", type=int, default=None, help="with --heldout: only the first N of each set"
    )
    p.add_argument("--jobs", type=int, default=1, help="with --heldout: processes (-1: all CPUs)")
    p.add_argument(
        "--select",
        nargs="+",
        default=None,
        choices=["best", "online", "last"],
        help="which of each run's models to evaluate (default: all three with --heldout, "
        "last with --validation)",
    )
    p.add_argument(
        "--cached",
        action="store_true",
        help="with --heldout: tables from the results already in each run's heldout/ only",
    )
    p.add_argument(
        "--validation",
        type=int,
        default=None,
        metavar="N",
        help="also evaluate each run's --select models (default here: last) on the first N "
        "validation episodes of each validation task (cached in each run's validation/ folder)",
    )
    a = p.parse_args(args)
    if a.episodes is not None and a.episodes < 1:
        print(f"error: --episodes={a.episodes}: must be an integer >= 1", file=sys.stderr)
        return 2
    if a.validation is not None and a.validation < 1:
        print(f"error: --validation={a.validation}: must be an integer >= 1", file=sys.stderr)
        return 2
    from attn_cli.agents.report import aggregate

    try:
        out = aggregate(
            [Path(d) for d in a.dir],
            Path(a.out) if a.out else None,
            a.heldout,
            a.greedy,
            a.episodes,
            a.jobs,
            tuple(a.select or ("best", "online", "last")),
            a.cached,
            a.log_x,
            a.validation,
            tuple(a.select or ("last",)),
        )
    except (ValueError, FileNotFoundError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(f"tables and learning curves written to {out}")
    return 0


def _generate_main(args: list[str]) -> int:
    import argparse

    from attn_cli.evaluation import episodes as E

    p = argparse.ArgumentParser(
        prog="attn eval generate",
        description="Rebuild the stored evaluation episodes of every configuration of the "
        "paper's sweeps from their seeds (or check that they reproduce).",
    )
    p.add_argument("--out", default=None, help=f"folder to write (default: {E.DATA_DIR})")
    p.add_argument("--check", action="store_true", help="compare with the stored sets only")
    p.add_argument("--episodes", type=int, default=E.LARGE_EPISODES)
    a = p.parse_args(args)
    from tqdm import tqdm

    from attn_cli.evaluation.blocks import block_tasks

    tasks = block_tasks()  # every configuration of the paper's blocks
    bar = tqdm(total=len(tasks) * a.episodes, unit="ep", desc="generating")
    sets = [E.generate_set(t, a.episodes, progress=bar.update) for t in tasks]
    bar.close()
    if a.check:
        manifest = E.read_manifest()["sets"]
        bad = []
        for s in sets:
            entry = manifest.get(s.config_id)
            stored = E.EpisodeSet.load(E.DATA_DIR / entry["file"]) if entry else None
            if stored is None or stored.head(len(s)).digest() != s.digest():
                bad.append(s.config_id)
        for s in sets:
            print(f"{'MISMATCH' if s.config_id in bad else 'ok':9s} {s.config_id}")
        return 1 if bad else 0
    out = Path(a.out) if a.out else E.DATA_DIR
    E.write_sets(sets, out)
    print(f"wrote {len(sets)} sets of {a.episodes} episodes to {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
