"""Episode traces: what ``render()`` draws, recorded at every step of an evaluation, stored
beside the belief positions in ``positions.npz``, and replayed into an environment to draw the
same frames again without running the policy (``attn eval replay``, ``video=``, the recovery
and scanned-area figures).

A trace holds, per state (index 0 the reset, t the state after step t), exactly what the
renderer reads: the robot pose, the targets' states, the beliefs' means and the position and
velocity blocks of their covariances, the reward, the collision count, the discovered and
observed flags, and the visit map's running log-decay; with the episode's obstacle layout it
restores the environment's state bit for bit, and the visit-frequency map is rebuilt from
the poses as the environment builds it. ``positions.npz`` keys: ``trace_<field>`` with the
episodes first, e.g. ``trace_pose`` (E, T+1, 3).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from attn_cli.evaluation.video import VideoWriter, video_suffix

PARTIAL_DIR = "partial_trace"  # one small file per finished episode while a job runs


@dataclass
class Trace:
    """One episode's states as the renderer reads them. T+1 states, N targets."""

    obstacles: np.ndarray  # (K,) obstacle indices of the layout (-1: none)
    rotations: np.ndarray  # (K,) their rotations
    pose: np.ndarray  # (T+1, 3) robot [x, y, theta]
    target: np.ndarray  # (T+1, N, 4) target [x, y, vx, vy]
    belief: np.ndarray  # (T+1, N, 4) belief means (after the prediction, as drawn)
    cov: np.ndarray  # (T+1, N, 2, 2, 2) [position block, velocity block] of the covariances
    reward: np.ndarray  # (T+1,) the step's reward (index 0: the reset state's)
    collisions: np.ndarray  # (T+1,) collisions so far
    discovered: np.ndarray  # (T+1, N) bool
    observed: np.ndarray  # (T+1, N) bool
    visit_log: np.ndarray  # (T+1,) the visit map's running sum of log decays

    @property
    def steps(self) -> int:
        return len(self.pose) - 1


FIELDS = tuple(f.name for f in fields(Trace))


class TraceRecorder(gym.Wrapper):
    """Records the trace of each episode run through it; ``pop()`` returns the last one.

    It keeps references to the arrays the environment's ``info`` already copies, so it costs
    a few list appends per step and renders nothing.
    """

    def __init__(self, env: gym.Env):
        super().__init__(env)
        self._rows: list[tuple] = []
        self._layout: tuple[list, list] = ([], [])

    def _row(self, info: Mapping[str, Any], reward: float) -> tuple:
        e = self.env.unwrapped
        return (
            info["agent_pose"],
            info["target_states"],
            info["belief_mean"],
            info["belief_cov"],
            float(reward),
            int(info["num_collisions"]),
            info["discovered"],
            info["observed"],
            float(e._visit_log),
        )

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        e = self.env.unwrapped
        self._layout = (list(e.obstacle_indices), list(e.obstacle_rotations))
        self._rows = [self._row(info, e._reward)]
        return obs, info

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        self._rows.append(self._row(info, reward))
        return obs, reward, terminated, truncated, info

    def pop(self) -> Trace:
        """The trace of the episode run last (reset and every step since)."""
        if not self._rows:
            raise RuntimeError("no episode recorded: reset the environment first")
        cols = list(zip(*self._rows, strict=True))
        cov = np.array(cols[3], dtype=np.float64)
        trace = Trace(
            obstacles=np.array(self._layout[0], dtype=np.int64),
            rotations=np.array(self._layout[1], dtype=np.float64),
            pose=np.array(cols[0], dtype=np.float64),
            target=np.array(cols[1], dtype=np.float64),
            belief=np.array(cols[2], dtype=np.float64),
            cov=np.stack([cov[..., :2, :2], cov[..., 2:, 2:]], axis=2),
            reward=np.array(cols[4], dtype=np.float64),
            collisions=np.array(cols[5], dtype=np.int32),
            discovered=np.array(cols[6], dtype=bool),
            observed=np.array(cols[7], dtype=bool),
            visit_log=np.array(cols[8], dtype=np.float64),
        )
        self._rows = []
        return trace


# ------------------------------------------------------------------------------ storage


def trace_arrays(traces: list[Trace] | None) -> dict[str, np.ndarray]:
    """``positions.npz`` entries of a job's traces (episodes stacked); empty without traces."""
    if not traces:
        return {}
    return {f"trace_{k}": np.stack([getattr(t, k) for t in traces]) for k in FIELDS}


