"""PPO with an LSTM core (agent.lstm): the core against the LSTM's equations, the rollout
replayed through the core as it was collected, a toy task only memory solves, the evaluated
policy's state, and the settings (exact resume: tests/test_ppo.py)."""

import numpy as np
import pytest
import torch

from attn_cli.agents import checkpoint as C
from attn_cli.agents.config import RunConfig
from attn_cli.agents.network import QNetwork
from attn_cli.agents.ppo_config import PPOConfig, check_ppo
from attn_cli.policies.learned import LearnedPolicy
from tests.test_ppo import Bandit, late_return, ppo_agent, trainer


def _net(lstm: int = 8) -> QNetwork:
    torch.manual_seed(0)
    return QNetwork((5, 7, 7), 8, 12, bayesian=False, hiddens=[16], critic=True, lstm=lstm)


def _lstm_by_hand(core: torch.nn.LSTMCell, x, h, c):
    """One step of the LSTM's equations (i, f, g, o gates), from its weights."""
    gates = x @ core.weight_ih.T + core.bias_ih + h @ core.weight_hh.T + core.bias_hh
    i, f, g, o = gates.chunk(4, dim=-1)
    c = torch.sigmoid(f) * c + torch.sigmoid(i) * torch.tanh(g)
    return torch.sigmoid(o) * torch.tanh(c), c


def test_the_core_follows_the_lstm_equations_and_forgets_at_each_start():
    net = _net()
    T, B = 6, 3
    g = torch.Generator().manual_seed(1)
    maps = torch.randn(T * B, 5, 7, 7, generator=g)
    feats = torch.randn(T * B, 8, generator=g)
    starts = torch.zeros(T, B)
    starts[0, 0] = starts[3, 1] = starts[4, 0] = 1.0
    h0 = torch.randn(B, 8, generator=g)
    c0 = torch.randn(B, 8, generator=g)
    with torch.no_grad():
        logits, values, (hT, cT) = net.recurrent_policy_value(maps, feats, (h0, c0), starts)
        x = net.torso(maps, feats).reshape(T, B, -1)
        h, c = h0, c0
        for t in range(T):
            keep = (1 - starts[t])[:, None]
            h_torch, c_torch = net.core(x[t], (h * keep, c * keep))  # torch's own LSTMCell
            h, c = _lstm_by_hand(net.core, x[t], h * keep, c * keep)
            torch.testing.assert_close(h_torch, h, atol=1e-6, rtol=1e-5)
            torch.testing.assert_close(c_torch, c, atol=1e-6, rtol=1e-5)
            torch.testing.assert_close(logits[t], net.head(h), atol=1e-6, rtol=1e-5)
            torch.testing.assert_close(values[t], net.critic(h)[:, 0], atol=1e-6, rtol=1e-5)
        torch.testing.assert_close(hT, h, atol=1e-6, rtol=1e-5)
        torch.testing.assert_close(cT, c, atol=1e-6, rtol=1e-5)
        # from a start on, sequence 1 is what a fresh state gives for its steps 3..5
        rows = [t * B + 1 for t in range(3, T)]
        fresh = net.recurrent_policy_value(
            maps[rows], feats[rows], net.initial_state(1), torch.zeros(T - 3, 1)
        )[0]
        torch.testing.assert_close(fresh[:, 0], logits[3:, 1], atol=1e-6, rtol=1e-5)
    # the spec rebuilds it, and a state-free pass is refused
    assert C.build_network(net.spec()).lstm_size == 8
    with pytest.raises(ValueError, match="acts with its state: recurrent_policy_value"):
        net(maps[:1], feats[:1])
    with pytest.raises(ValueError, match="actor-critic"):
        QNetwork((5, 7, 7), 8, 12, bayesian=False, lstm=8)


