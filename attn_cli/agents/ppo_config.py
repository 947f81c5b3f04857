"""Validated configuration of PPO (``conf/agent/ppo.yaml``, ``attn_cli.agents.ppo``): its
hyperparameters and the run settings it takes."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from attn_cli.agents.config import RunConfig, _check, _check_reward_norm, _from
from attn_cli.agents.shaping import COUNT_BONUS_SCOPES


@dataclass
class PPOConfig:
    """Hyperparameters of PPO (``attn_cli.agents.ppo``): the schema of ``conf/agent/ppo.yaml``
    (pulled in as ``schema/ppo``; each default is written here only). Names and defaults are
    CleanRL's ``ppo_atari.py`` where it has them, except ``num_steps`` (100, the episode
    length: every update then ends between episodes, where a checkpoint can be written)."""

    name: str = "ppo"
    algo: str = "ppo"
    num_steps: int = 100  # rollout length per env (the batch is num_envs x num_steps)
    num_minibatches: int = 4
    update_epochs: int = 4
    lr: float = 2.5e-4  # Adam (eps 1e-5)
    anneal_lr: bool = True  # linearly to 0 over total_steps
    gamma: float = 0.99
    gae_lambda: float = 0.95
    clip_coef: float = 0.2  # the policy ratio's clip
    clip_vloss: bool = True  # the value loss clipped around the rollout's values too
    norm_adv: bool = True  # advantages normalized per minibatch
    ent_coef: float = 0.01
    # an entropy schedule: linear from ent_coef at step 0 to this at total_steps (null: fixed)
    ent_coef_end: float | None = None
    vf_coef: float = 0.5
    max_grad_norm: float = 0.5  # global gradient norm
    target_kl: float | None = None  # stop the update's epochs past this approximate KL
    hiddens: list[int] = field(default_factory=lambda: [512, 512, 512])
    normalize_features: bool = True  # divide features by fixed scales, as the value learners
    # orthogonal initialisation (CleanRL's layer_init, SB3's ortho_init): gain sqrt(2) for the
    # torso, 0.01 for the policy head, 1 for the value head (false: the ATTN network's Glorot)
    ortho_init: bool = True
    # LayerNorm before each hidden layer's ReLU (false: the ATTN network as the paper's)
    layer_norm: bool = False
    # an LSTM core of this many units between the torso and the heads (0: none): the policy
    # remembers the episode so far
    lstm: int = 0
    # with lstm: the rollout is cut into sequences of this many steps, each run through the
    # core again from the state it was collected with, and a minibatch is whole sequences
    # (null: the whole rollout, num_steps, as CleanRL's ppo_atari_lstm)
    lstm_seq_len: int | None = None
    collision_input: bool = False  # one more feature: did the last move collide (0 at a reset)
    # the return's scale (attn_cli.agents.reward_norm): rewards divided by the running SD of
    # the discounted return as they are collected; evaluation, validation and the logged
    # returns keep the paper's reward (false: the raw reward)
    reward_norm: bool = False
    reward_norm_clip: float | None = 10.0
    # training-only reward terms (attn_cli.agents.shaping), added before the scaling: a bonus
    # per cell first scanned this episode with no target in sight, and a further penalty per
    # collision (0: the paper's reward)
    count_bonus: float = 0.0
    # when the bonus is paid: out_of_sight (no target in sight) or undiscovered (only until
    # every target has been seen once this episode, so that losing one never pays)
    count_bonus_scope: str = "out_of_sight"
    collision_shaping: float = 0.0
    geodesic_shaping: float = 0.0  # per metre: gamma Phi(s') - Phi(s), Phi = -this * geodesic
    # evaluation (attn eval agent=ppo, validation): epsilon-greedy on the policy's logits,
    # as the value learners are evaluated on their Q (0: the most likely action)
    test_eps: float = 0.05

    @classmethod
    def from_mapping(cls, cfg: Mapping[str, Any]) -> PPOConfig:
        return _from(cls, cfg, "agent")

    def validate(self) -> None:
        _check(self.algo == "ppo", "agent.algo", self.algo, "ppo (agent=ppo)")
        for key in ("num_steps", "num_minibatches", "update_epochs"):
            v = getattr(self, key)
            _check(isinstance(v, int) and v >= 1, f"agent.{key}", v, "an integer >= 1")
        _check(self.lr > 0, "agent.lr", self.lr, "> 0")
        _check(0 < self.gamma <= 1, "agent.gamma", self.gamma, "in (0, 1]")
        _check(0 <= self.gae_lambda <= 1, "agent.gae_lambda", self.gae_lambda, "in [0, 1]")
        _check(self.clip_coef > 0, "agent.clip_coef", self.clip_coef, "> 0")
        for key in ("ent_coef", "vf_coef"):
            v = getattr(self, key)
            _check(v >= 0, f"agent.{key}", v, ">= 0")
        _check(
            self.ent_coef_end is None or self.ent_coef_end >= 0,
            "agent.ent_coef_end",
            self.ent_coef_end,
            ">= 0 or null (a fixed ent_coef)",
        )
        _check(self.max_grad_norm > 0, "agent.max_grad_norm", self.max_grad_norm, "> 0")
        _check(
            self.target_kl is None or self.target_kl > 0,
            "agent.target_kl",
            self.target_kl,
            "> 0 or null (no early stop)",
        )
        _check(
            len(self.hiddens) >= 1 and all(int(h) >= 1 for h in self.hiddens),
            "agent.hiddens",
            self.hiddens,
            "a non-empty list of positive widths",
        )
        _check(
            isinstance(self.lstm, int) and not isinstance(self.lstm, bool) and self.lstm >= 0,
            "agent.lstm",
            self.lstm,
            "an integer >= 0 (0: no LSTM core)",
        )
        _check(
            self.lstm_seq_len is None
            or (
                isinstance(self.lstm_seq_len, int)
                and self.lstm_seq_len >= 1
                and self.num_steps % self.lstm_seq_len == 0
            ),
            "agent.lstm_seq_len",
            self.lstm_seq_len,
            f"null (the rollout) or a divisor of agent.num_steps = {self.num_steps}",
        )
        _check_reward_norm(self)
        for key in ("count_bonus", "collision_shaping", "geodesic_shaping"):
            v = getattr(self, key)
            _check(0 <= v <= 100, f"agent.{key}", v, "in [0, 100] (0: none)")
        _check(
            self.count_bonus_scope in COUNT_BONUS_SCOPES,
            "agent.count_bonus_scope",
            self.count_bonus_scope,
            " or ".join(COUNT_BONUS_SCOPES),
        )
        _check(0 <= self.test_eps <= 1, "agent.test_eps", self.test_eps, "in [0, 1]")


PPO_DEFAULT_ENVS = 8
# RunConfig keys of the value learners' teachers and demonstrations: PPO learns on-policy
# from its own actions, so they keep their defaults there.
_OFF_POLICY_KEYS = (
    "teacher",
    "teacher_fraction",
    "teacher_options",
    "teacher_labels",
    "demo_steps",
    "pretrain_steps",
    "dagger_rounds",
    "dagger_steps",
)


def check_ppo(agent: PPOConfig, run: RunConfig) -> int:
    """Settings of a PPO run that depend on both configs; returns the number of envs."""
    defaults = RunConfig()
    for key in _OFF_POLICY_KEYS:
        v = getattr(run, key)
        default = getattr(defaults, key)
        _check(
            v == default,
            key,
            v,
            f"{'null' if default is None else repr(default)} with agent=ppo (it learns "
            "on-policy, from its own actions only)",
        )
    n = PPO_DEFAULT_ENVS if run.num_envs is None else run.num_envs
    batch = n * agent.num_steps
    _check(
        batch % agent.num_minibatches == 0,
        "agent.num_minibatches",
        agent.num_minibatches,
        f"a divisor of the rollout, num_envs x agent.num_steps = {n} x {agent.num_steps} = {batch}",
    )
    if agent.lstm:  # a minibatch holds whole sequences
        seqs = n * agent.num_steps // (agent.lstm_seq_len or agent.num_steps)
        _check(
            seqs % agent.num_minibatches == 0,
            "agent.num_minibatches",
            agent.num_minibatches,
            f"a divisor of the rollout's {seqs} sequences with agent.lstm (num_envs x "
            "agent.num_steps / agent.lstm_seq_len; a minibatch is whole sequences)",
        )
    return n
