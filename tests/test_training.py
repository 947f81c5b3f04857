"""The ATTN network, the training loop (ADFQ, DQN, DDQN), resume and checkpoints."""

import json
import math
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch
from gymnasium import spaces

from attn_cli.agents import checkpoint as C
from attn_cli.agents.config import AgentConfig, RunConfig
from attn_cli.agents.losses import (
    LOSSES,
    Batch,
    clip_grad_per_tensor,
    hinge_every,
    large_margin,
    margin_cross_entropy,
)
from attn_cli.agents.network import QNetwork, count_parameters
from attn_cli.agents.replay import ReplayBuffer
from attn_cli.agents.train import Trainer
from attn_cli.policies.base import Policy
from attn_cli.policies.learned import LearnedPolicy, greedy_action


class ContextBandit(gym.Env):
    """A toy task with the simulator's observation layout: features[0] = +-1 says which
    action pays 1 (action 1 for +1, action 2 for -1); 4 actions, 10 steps per episode."""

    def __init__(self, k: int = 7):
        self.observation_space = spaces.Dict(
            {
                "maps": spaces.Box(-1, 1, (5, k, k), np.float32),
                "features": spaces.Box(-np.inf, np.inf, (8,), np.float32),
            }
        )
        self.action_space = spaces.Discrete(4)
        self.k = k

    def _obs(self):
        f = np.zeros(8, np.float32)
        f[0] = self.context
        return {"maps": np.zeros((5, self.k, self.k), np.float32), "features": f}

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.t = 0
        self.context = float(self.np_random.choice([-1.0, 1.0]))
        return self._obs(), {}

    def step(self, action):
        good = 1 if self.context > 0 else 2
        r = 1.0 if int(action) == good else 0.0
        self.t += 1
        self.context = float(self.np_random.choice([-1.0, 1.0]))
        return self._obs(), r, False, self.t >= 10, {"num_collisions": 0}


def toy_agent(**kw):
    return _toy_agent(**kw)


def _toy_agent(**kw):
    base = dict(
        gamma=0.5,
        hiddens=[64],
        batch_size=32,
        buffer_size=2000,
        learning_starts=100,
        target_update_freq=100,
        lr=3e-3,
        normalize_features=False,
    )
    base.update(kw)
    return AgentConfig(**base)


def toy_run(**kw):
    base = dict(
        seed=0,
        total_steps=1500,
        eval_every=500,
        eval_episodes=0,
        checkpoint_every=500,
        progress=False,
        tensorboard=False,
    )
    base.update(kw)
    return RunConfig(**base)


def greedy_accuracy(net: QNetwork) -> float:
    maps = torch.zeros(2, 5, 7, 7)
    feats = torch.zeros(2, 8)
    feats[0, 0], feats[1, 0] = 1.0, -1.0
    with torch.no_grad():
        q = net(maps, feats)[:, : net.num_actions].numpy()
    return float(np.mean([q[0].argmax() == 1, q[1].argmax() == 2]))


# ------------------------------------------------------------------------------ network


def test_network_shapes_and_initial_belief():
    net = QNetwork((5, 25, 25), 8, 12)
    # SAME padding: ceil(25 / 3) = 9, ceil(9 / 2) = 5, so 40 * 5 * 5 + 8 inputs to FC1.
    assert net.mlp[0].in_features == 1008
    by_hand = (
        (5 * 20 * 16 + 20)
        + (20 * 40 * 9 + 40)
        + (1008 * 512 + 512)
        + 2 * (512 * 512 + 512)
        + (512 * 24 + 24)
    )
    assert count_parameters(net) == by_hand == 1_063_092
    x = torch.randn(3, 5, 25, 25), torch.randn(3, 8) * 30
    out = net(*x)
    assert out.shape == (3, 24)
    # Zero head weights: every Q starts as N(1, 10^2) whatever the input.
    assert torch.allclose(out[:, :12], torch.ones(3, 12))
    assert torch.allclose(torch.exp(-out[:, 12:]), torch.full((3, 12), 10.0))
    two = QNetwork((5, 25, 25), 14, 12, bayesian=False)
    assert two.mlp[0].in_features == 1014 and two(
        torch.zeros(1, 5, 25, 25), torch.zeros(1, 14)
    ).shape == (1, 12)


def test_dueling_head_is_value_plus_centred_advantage():
    torch.manual_seed(0)
    net = QNetwork((5, 7, 7), 8, 4, hiddens=[16], dueling=True)
    x = torch.randn(3, 5, 7, 7), torch.randn(3, 8)
    out = net(*x)
    # Initially every Q is still N(1, 10^2).
    assert torch.allclose(out[:, :4], torch.ones(3, 4))
    assert torch.allclose(torch.exp(-out[:, 4:]), torch.full((3, 4), 10.0))
    with torch.no_grad():
        for p in net.parameters():
            p.add_(torch.randn_like(p) * 0.3)
        out = net(*x)
        seen = {}
        net.mlp.register_forward_hook(lambda m, a, y: seen.update(h=y))
        net(*x)
        h = seen["h"]
        v = h @ net.value.weight.T + net.value.bias
        raw = h @ net.head.weight.T + net.head.bias
        adv = raw[:, :4]
        # By hand: V + A - mean(A) for the means, the plain head for rho.
        assert torch.allclose(out[:, :4], v + adv - adv.mean(1, keepdim=True), atol=1e-5)
        assert torch.allclose(out[:, 4:], raw[:, 4:], atol=1e-6)
        # The means' average over actions is V itself.
        assert torch.allclose(out[:, :4].mean(1, keepdim=True), v, atol=1e-5)


@pytest.mark.parametrize("algo", ["adfq", "ddqn"])
def test_dueling_learns_the_toy_problem_and_round_trips(algo, tmp_path):
    agent = toy_agent(algo=algo, dueling=True, prioritized=algo == "adfq", eps_fraction=0.3)
    tr = Trainer(agent, toy_run(total_steps=2000), ContextBandit(), tmp_path)
    summary = tr.train()
    assert greedy_accuracy(tr.online) == 1.0
    net = C.network_from(C.load(summary["model"]))
    assert net.dueling and greedy_accuracy(net) == 1.0


def test_same_padding_matches_the_tf_rule():
    for k in (7, 10, 25, 31):
        net = QNetwork((5, k, k), 8, 4, hiddens=[8])
        c1 = math.ceil(k / 3)
        assert net.mlp[0].in_features == 40 * math.ceil(c1 / 2) ** 2 + 8


def test_feature_scaling_divides_and_clips():
    div = np.array([10, 2, 1, 1, 1, 1, 1, 1], dtype=np.float32)
    net = QNetwork((5, 7, 7), 8, 4, hiddens=[8], feature_divisor=div, feature_clip=3.0)
    seen = {}
    net.mlp.register_forward_pre_hook(lambda m, a: seen.update(x=a[0]))
    net(torch.zeros(1, 5, 7, 7), torch.tensor([[50.0, -1.0, 0, 0, 0, 0, 0, 0]]))
    assert seen["x"][0, -8:-6].tolist() == [3.0, -0.5]


def test_per_tensor_gradient_clipping():
    a = torch.nn.Parameter(torch.zeros(3))
    b = torch.nn.Parameter(torch.zeros(2))
    a.grad = torch.tensor([30.0, 40.0, 0.0])  # norm 50
    b.grad = torch.tensor([3.0, 4.0])  # norm 5: untouched
    clip_grad_per_tensor([a, b], 10.0)
    assert torch.allclose(a.grad, torch.tensor([6.0, 8.0, 0.0]))
    assert torch.allclose(b.grad, torch.tensor([3.0, 4.0]))


# ------------------------------------------------------------------------------- acting


def test_greedy_action_breaks_ties_uniformly():
    rng = np.random.default_rng(0)
    picks = [greedy_action(np.array([0.0, 1.0, 1.0, 1.0]), rng) for _ in range(3000)]
    counts = np.bincount(picks, minlength=4)
    assert counts[0] == 0
    assert np.all(np.abs(counts[1:] / 3000 - 1 / 3) < 0.03)


def _trainer_with_outputs(mu, sd, thompson, tmp_path):
    env = ContextBandit()
    tr = Trainer(toy_agent(thompson=thompson), toy_run(), env, tmp_path)
    with torch.no_grad():
        tr.online.head.bias[:4] = torch.tensor(mu)
        tr.online.head.bias[4:] = -torch.log(torch.tensor(sd))
    return tr, env.reset(seed=0)[0]


def test_thompson_sampling_independent_draws(tmp_path):
    # Equal means, sds 1 and 3 for two of the actions: P(pick) is that of the max of
    # independent N(0, s_a^2); by symmetry each of the four equal-sd... computed by sampling.
    mu, sd = [0.0] * 4, [1.0, 3.0, 1.0, 1.0]
    tr, obs = _trainer_with_outputs(mu, sd, "independent", tmp_path)
    picks = np.bincount([tr.act(obs, 0) for _ in range(4000)], minlength=4) / 4000
    rng = np.random.default_rng(1)
    want = np.bincount((rng.standard_normal((200000, 4)) * sd).argmax(1), minlength=4) / 2e5
    assert np.all(np.abs(picks - want) < 0.03)
    assert picks[0] > 0.05  # a low-sd action still gets picked: the draws are independent


def test_thompson_sampling_shared_draw_picks_extremes(tmp_path):
    # The reference's single z: the pick is the largest-sd action (z > 0) or the smallest
    # (z < 0), never one in between.
    mu, sd = [0.0] * 4, [1.0, 3.0, 2.0, 0.5]
    tr, obs = _trainer_with_outputs(mu, sd, "shared", tmp_path)
    picks = np.bincount([tr.act(obs, 0) for _ in range(2000)], minlength=4) / 2000
    assert picks[0] == 0 and picks[2] == 0
    assert abs(picks[1] - 0.5) < 0.05 and abs(picks[3] - 0.5) < 0.05


# -------------------------------------------------------------------------------- replay


