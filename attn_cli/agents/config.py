"""Validated configurations of a learning agent (``conf/agent/attn.yaml``, ``dqn.yaml``,
``ddqn.yaml``) and of a training run (``conf/train.yaml``)."""

from __future__ import annotations

import dataclasses
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from attn_cli.config import plain

_DEVICE = re.compile(r"cpu|auto|cuda(:[0-9]+)?")

ALGOS = ("adfq", "dqn", "ddqn")  # the value learners (AgentConfig); PPO's: ppo_config.py
THOMPSON = ("independent", "shared")
SELECT = ("best", "online", "last")
CENTERING = ("simple", "value")
DEMO_LOSS_NAMES = ("margin", "hinge", "cross_entropy")  # agents/losses.py DEMO_LOSSES


# What each annotated field type accepts (bools are not numbers here: `lr=true` is an error).
_TYPES = {
    "float": (lambda v: isinstance(v, int | float) and not isinstance(v, bool), "a number"),
    "int": (lambda v: isinstance(v, int) and not isinstance(v, bool), "an integer"),
    "bool": (lambda v: isinstance(v, bool), "true or false"),
    "str": (lambda v: isinstance(v, str), "a string"),
    "list[int]": (
        lambda v: (
            isinstance(v, list | tuple)
            and all(isinstance(x, int) and not isinstance(x, bool) for x in v)
        ),
        "a list of integers",
    ),
    "dict[str, float]": (
        lambda v: (
            isinstance(v, Mapping)
            and all(
                isinstance(k, str) and isinstance(x, int | float) and not isinstance(x, bool)
                for k, x in v.items()
            )
        ),
        "a mapping of names to numbers",
    ),
    "list[str]": (
        lambda v: isinstance(v, list | tuple) and all(isinstance(x, str) for x in v),
        "a list of names",
    ),
}


def _check_type(prefix: str, name: str, annotation: str, value: Any) -> None:
    """Refuse a value of the wrong type, naming the key (a TypeError deep in validation
    would otherwise surface as a traceback)."""
    alternatives = [a.strip() for a in str(annotation).split("|")]
    if value is None and "None" in alternatives:
        return
    wants = []
    for alt in alternatives:
        if alt in _TYPES:
            ok, want = _TYPES[alt]
            if ok(value):
                return
            wants.append(want)
    if wants:
        if "None" in alternatives:
            wants.append("null")
        raise ValueError(f"{prefix}{name}={value!r}: must be {' or '.join(wants)}")


def _from(cls, cfg: Mapping[str, Any], what: str):
    data = plain(cfg)
    valid = [f.name for f in dataclasses.fields(cls)]
    unknown = sorted(set(data) - set(valid))
    if unknown:
        raise ValueError(f"unknown {what} key(s) {unknown}; valid keys: {valid}")
    prefix = f"{what}." if what == "agent" else ""
    for f in dataclasses.fields(cls):
        if f.name in data:
            _check_type(prefix, f.name, f.type, data[f.name])
    obj = cls(**data)
    obj.validate()
    return obj


def _check(cond: bool, key: str, value: Any, want: str) -> None:
    if not cond:
        raise ValueError(f"{key}={value!r}: must be {want}")


def _check_reward_norm(agent) -> None:
    c = agent.reward_norm_clip
    _check(c is None or c > 0, "agent.reward_norm_clip", c, "> 0 or null (no clip)")


