"""A FIFO replay buffer of (s, a, r, s', done) for dict observations, optionally prioritized.

Each transition also records whether a teacher chose its action (``expert``) and the action a
teacher recommends there (``label``: the teacher's own action, or its advice where the learner
acted; -1: none), for the demonstration loss of ``agent.demo_margin``. The first ``reserved``
transitions stored are never overwritten (DQfD keeps its demonstrations for the whole run,
Hester et al. 2018): the oldest of the others is.

Maps are stored as float16 (their values lie in [-1, 1]; this halves the memory) and features
as float32. Prioritized replay is proportional (Schaul et al. 2016): P(i) = p_i^alpha / sum,
importance weights (N P(i))^-beta normalised by the largest possible weight; new
transitions get the largest priority seen so far. Sampling is a cumulative sum and a binary
search over the stored priorities, exact and fast for the buffer sizes used here (~5,000).

``state_dict()`` / ``load_state_dict()`` hold the whole buffer as numpy arrays, so a resumed
run continues with the same contents, position and priorities.

n-step transitions (``agent.n_step``) are made by an :class:`NStepWindow` per env, so that none
spans two envs stepped together.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Mapping

import numpy as np

# Arrays added after the first checkpoints were written, and their value in older ones.
_ADDED_LATER = {"horizons": 1, "experts": 0.0, "labels": -1, "blocked": 0}


class ReplayBuffer:
    """Circular buffer of transitions.

    Args:
        capacity: number of transitions kept (the oldest is overwritten).
        reserved: how many of them, the first stored, stay for good (0 <= reserved < capacity).
        map_shape, num_features: observation shapes.
        prioritized: proportional prioritized replay.
        alpha: priority exponent.
        eps: added to every priority so no transition has probability 0.
    """

    def __init__(
        self,
        capacity: int,
        map_shape: tuple[int, ...],
        num_features: int,
        prioritized: bool = False,
        alpha: float = 0.6,
        eps: float = 1e-6,
        reserved: int = 0,
    ) -> None:
        if int(capacity) < 1:
            raise ValueError(f"buffer_size must be >= 1, got {capacity}")
        if not 0 <= int(reserved) < int(capacity):
            raise ValueError(f"reserved must be in [0, {capacity}), got {reserved}")
        self.capacity = int(capacity)
        self.reserved = int(reserved)
        self.prioritized = bool(prioritized)
        self.alpha = float(alpha)
        self.eps = float(eps)
        self.maps = np.zeros((self.capacity, *map_shape), dtype=np.float16)
        self.next_maps = np.zeros_like(self.maps)
        self.features = np.zeros((self.capacity, num_features), dtype=np.float32)
        self.next_features = np.zeros_like(self.features)
        self.actions = np.zeros(self.capacity, dtype=np.int64)
        self.rewards = np.zeros(self.capacity, dtype=np.float32)
        self.dones = np.zeros(self.capacity, dtype=np.float32)
        self.horizons = np.ones(self.capacity, dtype=np.int64)  # steps from obs to next_obs
        self.experts = np.zeros(self.capacity, dtype=np.float32)  # 1: a teacher's action
        self.labels = np.full(self.capacity, -1, dtype=np.int64)  # the teacher's action; -1: none
        # bit a set: action a's move from obs would have collided (0 where not recorded)
        self.blocked = np.zeros(self.capacity, dtype=np.int64)
        self.priorities = np.zeros(self.capacity, dtype=np.float64)
        self.pos = 0
        self.size = 0
        self.max_priority = 1.0

    def __len__(self) -> int:
        return self.size

    def add(
        self,
        obs: Mapping[str, np.ndarray],
        action: int,
        reward: float,
        next_obs: Mapping[str, np.ndarray],
        done: bool,
        horizon: int = 1,
        expert: bool = False,
        label: int | None = None,
        blocked: int = 0,
    ) -> None:
        """Store one transition; ``done`` only for true terminals (not time limits).

        ``horizon`` is the number of steps from ``obs`` to ``next_obs`` (n-step transitions,
        whose ``reward`` is the discounted sum over those steps); ``expert``: a teacher, not
        the learner, chose ``action``; ``label``: the action a teacher recommends at ``obs``
        (default: ``action`` for an expert transition, none otherwise); ``blocked``: the
        bit mask of the actions whose move from ``obs`` would collide.
        """
        i = self.pos
        self.maps[i] = obs["maps"]
        self.features[i] = obs["features"]
        self.next_maps[i] = next_obs["maps"]
        self.next_features[i] = next_obs["features"]
        self.actions[i] = action
        self.rewards[i] = reward
        self.dones[i] = float(done)
        self.horizons[i] = int(horizon)
        self.experts[i] = float(expert)
        self.labels[i] = (action if expert else -1) if label is None else int(label)
        self.blocked[i] = int(blocked)
        self.priorities[i] = self.max_priority
        self.pos = i + 1 if i + 1 < self.capacity else self.reserved
        self.size = min(self.size + 1, self.capacity)

    def sample(self, batch_size: int, rng: np.random.Generator, beta: float = 0.4):
        """A batch: dict of arrays plus ``indices`` and importance ``weights``."""
        if self.size == 0:
            raise RuntimeError("cannot sample from an empty replay buffer")
        n = self.size
        if self.prioritized:
            p = self.priorities[:n] ** self.alpha
            cum = np.cumsum(p)
            total = cum[-1]
            idx = np.searchsorted(cum, rng.random(batch_size) * total, side="right")
            idx = np.minimum(idx, n - 1)
            probs = p[idx] / total
            w_max = (n * p.min() / total) ** (-beta)
            weights = (n * probs) ** (-beta) / w_max
        else:
            idx = rng.integers(0, n, size=batch_size)
            weights = np.ones(batch_size)
        return {
            "maps": self.maps[idx].astype(np.float32),
            "features": self.features[idx],
            "next_maps": self.next_maps[idx].astype(np.float32),
            "next_features": self.next_features[idx],
            "actions": self.actions[idx],
            "rewards": self.rewards[idx],
            "dones": self.dones[idx],
            "horizons": self.horizons[idx],
            "experts": self.experts[idx],
            "labels": self.labels[idx],
            "blocked": self.blocked[idx],
            "indices": idx,
            "weights": weights.astype(np.float32),
        }

    def update_priorities(self, indices: np.ndarray, priorities: np.ndarray) -> None:
        pr = np.asarray(priorities, dtype=np.float64) + self.eps
        if not np.all(np.isfinite(pr)) or np.any(pr <= 0):
            raise ValueError("priorities must be finite and positive")
        self.priorities[indices] = pr
        self.max_priority = max(self.max_priority, float(pr.max()))

    _ARRAYS = (
        "maps",
        "next_maps",
        "features",
        "next_features",
        "actions",
        "rewards",
        "dones",
        "priorities",
        "horizons",
        "experts",
        "labels",
        "blocked",
    )

    def state_dict(self) -> dict[str, np.ndarray]:
        n = self.size
        state = {k: getattr(self, k)[:n] for k in self._ARRAYS}
        state["meta"] = np.array(
            [self.pos, self.size, self.capacity, self.reserved], dtype=np.int64
        )
        state["max_priority"] = np.array([self.max_priority])
        return state

    def load_state_dict(self, state: Mapping[str, np.ndarray]) -> None:
        meta = [int(x) for x in state["meta"]]
        pos, size, capacity = meta[:3]
        reserved = meta[3] if len(meta) > 3 else 0  # saved before the reserved part existed
        if (capacity, reserved) != (self.capacity, self.reserved):
            raise ValueError(
                f"the saved replay buffer holds {capacity} transitions ({reserved} kept for "
                f"good), this run's holds {self.capacity} ({self.reserved})"
            )
        for k in self._ARRAYS:
            if k not in state and k in _ADDED_LATER:  # saved before this array existed
                getattr(self, k)[:size] = _ADDED_LATER[k]
                if k == "labels":  # the teacher's transitions are labelled with its action
                    expert = self.experts[:size] == 1
                    self.labels[:size][expert] = self.actions[:size][expert]
                continue
            arr = np.asarray(state[k])
            if arr.shape[1:] != getattr(self, k).shape[1:] or len(arr) != size:
                raise ValueError(f"saved replay array {k!r} has shape {arr.shape}")
            getattr(self, k)[:size] = arr
        self.pos, self.size = pos, size
        self.max_priority = float(state["max_priority"][0])


class NStepWindow:
    """One env's last steps, waiting to enter a replay as n-step transitions.

    A transition leaves once it spans ``n`` steps (reward: the discounted sum of the n
    rewards; next state: n steps on), and at the episode's end every waiting one leaves with
    the steps that remain (only those that reach a true terminal are done). With n = 1 this
    is the one-step transition.
    """

    def __init__(self, n: int, gamma: float) -> None:
        self.n, self.gamma = int(n), float(gamma)
        self.steps: deque[tuple[dict[str, np.ndarray], int, float, bool, int | None, int]] = deque()

    def __len__(self) -> int:
        return len(self.steps)

    def push(
        self,
        buffer: ReplayBuffer,
        obs: Mapping[str, np.ndarray],
        action: int,
        reward: float,
        next_obs: Mapping[str, np.ndarray],
        terminated: bool,
        end: bool,
        expert: bool = False,
        label: int | None = None,
        blocked: int = 0,
    ) -> None:
        """Add the step from ``obs`` (``end``: its episode ended there, ``terminated``: at a
        true terminal) and put the transitions it completes into ``buffer``; the other
        arguments as :meth:`ReplayBuffer.add`'s."""
        copy_obs = {k: np.array(v) for k, v in obs.items()}
        self.steps.append((copy_obs, int(action), float(reward), expert, label, int(blocked)))
        if len(self.steps) == self.n:
            self._emit(buffer, next_obs, terminated)
        while end and self.steps:
            self._emit(buffer, next_obs, terminated)

    def _emit(self, buffer: ReplayBuffer, next_obs, terminated: bool) -> None:
        o, a, _, expert, label, blocked = self.steps[0]
        ret = sum(self.gamma**k * p[2] for k, p in enumerate(self.steps))
        buffer.add(
            o,
            a,
            ret,
            next_obs,
            terminated,
            horizon=len(self.steps),
            expert=expert,
            label=label,
            blocked=blocked,
        )
        self.steps.popleft()
