"""``attn eval``: run one policy on one task's fixed episodes and record the paper's metrics.

A job writes, atomically, ``episodes.csv`` (one row per episode), ``positions.npz`` (belief and
target positions in the robot frame, for the density figure, and each episode's trace for
replays: :mod:`attn_cli.evaluation.replay`) and last ``summary.json``, whose ``status: ok``
marks the job finished; with ``video=K`` it then renders the first K episodes' videos from
the stored traces. A job whose folder already holds a finished summary with
the same fingerprint (config, episode set, code version) is skipped, and an interrupted job
resumes after its last finished episode, so re-running a sweep only runs what is missing.
"""

from __future__ import annotations

import functools
import hashlib
import json
import math
import time
import traceback
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from omegaconf import DictConfig, OmegaConf

from attn_cli.config import check_int, override_keys, record_job
from attn_cli.evaluation import replay
from attn_cli.evaluation.batch import batch_episode_results
from attn_cli.evaluation.blocks import blocks_of
from attn_cli.evaluation.episodes import EpisodeSet, policy_seed, resolve_set
from attn_cli.evaluation.metrics import (
    EpisodeRecord,
    episode_metrics,
    j_bounds,
    mean_ci95,
    to_agent_frame,
)
from attn_cli.evaluation.tasks import TaskSpec
from attn_cli.evaluation.video import check_video
from attn_cli.io import atomic_write, atomic_write_json, atomic_write_text
from attn_cli.policies import Policy, make_policy

SUMMARY_METRICS = (
    "j_bar",
    "eta",
    "discovered",
    "steps_to_discovery",
    "collisions",
    "sd_j_bar",
    "mean_std_nlogdetcov",
    "mean_target_distance",
    "decision_ms",
    "return",
)
_PARTIAL = "partial.json"


def run_episode(env, policy: Policy, episodes: EpisodeSet, k: int, task: TaskSpec, seed: int):
    """Replay episode ``k`` with ``policy``; returns the EpisodeRecord."""
    e = env.unwrapped
    s = policy_seed(seed, k)
    obs, info = env.reset(seed=s, options={"episode": episodes.episode(k)})
    policy.reset(e, s)
    hist: dict[str, list] = {key: [] for key in ("observed", "logdet_pred", "std", "pose", "tx")}
    hist["bx"] = []

    def record(info):
        hist["observed"].append(info["observed"])
        hist["logdet_pred"].append(info["logdet_pred"])
        hist["std"].append(info["std_nlogdetcov"])
        hist["pose"].append(info["agent_pose"])
        hist["tx"].append(info["target_states"][:, :2])
        hist["bx"].append(info["belief_mean"][:, :2])

    record(info)
    ret, decide = 0.0, []
    done = False
    while not done:
        t0 = time.perf_counter()
        a = policy.act(obs, info)
        decide.append(time.perf_counter() - t0)
        obs, r, term, trunc, info = env.step(a)
        ret += float(r)
        record(info)
        done = term or trunc
    return EpisodeRecord(
        observed=np.array(hist["observed"], dtype=bool),
        logdet_pred=np.array(hist["logdet_pred"]),
        std_nlogdetcov=np.array(hist["std"]),
        agent_pose=np.array(hist["pose"]),
        target_xy=np.array(hist["tx"]),
        belief_xy=np.array(hist["bx"]),
        collisions=int(info["num_collisions"]),
        ret=ret,
        decision_s=np.array(decide),
    )


@functools.cache
def task_bounds(task: TaskSpec, env) -> tuple[float, float]:
    """J-bar's bounds (J_min, J_max) for the task's episodes in ``env`` (paper Sec. V-D)."""
    e = env.unwrapped
    return j_bounds(task.q_b_eff, e.episode_length, e.init_cov, e.tau)


def episode_results(env, policy: Policy, episodes: EpisodeSet, task: TaskSpec, seed: int, first=0):
    """Replay episodes ``first``.. of a set with ``policy``, as ``attn eval`` does: yields
    (k, its EpisodeRecord, its metrics). Training's validation runs through here too."""
    j_min, j_max = task_bounds(task, env)
    for k in range(first, len(episodes)):
        rec = run_episode(env, policy, episodes, k, task, seed)
        yield k, rec, episode_metrics(rec, j_min, j_max)