@dataclass
class AgentConfig:
    """Hyperparameters of Deep ADFQ / DQN / Double DQN: the schema of the ``agent`` config of
    ``attn train`` (``conf/agent/attn.yaml`` pulls these defaults in through Hydra's
    ConfigStore, see ``hydra_plugins/attn_schema``; each default is written here only).

    Defaults: coco66/ADFQ `deep_adfq/run_tracking.py` and `deep_adfq/deepadfq.py` `learn`
    (paper Sec. V-A), except noise and varth: the reference used noise 1.0 and varth 1e-10
    (``agent=attn_reference``); its posterior variance collapses and the update's rate
    var / (var + v + noise) goes to 0, so learning stops within 30K steps. A floor of 0.01
    with noise 0.01 keeps the rate >= 1/3."""

    name: str = "attn"
    algo: str = "adfq"  # adfq | dqn | ddqn
    gamma: float = 0.99
    lr: float = 1e-3  # Adam
    batch_size: int = 32
    buffer_size: int = 5000
    prioritized: bool = True  # proportional prioritized replay
    per_alpha: float = 0.6
    per_beta0: float = 0.4  # importance exponent, linear to 1 over the run
    per_eps: float = 1e-6
    learning_starts: int = 500
    train_freq: int = 1
    gradient_steps: int = 1  # gradient steps each time it trains (SB3's name; 1: the paper)
    # gradient steps per env step (all envs together), kept exact over the run in place of
    # train_freq and gradient_steps: e.g. 0.25 with num_envs=16 is 4 per vector step (null:
    # train_freq and gradient_steps)
    replay_ratio: float | None = None
    n_step: int = 1  # transitions span n steps: reward sum of n, then gamma**n (1: the paper)
    target_update_freq: float = 500  # >= 1: hard copy every so many steps; < 1: Polyak rate
    # advantage learning's alpha (Bellemare et al. 2016): targets minus alpha times the target
    # network's action gap at s, in [0, 1); 0: off (the paper)
    advantage_learning: float = 0.0
    # learning from demonstrations (DQfD's large-margin loss, Hester et al. 2018): on the
    # transitions a teacher acted (RunConfig.teacher), demo_weight times
    # max_a [Q(s, a) + demo_margin [a != a_E]] - Q(s, a_E) is added to the loss, so the
    # teacher's action leads by at least the margin; 0: off (the paper)
    demo_margin: float = 0.0
    demo_weight: float = 1.0
    # margin: DQfD's (the best other action only) | hinge: a hinge on every other action |
    # cross_entropy: softmax cross-entropy over Q with the margin added to the other actions
    demo_loss: str = "margin"
    # the demonstration loss's margin is larger by this for the actions whose move would
    # collide from the state (the simulator tells, TargetTrackingEnv.blocked_actions): where
    # the network cannot tell the teacher's choice it should still not pick a wall; privileged
    # information at training time only, a departure from the paper (0: off)
    collision_margin: float = 0.0
    # reward centering (Naik et al. 2024): learn on r - r_bar, r_bar a running mean of the
    # rewards with this step size; the values lose the offset r_bar / (1 - gamma) that all
    # actions share (about -140 here), the ranking of actions is unchanged; 0: off (the paper)
    reward_centering: float = 0.0
    # simple: r_bar tracks the rewards the behaviour earns; value: r_bar moves with the mean TD
    # error, so it tracks the greedy policy's reward rate (Naik et al.'s off-policy variant)
    reward_centering_mode: str = "simple"
    grad_clip: float | None = 10.0  # per-tensor gradient norm (None: none)
    hiddens: list[int] = field(default_factory=lambda: [512, 512, 512])
    normalize_features: bool = True  # divide features by fixed scales (False: raw, as the ref.)
    # mean Q = V(s) + A(s, a) - mean A (Wang et al. 2016): on, a deviation measured to discover
    # more (RESULTS.md, 2026-12-16); the paper's network and the reference (--dueling 0): off
    dueling: bool = True
    # the network also takes whether the last move collided (info["collision"], one more
    # feature): a pushed wall leaves the robot and so its observation where they were, and a
    # deterministic policy repeats the move; a departure from the paper's observation (false)
    collision_input: bool = False
    # share of every replay batch mirrored left-right (attn_cli.agents.augment: the patches,
    # bearings and turns reflected), both in the TD and the demonstration loss; a data
    # augmentation the paper does not use (0: off)
    mirror: float = 0.0
    # Deep ADFQ
    noise: float = 0.01  # nu; the reference: 1.0 (conf/agent/attn_reference.yaml)
    varth: float = 0.01  # variance floor, sigma in [sqrt(varth), sd_max]; the reference: 1e-10
    sd_max: float = 1e5
    init_mean: float = 1.0  # every Q starts as N(init_mean, init_sd^2)
    init_sd: float = 10.0
    thompson: str = "independent"  # one draw per action | shared: the reference's single draw
    # DQN / Double DQN exploration: linear epsilon schedule
    eps_start: float = 1.0
    eps_end: float = 0.02
    eps_fraction: float = 0.1
    # the return's scale (attn_cli.agents.reward_norm, SB3's VecNormalize(norm_obs=False)):
    # training rewards divided by the running SD of the discounted return (gamma: agent.gamma),
    # at replay-sampling time with the statistics of then, as SB3's off-policy learners do;
    # evaluation, validation and the logged returns keep the paper's reward (false: the paper)
    reward_norm: bool = False
    reward_norm_clip: float | None = 10.0  # scaled rewards clipped to +-this (null: none)
    # evaluation: epsilon-greedy on the mean Q, as the reference evaluated (0: greedy)
    test_eps: float = 0.05

    @classmethod
    def from_mapping(cls, cfg: Mapping[str, Any]) -> AgentConfig:
        return _from(cls, cfg, "agent")

    def validate(self) -> None:
        _check(self.algo in ALGOS, "agent.algo", self.algo, f"one of {list(ALGOS)}")
        _check(
            self.thompson in THOMPSON, "agent.thompson", self.thompson, f"one of {list(THOMPSON)}"
        )
        _check(0 < self.gamma <= 1, "agent.gamma", self.gamma, "in (0, 1]")
        _check(self.lr > 0, "agent.lr", self.lr, "> 0")
        for key in ("batch_size", "buffer_size", "train_freq", "gradient_steps", "n_step"):
            v = getattr(self, key)
            _check(isinstance(v, int) and v >= 1, f"agent.{key}", v, "an integer >= 1")
        rr = self.replay_ratio
        _check(
            rr is None or rr > 0,
            "agent.replay_ratio",
            rr,
            "> 0 (gradient steps per env step) or null (train_freq and gradient_steps)",
        )
        _check(
            isinstance(self.learning_starts, int) and self.learning_starts >= 0,
            "agent.learning_starts",
            self.learning_starts,
            "an integer >= 0",
        )
        _check(
            self.target_update_freq > 0,
            "agent.target_update_freq",
            self.target_update_freq,
            "> 0 (>= 1: steps between copies; < 1: Polyak rate)",
        )
        _check(
            isinstance(self.advantage_learning, int | float) and 0 <= self.advantage_learning < 1,
            "agent.advantage_learning",
            self.advantage_learning,
            "a number in [0, 1) (0: off)",
        )
        _check(
            isinstance(self.reward_centering, int | float)
            and 0 <= self.reward_centering <= 1
            and (self.reward_centering == 0 or self.gamma < 1),
            "agent.reward_centering",
            self.reward_centering,
            "a step size in [0, 1] (0: off), above 0 only with gamma < 1",
        )
        _check(
            self.reward_centering_mode in CENTERING,
            "agent.reward_centering_mode",
            self.reward_centering_mode,
            f"one of {list(CENTERING)}",
        )
        for key in ("demo_margin", "demo_weight", "collision_margin"):
            v = getattr(self, key)
            _check(isinstance(v, int | float) and v >= 0, f"agent.{key}", v, "a number >= 0")
        _check(
            self.collision_margin == 0 or self.demo_margin > 0,
            "agent.collision_margin",
            self.collision_margin,
            "0 without the demonstration loss (it widens that loss's margin): set "
            "agent.demo_margin > 0",
        )
        _check(
            self.demo_loss in DEMO_LOSS_NAMES,
            "agent.demo_loss",
            self.demo_loss,
            f"one of {list(DEMO_LOSS_NAMES)}",
        )
        _check(
            self.grad_clip is None or self.grad_clip > 0,
            "agent.grad_clip",
            self.grad_clip,
            "> 0 or null",
        )
        _check(
            len(self.hiddens) >= 1 and all(int(h) >= 1 for h in self.hiddens),
            "agent.hiddens",
            self.hiddens,
            "a non-empty list of positive widths",
        )
        _check(self.noise >= 0, "agent.noise", self.noise, ">= 0")
        _check(
            0 < self.varth and self.sd_max > math.sqrt(self.varth),
            "agent.varth",
            self.varth,
            "> 0 with sqrt(varth) < sd_max",
        )
        _check(self.init_sd > 0, "agent.init_sd", self.init_sd, "> 0")
        for key in ("dueling", "collision_input", "normalize_features", "reward_norm"):
            v = getattr(self, key)
            _check(isinstance(v, bool), f"agent.{key}", v, "true or false")
        _check_reward_norm(self)
        _check(
            not (self.reward_norm and self.reward_centering > 0),
            "agent.reward_norm",
            self.reward_norm,
            "false with agent.reward_centering > 0 (one transform of the reward at a time)",
        )
        for key in ("per_alpha", "per_beta0", "eps_start", "eps_end", "test_eps", "mirror"):
            v = getattr(self, key)
            _check(0 <= v <= 1, f"agent.{key}", v, "in [0, 1]")
        _check(0 < self.eps_fraction <= 1, "agent.eps_fraction", self.eps_fraction, "in (0, 1]")

    @property
    def bayesian(self) -> bool:
        return self.algo == "adfq"


