"""The ATTN Q-network: a CNN over the five egocentric maps plus an MLP over the features.

Paper architecture (Sec. V-A and Fig. 1; SAME padding and the head's initialisation as
the TensorFlow layers of coco66/ADFQ `deep_adfq/models.py`, `init_mean`/`init_sd` from
`deep_adfq/run_tracking.py`): conv 20@4x4 stride 3 and conv 40@3x3 stride 2 with TF "SAME"
padding (25x25 -> 9x9 -> 5x5), the flattened 1000 conv features concatenated with the 6N+2
feature vector, three fully connected layers of 512 with ReLU, and a linear head.

For Deep ADFQ the head has 2A outputs: A means and A values of rho = -log sigma, initialised
(zero weights, biases init_mean and -log init_sd) so that every Q starts as N(1, 10^2). For
DQN and Double DQN the head has A outputs with the default initialisation.

With ``critic`` (PPO, attn_cli/agents/ppo.py) the network is an actor-critic: the head's A
outputs are the policy's logits and one more linear head on the last hidden layer is the state
value; evaluated as the others are, on its A outputs (the logits).

With ``lstm`` (an actor-critic only) an LSTM core of that many units (Hochreiter and
Schmidhuber 1997) sits between the last hidden layer and the two heads, as in CleanRL's
``ppo_atari_lstm.py``: the policy then remembers what it saw earlier in the episode (where it
has searched, where the target was last seen) beyond what the visit map keeps. Its state starts
at zero with each episode; such a network acts through :meth:`QNetwork.recurrent_policy_value`
with its state, never through ``forward``.

With ``dueling`` (Wang et al. 2016; the reference's ``--dueling`` option, off for the paper) the
mean Q is V(s) + A(s, a) - mean_b A(s, b) from two linear heads on the last hidden layer: the
state value no longer has to be carried by every action's output, so small action gaps are
not swamped by the much larger spread of V over states. Deep ADFQ's rho stays one output per
action.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
import torch
import torch.nn.functional as F
from gymnasium import spaces
from torch import nn


def feature_scale(num_targets: int, sensor_range: float = 10.0) -> np.ndarray:
    """Divisors that bring each feature to order 1: per target (r, alpha, r_dot, alpha_dot,
    log det, observed), then the closest obstacle's (o_r, o_alpha)."""
    per_target = [sensor_range, math.pi, 3.0, math.pi, 10.0, 1.0]
    return np.array(per_target * num_targets + [sensor_range, math.pi], dtype=np.float32)


