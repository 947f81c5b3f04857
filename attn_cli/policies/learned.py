"""Trained network policies for evaluation: ``agent=attn`` (Deep ADFQ), ``dqn``, ``ddqn``,
``ppo``.

They act greedily on the network's mean Q, a PPO model on its policy's logits (its most
likely action; ``agent.test_eps`` > 0 adds epsilon-greedy, the reference's evaluation during
training used 0.05). A PPO model with an LSTM core (``agent.lstm``) carries its state through
the episode, from zero at each reset, and sees every observation, random steps included.
Without ``checkpoint=PATH`` the policy uses the model the repository ships for its agent and
the task's number of targets; with several shipped models (ATTN: three training seeds)
evaluation seed s uses model s mod 3, so the paper's protocol (3 seeds) evaluates the three
trained models.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np

from attn_cli.agents import checkpoint as C
from attn_cli.agents.network import mean_q, with_collision_flags, with_collision_input
from attn_cli.policies.base import Policy

MODELS_DIR = Path(__file__).resolve().parent.parent / "data" / "models"


@cache
def shipped_models() -> dict[str, dict[str, list[str]]]:
    """``{agent: {num_targets: [file, ...]}}`` from ``attn_cli/data/models/manifest.json``."""
    path = MODELS_DIR / "manifest.json"
    if not path.is_file():
        return {}
    return {k: v["files"] for k, v in json.loads(path.read_text())["agents"].items()}


def shipped_model(agent: str, num_targets: int, seed: int) -> Path:
    """The shipped model file evaluation seed ``seed`` uses for ``agent``."""
    files = shipped_models().get(agent, {}).get(str(num_targets))
    if not files:
        raise ValueError(
            f"no model is shipped for agent={agent!r} with {num_targets} target(s); train one "
            f"(attn train agent={agent}) and pass checkpoint=PATH"
        )
    return MODELS_DIR / files[int(seed) % len(files)]


def file_digest(path: str | Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()[:16]


def greedy_action(q: np.ndarray, rng: np.random.Generator) -> int:
    """argmax with ties broken uniformly at random."""
    best = np.flatnonzero(q >= q.max())
    return int(best[0] if len(best) == 1 else rng.choice(best))


def exploring_action(rng: np.random.Generator, eps: float, num_actions: int) -> int | None:
    """With probability ``eps`` a uniformly random action, else None (act greedily): the one
    rule, and order of draws, of every evaluated model's epsilon-greedy step."""
    if eps > 0 and rng.random() < eps:
        return int(rng.integers(num_actions))
    return None


def epsilon_greedy_action(net, obs: Mapping[str, np.ndarray], rng, eps: float) -> int:
    """With probability ``eps`` a uniformly random action, else greedy on the mean Q: how an
    evaluated model acts (and so how validation during training acts)."""
    a = exploring_action(rng, eps, net.num_actions)
    return greedy_action(mean_q(net, obs), rng) if a is None else a