@dataclass
class RunConfig:
    """A training run: the schema of ``conf/train.yaml``'s top-level keys (pulled in through
    Hydra's ConfigStore as ``schema/train_run``; each default is written here only)."""

    @classmethod
    def from_mapping(cls, cfg: Mapping[str, Any]) -> RunConfig:
        return _from(cls, cfg, "run")

    seed: int = 0
    total_steps: int = 30000
    stop_at: int | None = None  # save and stop at this step (resume later); None: run to the end
    eval_every: int = 2500  # steps between validations (and snapshots)
    eval_episodes: int = 50  # validation episodes per task, disjoint from evaluation (0: none)
    eval_tasks: list[str] | str = "auto"  # auto: in_sight, navigation, discovery | two_target
    collision_cost: float = 0.02  # validation score: minus this per collision per episode
    snapshots: bool = True  # keep the model of every evaluation in snapshots/
    frozen_fraction: float | None = None  # training episodes with frozen targets (None: env.frozen)
    # shares of the training episodes that start as an evaluation task's do (its distances,
    # angles and occlusion, targets frozen until seen) with the training env's q, q_b and
    # nu_max: e.g. episode_mix.discovery=0.3; the other episodes are the training env's
    # (another task of conf/task: +episode_mix.NAME=SHARE)
    episode_mix: dict[str, float] = field(
        default_factory=lambda: {"in_sight": 0.0, "navigation": 0.0, "discovery": 0.0}
    )
    # a registered baseline (greedy, random, arvi) that acts in this share of the training
    # episodes instead of the learner, which still learns from every transition (off-policy):
    # an exploration control, not the paper's protocol (None / 0: the learner acts throughout)
    teacher: str | None = None
    teacher_fraction: float = 0.0
    # the teacher's own settings, the keys of its conf/agent/NAME.yaml (what agent.KEY=VALUE
    # sets for attn eval agent=NAME): e.g. +teacher_options.discount_dist=5 ({}: its defaults)
    teacher_options: dict[str, Any] = field(default_factory=dict)
    # DQfD's demonstrations and pre-training (Hester et al. 2018): before the first step the
    # teacher acts for demo_steps steps (episodes of the training distribution); those
    # transitions stay in the replay for the whole run, on top of agent.buffer_size, and the
    # learner first takes pretrain_steps gradient steps on them alone (0: none, the paper)
    demo_steps: int = 0
    pretrain_steps: int = 0
    # the pre-training's loss: TD plus the demonstration loss (DQfD) | false: the
    # demonstration loss alone (agent.demo_loss; supervised, as a behaviour clone starts)
    pretrain_td: bool = True
    # DAgger rounds of the pre-training (Ross et al. 2011): after the pre-training the network
    # acts as it is evaluated (epsilon agent.test_eps) for dagger_steps more steps, the
    # teacher labels every state, those transitions join the permanent part, and
    # pretrain_steps more gradient steps follow; repeated this many times (0: none). The
    # labels show the teacher's advice where the learner's own mistakes lead it (next to walls)
    dagger_rounds: int = 0
    dagger_steps: int | None = None  # the learner's steps per round (None: demo_steps)
    # the teacher also gives its action at every state the learner acts in (DAgger's labels,
    # Ross et al. 2011), and the margin loss covers those states too: the learner's own
    # mistakes (near walls, off the path) get the teacher's advice (false: the paper)
    teacher_labels: bool = False
    # how the teacher labels the learner's states (teacher_labels, dagger_rounds): true: from
    # its memory of the learner's path so far (the searcher's search goal, picked from the
    # learner's history) | false: as if it had just arrived there (Policy.advise: a fresh
    # goal at each state, a label the state itself decides)
    teacher_memory: bool = True
    checkpoint_every: int = 500  # steps between full training states (a multiple of T)
    # model.pt = best: the best validation score | online: the best mean online return of the
    # last 100 episodes (the reference's rule) | last: the final weights
    select: str = "best"
    threads: int = 1  # torch threads
    progress: bool = True
    tensorboard: bool = True  # also TensorBoard events, when tensorboard is installed
    # environments stepped together, one gymnasium vector env (attn_cli.agents.envs); null:
    # 8 for PPO, 1 for the value learners (more: attn_cli.agents.vector_trainer)
    num_envs: int | None = None
    # where the learner's network runs: cpu | cuda | cuda:N | auto (cuda when there is one);
    # the simulator and the validation run on the CPU. PPO only for now: the value learners
    # take cpu
    device: str = "cpu"

    @property
    def permanent_steps(self) -> int:
        """Transitions the replay keeps for the whole run: the demonstrations and the
        DAgger rounds' labelled steps."""
        return self.demo_steps + self.dagger_rounds * self.round_steps

    @property
    def round_steps(self) -> int:
        """The learner's steps in each DAgger round."""
        return self.demo_steps if self.dagger_steps is None else self.dagger_steps

    @property
    def uses_teacher(self) -> bool:
        """Whether the run needs its teacher: to act, to demonstrate or to label."""
        return self.teacher is not None and (
            self.teacher_fraction > 0 or self.demo_steps > 0 or self.teacher_labels
        )

    def validate(self) -> None:
        _check(isinstance(self.seed, int) and self.seed >= 0, "seed", self.seed, "an integer >= 0")
        _check(
            self.num_envs is None or (isinstance(self.num_envs, int) and self.num_envs >= 1),
            "num_envs",
            self.num_envs,
            "null or an integer >= 1",
        )
        _check(
            isinstance(self.device, str) and _DEVICE.fullmatch(self.device) is not None,
            "device",
            self.device,
            "cpu, cuda, cuda:N or auto",
        )
        _check(
            isinstance(self.total_steps, int) and self.total_steps >= 1,
            "total_steps",
            self.total_steps,
            "an integer >= 1",
        )
        _check(
            self.stop_at is None or (isinstance(self.stop_at, int) and self.stop_at >= 1),
            "stop_at",
            self.stop_at,
            "null or an integer >= 1",
        )
        for key in ("eval_every", "checkpoint_every", "threads"):
            v = getattr(self, key)
            _check(isinstance(v, int) and v >= 1, key, v, "an integer >= 1")
        _check(
            isinstance(self.eval_episodes, int) and self.eval_episodes >= 0,
            "eval_episodes",
            self.eval_episodes,
            "an integer >= 0 (0: no evaluation)",
        )
        _check(self.select in SELECT, "select", self.select, f"one of {list(SELECT)}")
        _check(
            isinstance(self.collision_cost, int | float) and self.collision_cost >= 0,
            "collision_cost",
            self.collision_cost,
            "a number >= 0",
        )
        from attn_cli.policies.registry import LEARNED, agent_names

        teachers = [a for a in agent_names() if a not in LEARNED]
        _check(
            self.teacher is None or self.teacher in teachers,
            "teacher",
            self.teacher,
            f"null or one of {teachers}",
        )
        _check(
            isinstance(self.teacher_options, dict)
            and (not self.teacher_options or self.teacher is not None),
            "teacher_options",
            self.teacher_options,
            "a mapping of the teacher's settings, empty without a teacher",
        )
        if self.teacher is not None and self.teacher_options:
            from attn_cli.policies.registry import make_policy, policy_class

            valid = policy_class(self.teacher).settings()
            for key, value in self.teacher_options.items():
                _check(
                    key in valid,
                    f"teacher_options.{key}",
                    value,
                    f"a setting of teacher={self.teacher}: one of {valid}",
                )
            try:  # the teacher checks its own values (a policy is cheap to build)
                make_policy({"name": self.teacher, **self.teacher_options})
            except ValueError as e:
                raise ValueError(f"teacher_options of teacher={self.teacher}: {e}") from None
        tf = self.teacher_fraction
        _check(
            isinstance(tf, int | float) and 0 <= tf <= 1 and (tf == 0 or self.teacher is not None),
            "teacher_fraction",
            tf,
            "a number in [0, 1], above 0 only with a teacher",
        )
        for key in ("demo_steps", "pretrain_steps", "dagger_rounds"):
            v = getattr(self, key)
            _check(isinstance(v, int) and v >= 0, key, v, "an integer >= 0 (0: none)")
        _check(
            self.demo_steps == 0 or self.teacher is not None,
            "demo_steps",
            self.demo_steps,
            "0 without a teacher (teacher=NAME records the demonstrations)",
        )
        _check(
            not self.teacher_labels or self.teacher is not None,
            "teacher_labels",
            self.teacher_labels,
            "false without a teacher (teacher=NAME gives the labels)",
        )
        _check(
            self.pretrain_steps == 0 or self.demo_steps > 0,
            "pretrain_steps",
            self.pretrain_steps,
            "0 without demonstrations (demo_steps > 0)",
        )
        ds = self.dagger_steps
        _check(
            ds is None or (isinstance(ds, int) and not isinstance(ds, bool) and ds >= 1),
            "dagger_steps",
            ds,
            "null (demo_steps) or an integer >= 1",
        )
        for key in ("pretrain_td", "teacher_memory"):
            v = getattr(self, key)
            _check(isinstance(v, bool), key, v, "true or false")
        _check(
            self.dagger_rounds == 0 or self.pretrain_steps > 0,
            "dagger_rounds",
            self.dagger_rounds,
            "0 without pre-training (demo_steps > 0 and pretrain_steps > 0)",
        )
        ff = self.frozen_fraction
        _check(
            ff is None or (isinstance(ff, int | float) and 0 <= ff <= 1),
            "frozen_fraction",
            ff,
            "null or a number in [0, 1]",
        )
        from attn_cli.evaluation.tasks import task_names

        tasks = task_names()
        for name, share in self.episode_mix.items():
            if name not in tasks:
                raise ValueError(f"episode_mix.{name}: {name!r} is not a task; tasks: {tasks}")
            _check(0 <= share <= 1, f"episode_mix.{name}", share, "a number in [0, 1]")
        total = sum(self.episode_mix.values())
        _check(
            total <= 1 + 1e-9,
            "episode_mix",
            dict(self.episode_mix),
            f"shares that sum to at most 1 (they sum to {total:g})",
        )