class QNetwork(nn.Module):
    """CNN + MLP over ``maps`` (B, C, K, K) and ``features`` (B, F).

    Args:
        map_shape: (C, K, K) of the observation's ``maps``.
        num_features: length of the observation's ``features``.
        num_actions: A.
        bayesian: output (mean, rho) per action (Deep ADFQ) instead of one Q per action.
        hiddens: widths of the fully connected layers.
        init_mean, init_sd: the initial belief N(init_mean, init_sd^2) of every Q (bayesian).
        feature_divisor: fixed per-feature scale (None: features enter unscaled, as in the
            reference code); features are divided by it and clipped to [-feature_clip, +].
        collision_input: the last feature is whether the last move collided, appended to
            the environment's (:func:`with_collision_input`); ``num_features`` counts it.
        critic: a state-value head beside the A outputs (the policy's logits), for PPO.
        layer_norm: LayerNorm before each hidden layer's ReLU.
        lstm: the units of an LSTM core between the torso and the heads (0: none; an
            actor-critic only).
    """

    def __init__(
        self,
        map_shape: Sequence[int],
        num_features: int,
        num_actions: int,
        bayesian: bool = True,
        hiddens: Sequence[int] = (512, 512, 512),
        init_mean: float = 1.0,
        init_sd: float = 10.0,
        feature_divisor: Sequence[float] | None = None,
        feature_clip: float = 10.0,
        dueling: bool = False,
        collision_input: bool = False,
        critic: bool = False,
        layer_norm: bool = False,
        lstm: int = 0,
    ) -> None:
        super().__init__()
        if critic and (bayesian or dueling):
            raise ValueError("an actor-critic network (critic) has neither ADFQ nor dueling heads")
        if int(lstm) < 0 or (lstm and not critic):
            raise ValueError(
                f"lstm={lstm!r}: an LSTM core is 0 (none) or a positive size, for an "
                "actor-critic (critic) only"
            )
        self.collision_input = bool(collision_input)
        c, k, k2 = (int(x) for x in map_shape)
        if k != k2:
            raise ValueError(f"maps must be square, got {tuple(map_shape)}")
        self.map_shape = (c, k, k)
        self.num_features = int(num_features)
        self.num_actions = int(num_actions)
        self.bayesian = bool(bayesian)
        self.conv1 = nn.Conv2d(c, 20, kernel_size=4, stride=3)
        self.conv2 = nn.Conv2d(20, 40, kernel_size=3, stride=2)
        # TF SAME padding: total pad = max(kernel - (size mod stride or stride), 0), extra on
        # the bottom/right.
        self._pad1 = _same_pad(k, 4, 3)
        k1 = math.ceil(k / 3)
        self._pad2 = _same_pad(k1, 3, 2)
        k2_out = math.ceil(k1 / 2)
        layers: list[nn.Module] = []
        width = 40 * k2_out * k2_out + self.num_features
        # layer_norm: LayerNorm before each hidden ReLU (Ba et al. 2016), which keeps the torso's
        # features at one scale whatever the value loss does to them
        self.layer_norm = bool(layer_norm)
        for h in hiddens:
            layers += [nn.Linear(width, int(h))]
            layers += [nn.LayerNorm(int(h))] if self.layer_norm else []
            layers += [nn.ReLU()]
            width = int(h)
        self.mlp = nn.Sequential(*layers)
        self.lstm_size = int(lstm)
        # an LSTMCell's weights, stepped by recurrent_policy_value's own loop: on the CPU,
        # nn.LSTM called per step has a backward about 10x slower
        self.core = nn.LSTMCell(width, self.lstm_size) if self.lstm_size else None
        width = self.lstm_size or width
        self.head = nn.Linear(width, 2 * num_actions if self.bayesian else num_actions)
        self.dueling = bool(dueling)
        # The state-value stream of a dueling head (None: the plain head).
        self.value = nn.Linear(width, 1) if self.dueling else None
        # The state value of an actor-critic (None: a Q-network).
        self.critic = nn.Linear(width, 1) if critic else None
        if feature_divisor is None:
            div = torch.ones(self.num_features)
            self.feature_clip = math.inf
        else:
            div = torch.as_tensor(np.asarray(feature_divisor, dtype=np.float32))
            if div.shape != (self.num_features,) or bool((div <= 0).any()):
                raise ValueError(
                    f"feature_divisor must be {self.num_features} positive numbers, got {div}"
                )
            self.feature_clip = float(feature_clip)
        self.normalized = feature_divisor is not None
        self.register_buffer("feature_divisor", div)
        # Glorot-uniform weights and zero biases (the reference's TF defaults).
        for mod in [self.conv1, self.conv2, *self.mlp]:
            if isinstance(mod, (nn.Conv2d, nn.Linear)):
                nn.init.xavier_uniform_(mod.weight)
                nn.init.zeros_(mod.bias)
        if self.bayesian:
            nn.init.zeros_(self.head.weight)
            with torch.no_grad():
                self.head.bias[:num_actions] = init_mean
                self.head.bias[num_actions:] = -math.log(init_sd)
                if self.value is not None:
                    # every Q still starts as N(init_mean, init_sd^2): V carries the mean
                    nn.init.zeros_(self.value.weight)
                    self.value.bias.fill_(init_mean)
                    self.head.bias[:num_actions] = 0.0
        else:
            nn.init.xavier_uniform_(self.head.weight)
            nn.init.zeros_(self.head.bias)
            for extra in (self.value, self.critic):
                if extra is not None:
                    nn.init.xavier_uniform_(extra.weight)
                    nn.init.zeros_(extra.bias)

    def torso(self, maps: torch.Tensor, features: torch.Tensor) -> torch.Tensor:
        """The last hidden layer's (B, width) activations, which the heads read."""
        x = F.relu(self.conv1(F.pad(maps, self._pad1)))
        x = F.relu(self.conv2(F.pad(x, self._pad2)))
        f = features / self.feature_divisor
        if math.isfinite(self.feature_clip):
            f = f.clamp(-self.feature_clip, self.feature_clip)
        return self.mlp(torch.cat([x.flatten(1), f], dim=1))

    @property
    def recurrent(self) -> bool:
        """Whether the network has an LSTM core (it then acts with a state)."""
        return self.core is not None

    def _no_core(self, what: str) -> None:
        if self.recurrent:
            raise ValueError(
                f"a network with an LSTM core (lstm={self.lstm_size}) acts with its state: "
                f"recurrent_policy_value, not {what}"
            )

    def policy_value(
        self, maps: torch.Tensor, features: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """An actor-critic's (B, A) logits and (B,) state values, from one torso pass."""
        self._no_core("policy_value")
        h = self.torso(maps, features)
        return self.head(h), self.critic(h).squeeze(-1)

    def initial_state(self, batch: int) -> tuple[torch.Tensor, torch.Tensor]:
        """The LSTM core's (h, c) at an episode's start: zeros of (batch, lstm)."""
        z = torch.zeros(int(batch), self.lstm_size, device=self.head.weight.device)
        return z, z.clone()

    def recurrent_policy_value(
        self,
        maps: torch.Tensor,
        features: torch.Tensor,
        state: tuple[torch.Tensor, torch.Tensor],
        starts: torch.Tensor,
    ) -> tuple[torch.Tensor, torch.Tensor, tuple[torch.Tensor, torch.Tensor]]:
        """Logits (T, B, A) and state values (T, B) of T steps of B sequences, and the core's
        state after the last step.

        Args:
            maps, features: the observations, time-major and flattened: row t * B + b is
                step t of sequence b.
            state: the core's (h, c), each (B, lstm), before step 0.
            starts: (T, B), 1 where step t's observation is the first of an episode: the
                state is zeroed before it, so that nothing carries across episodes.
        """
        T, B = starts.shape
        core = self.core
        # the input's share of the gates for every step at once (one matmul, and one for its
        # gradient); only the recurrent share goes step by step
        gx = F.linear(self.torso(maps, features), core.weight_ih, core.bias_ih + core.bias_hh)
        gx = gx.reshape(T, B, -1)
        h, c = state
        outs = []
        for t in range(T):  # the resets fall inside sequences: one step of the core at a time
            keep = (1.0 - starts[t])[:, None]
            h, c = h * keep, c * keep
            i, f, g, o = (gx[t] + F.linear(h, core.weight_hh)).chunk(4, dim=1)
            c = torch.sigmoid(f) * c + torch.sigmoid(i) * torch.tanh(g)
            h = torch.sigmoid(o) * torch.tanh(c)
            outs.append(h)
        y = torch.stack(outs)
        return self.head(y), self.critic(y).squeeze(-1), (h, c)

    def forward(self, maps: torch.Tensor, features: torch.Tensor) -> torch.Tensor:
        """(B, 2A) = [mean | rho] for Deep ADFQ, or (B, A) Q-values (an actor-critic: its
        logits)."""
        self._no_core("forward")
        h = self.torso(maps, features)
        out = self.head(h)
        if self.value is None:
            return out
        a = self.num_actions
        adv = out[:, :a]
        mean = self.value(h) + adv - adv.mean(dim=1, keepdim=True)
        return torch.cat([mean, out[:, a:]], dim=1)

    @classmethod
    def for_agent(
        cls, agent, map_shape: Sequence[int], num_features: int, num_actions: int
    ) -> QNetwork:
        """The network an ``AgentConfig`` describes (Bayesian outputs for ADFQ), for
        observations of ``map_shape`` and ``num_features`` and ``num_actions`` actions."""
        num_targets = (num_features - 2) // 6
        divisor = None
        if agent.normalize_features:  # the collision flag is 0 or 1 already
            divisor = [*feature_scale(num_targets), *[1.0] * agent.collision_input]
        return cls(
            map_shape,
            num_features,
            num_actions,
            bayesian=agent.bayesian,
            hiddens=agent.hiddens,
            init_mean=agent.init_mean,
            init_sd=agent.init_sd,
            feature_divisor=divisor,
            dueling=agent.dueling,
            collision_input=agent.collision_input,
        )

    def spec(self) -> dict:
        """What a checkpoint records to rebuild this network and check it against an env."""
        return {
            "map_shape": list(self.map_shape),
            "num_features": self.num_features,
            "num_actions": self.num_actions,
            "bayesian": self.bayesian,
            "hiddens": [m.out_features for m in self.mlp if isinstance(m, nn.Linear)],
            "normalized": self.normalized,
            "feature_clip": self.feature_clip if self.normalized else 10.0,
            "dueling": self.dueling,
            "collision_input": self.collision_input,
            "critic": self.critic is not None,
            "layer_norm": self.layer_norm,
            "lstm": self.lstm_size,
        }


def _same_pad(size: int, kernel: int, stride: int) -> tuple[int, int, int, int]:
    rem = size % stride
    total = max(kernel - (rem if rem else stride), 0)
    lo = total // 2
    return (lo, total - lo, lo, total - lo)


def with_collision_input(obs: Mapping[str, np.ndarray], info: Mapping[str, Any]) -> dict:
    """``obs`` with one more feature: 1.0 if the move that led to it collided, else 0.0
    (``info["collision"]``; 0.0 at a reset)."""
    flag = np.float32(bool(info["collision"]))
    features = np.append(np.asarray(obs["features"], dtype=np.float32), flag)
    return {**obs, "features": features}


def with_collision_flags(obs: Mapping[str, np.ndarray], flags) -> dict:
    """A batch of observations with one more feature per row: ``flags`` (N,), 1.0 where the
    move that led to that row's observation collided (:func:`with_collision_input`, batched)."""
    feats = np.asarray(obs["features"], dtype=np.float32)
    column = np.asarray(flags, dtype=np.float32)[:, None]
    return {**obs, "features": np.concatenate([feats, column], axis=1)}


class CollisionInput(gym.Wrapper):
    """A training env whose observations carry :func:`with_collision_input`'s flag."""

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        space = env.observation_space
        f = space["features"]
        low = np.append(f.low, np.float32(0.0)).astype(f.dtype)
        high = np.append(f.high, np.float32(1.0)).astype(f.dtype)
        self.observation_space = spaces.Dict(
            {**space.spaces, "features": spaces.Box(low, high, dtype=f.dtype)}
        )

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        return with_collision_input(obs, info), info

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        return with_collision_input(obs, info), reward, terminated, truncated, info


def obs_tensors(obs: Mapping[str, np.ndarray] | Sequence[Mapping[str, np.ndarray]]):
    """One observation (or a batch as stacked arrays) as (maps, features) float32 tensors."""
    maps = torch.as_tensor(np.asarray(obs["maps"], dtype=np.float32))
    feats = torch.as_tensor(np.asarray(obs["features"], dtype=np.float32))
    if maps.dim() == 3:
        maps, feats = maps.unsqueeze(0), feats.unsqueeze(0)
    return maps, feats


@torch.no_grad()
def mean_q(net: QNetwork, obs: Mapping[str, np.ndarray]) -> np.ndarray:
    """The mean Q of every action for one observation."""
    return net(*obs_tensors(obs))[0, : net.num_actions].numpy()


def count_parameters(net: nn.Module) -> int:
    return sum(p.numel() for p in net.parameters())