class LearnedPolicy(Policy):
    """Acts on a trained Q-network's mean values.

    Args:
        name: the agent (attn, dqn, ddqn); selects the shipped model when no checkpoint.
        checkpoint: a model file (``model.pt``/``best.pt``), a training ``checkpoint.pt``, or a
            run folder (its ``model.pt``).
        seed: the evaluation seed (picks one of several shipped models).
        test_eps: probability of a uniformly random action.
        **training_keys: the agent config's training hyperparameters (ignored here).
    """

    def __init__(
        self,
        name: str = "attn",
        checkpoint: str | None = None,
        seed: int = 0,
        test_eps: float = 0.0,
        **training_keys: Any,
    ) -> None:
        if not 0.0 <= float(test_eps) <= 1.0:
            raise ValueError(f"agent.test_eps={test_eps!r} must be in [0, 1]")
        self.name = str(name)
        self.checkpoint = None if checkpoint in (None, "") else str(checkpoint)
        self.seed = int(seed)
        self.test_eps = float(test_eps)
        self.net = None
        self.ckpt: dict[str, Any] | None = None
        self._loaded_for: int | None = None
        if self.checkpoint is not None:  # fail at construction, before any episode runs
            self._load(None)

    @classmethod
    def from_network(cls, net, test_eps: float = 0.0, name: str = "attn") -> LearnedPolicy:
        """A policy acting with an in-memory network, as an evaluated model of it would
        (validation during training)."""
        policy = cls(name=name, test_eps=test_eps)
        policy.net = net
        policy.ckpt = None
        return policy

    def model_path(self, num_targets: int) -> Path:
        if self.checkpoint is not None:
            return Path(self.checkpoint)
        return shipped_model(self.name, num_targets, self.seed)

    def digest(self, num_targets: int) -> str:
        """Content digest of the model used with ``num_targets`` targets (job fingerprints)."""
        p = self.model_path(num_targets)
        if p.is_dir():
            p = p / "model.pt"
        return file_digest(p) if p.is_file() else "missing"

    def model_info(self, num_targets: int) -> dict[str, Any]:
        """What an evaluation's summary records of the model (with :meth:`digest`, which the
        job's fingerprint already holds): its file, and the algorithm, step, validation score
        and training config stored in it (the job's own ``agent`` config holds only
        evaluation settings and defaults)."""
        if self.ckpt is None or self._loaded_for not in (None, num_targets):
            self._load(num_targets)
        ckpt = self.ckpt
        return {
            "path": str(self.model_path(num_targets)),
            "algo": ckpt.get("algo"),
            "step": ckpt.get("step"),
            "score": ckpt.get("score"),
            "training_config": C.config_of(ckpt),
        }

    def _load(self, num_targets: int | None) -> None:
        import torch

        # One observation per decision: a second thread only adds synchronisation (under
        # load, 47 ms per decision with two threads against 1.3 ms with one).
        torch.set_num_threads(1)
        path = self.model_path(num_targets or 1)
        ckpt = C.load(path)
        key = "state_dict"
        self.net = C.network_from(ckpt, key)
        self.bayesian = bool(ckpt["net"]["bayesian"])
        self.ckpt = ckpt
        self._loaded_for = num_targets

    def reset(self, env: Any, seed: int) -> None:
        super().reset(env, seed)
        n = int(env.num_targets)
        if self.net is None or (
            self.ckpt is not None and self.checkpoint is None and self._loaded_for != n
        ):
            self._load(n)
        if self.ckpt is not None:
            space = env.observation_space
            C.check_spaces(
                self.ckpt, space["maps"].shape, space["features"].shape[0], env.action_space.n
            )
        # an LSTM core's state: zero at each episode's start
        self.state = self.net.initial_state(1) if self.net.recurrent else None

    def network_input(self, obs: Mapping[str, np.ndarray], info: Mapping[str, Any]):
        """The observation as the network takes it (with the collision flag, for a network
        trained with ``agent.collision_input``)."""
        return with_collision_input(obs, info) if self.net.collision_input else obs

    def act(self, obs: Mapping[str, np.ndarray], info: Mapping[str, Any]) -> int:
        if self.net.recurrent:
            return self._act_recurrent(self.network_input(obs, info))
        return epsilon_greedy_action(
            self.net, self.network_input(obs, info), self.rng, self.test_eps
        )

    def _act_recurrent(self, obs: Mapping[str, np.ndarray]) -> int:
        """epsilon-greedy on the logits after this observation (:func:`exploring_action`);
        the core's state moves on at every step, random ones included."""
        import torch

        from attn_cli.agents.network import obs_tensors

        with torch.no_grad():
            logits, _, self.state = self.net.recurrent_policy_value(
                *obs_tensors(obs), self.state, torch.zeros(1, 1)
            )
        a = exploring_action(self.rng, self.test_eps, self.net.num_actions)
        return greedy_action(logits[0, 0].numpy(), self.rng) if a is None else a

    batchable = True
    # A batched forward pass rounds differently from a one-observation pass (up to 3e-5 on
    # the shipped models): where the two best actions are closer than this, the observation
    # is run alone, so that the batch takes exactly the actions ``act`` would.
    BATCH_TIE_GAP = 1e-3

    @classmethod
    def act_batch(cls, policies, obs, info) -> np.ndarray:
        """``act`` for a batch, with one forward pass of the network (see BATCH_TIE_GAP)."""
        import torch

        from attn_cli.agents.network import obs_tensors

        net = policies[0].net
        if net.recurrent:  # one observation at a time keeps each state as ``act`` moves it
            return Policy.act_batch(policies, obs, info)
        batch = with_collision_flags(obs, info["collision"]) if net.collision_input else obs
        with torch.no_grad():
            q = net(*obs_tensors(batch))
        q = q[:, : net.num_actions].numpy()
        out = np.empty(len(policies), dtype=np.int64)
        for i, p in enumerate(policies):
            a = exploring_action(p.rng, p.test_eps, net.num_actions)
            if a is not None:
                out[i] = a
                continue
            qi = q[i]
            top = np.sort(qi)[-2:]
            if top[1] - top[0] <= cls.BATCH_TIE_GAP * max(1.0, abs(float(top[1]))):
                one = {k: v[i] for k, v in obs.items()}
                qi = mean_q(net, p.network_input(one, {k: v[i] for k, v in info.items()}))
            out[i] = greedy_action(qi, p.rng)
        return out