def code_digest() -> str:
    """SHA-256 of the package's Python sources: results of other code are not reused."""
    h = hashlib.sha256()
    root = Path(__file__).resolve().parent.parent
    for path in sorted(root.rglob("*.py")):
        h.update(str(path.relative_to(root)).encode())
        h.update(path.read_bytes())
    return h.hexdigest()[:16]


def fingerprint(cfg: DictConfig, episodes: EpisodeSet, model: str | None = None) -> str:
    """What determines a job's results: its config (minus display options), the episodes and
    the code (version and a digest of the sources)."""
    from attn_cli import __version__

    c = OmegaConf.to_container(cfg, resolve=True)
    for key in ("progress", "n_jobs", "video", "num_envs"):  # display, parallelism: no result
        c.pop(key, None)
    blob = json.dumps(
        {
            "cfg": c,
            "episodes": episodes.digest(),
            "v": __version__,
            "code": code_digest(),
            **({"model": model} if model else {}),
        },
        sort_keys=True,
    )
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def _job_fields(task: TaskSpec, agent: str, seed: int, set_name: str) -> dict[str, Any]:
    return {
        "agent": agent,
        **task.columns(),
        "seed": seed,
        "episode_set": set_name,
    }


def _finished(out_dir: Path, fp: str) -> dict | None:
    path = out_dir / "summary.json"
    if not path.is_file():
        return None
    try:
        s = json.loads(path.read_text())
    except json.JSONDecodeError:
        return None
    return s if s.get("status") == "ok" and s.get("fingerprint") == fp else None


def _summarize(df: pd.DataFrame) -> dict[str, dict[str, float]]:
    out = {}
    for m in SUMMARY_METRICS:
        x = df[m].astype(float).to_numpy()
        mean, ci = mean_ci95(x)
        valid = x[~np.isnan(x)]
        std = float(valid.std(ddof=1)) if valid.size > 1 else math.nan
        out[m] = {"mean": mean, "std": std, "ci95": ci, "n": int(valid.size)}
    losses = int(df["losses"].sum())
    out["eta_pooled"] = {
        "mean": float(df["rediscoveries"].sum() / losses) if losses else math.nan,
        "n": len(df),
    }
    return out