class StoredTraces:
    """The traces in a ``positions.npz``, episode by episode."""

    def __init__(self, path: str | Path):
        path = Path(path)
        try:
            with np.load(path, allow_pickle=False) as z:
                keys = set(z.files)
                if not {f"trace_{k}" for k in FIELDS} <= keys:
                    raise ValueError(
                        f"{str(path)!r} holds no episode traces (written by an earlier attn, or "
                        "by a batched run); evaluate the job again to record them"
                    )
                self._arrays = {k: z[f"trace_{k}"] for k in FIELDS}
        except (OSError, EOFError) as e:
            raise FileNotFoundError(f"cannot read {str(path)!r}: {e}") from None

    def __len__(self) -> int:
        return len(self._arrays["pose"])

    def episode(self, k: int) -> Trace:
        if not 0 <= k < len(self):
            raise ValueError(f"--episode={k}: the run holds episodes 0 to {len(self) - 1}")
        return Trace(**{name: a[k] for name, a in self._arrays.items()})


def save_partial(out_dir: Path, k: int, trace: Trace) -> None:
    """Keep episode ``k``'s trace while the job runs: one small uncompressed file per episode,
    so the cost per episode does not grow with the episodes done. Written to a temporary
    file and renamed, but not synced to disk: it only spares a resumed job the episodes it
    already ran, and one lost in a crash only means a job without traces."""
    path = Path(out_dir) / PARTIAL_DIR / f"episode_{k:05d}.npz"
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp")
    with open(tmp, "wb") as f:
        np.savez(f, **{name: getattr(trace, name) for name in FIELDS})
    os.replace(tmp, path)


def resume_partial(out_dir: Path, first: int) -> list[Trace] | None:
    """The traces of the ``first`` episodes a resumed job already ran; None if any is missing
    (then the job's positions.npz gets no traces)."""
    traces = []
    for k in range(first):
        try:
            with np.load(Path(out_dir) / PARTIAL_DIR / f"episode_{k:05d}.npz") as z:
                traces.append(Trace(**{name: z[name] for name in FIELDS}))
        except (OSError, KeyError, ValueError, EOFError):
            return None
    return traces


def drop_partial(out_dir: Path) -> None:
    shutil.rmtree(Path(out_dir) / PARTIAL_DIR, ignore_errors=True)


# ------------------------------------------------------------------------------ replay


def replay_env(config: Mapping[str, Any], steps: int, render: bool = True):
    """An environment built as the job ``config`` (its ``env`` and ``task``) built its own,
    for episodes of ``steps`` steps, in rgb_array mode."""
    from attn_cli.env.factory import env_kwargs
    from attn_cli.env.tracking_env import TargetTrackingEnv
    from attn_cli.evaluation.tasks import TaskSpec

    task = TaskSpec.from_mapping(config["task"])
    kwargs = env_kwargs(config.get("env") or {})
    kwargs.update(task.env_args())
    kwargs["episode_length"] = int(steps)
    return TargetTrackingEnv(**kwargs, render_mode="rgb_array" if render else None)


def replay_states(env, trace: Trace) -> Iterator[tuple[int, np.ndarray]]:
    """Put ``env`` (unwrapped) in each of the trace's states in turn; yields (t, the flat
    indices of the cells the sensor scanned at t). The visit map is rebuilt as
    ``TargetTrackingEnv._finish_step`` builds it: the scanned cells are stamped with the
    running log-decay."""
    e = env.unwrapped
    n = trace.target.shape[1]
    if n != e.num_targets:
        raise ValueError(f"the trace has {n} target(s), the environment {e.num_targets}")
    e.reset(
        seed=0,
        options={
            "episode": {
                "obstacles": trace.obstacles.tolist(),
                "rotations": trace.rotations.tolist(),
                "agent": trace.pose[0],
                "beliefs": trace.belief[0],
                "targets": trace.target[0],
            }
        },
    )
    e._visit_stamp = np.full(e._visit_stamp.shape, np.inf)
    e._visit_count = np.zeros(e._visit_count.shape, dtype=np.int64)
    for t in range(trace.steps + 1):
        e.t = t
        e.agent = trace.pose[t].copy()
        e.targets = trace.target[t].copy()
        e.belief_mean = trace.belief[t].copy()
        cov = np.zeros((n, 4, 4))
        cov[:, :2, :2] = trace.cov[t, :, 0]
        cov[:, 2:, 2:] = trace.cov[t, :, 1]
        e.belief_cov = cov
        e._reward = float(trace.reward[t])
        e.num_collisions = int(trace.collisions[t])
        e.discovered = trace.discovered[t].copy()
        fan = e.grid.fan(e.agent[:2], e.sensor_fan + e.agent[2], e.sensor_range)
        scanned = fan.scanned()
        if not trace.observed[t].any():
            e._visit_count.ravel()[scanned] += 1
        e._visit_log = float(trace.visit_log[t])
        e._visit_stamp.ravel()[scanned] = e._visit_log
        e.agent_path = trace.pose[: t + 1, :2]
        e.target_path = trace.target[: t + 1, :, :2]
        yield t, scanned


