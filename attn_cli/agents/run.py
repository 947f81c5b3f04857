"""``attn train``: the job around a training run: its folder (refusing to write over results),
resuming, building the environment, the agent and the validation from the config, and the
Hydra record of the job."""

from __future__ import annotations

import json
import shutil
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from attn_cli.agents import checkpoint as C
from attn_cli.agents.config import AgentConfig, RunConfig, check_together, resolve_device
from attn_cli.agents.ppo_config import PPOConfig, check_ppo
from attn_cli.agents.train import Trainer
from attn_cli.agents.validation import default_eval_tasks, make_evaluator
from attn_cli.config import override_keys

# Files of a finished job of any attn command: a new training run never writes over them.
RESULT_FILES = ("summary.json", "episodes.csv", "progress.csv", "eval.csv", "partial.json")
RESUMABLE_KEYS = (
    "resume",
    "total_steps",
    "stop_at",
    "progress",
    "threads",
    "tensorboard",
    "n_jobs",
    "device",
)


def resume_config(cfg, saved: Mapping[str, Any], overrides: list[str]):
    """The saved run's config, with only the keys a resumed run may change taken from
    ``cfg``; any other command-line override that changes a saved value is an error."""
    from omegaconf import OmegaConf

    saved_cfg = OmegaConf.create(dict(saved))
    bad = []
    for key in override_keys(overrides):
        if key.split(".")[0] in RESUMABLE_KEYS or key.startswith("hydra"):
            continue
        given = OmegaConf.select(cfg, key, default=None)
        old = OmegaConf.select(saved_cfg, key, default=None)
        to_plain = lambda v: OmegaConf.to_container(v) if OmegaConf.is_config(v) else v  # noqa: E731
        if to_plain(given) != to_plain(old):
            bad.append(f"{key} (checkpoint: {to_plain(old)!r}, given: {to_plain(given)!r})")
    if bad:
        raise ValueError(
            f"resume: the checkpoint's run used other settings: {'; '.join(bad)}. Only "
            f"{list(RESUMABLE_KEYS[1:])} may change when resuming"
        )
    given = set(override_keys(overrides))
    for key in RESUMABLE_KEYS[1:]:
        if key in given:
            saved_cfg[key] = cfg[key]
    if "stop_at" not in given:  # a stop point of the earlier session is behind us
        saved_cfg["stop_at"] = None
    saved_cfg["resume"] = cfg.get("resume")
    return saved_cfg


def _drop_empty_run_dir(d: Path) -> None:
    """Remove the fresh folder Hydra made for a resume command (the run goes on in the
    checkpoint's folder), if it holds nothing but Hydra's own files."""
    try:
        names = {p.name for p in d.iterdir()}
        log = d / "train.log"
        if names <= {".hydra", "train.log"} and (not log.exists() or log.stat().st_size == 0):
            shutil.rmtree(d)
    except OSError:
        pass


def _check_targets(key: str, task: str, num_targets: int) -> None:
    """Refuse a task (validation or training mix) with another number of targets than the
    training env."""
    from attn_cli.evaluation.tasks import load_task

    n = load_task(task).num_targets
    if n != num_targets:
        raise ValueError(
            f"{key}: task {task!r} has {n} target(s), the training env has {num_targets}"
        )