def test_prioritized_sampling_follows_priorities():
    buf = ReplayBuffer(4, (1, 2, 2), 2, prioritized=True, alpha=1.0, eps=0.0)
    o = {"maps": np.zeros((1, 2, 2)), "features": np.zeros(2)}
    for i in range(4):
        buf.add(o, i, 0.0, o, False)
    buf.update_priorities(np.arange(4), np.array([1.0, 2.0, 3.0, 4.0]))
    b = buf.sample(40000, np.random.default_rng(0), beta=1.0)
    freq = np.bincount(b["actions"], minlength=4) / 40000
    assert np.allclose(freq, [0.1, 0.2, 0.3, 0.4], atol=0.01)
    # Importance weights (N P)^-beta normalised by the largest: P = 0.1 gets weight 1.
    w = {int(a): float(x) for a, x in zip(b["actions"], b["weights"], strict=False)}
    assert w[0] == pytest.approx(1.0) and w[3] == pytest.approx(0.25)


def test_replay_overwrites_the_oldest():
    buf = ReplayBuffer(3, (1, 2, 2), 2)
    o = {"maps": np.zeros((1, 2, 2)), "features": np.zeros(2)}
    for i in range(5):
        buf.add(o, i, float(i), o, False)
    assert len(buf) == 3 and sorted(buf.actions.tolist()) == [2, 3, 4]


@pytest.mark.parametrize("terminated", [False, True])
def test_n_step_transitions_by_hand(terminated, tmp_path):
    # Five steps with rewards 1..5, n = 3, gamma = 0.5; features[0] numbers the states.
    tr = Trainer(toy_agent(n_step=3, gamma=0.5), toy_run(), ContextBandit(), tmp_path)
    state = lambda t: {"maps": np.zeros((5, 7, 7)), "features": np.full(8, float(t))}  # noqa: E731
    for t in range(5):
        end = t == 4
        tr.store(state(t), t, t + 1.0, state(t + 1), terminated and end, end)
    buf = tr.buffer
    assert len(buf) == 5 and not tr._pending
    order = np.argsort(buf.features[:5, 0])
    # From state t: sum_k 0.5^k r_{t+k} over min(3, 5 - t) steps, then state min(t + 3, 5).
    want_ret = [1 + 1 + 0.75, 2 + 1.5 + 1, 3 + 2 + 1.25, 4 + 2.5, 5]
    np.testing.assert_allclose(buf.rewards[order], want_ret)
    np.testing.assert_array_equal(buf.next_features[order, 0], [3, 4, 5, 5, 5])
    np.testing.assert_array_equal(buf.horizons[order], [3, 3, 3, 2, 1])
    np.testing.assert_array_equal(buf.actions[order], [0, 1, 2, 3, 4])
    # Only the transitions that reach the terminal state are terminal.
    np.testing.assert_array_equal(buf.dones[order], [0, 0] + [float(terminated)] * 3)


def test_n_step_one_is_the_one_step_transition(tmp_path):
    tr = Trainer(toy_agent(), toy_run(), ContextBandit(), tmp_path)
    o = {"maps": np.zeros((5, 7, 7)), "features": np.zeros(8)}
    tr.store(o, 2, 0.5, o, False, False)
    assert len(tr.buffer) == 1 and tr.buffer.horizons[0] == 1 and tr.buffer.rewards[0] == 0.5


def test_n_step_adfq_learns_the_toy_problem(tmp_path):
    tr = Trainer(toy_agent(n_step=3), toy_run(total_steps=2000), ContextBandit(), tmp_path)
    tr.train()
    assert greedy_accuracy(tr.online) == 1.0


# ------------------------------------------------------------------------------ learning


@pytest.mark.parametrize("algo", ["adfq", "dqn", "ddqn"])
def test_learns_the_toy_problem(algo, tmp_path):
    env = ContextBandit()
    agent = toy_agent(algo=algo, prioritized=algo == "adfq", eps_fraction=0.3)
    tr = Trainer(agent, toy_run(total_steps=2000), env, tmp_path)
    assert greedy_accuracy(tr.online) < 1.0  # untrained: constant outputs
    summary = tr.train()
    assert summary["status"] == "finished" and summary["steps"] == 2000
    assert greedy_accuracy(tr.online) == 1.0
    # Q of the paying action ~ 1 + gamma V with V = 1 / (1 - gamma) = 2: about 2.
    with torch.no_grad():
        q = tr.online(torch.zeros(1, 5, 7, 7), torch.tensor([[1.0] + [0.0] * 7]))[0, 1]
    assert abs(float(q) - 2.0) < 0.5
    log = (tmp_path / "progress.csv").read_text().splitlines()
    assert len(log) == 1 + 200  # header + one row per 10-step episode
    assert Path(summary["model"]).is_file()


def _al_case(bayesian: bool):
    """A target network with outputs that differ across states and actions, and a batch."""
    torch.manual_seed(0)
    A, B = 4, 16
    target = QNetwork((5, 7, 7), 8, A, bayesian=bayesian, hiddens=[16], init_sd=1.0)
    for p in target.parameters():
        torch.nn.init.normal_(p, std=0.1)
    gen = np.random.default_rng(1)
    b = Batch(
        maps=torch.randn(B, 5, 7, 7),
        features=torch.randn(B, 8),
        next_maps=torch.randn(B, 5, 7, 7),
        next_features=torch.randn(B, 8),
        actions=torch.from_numpy(gen.integers(0, A, B)),
        rewards=gen.normal(size=B).astype(np.float32),
        dones=(gen.random(B) < 0.25).astype(np.float32),
        discounts=np.full(B, 0.99),
    )
    with torch.no_grad():
        mu_s = target(b.maps, b.features)[:, :A].double().numpy()
    gap = mu_s.max(axis=1) - mu_s[np.arange(B), b.actions.numpy()]
    assert gap.max() > 0.1  # the checks below are not vacuous
    return target, b, gap


@pytest.mark.parametrize("algo", ["dqn", "ddqn"])
def test_advantage_learning_lowers_each_td_target_by_alpha_times_the_gap(algo):
    # With the online outputs far above every target, the TD error is out - target > 0, so
    # |error| rises by exactly what the target falls: alpha (max_b Q-(s, b) - Q-(s, a)).
    target, b, gap = _al_case(bayesian=False)
    out = torch.full((len(gap), 4), 1000.0)
    td = {}
    for alpha in (0.0, 0.6):
        agent = AgentConfig(algo=algo, advantage_learning=alpha)
        _, td[alpha], _ = LOSSES[algo](target, target, b, agent, out)
    np.testing.assert_allclose(td[0.6].numpy() - td[0.0].numpy(), 0.6 * gap, atol=2e-4)


def test_advantage_learning_in_adfq_shifts_the_observed_target():
    # ADFQ's posterior is computed as if each reward were r - alpha * gap: the correction is on
    # the target r + gamma max Q(s', .), so it is not scaled up by the partial update.
    from attn_cli.agents.adfq import posterior_adfq
    from attn_cli.agents.losses import rho_bounds

    target, b, gap = _al_case(bayesian=True)
    agent = AgentConfig(algo="adfq", advantage_learning=0.6)
    B, A = len(gap), 4
    out = torch.zeros(B, 2 * A)
    out[:, :A] = 1000.0  # mean errors positive; rho = 0, inside the clip
    _, td, _ = LOSSES["adfq"](target, target, b, agent, out)
    lo, hi = rho_bounds(agent)
    with torch.no_grad():
        t_s = target(b.maps, b.features).double().numpy()
        t_n = target(b.next_maps, b.next_features).double().numpy()
    rows, a = np.arange(B), b.actions.numpy()
    var_s = np.exp(-2 * np.clip(t_s[:, A:], lo, hi))
    mu, var = posterior_adfq(
        t_s[rows, a],
        var_s[rows, a],
        t_n[:, :A],
        np.exp(-2 * np.clip(t_n[:, A:], lo, hi)),
        b.rewards - 0.6 * gap,
        b.discounts,
        done=b.dones,
        noise=agent.noise,
        var_floor=agent.varth,
    )
    want = (1000.0 - mu) + np.abs(0.5 * np.log(var))
    np.testing.assert_allclose(td.numpy(), want, rtol=1e-5)


@pytest.mark.parametrize("algo", ["adfq", "dqn"])
def test_advantage_learning_widens_the_gap_to_its_fixed_point(algo, tmp_path):
    # The toy task with gamma = 0.5: V = 2 everywhere, the paying action has Q = 2, the others
    # Q = 0 + gamma V = 1. Advantage learning's fixed point keeps the best action's value and puts
    # the others at (r + gamma V - alpha V) / (1 - alpha): 0 at alpha = 0.5, a gap of 2, not 1.
    agent = toy_agent(
        algo=algo, prioritized=algo == "adfq", eps_fraction=0.3, advantage_learning=0.5
    )
    tr = Trainer(agent, toy_run(total_steps=2000), ContextBandit(), tmp_path)
    tr.train()
    assert greedy_accuracy(tr.online) == 1.0
    with torch.no_grad():
        q = tr.online(torch.zeros(1, 5, 7, 7), torch.tensor([[1.0] + [0.0] * 7]))[0, :4]
    assert abs(float(q[1]) - 2.0) < 0.5
    assert abs(float(q[1] - q[[0, 2, 3]].mean()) - 2.0) < 0.5


@pytest.mark.parametrize("train_freq,gradient_steps", [(1, 1), (1, 3), (4, 2)])
def test_gradient_steps_per_training_step(train_freq, gradient_steps, tmp_path):
    # Updates happen at the steps t > learning_starts (100) with t % train_freq == 0, each
    # with gradient_steps optimizer steps: counted by hand for t in 0..299.
    agent = toy_agent(train_freq=train_freq, gradient_steps=gradient_steps)
    tr = Trainer(agent, toy_run(total_steps=300, checkpoint_every=300), ContextBandit(), tmp_path)
    tr.train()
    updates = len([t for t in range(300) if t > 100 and t % train_freq == 0])
    adam_steps = {int(s["step"]) for s in tr.optimizer.state_dict()["state"].values()}
    assert adam_steps == {updates * gradient_steps}