def frames(env, trace: Trace, steps: Iterable[int] | None = None) -> Iterator[np.ndarray]:
    """The frames ``env.render()`` draws in the trace's states (all, or only ``steps``)."""
    wanted = None if steps is None else set(steps)
    for t, _ in replay_states(env, trace):
        if wanted is None or t in wanted:
            yield env.unwrapped.render()


def scan_counts(env, trace: Trace) -> np.ndarray:
    """Per map cell [cy, cx], the number of states whose sensor fan scanned it."""
    e = env.unwrapped
    count = None
    for _, scanned in replay_states(env, trace):
        if count is None:
            count = np.zeros(e.grid.blocked_padded.shape, dtype=np.int64)
        count.ravel()[scanned] += 1
    p = e.grid.PAD
    return count[p:-p, p:-p]


# ------------------------------------------------------------------------------ a job's videos


def run_config(run_dir: Path) -> dict[str, Any]:
    """The resolved config of the finished evaluation job in ``run_dir``."""
    path = Path(run_dir) / "summary.json"
    try:
        summary = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        summary = {}
    if summary.get("status") != "ok" or "config" not in summary:
        raise FileNotFoundError(
            f"{str(run_dir)!r} holds no finished evaluation job (summary.json with status ok)"
        )
    return summary["config"]


def video_path(run_dir: Path, k: int, suffix: str | None = None) -> Path:
    return Path(run_dir) / f"episode_{k:03d}{suffix or video_suffix()}"


def _render(path: Path, env, trace: Trace) -> Path:
    with VideoWriter(path) as w:
        for f in frames(env, trace):
            w.append(f)
    return w.path


def write_videos(
    run_dir: Path, episodes: Iterable[int], quiet: bool = False, out: Path | None = None
) -> list[Path]:
    """Videos of ``episodes`` of the finished job in ``run_dir``, rendered from its stored
    traces, next to its episodes.csv (or, for one episode, to ``out``)."""
    run_dir = Path(run_dir)
    traces = StoredTraces(run_dir / "positions.npz")
    chosen = [traces.episode(k) for k in episodes]  # every index checked before any render
    if not chosen:
        return []
    env = replay_env(run_config(run_dir), chosen[0].steps)
    try:
        paths = [
            _render(out if out is not None else video_path(run_dir, k), env, trace)
            for k, trace in zip(episodes, chosen, strict=True)
        ]
    finally:
        env.close()
    if not quiet:
        print(f"{len(paths)} video(s) written to {run_dir}: {', '.join(p.name for p in paths)}")
    return paths


def video_episodes(run_dir: Path, count: int) -> list[int]:
    """The first ``count`` episodes of a finished job (all of them, if it has fewer)."""
    return list(range(min(int(count), len(StoredTraces(Path(run_dir) / "positions.npz")))))


def main(args: list[str]) -> int:
    """``attn eval replay RUN [--episode k] [--out FILE]``."""
    p = argparse.ArgumentParser(
        prog="attn eval replay",
        description="Render an evaluated episode again from what its job stored "
        "(positions.npz): the same frames `attn eval ... video=K` writes, without running "
        "the policy.",
    )
    p.add_argument("run", help="an `attn eval` job folder (summary.json, positions.npz)")
    p.add_argument("--episode", type=int, default=0, help="the episode's index in the job")
    p.add_argument(
        "--out", default=None, help="the video file, .mp4 or .gif (default: RUN/episode_<k>.mp4)"
    )
    a = p.parse_args(args)
    run = Path(a.run)
    try:
        if not run.is_dir():
            raise FileNotFoundError(f"{str(run)!r} is not a folder")
        out = Path(a.out) if a.out else None
        if out is not None and out.suffix.lower() not in (".mp4", ".gif"):
            raise ValueError(f"--out={a.out!r}: the file must end in .mp4 or .gif")
        if out is not None and out.suffix.lower() == ".mp4" and video_suffix() != ".mp4":
            raise ValueError(f"--out={a.out!r}: no ffmpeg here to write MP4; give a .gif")
        run_config(run)
        (path,) = write_videos(run, [a.episode], quiet=True, out=out)
    except (ValueError, FileNotFoundError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(f"episode {a.episode} of {run} written to {path}")
    return 0
