"""Fixed evaluation episodes: generated from a seed, stored, replayed exactly (generated as
coco66/ttenv `pub/gen_trajectory.py` on branch dev does, replayed as `Agent2DFixedPath` in
`ttenv/agent_models.py`; paper Sec. V-C: "the target starts to move once it is observed").

Each episode is the start of a reset (map layout, robot pose, beliefs, targets) and each
target's path, recorded over ``horizon`` steps of random robot actions with the targets moving
from the start. At evaluation the targets are frozen until first observed and then replay their
path from its first entry, so "the target starts moving once first observed" and every policy
sees the same target motion.

The repository ships one set of ``LARGE_EPISODES`` episodes per configuration of the paper's
sweeps (``attn_cli/data/episodes/<version>/``); the paper's set is its first ``PAPER_EPISODES``.
Any other configuration is generated on the fly from the same seeds, so it is just as
reproducible.
"""

from __future__ import annotations

import hashlib
import io
import json
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from attn_cli.evaluation.tasks import TaskSpec
from attn_cli.io import atomic_write, atomic_write_json

SET_VERSION = "v1"
SET_SEED = 20200  # the base seed of every stored set
PAPER_EPISODES = 10
LARGE_EPISODES = 100
HORIZON = 100
DATA_DIR = Path(__file__).resolve().parent.parent / "data" / "episodes" / SET_VERSION
SET_CHOICES = ("paper", "large")
_ARRAYS = ("obstacles", "rotations", "agent", "beliefs", "targets", "paths")


def episode_seed(set_seed: int, config_id: str, index: int) -> int:
    """The seed of episode ``index`` of a set: independent per configuration and episode, so a
    set's first n episodes do not depend on how many are generated."""
    ss = np.random.SeedSequence([int(set_seed), zlib.crc32(config_id.encode()), int(index)])
    return int(ss.generate_state(1, dtype=np.uint32)[0])


@dataclass
class EpisodeSet:
    """A set of fixed episodes of one configuration; arrays are indexed by episode first."""

    config_id: str
    params: dict[str, Any]
    set_seed: int
    obstacles: np.ndarray  # (E, 4) int
    rotations: np.ndarray  # (E, 4) degrees
    agent: np.ndarray  # (E, 3)
    beliefs: np.ndarray  # (E, N, 4)
    targets: np.ndarray  # (E, N, 4)
    paths: np.ndarray  # (E, N, T, 4) float32

    def __len__(self) -> int:
        return len(self.agent)

    def episode(self, k: int) -> dict[str, Any]:
        """The ``options["episode"]`` that replays episode ``k``."""
        return {
            "obstacles": self.obstacles[k].tolist(),
            "rotations": self.rotations[k].tolist(),
            "agent": self.agent[k],
            "beliefs": self.beliefs[k],
            "targets": self.targets[k],
            "target_paths": self.paths[k].astype(np.float64),
        }

    def head(self, n: int) -> EpisodeSet:
        """The first ``n`` episodes."""
        if not 1 <= n <= len(self):
            raise ValueError(f"episodes={n!r} must be between 1 and {len(self)} for this set")
        return EpisodeSet(
            self.config_id,
            dict(self.params),
            self.set_seed,
            *(getattr(self, a)[:n] for a in _ARRAYS),
        )

    def digest(self) -> str:
        """SHA-256 of the arrays' bytes and the parameters (not of the file, whose zip headers
        carry timestamps)."""
        h = hashlib.sha256()
        h.update(json.dumps(self.params, sort_keys=True).encode())
        for a in _ARRAYS:
            arr = np.ascontiguousarray(getattr(self, a))
            h.update(f"{a}:{arr.dtype.str}:{arr.shape}".encode())
            h.update(arr.tobytes())
        return h.hexdigest()

    def save(self, path: Path) -> Path:
        """Write the set as a compressed .npz, atomically."""
        meta = json.dumps(
            {"config_id": self.config_id, "params": self.params, "set_seed": self.set_seed}
        )
        arrays = {a: getattr(self, a) for a in _ARRAYS}
        buf = io.BytesIO()
        np.savez_compressed(buf, meta=np.array(meta), **arrays)
        return atomic_write(path, lambda f: f.write(buf.getvalue()))

    @classmethod
    def load(cls, path: Path) -> EpisodeSet:
        """Read a set written by ``save`` (no pickles are loaded)."""
        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(f"episode set {str(path)!r} does not exist")
        try:
            with np.load(path, allow_pickle=False) as z:
                meta = json.loads(str(z["meta"]))
                arrays = {a: z[a] for a in _ARRAYS}
        except (KeyError, ValueError, OSError, json.JSONDecodeError) as e:
            raise ValueError(f"{str(path)!r} is not an attn episode set: {e}") from e
        return cls(meta["config_id"], meta["params"], int(meta["set_seed"]), **arrays)