def test_adfq_variance_shrinks_but_stays_above_the_floor(tmp_path):
    env = ContextBandit()
    tr = Trainer(toy_agent(), toy_run(total_steps=1500), env, tmp_path)
    tr.train()
    import pandas as pd

    df = pd.read_csv(tmp_path / "progress.csv")
    sig = df["sigma_mean"].dropna().to_numpy()
    assert sig[0] > 2.0 and sig[-1] < sig[0] / 2  # from the initial 10 towards the data
    assert np.all(sig >= math.sqrt(AgentConfig().varth) * (1 - 1e-6))  # the clip holds


@pytest.mark.parametrize("centering", [0.0, 0.01])
def test_resume_continues_exactly(centering, tmp_path):
    toy_agent = lambda: _toy_agent(reward_centering=centering)  # noqa: E731
    full = Trainer(
        toy_agent(),
        toy_run(total_steps=900, checkpoint_every=300),
        ContextBandit(),
        tmp_path / "full",
    )
    full.train()
    part = Trainer(
        toy_agent(),
        toy_run(total_steps=900, checkpoint_every=300, stop_at=400),
        ContextBandit(),
        tmp_path / "part",
    )
    assert part.train()["status"] == "stopped"
    ckpt = C.load(tmp_path / "part" / "checkpoint.pt", expect=C.TRAIN_FORMAT)
    assert ckpt["step"] == 400
    again = Trainer(
        toy_agent(),
        toy_run(total_steps=900, checkpoint_every=300),
        ContextBandit(),
        tmp_path / "part",
    )
    again.load_state(ckpt)
    again.train()
    for k, v in full.online.state_dict().items():
        assert torch.equal(v, again.online.state_dict()[k]), k
    strip = lambda p: [ln.rsplit(",", 2)[0] for ln in p.read_text().splitlines()]  # noqa: E731
    assert strip(tmp_path / "full" / "progress.csv") == strip(tmp_path / "part" / "progress.csv")
    assert again.reward_mean == full.reward_mean and (full.reward_mean != 0) == (centering > 0)


# --------------------------------------------------------------------------- checkpoints


def test_bad_checkpoints_fail_cleanly(tmp_path):
    garbage = tmp_path / "garbage.pt"
    garbage.write_bytes(b"not a checkpoint")
    with pytest.raises(ValueError, match="cannot be loaded safely"):
        C.load(garbage)
    pickled = tmp_path / "pickled.pt"
    torch.save({"format": "attn-model", "obj": ContextBandit}, pickled)
    with pytest.raises(ValueError, match="cannot be loaded safely"):
        C.load(pickled)  # weights_only refuses pickled classes
    foreign = tmp_path / "foreign.pt"
    torch.save({"weights": torch.zeros(3)}, foreign)
    with pytest.raises(ValueError, match="not an attn checkpoint"):
        C.load(foreign)
    with pytest.raises(FileNotFoundError, match="does not exist"):
        C.load(tmp_path / "missing.pt")


def test_checkpoint_must_match_the_environment(tmp_path):
    from attn_cli.env.tracking_env import TargetTrackingEnv

    env2 = TargetTrackingEnv(num_targets=2)
    tr = Trainer(toy_agent(hiddens=[8]), toy_run(), env2, tmp_path)
    tr.save_model(tmp_path / "two.pt")
    pol = LearnedPolicy(checkpoint=str(tmp_path / "two.pt"))
    env1 = TargetTrackingEnv(num_targets=1)
    with pytest.raises(ValueError, match=r"num_features: checkpoint 14, environment 8.*2 target"):
        pol.reset(env1, 0)
    pol.reset(env2, 0)  # the matching environment is fine
    obs, info = env2.reset(seed=0)
    assert 0 <= pol.act(obs, info) < 12


def test_agent_config_errors_name_the_key():
    with pytest.raises(ValueError, match="agent.algo='sarsa'.*adfq"):
        AgentConfig.from_mapping({"algo": "sarsa"})
    with pytest.raises(ValueError, match=r"unknown agent key\(s\) \['lr_decay'\]"):
        AgentConfig.from_mapping({"lr_decay": 0.5})
    with pytest.raises(ValueError, match="agent.batch_size"):
        AgentConfig.from_mapping({"batch_size": 0})
    with pytest.raises(ValueError, match="agent.n_step=0: must be an integer >= 1"):
        AgentConfig.from_mapping({"n_step": 0})
    with pytest.raises(ValueError, match="agent.gradient_steps=0: must be an integer >= 1"):
        AgentConfig.from_mapping({"gradient_steps": 0})
    with pytest.raises(
        ValueError, match=r"agent.advantage_learning=1.0: must be a number in \[0, 1\)"
    ):
        AgentConfig.from_mapping({"advantage_learning": 1.0})
    with pytest.raises(ValueError, match="select"):
        RunConfig(select="worst").validate()
    with pytest.raises(ValueError, match=r"teacher='attn'.*'greedy'"):
        RunConfig(teacher="attn").validate()
    with pytest.raises(ValueError, match="teacher_fraction=0.5: must be .* only with a teacher"):
        RunConfig(teacher_fraction=0.5).validate()
    with pytest.raises(ValueError, match="teacher_options=.*empty without a teacher"):
        RunConfig(teacher_options={"discount_dist": 5}).validate()
    with pytest.raises(
        ValueError,
        match=r"teacher_options.discount=5: must be a setting of teacher=search: .*"
        r"'discount_dist'",
    ):
        RunConfig(teacher="search", teacher_options={"discount": 5}).validate()
    with pytest.raises(ValueError, match=r"teacher_options of teacher=search: .*discount_dist=-1"):
        RunConfig(teacher="search", teacher_options={"discount_dist": -1}).validate()
    # settings a subclass passes on to its parent (watch -> search -> the field planner) are
    # the teacher's too, and ARVI's planner settings go to its config
    with pytest.raises(ValueError, match=r"teacher=watch: one of .*'lost_sd'.*'edge_cost'"):
        RunConfig(teacher="watch", teacher_options={"edge": 0.5}).validate()
    RunConfig(teacher="watch", teacher_options={"edge_cost": 0.5, "view_range": 7}).validate()
    RunConfig(teacher="arvi", teacher_options={"budget_nodes": 1000, "mode": "paper"}).validate()
    with pytest.raises(ValueError, match="agent.demo_margin=-0.8: must be a number >= 0"):
        AgentConfig.from_mapping({"demo_margin": -0.8})
    with pytest.raises(
        ValueError, match=r"agent.reward_centering=1.5: must be a step size in \[0, 1\]"
    ):
        AgentConfig.from_mapping({"reward_centering": 1.5})
    with pytest.raises(ValueError, match="agent.reward_centering=0.01: .* only with gamma < 1"):
        AgentConfig.from_mapping({"reward_centering": 0.01, "gamma": 1.0})
    with pytest.raises(ValueError, match="agent.reward_centering_mode='td': must be one of"):
        AgentConfig.from_mapping({"reward_centering_mode": "td"})
    with pytest.raises(ValueError, match="agent.demo_weight='x': must be"):
        AgentConfig.from_mapping({"demo_weight": "x"})
    with pytest.raises(ValueError, match=r"agent.mirror=1.5: must be in \[0, 1\]"):
        AgentConfig.from_mapping({"mirror": 1.5})


def test_the_demonstration_loss_needs_a_teacher(tmp_path):
    with pytest.raises(ValueError, match=r"agent.demo_margin=0.8: must be 0 without a teacher"):
        Trainer(toy_agent(demo_margin=0.8), toy_run(), ContextBandit(), tmp_path)


# ---------------------------------------------------------------- protocol and selection


class RecordingBandit(ContextBandit):
    """The toy task, recording each reset's options."""

    def __init__(self):
        super().__init__()
        self.options = []

    def reset(self, *, seed=None, options=None):
        self.options.append(options)
        return super().reset(seed=seed, options=options)


@pytest.mark.parametrize("fraction", [1.0, 0.3])
def test_a_teacher_acts_in_its_share_of_the_episodes(fraction, tmp_path, monkeypatch):
    # The learner's own act() runs only in the episodes the teacher does not take: all of
    # them at fraction 1; at 0.3, the learner's episodes out of 150 are Binomial(150, 0.7).
    calls = []
    orig = Trainer.act
    monkeypatch.setattr(Trainer, "act", lambda self, obs, t: calls.append(t) or orig(self, obs, t))
    run = toy_run(total_steps=1500, teacher="random", teacher_fraction=fraction)
    tr = Trainer(toy_agent(), run, ContextBandit(), tmp_path)
    tr.train()
    assert len(calls) % 10 == 0  # whole episodes
    learner_episodes = len(calls) // 10
    if fraction == 1.0:
        assert learner_episodes == 0
    else:
        sd = math.sqrt(150 * 0.7 * 0.3)
        assert abs(learner_episodes - 105) < 4 * sd


def test_the_teacher_is_built_with_its_options(tmp_path):
    # teacher_options are the teacher's own settings, as agent.KEY=VALUE sets them for
    # `attn eval agent=NAME`; without them the teacher has its defaults.
    from attn_cli.policies.baselines import GreedyPolicy

    run = toy_run(teacher="greedy", teacher_fraction=0.5, teacher_options={"standoff": 3.5})
    tr = Trainer(toy_agent(), run, ContextBandit(), tmp_path / "a")
    assert isinstance(tr.teacher, GreedyPolicy)
    assert tr.teacher.standoff == 3.5 and tr.teacher.heading_weight == 2.0
    plain = Trainer(
        toy_agent(),
        toy_run(teacher="greedy", teacher_fraction=0.5),
        ContextBandit(),
        tmp_path / "b",
    )
    assert plain.teacher.standoff == 2.0


