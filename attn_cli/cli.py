"""The ``attn`` command line: ``attn <command> [hydra overrides]``."""

from __future__ import annotations

import sys
from pathlib import Path

COMMANDS = {
    "simulate": "roll out a policy in the simulator (Hydra config: conf/simulate.yaml)",
    "train": "train ATTN with Deep ADFQ, DQN or Double DQN (not built yet)",
    "eval": "evaluate a policy on the fixed evaluation sets; `attn eval sweep` (not built yet)",
}
NOT_BUILT = {
    "train": "training (ATTN / Deep ADFQ) is not built yet",
    "eval": "the evaluation harness (tasks, metrics, sweeps) is not built yet",
}


def config_dir() -> Path:
    """The Hydra config folder: inside the package when installed from a wheel, else the
    repository's top-level conf/."""
    here = Path(__file__).resolve().parent
    for cand in (here / "conf", here.parent / "conf"):
        if cand.is_dir():
            return cand
    raise FileNotFoundError("cannot find the attn config folder (conf/)")


def usage() -> str:
    lines = ["usage: attn <command> [key=value ...]", "", "commands:"]
    lines += [f"  {name:<10} {text}" for name, text in COMMANDS.items()]
    lines += [
        "",
        "Each command takes Hydra overrides, e.g. `attn simulate map=unseen env.num_targets=2`;",
        "`attn <command> --help` shows its configuration.",
    ]
    return "\n".join(lines)


def _run_hydra(config_name: str, task, argv: list[str]) -> int:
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

    saved = sys.argv
    sys.argv = [f"attn {config_name}", *argv]
    try:
        _main()
    except SystemExit as e:  # Hydra exits on config errors (unknown key or group option)
        return e.code if isinstance(e.code, int) else 1
    finally:
        sys.argv = saved
    return status["code"]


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
    if cmd in NOT_BUILT:
        print(f"error: `attn {cmd}`: {NOT_BUILT[cmd]}.", file=sys.stderr)
        return 3
    if cmd == "simulate":
        from attn_cli.simulate import run_simulation

        return _run_hydra("simulate", run_simulation, rest)
    raise AssertionError(cmd)  # pragma: no cover


if __name__ == "__main__":
    sys.exit(main())