def _clean(obj):
    """JSON-safe: NaN -> None (strict JSON has no NaN)."""
    if isinstance(obj, dict):
        return {k: _clean(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_clean(v) for v in obj]
    if isinstance(obj, float) and math.isnan(obj):
        return None
    return obj


def check_env_keys(cfg: DictConfig) -> None:
    """Refuse this Hydra job's ``env.KEY`` overrides of keys the task sets."""
    try:
        from hydra.core.hydra_config import HydraConfig

        given = list(HydraConfig.get().overrides.task)
    except (ImportError, ValueError):
        return
    check_env_overrides(given)


def check_env_overrides(overrides: list[str]) -> None:
    """Refuse ``env.KEY=V`` overrides of keys the task sets (they would be silently replaced
    by the task's value), pointing to ``task.KEY``."""
    from attn_cli.evaluation.tasks import TASK_ENV_KEYS

    for key in override_keys(overrides):
        name = key[len("env.") :] if key.startswith("env.") else None
        if name == "frozen":
            raise ValueError("env.frozen: evaluation always freezes targets until first seen")
        if name == "episode_length":
            raise ValueError("env.episode_length: evaluation episodes last as their set does")
        if name in TASK_ENV_KEYS:
            raise ValueError(f"env.{name} is set by the task in attn eval: give task.{name}")


def evaluate(cfg: DictConfig, out_dir: Path, quiet: bool = False) -> dict[str, Any]:
    """Run the job ``cfg`` describes (task, agent, seed, episode set) into ``out_dir``."""
    t_start = time.perf_counter()
    out_dir = Path(out_dir)
    seed = check_int("seed", cfg.seed)
    video = check_video(cfg.get("video", 0))
    num_envs = check_int("num_envs", cfg.get("num_envs", 1), minimum=1)
    check_env_keys(cfg)
    task = TaskSpec.from_mapping(cfg.task)
    policy = make_policy(cfg.agent, checkpoint=cfg.get("checkpoint"), seed=seed)
    agent_name = str(cfg.agent.name)
    episodes, source = resolve_set(task, str(cfg.episode_set), cfg.get("episodes"))
    # A learned agent's results depend on its weights, not on the checkpoint's path.
    model = policy.digest(task.num_targets) if hasattr(policy, "digest") else None
    fp = fingerprint(cfg, episodes, model)
    done = _finished(out_dir, fp)
    if done is not None:
        if not quiet:
            print(f"skipped: {out_dir} already holds this finished job")
        done["skipped"] = True
        if video:  # the stored traces give the videos without running the episodes again
            replay.write_videos(out_dir, replay.video_episodes(out_dir, video), quiet)
        return done

    env = task.make_env(cfg.env, episode_length=episodes.paths.shape[2])
    j_min, j_max = task_bounds(task, env)
    fields = _job_fields(task, agent_name, seed, str(cfg.episode_set))
    if len(episodes):  # a model that does not fit the task fails here, before any bar
        env.reset(seed=policy_seed(seed, 0), options={"episode": episodes.episode(0)})
        policy.reset(env, policy_seed(seed, 0))
    record_job(out_dir, cfg)  # validated: from here on the folder holds this job

    rows, beliefs, targets = _resume(out_dir, fp)
    first = len(rows)
    traces = replay.resume_partial(out_dir, first)
    recorder = replay.TraceRecorder(env)
    bar = None
    if cfg.get("progress", True) and not quiet:
        from tqdm import tqdm

        bar = tqdm(
            total=len(episodes),
            initial=first,
            desc=f"{agent_name} on {task.config_id}",
            unit="ep",
            leave=False,
        )
    if policy.batchable and num_envs > 1:  # side by side on the batched simulator
        results = batch_episode_results(task, cfg.env, policy, episodes, seed, first, num_envs)
    else:
        results = (
            (k, rec, metrics, recorder.pop())
            for k, rec, metrics in episode_results(recorder, policy, episodes, task, seed, first)
        )
    for k, rec, metrics, trace in results:
        rows.append({**fields, "episode": k, **metrics})
        if traces is not None:
            traces.append(trace)
            replay.save_partial(out_dir, k, traces[-1])
        beliefs.append(to_agent_frame(rec.belief_xy, rec.agent_pose).astype(np.float32))
        targets.append(to_agent_frame(rec.target_xy, rec.agent_pose).astype(np.float32))
        _save_partial(out_dir, fp, rows, beliefs, targets)
        if bar is not None:
            bar.update(1)
    if bar is not None:
        bar.close()
    env.close()

    df = pd.DataFrame(rows)
    atomic_write_text(out_dir / "episodes.csv", df.to_csv(index=False))
    _save_positions(out_dir / "positions.npz", beliefs, targets, replay.trace_arrays(traces))
    summary = {
        "status": "ok",
        "fingerprint": fp,
        **fields,
        "episodes": len(df),
        "episode_source": source,
        "episode_digest": episodes.digest(),
        "blocks": blocks_of(task),  # the paper blocks this configuration belongs to
        "j_min": j_min,
        "j_max": j_max,
        "metrics": _summarize(df),
        "wall_s": time.perf_counter() - t_start,
        "config": OmegaConf.to_container(cfg, resolve=True),
    }
    if hasattr(policy, "model_info"):  # a learned agent: the model it evaluated
        summary["model"] = {"digest": model, **policy.model_info(task.num_targets)}
    atomic_write_json(out_dir / "summary.json", _clean(summary))
    for p in (out_dir / _PARTIAL, out_dir / "partial.csv", out_dir / "partial.npz"):
        p.unlink(missing_ok=True)
    replay.drop_partial(out_dir)
    if not quiet:
        print_summary(summary)
        print(f"\nresults written to {out_dir}")
    if video:
        replay.write_videos(out_dir, replay.video_episodes(out_dir, video), quiet)
    return summary


def evaluate_safely(cfg: DictConfig, out_dir: Path) -> dict[str, Any]:
    """``evaluate`` for sweep jobs: a failure is written to the job's summary.json (status
    "failed", with the error) instead of stopping the other jobs."""
    t0 = time.perf_counter()
    try:
        summary = evaluate(cfg, out_dir, quiet=True)
    except Exception as e:  # noqa: BLE001 - every failure is reported, none stops the sweep
        summary = {
            "status": "failed",
            "error": f"{type(e).__name__}: {e}",
            "traceback": traceback.format_exc(),
            "config": OmegaConf.to_container(cfg, resolve=False),
        }
        atomic_write_json(Path(out_dir) / "summary.json", summary)
    _progress_line(Path(out_dir), summary, time.perf_counter() - t0)
    return summary


def _progress_line(out_dir: Path, summary: dict[str, Any], wall: float) -> None:
    """One line per finished sweep job: done/total over the whole sweep, failures, time.
    The sweeper writes the job count to ``jobs.json`` in the sweep folder."""
    root = out_dir.parent
    meta = root / "jobs.json"
    if not meta.is_file():
        return
    total = json.loads(meta.read_text()).get("jobs")
    done = failed = 0
    for p in root.glob("*/summary.json"):
        try:
            status = json.loads(p.read_text()).get("status")
        except (OSError, ValueError):
            continue
        done += 1
        failed += status == "failed"
    state = "skipped" if summary.get("skipped") else summary.get("status", "?")
    print(
        f"[{done}/{total} jobs, {failed} failed] {out_dir.name}: {state} in {wall:.0f} s",
        flush=True,
    )


def _save_positions(path: Path, beliefs: list, targets: list, extra: dict | None = None) -> None:
    def write(f):
        np.savez_compressed(f, belief=np.array(beliefs), target=np.array(targets), **(extra or {}))

    atomic_write(path, write)


def _save_partial(out_dir: Path, fp: str, rows: list, beliefs: list, targets: list) -> None:
    # After every episode, so an interrupted job resumes where it stopped.
    atomic_write_text(out_dir / "partial.csv", pd.DataFrame(rows).to_csv(index=False))
    _save_positions(out_dir / "partial.npz", beliefs, targets)
    atomic_write_json(out_dir / _PARTIAL, {"fingerprint": fp, "episodes": len(rows)})


def _resume(out_dir: Path, fp: str) -> tuple[list, list, list]:
    try:
        meta = json.loads((out_dir / _PARTIAL).read_text())
        if meta.get("fingerprint") != fp:
            return [], [], []
        df = pd.read_csv(out_dir / "partial.csv")
        with np.load(out_dir / "partial.npz", allow_pickle=False) as z:
            b, t = list(z["belief"]), list(z["target"])
    except (OSError, ValueError, KeyError, json.JSONDecodeError, pd.errors.ParserError):
        return [], [], []
    n = int(meta["episodes"])
    if len(df) != n or len(b) != n or len(t) != n:
        return [], [], []
    return df.to_dict("records"), b, t


def print_summary(summary: dict[str, Any]) -> None:
    """Print a job's summary as a small table."""
    from tabulate import tabulate

    m = summary["metrics"]
    rows = []
    for key in SUMMARY_METRICS + ("eta_pooled",):
        v = m[key]
        rows.append([key, v.get("mean"), v.get("std"), v.get("ci95")])
    head = (
        f"{summary['agent']} on {summary['task']} (map {summary['map']}, q={summary['q']:g}, "
        f"q_b={summary['q_b']:g}, nu_max={summary['nu_max']:g}), seed {summary['seed']}, "
        f"{summary['episodes']} episodes ({summary['episode_set']}, {summary['episode_source']})"
    )
    print(head)
    print(
        tabulate(
            rows,
            headers=["metric", "mean", "std", "95% CI ±"],
            tablefmt="github",
            floatfmt=".3f",
            missingval="-",
        )
    )