def test_learning_off_policy_from_a_random_teacher(tmp_path):
    # Q-learning is off-policy: from the random teacher's transitions alone (the learner never
    # acts) it still finds the paying action of the toy task.
    run = toy_run(total_steps=2000, teacher="random", teacher_fraction=1.0)
    tr = Trainer(toy_agent(), run, ContextBandit(), tmp_path)
    tr.train()
    assert greedy_accuracy(tr.online) == 1.0


@pytest.mark.parametrize("p", [None, 0.0, 0.3, 1.0])
def test_frozen_fraction_sets_each_training_episode(p, tmp_path):
    env = RecordingBandit()
    agent = toy_agent(learning_starts=10**6)  # the protocol only: no learning needed
    Trainer(agent, toy_run(total_steps=3000, frozen_fraction=p), env, tmp_path).train()
    env.options = env.options[:300]  # every episode's reset, the first included
    if p is None:
        assert all(o is None for o in env.options)  # env.frozen decides
        return
    frozen = np.array([o["frozen"] for o in env.options])
    # Bernoulli(p) over 300 episodes: within 4 standard deviations
    assert abs(frozen.mean() - p) <= 4 * math.sqrt(p * (1 - p) / 300) + 1e-12


def test_episode_mix_starts_its_share_of_episodes_as_each_task(tmp_path):
    from attn_cli.evaluation.tasks import load_task

    env = RecordingBandit()
    agent = toy_agent(learning_starts=10**6)  # the protocol only: no learning needed
    mix = {"in_sight": 0.0, "navigation": 0.2, "discovery": 0.3}
    run = toy_run(total_steps=4000, episode_mix=mix, frozen_fraction=0.5)
    Trainer(agent, run, env, tmp_path).train()
    options = env.options[:400]  # every episode's reset, the first included
    nav, disc = (load_task(t).start_options() for t in ("navigation", "discovery"))
    assert list(disc["b2t_dist"]) == [15.0, 20.0] and disc["frozen"] is True
    assert not {"q", "q_b", "nu_max"} & set(disc)  # the training env's target model stays
    kinds = ["nav" if o == nav else "disc" if o == disc else "rest" for o in options]
    # Multinomial(400; 0.2, 0.3, 0.5): each count within 4 standard deviations
    for kind, p in (("nav", 0.2), ("disc", 0.3), ("rest", 0.5)):
        assert abs(kinds.count(kind) / 400 - p) <= 4 * math.sqrt(p * (1 - p) / 400)
    # the other episodes are the training env's, frozen with frozen_fraction's probability
    rest = [o for o, k in zip(options, kinds, strict=True) if k == "rest"]
    assert all(set(o) == {"frozen"} for o in rest)
    share = np.mean([o["frozen"] for o in rest])
    assert abs(share - 0.5) <= 4 * math.sqrt(0.25 / len(rest))


def test_episode_mix_starts_reach_the_simulator():
    from attn_cli.env.tracking_env import TargetTrackingEnv
    from attn_cli.evaluation.tasks import load_task

    env = TargetTrackingEnv(map="dynamic")  # the training env: q = 0.5, nu_max = 3.5
    options = load_task("discovery").start_options()
    for seed in range(20):
        env.reset(seed=seed, options=options)
        a2b = np.linalg.norm(env.belief_mean[0, :2] - env.agent[:2])
        b2t = np.linalg.norm(env.targets[0, :2] - env.belief_mean[0, :2])
        assert 3.0 <= a2b <= 10.0 and 15.0 <= b2t <= 20.0
        # the target lies beyond the belief: within 90 degrees of the agent -> belief line
        away = env.belief_mean[0, :2] - env.agent[:2]
        assert np.dot(env.targets[0, :2] - env.belief_mean[0, :2], away) >= -1e-9
        assert env.q == 0.5 and env.nu_max == 3.5 and not env.discovered.any()


def test_frozen_fraction_reaches_the_simulator():
    from attn_cli.env.tracking_env import TargetTrackingEnv

    env = TargetTrackingEnv(map="empty")
    env.reset(seed=3, options={"frozen": True})
    assert not env.discovered.any()
    start = env.targets.copy()
    for _ in range(5):
        env.step(11)  # stand still
    if not env.discovered.any():
        assert np.allclose(env.targets[:, :2], start[:, :2])
    env.reset(seed=3, options={"frozen": False})
    assert env.discovered.all()


def test_select_online_keeps_the_best_mean_online_return(tmp_path):
    run = toy_run(total_steps=1500, select="online")
    t = Trainer(toy_agent(), run, ContextBandit(), tmp_path)
    s = t.train()
    prog = __import__("pandas").read_csv(tmp_path / "progress.csv")
    # The reference's rule: mean of the last 100 returns, after warm-up and 10 episodes.
    best, best_step = -math.inf, None
    for i in range(len(prog)):
        if prog.step[i] <= 100 or i + 1 < 10:
            continue
        m = prog["return"][max(0, i - 99) : i + 1].mean()
        if m > best:
            best, best_step = m, int(prog.step[i])
    assert s["best_online_return"] == pytest.approx(best, rel=1e-6)
    assert s["model_step"] == best_step
    chosen = C.load(tmp_path / "model.pt")
    assert int(chosen["step"]) == best_step
    assert int(C.load(tmp_path / "last.pt")["step"]) == 1500


def test_validation_score_charges_collisions(tmp_path):
    from attn_cli.agents.validation import make_evaluator

    cfg = {"q": 0.5, "nu_max": 3.5}
    free = make_evaluator(["navigation"], 2, cfg, collision_cost=0.0)
    costly = make_evaluator(["navigation"], 2, cfg, collision_cost=0.5)

    class Forward:  # drive straight at 3 m/s: collides on most maps
        name = "forward"

        def reset(self, env, seed):
            pass

        def act(self, obs, info):
            return 1

    rows0, s0 = free(Forward())
    rows1, s1 = costly(Forward())
    assert rows0 == rows1
    assert s0 == pytest.approx(rows0[0]["discovered"])
    assert s1 == pytest.approx(s0 - 0.5 * rows0[0]["collisions"])


def test_a_checkpoint_from_before_the_dueling_option_resumes_with_its_plain_head(tmp_path):
    agent = toy_agent(dueling=False)
    tr = Trainer(agent, toy_run(total_steps=500), ContextBandit(), tmp_path, config={})
    tr.train()
    ckpt = C.load(tmp_path / "checkpoint.pt")
    import json

    old = {"agent": {k: v for k, v in vars(agent).items() if k != "dueling"}}
    ckpt["config"] = json.dumps(old)
    cfg = C.config_of(ckpt)
    assert cfg["agent"]["dueling"] is False  # what that run had
    assert AgentConfig.from_mapping(cfg["agent"]).dueling is False


# ----------------------------------------------------------- learning from demonstrations


def test_large_margin_loss_by_hand():
    # max_a [q(a) + 0.8 [a != a_E]] - q(a_E), row by row, and its gradient.
    q = torch.tensor([[1.0, 2.0, 0.5], [1.0, 2.0, 0.5], [1.0, 2.0, 0.5], [3.0, 2.0, 2.1]])
    q.requires_grad_(True)
    a = torch.tensor([0, 1, 2, 0])
    loss = large_margin(q, a, 0.8)
    # row 0: max(1, 2.8, 1.3) - 1; row 1: max(1.8, 2, 1.3) - 2; row 2: max(1.8, 2.8, 0.5) - 0.5;
    # row 3: the demonstrated action leads by 0.9 > 0.8, no loss
    np.testing.assert_allclose(loss.detach().numpy(), [1.8, 0.0, 2.3, 0.0], atol=1e-6)
    loss.sum().backward()
    np.testing.assert_array_equal(q.grad.numpy(), [[-1, 1, 0], [0, 0, 0], [0, 1, -1], [0, 0, 0]])


def test_demo_loss_variants_by_hand():
    # The hinge sums max(0, q(a) + 0.8 - q(a_E)) over the other actions; the cross-entropy is
    # log sum_a exp(q(a) + 0.8 [a != a_E]) - q(a_E), always above DQfD's maximum.
    q = torch.tensor([[1.0, 2.0, 0.5], [3.0, 2.0, 2.1]], requires_grad=True)
    a = torch.tensor([0, 0])
    hinge = hinge_every(q, a, 0.8)
    # row 0: (2 + 0.8 - 1) + (0.5 + 0.8 - 1); row 1: both others trail by more than 0.8
    np.testing.assert_allclose(hinge.detach().numpy(), [1.8 + 0.3, 0.0], atol=1e-6)
    hinge.sum().backward()
    np.testing.assert_array_equal(q.grad.numpy(), [[-2, 1, 1], [0, 0, 0]])
    ce = margin_cross_entropy(q, a, 0.8).detach().numpy()
    by_hand = [
        np.log(np.exp(1.0) + np.exp(2.8) + np.exp(1.3)) - 1.0,
        np.log(np.exp(3.0) + np.exp(2.8) + np.exp(2.9)) - 3.0,
    ]
    np.testing.assert_allclose(ce, by_hand, rtol=1e-6)
    assert np.all(ce > large_margin(q, a, 0.8).detach().numpy())


class AlwaysThree(Policy):
    """A teacher that always takes action 3, which never pays on the toy task."""

    def act(self, obs, info):
        return 3