@pytest.mark.parametrize("seq_len", [None, 5])
def test_each_minibatch_replays_the_rollout_through_the_core_as_it_was_collected(seq_len, tmp_path):
    """25-step rollouts of 10-step episodes: episodes start inside the rollout and a rollout
    starts inside episodes (from a non-zero state). Before any update, the core run again
    over each minibatch's sequences (the whole rollout, or 5-step pieces of it) from their
    stored states gives back the logits and values it acted with, and an epoch covers every
    step once."""
    from attn_cli.agents.logs import TrainingLogs

    agent = ppo_agent(num_steps=25, num_minibatches=3, lstm=8, lstm_seq_len=seq_len)
    tr = trainer(tmp_path, agent=agent, num_envs=3, total_steps=75)
    logs = TrainingLogs(tmp_path, False, 0, updates=True)
    tr.obs, _ = tr.envs.reset(seed=0)
    for k in range(2):
        last = tr.collect(logs)
        r = tr.rollout
        assert r.starts.sum() == (3 * 3 if k == 0 else 2 * 3)  # t = 0 (first), 10, 20 / 5, 15
        assert (float(r.h[0].abs().sum()) > 0) == (k == 1)
        seen = []
        for mb, (state, starts) in tr._minibatches():
            seen += mb.tolist()
            with torch.no_grad():
                logits, values, _ = tr.net.recurrent_policy_value(
                    r.maps.reshape(-1, 5, 7, 7)[mb], r.features.reshape(-1, 8)[mb], state, starts
                )
            L, n = starts.shape
            assert (L, n) == ((25, 1) if seq_len is None else (5, 5))
            logp = torch.log_softmax(logits, -1).reshape(-1, 12)
            logp = logp.gather(1, r.actions.reshape(-1)[mb, None]).squeeze(1)
            torch.testing.assert_close(logp, r.logprobs.reshape(-1)[mb], atol=1e-5, rtol=1e-5)
            torch.testing.assert_close(
                values.reshape(-1), r.values.reshape(-1)[mb], atol=1e-5, rtol=1e-5
            )
        assert sorted(seen) == list(range(75))
        tr.learn(last)
    logs.close()


class Cue(Bandit):
    """The first observation of an episode shows a cue (features[0] = +-1), every later one
    shows 0; each step pays 1 for the cue's action (1 for +1, 2 for -1). Without memory the
    best is 1 + 9 / 2 = 5.5 per 10-step episode; with it, 10."""

    def reset(self, *, seed=None, options=None):
        obs, info = super().reset(seed=seed, options=options)
        self.cue = self.context
        return obs, info

    def step(self, action):
        r = 1.0 if int(action) == (1 if self.cue > 0 else 2) else 0.0
        self.t += 1
        self.context = 0.0
        return self._obs(), r, False, self.t >= self.length, {"num_collisions": 0}


def test_an_lstm_core_learns_what_only_memory_tells_and_acts_on_it_in_evaluation(tmp_path):
    agent = ppo_agent(num_steps=20, lstm=16, num_minibatches=2, gamma=0.9)
    assert late_return(tmp_path, Cue, agent, 8000) >= 8.0  # a memoryless policy: 5.5 at most
    # the saved model, as attn eval runs it: its state zeroed at each reset
    policy = LearnedPolicy(name="ppo", checkpoint=str(tmp_path / "model.pt"), test_eps=0.0)
    env = Cue()
    for seed in (1, 2, 3):
        policy.reset(env, seed)
        obs, info = env.reset(seed=seed)
        want = 1 if obs["features"][0] > 0 else 2
        for _ in range(10):
            assert policy.act(obs, info) == want
            obs, *_ = env.step(want)
    # a batch of copies acts as each copy would alone, test_eps draws included
    import copy

    policies, envs, obs = [], [], []
    for seed in range(4):
        p = copy.copy(
            LearnedPolicy(name="ppo", checkpoint=str(tmp_path / "model.pt"), test_eps=0.3)
        )
        env = Cue()
        p.reset(env, seed)
        envs.append(env)
        policies.append(p)
        obs.append(env.reset(seed=seed)[0])
    alone = [copy.deepcopy(p) for p in policies]
    for _ in range(10):
        batch = {k: np.stack([o[k] for o in obs]) for k in obs[0]}
        got = LearnedPolicy.act_batch(policies, batch, {})
        want = [a.act(o, {}) for a, o in zip(alone, obs, strict=True)]
        assert got.tolist() == want
        obs = [e.step(int(a))[0] for e, a in zip(envs, got, strict=True)]
    # the memoryless network cannot: the same training without the core
    blind = ppo_agent(num_steps=20, num_minibatches=2, gamma=0.9)
    assert late_return(tmp_path / "blind", Cue, blind, 8000) < 6.5


def test_lstm_settings_are_checked():
    with pytest.raises(ValueError, match=r"agent.lstm=-1: must be an integer >= 0"):
        PPOConfig.from_mapping({"lstm": -1})
    with pytest.raises(ValueError, match="agent.lstm_seq_len=3: must be null .*num_steps = 10"):
        PPOConfig.from_mapping({"lstm": 8, "num_steps": 10, "lstm_seq_len": 3})
    with pytest.raises(
        ValueError, match="agent.num_minibatches=4: must be a divisor of the rollout's 6 sequences"
    ):
        check_ppo(ppo_agent(lstm=8, num_minibatches=4, num_steps=10), RunConfig(num_envs=6))
    assert check_ppo(ppo_agent(lstm=8, num_minibatches=3), RunConfig(num_envs=6)) == 6
    # 6 envs x 10 steps in 5-step sequences: 12, which 4 divides
    agent = ppo_agent(lstm=8, num_minibatches=4, num_steps=10, lstm_seq_len=5)
    assert check_ppo(agent, RunConfig(num_envs=6)) == 6