def check_together(agent: AgentConfig, run: RunConfig) -> None:
    """Settings that depend on both configs: the demonstration loss needs a teacher; the
    teacher's keys need one env; the CPU."""
    n = run.num_envs or 1
    _check(
        run.teacher is None or n == 1,
        "teacher",
        run.teacher,
        f"null with num_envs={n}: a teacher and its keys (teacher_fraction, demo_steps, "
        "pretrain_steps, dagger_rounds, teacher_labels) need num_envs=1",
    )
    _check(
        run.device == "cpu",
        "device",
        run.device,
        f"cpu for agent.algo={agent.algo} (the value learners run on the CPU for now; "
        "agent=ppo takes cuda)",
    )
    _check(
        agent.demo_margin == 0 or run.uses_teacher,
        "agent.demo_margin",
        agent.demo_margin,
        "0 without a teacher: the demonstration loss needs teacher=NAME with "
        "teacher_fraction > 0, demo_steps > 0 or teacher_labels=true",
    )
    _check(
        run.pretrain_td or (agent.demo_margin > 0 and run.pretrain_steps > 0),
        "pretrain_td",
        run.pretrain_td,
        "true unless pre-training has a demonstration loss to learn alone "
        "(pretrain_steps > 0 and agent.demo_margin > 0)",
    )
    _check(
        run.dagger_rounds == 0 or agent.demo_margin > 0,
        "dagger_rounds",
        run.dagger_rounds,
        "0 without a demonstration loss: the rounds' labels need agent.demo_margin > 0",
    )


def resolve_device(name: str):
    """The torch device ``device=NAME`` names (auto: cuda when there is one); asking for cuda
    where there is none is an error."""
    import torch

    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if name.startswith("cuda"):
        if not torch.cuda.is_available():
            raise ValueError(
                f"device={name!r}: no CUDA device is available to this torch "
                f"({torch.__version__}); use device=cpu (or device=auto)"
            )
        index = int(name.split(":")[1]) if ":" in name else 0
        count = torch.cuda.device_count()
        if index >= count:
            raise ValueError(f"device={name!r}: there are {count} CUDA device(s) (cuda:0 ...)")
    return torch.device(name)