@pytest.mark.parametrize("algo, margins", [("adfq", (0.0, 0.8)), ("dqn", (0.8,))])
def test_the_demonstration_loss_makes_the_teachers_action_lead(algo, margins, tmp_path):
    # A teacher acts in half the episodes and always takes the unpaid action 3. Without the
    # loss the learner still finds the paying actions from its own episodes; with it (weight
    # 5, margin 0.8) the teacher's action leads in both contexts, as DQfD's loss intends, by
    # about the margin. (The control without the loss runs once: the toy runs are slow.)
    results = {}
    for margin in margins:
        agent = toy_agent(algo=algo, eps_fraction=0.3, demo_margin=margin, demo_weight=5.0)
        run = toy_run(total_steps=2000, teacher="random", teacher_fraction=0.5)
        tr = Trainer(agent, run, ContextBandit(), tmp_path / f"{algo}_{margin}")
        tr.teacher = AlwaysThree()
        tr.train()
        experts = tr.buffer.experts[: len(tr.buffer)]
        taken = tr.buffer.actions[: len(tr.buffer)]
        assert np.all(taken[experts == 1] == 3)  # flags mark the teacher's transitions
        assert abs(experts.mean() - 0.5) < 0.15  # about half the episodes (20 of them here)
        maps, feats = torch.zeros(2, 5, 7, 7), torch.zeros(2, 8)
        feats[0, 0], feats[1, 0] = 1.0, -1.0
        with torch.no_grad():
            results[margin] = tr.online(maps, feats)[:, :4].numpy()
    if 0.0 in results:
        assert greedy_accuracy_of(results[0.0]) == 1.0
    q = results[0.8]
    assert np.all(q.argmax(axis=1) == 3)
    lead = q[:, 3] - np.delete(q, 3, axis=1).max(axis=1)
    assert np.all(lead > 0.4) and np.all(lead < 1.6)


def greedy_accuracy_of(q: np.ndarray) -> float:
    return float(np.mean([q[0].argmax() == 1, q[1].argmax() == 2]))


def test_replay_keeps_the_teacher_flags_through_a_checkpoint():
    buf = ReplayBuffer(4, (1, 2, 2), 2)
    o = {"maps": np.zeros((1, 2, 2)), "features": np.zeros(2)}
    for i in range(3):
        buf.add(o, i, 0.0, o, False, expert=i == 1, blocked=5 * i)
    state = buf.state_dict()
    again = ReplayBuffer(4, (1, 2, 2), 2)
    again.load_state_dict(state)
    np.testing.assert_array_equal(again.blocked[:3], [0, 5, 10])
    before_masks = ReplayBuffer(4, (1, 2, 2), 2)  # saved before the masks were recorded
    before_masks.load_state_dict({k: v for k, v in state.items() if k != "blocked"})
    np.testing.assert_array_equal(before_masks.blocked[:3], [0, 0, 0])
    np.testing.assert_array_equal(again.experts[:3], [0, 1, 0])
    np.testing.assert_array_equal(again.labels[:3], [-1, 1, -1])  # the teacher's own action
    old = {k: v for k, v in state.items() if k not in ("experts", "labels")}  # from before
    older = ReplayBuffer(4, (1, 2, 2), 2)
    older.load_state_dict(old)
    np.testing.assert_array_equal(older.experts[:3], [0, 0, 0])
    np.testing.assert_array_equal(older.labels[:3], [-1, -1, -1])
    no_labels = {k: v for k, v in state.items() if k != "labels"}  # flags, but no labels yet
    flagged = ReplayBuffer(4, (1, 2, 2), 2)
    flagged.load_state_dict(no_labels)
    np.testing.assert_array_equal(flagged.labels[:3], [-1, 1, -1])
    assert buf.sample(8, np.random.default_rng(0))["experts"].shape == (8,)


# ------------------------------------------------------------------------ reward centering


class OffsetBandit(ContextBandit):
    """The toy task with every reward lowered by ``offset``."""

    def __init__(self, offset: float):
        super().__init__()
        self.offset = offset

    def step(self, action):
        obs, r, term, trunc, info = super().step(action)
        return obs, r - self.offset, term, trunc, info


def test_reward_centering_tracks_the_mean_reward_and_shifts_the_targets(tmp_path, monkeypatch):
    # r_bar is the exponential moving average of the rewards, computed here by hand; the loss
    # sees r - r_bar on one-step and R_n - r_bar (1 - gamma^n) / (1 - gamma) on n-step rewards.
    seen = []
    orig = LOSSES["dqn"]

    def spy(online, target, b, agent, out):
        seen.append((b.rewards.copy(), b.discounts.copy()))
        return orig(online, target, b, agent, out)

    monkeypatch.setitem(LOSSES, "dqn", spy)
    beta, gamma = 0.05, 0.5
    agent = toy_agent(algo="dqn", reward_centering=beta, gamma=gamma, n_step=2, learning_starts=50)
    env = OffsetBandit(3.0)
    tr = Trainer(agent, toy_run(total_steps=100), env, tmp_path)
    rewards = []
    orig_step = env.step
    monkeypatch.setattr(env, "step", lambda a: (lambda o: rewards.append(o[1]) or o)(orig_step(a)))
    raw = []
    orig_sample = tr.buffer.sample
    monkeypatch.setattr(
        tr.buffer, "sample", lambda *a, **k: (lambda b: raw.append(b) or b)(orig_sample(*a, **k))
    )
    means = []
    orig_learn = tr.learn
    monkeypatch.setattr(tr, "learn", lambda t: means.append(tr.reward_mean) or orig_learn(t))
    tr.train()
    r_bar = 0.0
    for r in rewards:
        r_bar += beta * (r - r_bar)
    assert tr.reward_mean == pytest.approx(r_bar, rel=1e-12)
    assert len(seen) == len(raw) == len(means) > 0
    for (got, disc), b, m in zip(seen, raw, means, strict=True):
        want = b["rewards"] - m * (1 - disc) / (1 - gamma)
        np.testing.assert_allclose(got, want, rtol=1e-5, atol=1e-5)
        assert set(np.round(disc, 6)) <= {0.5, 0.25}  # one- and two-step transitions


def test_reward_centering_removes_the_shared_offset_and_keeps_the_policy(tmp_path):
    # Every reward 20 lower (gamma 0.5): uncentred values sit near (1 - 20) / (1 - 0.5) = -38;
    # centred, the paying action's value is about its reward above the mean, within 1 of 0,
    # the unpaid actions about 1 below it, and the policy is the same. The simple variant
    # shifts the rewards before any loss sees them, so ADFQ alone runs it here (the value
    # variant, which reads each loss's errors, runs with both below).
    agent = toy_agent(algo="adfq", eps_fraction=0.3, reward_centering=0.01)
    tr = Trainer(agent, toy_run(total_steps=2000), OffsetBandit(20.0), tmp_path)
    tr.train()
    assert greedy_accuracy(tr.online) == 1.0
    # rewards are -19 (paying) or -20: r_bar near -19 says the learner mostly pays
    assert tr.reward_mean > -19.1
    with torch.no_grad():
        q = tr.online(torch.zeros(1, 5, 7, 7), torch.tensor([[1.0] + [0.0] * 7]))[0, :4].numpy()
    assert abs(q[1]) < 1.0
    assert 0.6 < q[1] - np.delete(q, 1).max() < 1.4


def test_value_based_centering_moves_r_bar_with_the_mean_td_error(tmp_path, monkeypatch):
    # r_bar += beta * mean(delta * (1 - gamma) / (1 - gamma^n)) after every gradient step, delta
    # the signed error of the mean Q (|delta| is DQN's TD error); rewards alone do not move it.
    seen = []
    orig = LOSSES["dqn"]

    def spy(online, target, b, agent, out):
        res = orig(online, target, b, agent, out)
        seen.append((res[2]["delta"].copy(), res[1].numpy().copy(), b.discounts.copy()))
        return res

    monkeypatch.setitem(LOSSES, "dqn", spy)
    beta, gamma = 0.05, 0.5
    agent = toy_agent(
        algo="dqn", reward_centering=beta, reward_centering_mode="value", gamma=gamma, n_step=2
    )
    tr = Trainer(agent, toy_run(total_steps=300), OffsetBandit(3.0), tmp_path)
    tr.train()
    r_bar = 0.0
    for delta, td, disc in seen:
        np.testing.assert_allclose(np.abs(delta), td, rtol=1e-5, atol=1e-6)
        r_bar += beta * float(np.mean(delta * (1 - gamma) / (1 - disc)))
    assert len(seen) == 300 - 100 - 1 and tr.reward_mean == pytest.approx(r_bar, rel=1e-9)
    assert tr.reward_mean < -0.5  # the rewards are -3 or -2: the errors pulled it down


@pytest.mark.parametrize("algo", ["adfq", "dqn"])
def test_value_based_centering_centres_the_values(algo, tmp_path):
    # As the simple variant: values near 0 instead of -38, the same policy.
    agent = toy_agent(
        algo=algo, eps_fraction=0.3, reward_centering=0.1, reward_centering_mode="value"
    )
    tr = Trainer(agent, toy_run(total_steps=2000), OffsetBandit(20.0), tmp_path)
    tr.train()
    assert greedy_accuracy(tr.online) == 1.0
    with torch.no_grad():
        q = tr.online(torch.zeros(1, 5, 7, 7), torch.tensor([[1.0] + [0.0] * 7]))[0, :4].numpy()
    assert abs(q[1]) < 2.0 and -20 < tr.reward_mean < -18
    assert 0.6 < q[1] - np.delete(q, 1).max() < 1.4


# ------------------------------------------------------------- DQfD's demonstration phase


def test_replay_keeps_its_reserved_part_for_good():
    # Capacity 5 with 2 reserved: after 8 additions the first 2 stay and the other 3 slots
    # hold the newest 3 (5, 6, 7), oldest overwritten first.
    buf = ReplayBuffer(5, (1, 2, 2), 2, reserved=2)
    o = {"maps": np.zeros((1, 2, 2)), "features": np.zeros(2)}
    for i in range(8):
        buf.add(o, i, 0.0, o, False, expert=i < 2)
    assert len(buf) == 5 and buf.actions[:2].tolist() == [0, 1]
    assert sorted(buf.actions[2:].tolist()) == [5, 6, 7]
    again = ReplayBuffer(5, (1, 2, 2), 2, reserved=2)
    again.load_state_dict(buf.state_dict())
    again.add(o, 8, 0.0, o, False)  # continues where it left off: replaces 5
    assert again.actions.tolist()[:2] == [0, 1] and sorted(again.actions[2:].tolist()) == [6, 7, 8]
    with pytest.raises(ValueError, match=r"holds 5 transitions \(2 kept for good\).*\(0\)"):
        ReplayBuffer(5, (1, 2, 2), 2).load_state_dict(buf.state_dict())
    plain_buf = ReplayBuffer(4, (1, 2, 2), 2)
    plain_buf.add(o, 1, 0.0, o, False)
    old = plain_buf.state_dict()
    old["meta"] = old["meta"][:3]  # a checkpoint from before the reserved part
    ReplayBuffer(4, (1, 2, 2), 2).load_state_dict(old)
    with pytest.raises(ValueError, match=r"reserved must be in \[0, 3\)"):
        ReplayBuffer(3, (1, 2, 2), 2, reserved=3)