def generate_episode(env, task: TaskSpec, seed: int, horizon: int = HORIZON) -> dict[str, Any]:
    """One episode: reset with the task's ranges, then ``horizon`` random actions with moving
    targets, recording each target's state (x, y, vx, vy) after every step."""
    e = env.unwrapped
    # The recorded paths are of moving targets (replay freezes them until first seen).
    options = task.episode.updated({"q_b": task.q_b_eff, "frozen": False}).as_dict()
    env.reset(seed=seed, options=options)
    start = e.episode_spec
    actions = np.random.default_rng(seed).integers(0, env.action_space.n, horizon)
    path = np.empty((task.num_targets, horizon, 4))
    for t, a in enumerate(actions):
        env.step(int(a))
        path[:, t] = e.targets
    return {**start, "paths": path}


def generate_set(
    task: TaskSpec, episodes: int = LARGE_EPISODES, set_seed: int = SET_SEED, progress=None
) -> EpisodeSet:
    """Generate ``episodes`` episodes of ``task`` deterministically from ``set_seed``."""
    env = task.make_env(episode_length=HORIZON)
    eps = []
    for k in range(episodes):
        eps.append(generate_episode(env, task, episode_seed(set_seed, task.config_id, k)))
        if progress is not None:
            progress(1)
    env.close()
    return EpisodeSet(
        config_id=task.config_id,
        params=task.episode_params(),
        set_seed=int(set_seed),
        obstacles=np.array([e["obstacles"] for e in eps], dtype=np.int64),
        rotations=np.array([e["rotations"] for e in eps], dtype=np.float64),
        agent=np.array([e["agent"] for e in eps], dtype=np.float64),
        beliefs=np.array([e["beliefs"] for e in eps], dtype=np.float64),
        targets=np.array([e["targets"] for e in eps], dtype=np.float64),
        # float32 halves the stored size; the stored values are what every replay uses.
        paths=np.array([e["paths"] for e in eps], dtype=np.float32),
    )


def manifest_path(data_dir: Path = DATA_DIR) -> Path:
    return Path(data_dir) / "manifest.json"


def read_manifest(data_dir: Path = DATA_DIR) -> dict[str, Any]:
    """The stored sets' manifest: {config_id: {file, params, episodes, digest}}."""
    path = manifest_path(data_dir)
    if not path.is_file():
        return {"version": SET_VERSION, "set_seed": SET_SEED, "sets": {}}
    return json.loads(path.read_text())


def write_sets(sets: list[EpisodeSet], data_dir: Path = DATA_DIR) -> Path:
    """Store sets and their manifest in ``data_dir`` (files first, the manifest last)."""
    data_dir = Path(data_dir)
    entries = {}
    for s in sets:
        fname = f"{s.config_id}.npz"
        s.save(data_dir / fname)
        entries[s.config_id] = {
            "file": fname,
            "params": s.params,
            "episodes": len(s),
            "digest": s.digest(),
        }
    manifest = {
        "version": SET_VERSION,
        "set_seed": SET_SEED,
        "horizon": HORIZON,
        "generator": "reset with the task's ranges, then random actions with moving targets",
        "paper_episodes": PAPER_EPISODES,
        "sets": dict(sorted(entries.items())),
    }
    return atomic_write_json(manifest_path(data_dir), manifest)


def stored_set(task: TaskSpec, data_dir: Path = DATA_DIR) -> EpisodeSet | None:
    """The stored set of ``task``'s configuration, checked against the manifest; None if the
    repository has none for it."""
    entry = read_manifest(data_dir)["sets"].get(task.config_id)
    if entry is None or entry["params"] != task.episode_params():
        return None
    s = EpisodeSet.load(Path(data_dir) / entry["file"])
    if s.digest() != entry["digest"]:
        raise ValueError(
            f"stored episode set {entry['file']!r} does not match its manifest digest; "
            "rebuild it with `attn eval generate`"
        )
    return s


def resolve_set(task: TaskSpec, which: str, episodes: int | None = None) -> tuple[EpisodeSet, str]:
    """The episodes to evaluate ``task`` on and where they came from.

    ``which`` is "paper" (the first 10 episodes), "large" (100), or the path of an .npz set.
    Configurations without a stored set are generated from the same seeds.
    """
    if which in SET_CHOICES:
        n = PAPER_EPISODES if which == "paper" else LARGE_EPISODES
        s = stored_set(task)
        source = "stored"
        if s is None:
            # Each episode has its own seed, so the first k of a set are generated alone.
            s = generate_set(task, n if episodes is None else max(1, min(n, int(episodes))))
            source = "generated"
        s = s.head(min(n, len(s)))
    else:
        path = Path(which).expanduser()
        if path.suffix != ".npz":
            raise ValueError(
                f"episode_set={which!r} is not one of {list(SET_CHOICES)} or an .npz file"
            )
        s = EpisodeSet.load(path)
        if s.params != task.episode_params():
            raise ValueError(
                f"episode set {str(path)!r} was made for {s.config_id!r}, not for the task "
                f"{task.config_id!r}"
            )
        source = str(path)
    if episodes is not None:
        s = s.head(int(episodes))
    return s, source


def policy_seed(seed: int, episode: int) -> int:
    """Seed of the policy's and the environment's draws in one episode (independent per
    episode, so any episode can be re-run alone and a resumed job gives the same numbers)."""
    ss = np.random.SeedSequence([int(seed), int(episode), 0x617474])
    return int(ss.generate_state(1, dtype=np.uint32)[0])