def run_training(cfg, out_dir: Path) -> dict[str, Any]:
    """``attn train``: build the env, the agent and the evaluator from ``cfg`` and train
    (or resume ``cfg.resume``) into ``out_dir``."""
    from omegaconf import OmegaConf

    from attn_cli.config import plain
    from attn_cli.env.factory import env_kwargs
    from attn_cli.env.tracking_env import TargetTrackingEnv

    ckpt = None
    if cfg.get("resume") == "auto":  # sweeps: continue this folder's run, or start one
        done = Path(out_dir) / "summary.json"
        if done.is_file() and json.loads(done.read_text()).get("status") == "finished":
            summary = json.loads(done.read_text())
            print(f"{out_dir}: already trained ({summary['steps']} steps); skipped")
            return summary
        cfg.resume = str(out_dir) if (Path(out_dir) / "checkpoint.pt").is_file() else None
    if cfg.get("resume"):
        ckpt = C.load(cfg.resume, expect=C.TRAIN_FORMAT)
        try:
            from hydra.core.hydra_config import HydraConfig

            overrides = list(HydraConfig.get().overrides.task)
        except (ImportError, ValueError):
            overrides = []
        cfg = resume_config(cfg, C.config_of(ckpt), overrides)
        if Path(out_dir).resolve() != Path(ckpt["path"]).parent.resolve():
            _drop_empty_run_dir(Path(out_dir))
        out_dir = Path(ckpt["path"]).parent
        if ckpt.get("mid_episode"):
            print(
                "note: this checkpoint was saved mid-episode (second Ctrl-C); the resumed run "
                "starts a new episode there, so it will not match an uninterrupted run"
            )
    elif any((Path(out_dir) / f).exists() for f in ("checkpoint.pt", "model.pt")):
        raise ValueError(
            f"{out_dir} already holds a training run; continue it with resume={out_dir} or "
            "choose another hydra.run.dir"
        )
    else:
        held = [f for f in RESULT_FILES if (Path(out_dir) / f).exists()]
        if held:
            raise ValueError(
                f"{out_dir} already holds results ({', '.join(held)}); choose another hydra.run.dir"
            )
    config = OmegaConf.to_container(cfg, resolve=True)
    config.pop("hydra", None)
    if "algo" not in cfg.agent:
        raise ValueError(
            f"agent={cfg.agent.get('name')!r} is not a learning agent; attn train takes "
            "agent=attn, attn_reference, dqn, ddqn or ppo"
        )
    run_keys = {f for f in RunConfig.__dataclass_fields__}
    run = RunConfig.from_mapping({k: plain(cfg)[k] for k in run_keys if k in cfg})
    ppo = cfg.agent.get("algo") == "ppo"
    if ppo:
        agent = PPOConfig.from_mapping(cfg.agent)
        num_envs = check_ppo(agent, run)
    else:
        agent = AgentConfig.from_mapping(cfg.agent)
        check_together(agent, run)
        num_envs = run.num_envs or 1
        if run.checkpoint_every % int(cfg.env.episode_length):
            raise ValueError(
                f"checkpoint_every={run.checkpoint_every} must be a multiple of "
                f"env.episode_length={cfg.env.episode_length} (checkpoints are "
                "written between episodes)"
            )
    resolve_device(run.device)  # cuda where there is none: refused before anything is built
    if run.progress:
        print(f"run folder: {out_dir}\nbuilding the environment and the validation episodes ...")
    kwargs = env_kwargs(cfg.env, str(cfg.map.name))
    if ppo and cfg.agent.get("geodesic_shaping"):  # its potential: attn_cli.env.geodesic
        kwargs["geodesic_info"] = True
    if ppo or num_envs > 1:
        from attn_cli.agents.envs import make_vector_env

        env = make_vector_env(kwargs, num_envs)
        space = env.single_observation_space
    else:
        env = TargetTrackingEnv(**kwargs)
        space = env.observation_space
    num_targets = (int(space["features"].shape[0]) - 2) // 6
    tasks = run.eval_tasks
    if tasks == "auto":
        tasks = default_eval_tasks(num_targets)
    tasks = [tasks] if isinstance(tasks, str) else list(tasks)
    mixed = sorted(k for k, share in run.episode_mix.items() if share > 0)
    for name in mixed:
        _check_targets(f"episode_mix.{name}", name, num_targets)
    evaluator = None
    if run.eval_episodes > 0 and tasks:
        for name in tasks:
            _check_targets("eval_tasks", name, num_targets)
        evaluator = make_evaluator(tasks, run.eval_episodes, cfg.env, run.collision_cost)
    if ppo:
        from attn_cli.agents.ppo import PPO

        trainer = PPO(agent, run, env, out_dir, evaluator=evaluator, config=config)
    elif num_envs > 1:
        from attn_cli.agents.vector_trainer import VectorTrainer

        trainer = VectorTrainer(agent, run, env, out_dir, evaluator=evaluator, config=config)
    else:
        trainer = Trainer(agent, run, env, out_dir, evaluator=evaluator, config=config)
    if ckpt is not None:
        trainer.load_state(ckpt)
        pre = getattr(trainer, "pretraining", None)  # the value learners' demonstrations
        if trainer.step == 0 and pre is not None:
            from attn_cli.agents.demonstrations import parts

            where = f"in the pre-training, after part {pre['done']} of {parts(trainer)}"
        else:
            where = f"at step {trainer.step}"
        print(f"resuming {out_dir} {where}")
    else:  # validated, a new run: record its Hydra config (a resumed run keeps the original's)
        from attn_cli.config import record_job

        record_job(out_dir, cfg)
    summary = trainer.train()
    env.close()
    if summary["status"] == "interrupted":
        raise SystemExit(130)  # the shell's convention for Ctrl-C; the state is saved
    if summary["status"] == "finished":
        print(
            f"\ntrained {summary['steps']} steps in {summary['wall_s'] / 60:.1f} min; "
            f"best validation score {summary['best_score']}; model: {summary['model']}"
        )
    return summary