def test_demonstrations_come_first_and_stay(tmp_path):
    # 155 teacher steps (15 whole episodes of 10 and half of one) fill the reserved part;
    # 1,000 learner steps later, with room for 300 more, they are all still there, the
    # teacher's action 3 and flagged, and none of the learner's transitions is flagged.
    run = toy_run(total_steps=1000, teacher="random", demo_steps=155)
    tr = Trainer(toy_agent(buffer_size=300), run, ContextBandit(), tmp_path)
    tr.teacher = AlwaysThree()
    tr.train()
    assert tr.buffer.capacity == 455 and len(tr.buffer) == 455
    assert np.all(tr.buffer.actions[:155] == 3) and np.all(tr.buffer.experts[:155] == 1)
    assert np.all(tr.buffer.experts[155:] == 0)
    record = __import__("json").loads((tmp_path / "pretrain.json").read_text())
    assert record["demonstrations"]["episodes"] == 16 and record["pretrain_steps"] == 0


def test_pretraining_alone_makes_the_teachers_action_lead(tmp_path):
    # With learning_starts beyond the run, only the pre-training learns: 400 gradient steps
    # on 200 steps of a teacher that always takes the unpaid action 3, with the margin loss
    # (weight 5, margin 0.8). Its action then leads in both contexts by at least about the
    # margin (the loss stops pushing there; nothing pulls the unseen actions back up);
    # without pre-training the untrained network has no such lead.
    leads = {}
    for steps in (0, 400):
        agent = toy_agent(demo_margin=0.8, demo_weight=5.0, learning_starts=10**6)
        run = toy_run(total_steps=10, teacher="random", demo_steps=200, pretrain_steps=steps)
        tr = Trainer(agent, run, ContextBandit(), tmp_path / str(steps))
        tr.teacher = AlwaysThree()
        tr.train()
        maps, feats = torch.zeros(2, 5, 7, 7), torch.zeros(2, 8)
        feats[0, 0], feats[1, 0] = 1.0, -1.0
        with torch.no_grad():
            q = tr.online(maps, feats)[:, :4].numpy()
        leads[steps] = q[:, 3] - np.delete(q, 3, axis=1).max(axis=1)
    assert np.all(leads[400] > 0.7)
    assert np.all(leads[0] < 0.4)


def test_pretraining_without_td_learns_the_demonstration_loss_alone(tmp_path):
    # pretrain_td=false: the pre-training's gradient is the hinge's alone. The -log sigma
    # outputs of Deep ADFQ (the head's last A rows), which only the TD loss trains, stay as
    # initialised, and so do the replay's priorities (no TD error to set them); with TD they
    # move. The teacher's action 3 leads in both contexts either way.
    rows = {}
    for td in (False, True):
        agent = toy_agent(demo_margin=0.8, demo_weight=5.0, demo_loss="hinge")
        agent.learning_starts = 10**6
        run = toy_run(total_steps=10, teacher="random", demo_steps=200, pretrain_steps=300)
        run.pretrain_td = td
        tr = Trainer(agent, run, ContextBandit(), tmp_path / str(td))
        tr.teacher = AlwaysThree()
        before = tr.online.head.weight[4:].detach().clone()
        tr.train()
        rows[td] = torch.equal(before, tr.online.head.weight[4:].detach())
        # pretrain.json's curve: 50 chunks of 6 steps; its first 5 are the first tenth
        record = __import__("json").loads((tmp_path / str(td) / "pretrain.json").read_text())
        curve = np.array(record["loss_curve"])
        assert curve.shape == (50, 2) and curve[0, 0] == 6 and curve[-1, 0] == 300
        assert np.isclose(curve[:5, 1].mean(), record["loss_first_tenth"])
        assert curve[-5:, 1].mean() < curve[:5, 1].mean()
        priorities = tr.buffer.priorities[:200]
        assert np.all(priorities == priorities[0]) != td
        maps, feats = torch.zeros(2, 5, 7, 7), torch.zeros(2, 8)
        feats[0, 0], feats[1, 0] = 1.0, -1.0
        with torch.no_grad():
            q = tr.online(maps, feats)[:, :4].numpy()
        assert np.all(q[:, 3] - np.delete(q, 3, axis=1).max(axis=1) > 0.7)
    assert rows == {False: True, True: False}


def test_resume_with_demonstrations_continues_exactly(tmp_path):
    # The reserved part and the pre-trained weights travel in the checkpoint: a run stopped
    # at step 400 and resumed ends with the weights of the uninterrupted run.
    kw = dict(total_steps=900, checkpoint_every=300, teacher="random", demo_steps=150)
    kw.update(pretrain_steps=50, teacher_fraction=0.2)
    agent = lambda: _toy_agent(buffer_size=200, demo_margin=0.8)  # noqa: E731
    full = Trainer(agent(), toy_run(**kw), ContextBandit(), tmp_path / "full")
    full.train()
    part = Trainer(agent(), toy_run(stop_at=400, **kw), ContextBandit(), tmp_path / "part")
    assert part.train()["status"] == "stopped"
    again = Trainer(agent(), toy_run(**kw), ContextBandit(), tmp_path / "part")
    again.load_state(C.load(tmp_path / "part" / "checkpoint.pt", expect=C.TRAIN_FORMAT))
    again.train()
    for k, v in full.online.state_dict().items():
        assert torch.equal(v, again.online.state_dict()[k]), k
    np.testing.assert_array_equal(full.buffer.actions, again.buffer.actions)


def test_demonstration_settings_are_checked(tmp_path):
    with pytest.raises(ValueError, match="demo_steps=100: must be 0 without a teacher"):
        RunConfig(demo_steps=100).validate()
    with pytest.raises(ValueError, match="pretrain_steps=5: must be 0 without demonstrations"):
        RunConfig(teacher="random", pretrain_steps=5).validate()
    with pytest.raises(ValueError, match=r"demo_steps=-1: must be an integer >= 0"):
        RunConfig(teacher="random", demo_steps=-1).validate()
    with pytest.raises(ValueError, match=r"agent.demo_loss='max': must be one of \['margin'"):
        AgentConfig.from_mapping({"demo_loss": "max"})
    with pytest.raises(ValueError, match="pretrain_td=False: must be true unless pre-training"):
        Trainer(
            toy_agent(),
            toy_run(teacher="random", demo_steps=20, pretrain_steps=5, pretrain_td=False),
            ContextBandit(),
            tmp_path / "no_loss",
        )
    # demonstrations alone (no teacher online) are enough for the margin loss
    Trainer(
        toy_agent(demo_margin=0.8),
        toy_run(teacher="random", demo_steps=20),
        ContextBandit(),
        tmp_path,
    )


def test_teacher_labels_teach_where_only_the_learner_acts(tmp_path):
    # The teacher never acts (teacher_fraction 0) but labels every state the learner visits
    # with its action 3: the replay holds the learner's varied actions, each labelled 3, and
    # the margin loss (weight 5, margin 0.8) makes action 3 lead in both contexts, though the
    # learner's own transitions show it never pays.
    agent = toy_agent(demo_margin=0.8, demo_weight=5.0)
    run = toy_run(total_steps=1500, teacher="random", teacher_labels=True)
    tr = Trainer(agent, run, ContextBandit(), tmp_path)
    tr.teacher = AlwaysThree()
    tr.train()
    n = len(tr.buffer)
    assert np.all(tr.buffer.labels[:n] == 3) and np.all(tr.buffer.experts[:n] == 0)
    assert len(set(tr.buffer.actions[:n].tolist())) == 4  # the learner explored
    maps, feats = torch.zeros(2, 5, 7, 7), torch.zeros(2, 8)
    feats[0, 0], feats[1, 0] = 1.0, -1.0
    with torch.no_grad():
        q = tr.online(maps, feats)[:, :4].numpy()
    assert np.all(q.argmax(axis=1) == 3)
    with pytest.raises(ValueError, match="teacher_labels=True: must be false without a teacher"):
        RunConfig(teacher_labels=True).validate()


class WallNextToThePath(ContextBandit):
    """A toy task only a learner's mistakes reach: at the path (features[0] = +1) action 1
    keeps the robot there and any other action takes it to the wall (-1); at the wall only
    action 2 leads back, every other action stays there and counts as a collision."""

    def reset(self, *, seed=None, options=None):
        gym.Env.reset(self, seed=seed)
        self.t, self.context, self.collisions = 0, 1.0, 0
        return self._obs(), {"num_collisions": 0}

    def step(self, action):
        if self.context > 0:
            self.context = 1.0 if int(action) == 1 else -1.0
        elif int(action) == 2:
            self.context = 1.0
        else:
            self.collisions += 1
        self.t += 1
        return self._obs(), 0.0, False, self.t >= 10, {"num_collisions": self.collisions}


class KeepsToThePath(Policy):
    """The teacher of WallNextToThePath: action 1 on the path, action 2 at the wall."""

    def act(self, obs, info):
        return 1 if obs["features"][0] > 0 else 2


def test_dagger_rounds_label_the_states_only_the_learner_reaches(tmp_path):
    # The teacher never leaves the path, so its 100 demonstrations say nothing about the
    # wall. The pre-trained network acts with epsilon 0.3 in each DAgger round, reaches the
    # wall and gets the teacher's label 2 there: after two rounds action 2 leads at the wall
    # by about the margin (with none it does not), the second round's learner collides less
    # than the first's, and the permanent part holds the 100 demonstrations (the teacher's
    # actions) and the 2 x 100 learner steps (its own actions, the teacher's labels).
    leads, trainers = {}, {}
    for rounds in (0, 2):
        agent = toy_agent(demo_margin=0.8, demo_weight=5.0, learning_starts=10**6, test_eps=0.3)
        run = toy_run(
            total_steps=10, teacher="random", demo_steps=100, pretrain_steps=300,
            dagger_rounds=rounds,
        )  # fmt: skip
        tr = Trainer(agent, run, WallNextToThePath(), tmp_path / str(rounds))
        tr.teacher = KeepsToThePath()
        tr.train()
        maps, feats = torch.zeros(1, 5, 7, 7), torch.full((1, 8), 0.0)
        feats[0, 0] = -1.0
        with torch.no_grad():
            q = tr.online(maps, feats)[0, :4].numpy()
        leads[rounds] = q[2] - np.delete(q, 2).max()
        trainers[rounds] = tr
    assert leads[2] > 0.6 and leads[0] < 0.3
    buf = trainers[2].buffer
    assert buf.reserved == 300 and trainers[0].buffer.reserved == 100
    assert np.all(buf.experts[:100] == 1) and np.all(buf.actions[:100] == 1)
    assert np.all(buf.experts[100:300] == 0)
    at_wall = buf.features[100:300, 0] < 0
    assert at_wall.sum() > 20  # the learner reached the wall
    np.testing.assert_array_equal(buf.labels[100:300], np.where(at_wall, 2, 1))
    assert np.any(buf.actions[100:300] != buf.labels[100:300])  # its own actions
    record = __import__("json").loads((tmp_path / "2" / "pretrain.json").read_text())
    first, second = record["dagger_rounds"]
    assert first["actor"] == "learner" and first["episodes"] == 10
    assert second["mean_collisions"] < first["mean_collisions"]
    assert record["loss_curve"][-1][0] == 900  # three fits of 300 steps


def test_dagger_settings_are_checked(tmp_path):
    with pytest.raises(ValueError, match="dagger_rounds=1: must be 0 without pre-training"):
        RunConfig(teacher="random", demo_steps=20, dagger_rounds=1).validate()
    with pytest.raises(ValueError, match=r"dagger_rounds=-1: must be an integer >= 0"):
        RunConfig(teacher="random", demo_steps=20, pretrain_steps=5, dagger_rounds=-1).validate()
    for bad in (0, -3, 2.5, True, "10"):
        with pytest.raises(ValueError, match=r"dagger_steps=.*: must be null \(demo_steps\) or an"):
            RunConfig(
                teacher="random", demo_steps=20, pretrain_steps=5, dagger_rounds=1,
                dagger_steps=bad,
            ).validate()  # fmt: skip
    with pytest.raises(ValueError, match="dagger_rounds=2: must be 0 without a demonstration"):
        Trainer(
            toy_agent(),
            toy_run(teacher="random", demo_steps=20, pretrain_steps=5, dagger_rounds=2),
            ContextBandit(),
            tmp_path,
        )


def test_dagger_steps_sets_the_length_of_each_round(tmp_path):
    # 30 demonstrations, then two rounds of 12 learner steps: 54 permanent transitions, the
    # first 30 the teacher's own, and pretrain.json counts 12 steps per round.
    agent = toy_agent(demo_margin=0.8, learning_starts=10**6)
    run = toy_run(
        total_steps=5, teacher="random", demo_steps=30, pretrain_steps=5, dagger_rounds=2,
        dagger_steps=12,
    )  # fmt: skip
    assert run.permanent_steps == 54 and run.round_steps == 12
    tr = Trainer(agent, run, WallNextToThePath(), tmp_path)
    tr.teacher = KeepsToThePath()
    tr.train()
    buf = tr.buffer
    assert buf.reserved == 54
    assert np.all(buf.experts[:30] == 1) and np.all(buf.experts[30:54] == 0)
    assert np.all(buf.labels[:54] >= 0)
    record = __import__("json").loads((tmp_path / "pretrain.json").read_text())
    assert record["demonstrations"]["steps"] == 30
    assert [r["steps"] for r in record["dagger_rounds"]] == [12, 12]
    assert RunConfig(demo_steps=30, dagger_rounds=2).permanent_steps == 90  # null: demo_steps


class AdvisesOtherwise(Policy):
    """A teacher whose memory matters: it acts 1, and advises 2 at a state it did not reach."""

    def act(self, obs, info):
        return 1

    def advise(self, obs, info):
        return 2


@pytest.mark.parametrize("memory", [True, False])
def test_teacher_memory_picks_how_the_learners_states_are_labelled(memory, tmp_path):
    # DAgger rounds and teacher_labels both label the learner's states: from the teacher's
    # memory (act, 1) by default, as if it had just arrived (advise, 2) with
    # teacher_memory=false. The teacher's own demonstrations always carry its actions.
    agent = toy_agent(demo_margin=0.8, learning_starts=10**6)
    run = toy_run(
        total_steps=30, teacher="random", demo_steps=20, pretrain_steps=5, dagger_rounds=1,
        teacher_labels=True, teacher_memory=memory,
    )  # fmt: skip
    tr = Trainer(agent, run, WallNextToThePath(), tmp_path)
    tr.teacher = AdvisesOtherwise()
    tr.train()
    buf, n = tr.buffer, len(tr.buffer)
    assert n == 70 and buf.reserved == 40
    assert np.all(buf.labels[:20] == 1) and np.all(buf.actions[:20] == 1)
    np.testing.assert_array_equal(buf.labels[20:n], 1 if memory else 2)
    with pytest.raises(ValueError, match="teacher_memory='no': must be true or false"):
        RunConfig(teacher_memory="no").validate()


class PushedWall(ContextBandit):
    """A toy task whose observation never changes: only the collision flag tells the states
    apart. Free, action 0 pays 2 and takes the robot to the wall (no collision yet), any
    other action pays 0 and stays; at the wall action 2 turns it free (0) and any other
    collides (-1, it stays). A policy that sees the flag earns +2, -1, 0 per three steps;
    one that does not takes the same action everywhere: 0 (stuck at the wall from the second
    step on) or another (0 for ever)."""

    num_targets = 1  # what a LearnedPolicy asks its env

    def reset(self, *, seed=None, options=None):
        gym.Env.reset(self, seed=seed)
        self.t, self.context, self.at_wall, self.collisions = 0, 0.0, False, 0
        return self._obs(), {"collision": False, "num_collisions": 0}

    def step(self, action):
        a, collision, r = int(action), False, 0.0
        if not self.at_wall and a == 0:
            r, self.at_wall = 2.0, True
        elif self.at_wall and a == 2:
            self.at_wall = False
        elif self.at_wall:
            r, collision = -1.0, True
            self.collisions += 1
        self.t += 1
        info = {"collision": collision, "num_collisions": self.collisions}
        return self._obs(), r, False, self.t >= 10, info


def greedy_return(policy: Policy, env: gym.Env) -> float:
    obs, info = env.reset(seed=0)
    policy.reset(env, 0)
    total, done = 0.0, False
    while not done:
        obs, r, term, trunc, info = env.step(policy.act(obs, info))
        total, done = total + r, term or trunc
    return total


def test_the_collision_input_tells_a_pushed_wall_from_free_space(tmp_path):
    # With agent.collision_input the network learns to turn after a collision and earns 5 in
    # 10 steps (+2 -1 0, three times, then +2); without it the best it can do is 0. The
    # trained model then acts on the env's own observations: the policy appends the flag
    # (and the checkpoint records that it does).
    returns = {}
    for flag in (False, True):
        agent = toy_agent(collision_input=flag)
        tr = Trainer(agent, toy_run(total_steps=1500), PushedWall(), tmp_path / str(flag))
        assert tr.num_features == 8 + flag and tr.online.collision_input == flag
        summary = tr.train()
        n = len(tr.buffer)
        if flag:  # the stored flag is the collision of the move that led to the state
            hit = tr.buffer.rewards[:n] < 0
            np.testing.assert_array_equal(tr.buffer.next_features[:n, 8], hit)
            assert hit.any() and not hit.all()
        pol = LearnedPolicy(checkpoint=summary["model"], test_eps=0.0)
        returns[flag] = greedy_return(pol, PushedWall())
    assert returns[True] == 5.0 and returns[False] <= 0.0


def test_a_collision_input_model_checks_the_env_it_is_given(tmp_path):
    from attn_cli.env.tracking_env import TargetTrackingEnv

    env = TargetTrackingEnv(num_targets=1)
    tr = Trainer(toy_agent(hiddens=[8], collision_input=True), toy_run(), env, tmp_path)
    assert tr.num_features == 9
    tr.save_model(tmp_path / "flag.pt")
    pol = LearnedPolicy(checkpoint=str(tmp_path / "flag.pt"))
    pol.reset(env, 0)  # the 8 features of the env, and the flag the policy appends
    obs, info = env.reset(seed=0)
    assert 0 <= pol.act(obs, info) < 12
    with pytest.raises(ValueError, match=r"num_features: checkpoint 9, environment 15"):
        pol.reset(TargetTrackingEnv(num_targets=2), 0)
    with pytest.raises(ValueError, match="agent.collision_input=1: must be true or false"):
        toy_agent(collision_input=1).validate()


def test_the_collision_input_wrapper_flags_exactly_the_colliding_moves():
    # Straight ahead at full speed on the training map until walls are hit: the wrapped
    # env's last feature is 1 exactly after the moves the simulator counted as collisions,
    # and everything else is the plain env's observation, draw for draw.
    from attn_cli.agents.network import CollisionInput
    from attn_cli.env.tracking_env import TargetTrackingEnv

    plain, wrapped = (
        TargetTrackingEnv(map="dynamic"),
        CollisionInput(TargetTrackingEnv(map="dynamic")),
    )
    assert wrapped.observation_space["features"].shape == (9,)
    fast = max(range(12), key=lambda a: (plain.actions[a][0], -abs(plain.actions[a][1])))
    o1, i1 = plain.reset(seed=5)
    o2, _ = wrapped.reset(seed=5)
    assert o2["features"][8] == 0.0
    flags, counted = [], []
    for _ in range(100):
        o1, _, _, trunc, i1 = plain.step(fast)
        o2, _, _, _, i2 = wrapped.step(fast)
        np.testing.assert_array_equal(o2["features"][:8], o1["features"])
        np.testing.assert_array_equal(o2["maps"], o1["maps"])
        flags.append(o2["features"][8])
        counted.append(i2["num_collisions"])
        if trunc:
            break
    steps = np.diff([0, *counted])
    np.testing.assert_array_equal(flags, steps)
    assert steps.sum() > 5  # it did hit walls


class TwelveActions(ContextBandit):
    """The bandit with the simulator's 12 actions (4 speeds x 3 turns), for the mirror."""

    def __init__(self):
        super().__init__()
        self.action_space = spaces.Discrete(12)


@pytest.mark.parametrize("algo", ["adfq", "dqn"])
def test_a_mirrored_batch_trains_as_the_mirrored_transitions_would(algo, tmp_path):
    """agent.mirror=1 (every row reflected) must make the same gradient step as a plain
    trainer whose replay holds the reflected transitions (augment.mirror_numpy)."""
    from attn_cli.agents.augment import action_mirror, mirror_numpy

    rng = np.random.default_rng(5)
    kw = dict(algo=algo, prioritized=False, demo_margin=0.8, demo_loss="cross_entropy")
    run = toy_run(teacher="random", teacher_fraction=0.5)  # the demonstration loss needs one
    trainers = {
        m: Trainer(toy_agent(mirror=m, **kw), run, TwelveActions(), tmp_path / str(m))
        for m in (1.0, 0.0)
    }
    flip = action_mirror(12)
    for _ in range(64):
        obs = {"maps": rng.uniform(-1, 1, (5, 7, 7)), "features": rng.normal(size=8)}
        nxt = {"maps": rng.uniform(-1, 1, (5, 7, 7)), "features": rng.normal(size=8)}
        a, label, r = int(rng.integers(12)), int(rng.integers(-1, 12)), float(rng.normal())
        trainers[1.0].buffer.add(obs, a, r, nxt, False, label=label)
        m_obs, m_nxt = (
            {"maps": m, "features": f}
            for m, f in (
                mirror_numpy(obs["maps"], obs["features"]),
                mirror_numpy(nxt["maps"], nxt["features"]),
            )
        )
        trainers[0.0].buffer.add(
            m_obs, int(flip[a]), r, m_nxt, False, label=int(flip[label]) if label >= 0 else -1
        )
    for tr in trainers.values():  # (ADFQ's first targets ignore s': its head starts constant)
        tr.learn(1000)
    mirrored, plain = (dict(tr.online.named_parameters()) for tr in trainers.values())
    assert all(torch.allclose(mirrored[k], plain[k], atol=1e-6) for k in plain)
    # ... and differs from a step on the unreflected transitions.
    unmirrored = Trainer(toy_agent(mirror=0.0, **kw), run, TwelveActions(), tmp_path / "u")
    unmirrored.buffer = trainers[1.0].buffer
    unmirrored.learn(1000)
    u = dict(unmirrored.online.named_parameters())
    assert not all(torch.allclose(u[k], plain[k], atol=1e-6) for k in plain)


class TwelveActionsWithWalls(TwelveActions):
    """The 12-action bandit where the moves of actions 0, 1 and 2 always collide."""

    def blocked_actions(self):
        return np.arange(12) < 3


def test_the_collision_margin_widens_the_demonstration_margin_of_colliding_actions(tmp_path):
    # One supervised step: its loss must be the margin cross-entropy computed by hand with
    # margin 0.8 on every other action and 0.8 + 2 on those whose move collides (0-2 here).
    agent = toy_agent(
        demo_margin=0.8, demo_loss="cross_entropy", collision_margin=2.0, prioritized=False
    )
    run = toy_run(teacher="random", teacher_fraction=0.5)
    tr = Trainer(agent, run, TwelveActionsWithWalls(), tmp_path)
    rng = np.random.default_rng(2)
    for k in range(40):
        obs = {"maps": rng.uniform(-1, 1, (5, 7, 7)), "features": rng.normal(size=8)}
        tr.store(
            obs,
            int(rng.integers(12)),
            0.0,
            obs,
            False,
            True,
            label=k % 12 - 1,
            blocked=tr._blocked(),
        )
    assert (tr.buffer.blocked[:40] == 0b111).all()
    state = tr.rng.bit_generator.state
    sample = tr.buffer.sample(agent.batch_size, tr.rng)
    tr.rng.bit_generator.state = state  # learn() draws this same batch
    with torch.no_grad():
        q = tr.online(torch.from_numpy(sample["maps"]), torch.from_numpy(sample["features"]))
    q = q[:, :12].double().numpy()
    y = sample["labels"]
    margin = np.where(np.arange(12) < 3, 2.8, 0.8)
    expected = []
    for row, label in zip(q, y, strict=True):
        if label < 0:
            expected.append(0.0)
            continue
        lifted = row + np.where(np.arange(12) == label, 0.0, margin)
        expected.append(np.log(np.exp(lifted).sum()) - row[label])
    stats = tr.learn(0, td=False)
    assert stats["loss"] == pytest.approx(np.mean(expected), rel=1e-5)
    assert (y < 0).any() and (y >= 0).any() and (y < 3).any()  # every kind of row was there


def test_blocked_actions_are_the_moves_that_step_reports_as_collisions():
    # Independently of the method: step a copy of the simulator with each action in turn.
    import copy

    from attn_cli.env.tracking_env import TargetTrackingEnv

    env = TargetTrackingEnv(map="dynamic")
    rng = np.random.default_rng(0)
    env.reset(seed=4)
    seen = 0
    for _ in range(60):  # mostly straight at 3 m/s, so that it meets walls
        mask = env.blocked_actions()
        expected = [copy.deepcopy(env).step(a)[4]["collision"] for a in range(12)]
        assert mask.tolist() == expected
        seen += mask.any() and not mask.all()
        env.step(1 if rng.random() < 0.6 else int(rng.integers(12)))
    assert seen > 5  # the walk met walls


class StartsAnywhere(WallNextToThePath):
    """WallNextToThePath whose episodes start at the wall with probability 0.3 (a draw from
    the environment's generator, which a resumed run must replay)."""

    def reset(self, *, seed=None, options=None):
        obs, info = super().reset(seed=seed, options=options)
        self.context = -1.0 if self.np_random.random() < 0.3 else 1.0
        return self._obs(), info


class StopsAfterPart(Trainer):
    """A Trainer whose Ctrl-C comes when ``stop_after`` parts of the pre-training are done."""

    stop_after = 1

    def save_state(self, *args, **kw):
        path = super().save_state(*args, **kw)
        if self.pretraining is not None and self.pretraining["done"] == self.stop_after:
            self._interrupts = 1
        return path


def test_pretraining_resumes_exactly_after_each_part(tmp_path):
    # Demonstrations, fit, and two DAgger rounds (recording, refit): 6 parts. A run stopped
    # after the demonstrations (1), after the first fit (2) or in the middle of the second
    # round (5), then resumed, ends with the weights, replay, logs and pre-training record of
    # the uninterrupted run: the resumed run replays the reset that closed the last recording.
    agent = lambda: toy_agent(demo_margin=0.8, learning_starts=50, test_eps=0.3)  # noqa: E731
    run = lambda: toy_run(  # noqa: E731
        total_steps=300, checkpoint_every=100, teacher="random", teacher_fraction=0.5,
        demo_steps=60, pretrain_steps=40, dagger_rounds=2, dagger_steps=30,
    )  # fmt: skip

    def trainer(cls, name):
        tr = cls(agent(), run(), StartsAnywhere(), tmp_path / name)
        tr.teacher = KeepsToThePath()
        return tr

    full = trainer(Trainer, "full")
    assert full.train()["status"] == "finished"
    record = json.loads((tmp_path / "full" / "pretrain.json").read_text())
    assert len(record["dagger_rounds"]) == 2 and record["loss_curve"][-1][0] == 120
    for parts in (1, 2, 5):
        name = f"stop{parts}"
        part = trainer(StopsAfterPart, name)
        part.stop_after = parts
        out = part.train()
        assert out["status"] == "interrupted" and out["step"] == 0
        ckpt = C.load(tmp_path / name / "checkpoint.pt", expect=C.TRAIN_FORMAT)
        assert (
            ckpt["pretraining"]["done"] == parts
            and not (tmp_path / name / "pretrain.json").exists()
        )
        again = trainer(Trainer, name)
        again.load_state(ckpt)
        assert again.train()["status"] == "finished"
        for k, v in full.online.state_dict().items():
            assert torch.equal(v, again.online.state_dict()[k]), (parts, k)
        np.testing.assert_array_equal(full.buffer.actions, again.buffer.actions)
        np.testing.assert_array_equal(full.buffer.labels, again.buffer.labels)
        logs = [(tmp_path / d / "progress.csv").read_text().splitlines() for d in ("full", name)]
        assert (
            len(logs[0]) > 2
            and [[ln.rsplit(",", 2)[0] for ln in log] for log in logs]
            == [[ln.rsplit(",", 2)[0] for ln in logs[0]]] * 2
        )  # every column but the speed and the wall time
        again_record = json.loads((tmp_path / name / "pretrain.json").read_text())
        for key in ("loss_curve", "loss_first_tenth", "loss_last_tenth"):
            assert again_record[key] == record[key], (parts, key)
        for r_full, r_again in zip(
            record["dagger_rounds"], again_record["dagger_rounds"], strict=True
        ):
            assert {k: v for k, v in r_full.items() if k != "wall_s"} == {
                k: v for k, v in r_again.items() if k != "wall_s"
            }
