"""The return's scale (attn_cli/agents/reward_norm.py) against a literal implementation and
hand-computed values, and its use by PPO and by the value learners' trainer."""

import math

import numpy as np
import pytest

from attn_cli.agents import checkpoint as C
from attn_cli.agents.config import AgentConfig
from attn_cli.agents.logs import TrainingLogs
from attn_cli.agents.ppo_config import PPOConfig
from attn_cli.agents.reward_norm import ReturnNormalizer, RunningMeanStd


def pooled(values: list[float]) -> tuple[float, float]:
    """Mean and variance of ``values`` pooled with a prior of weight 1e-4 at mean 0 and
    variance 1 (the running statistics' start), from the whole list at once."""
    c0, x = 1e-4, np.asarray(values, dtype=np.float64)
    mean = x.sum() / (c0 + len(x))
    m2 = c0 * (1.0 + mean**2) + ((x - mean) ** 2).sum()
    return float(mean), float(m2 / (c0 + len(x)))


class LiteralNormalizer:
    """SB3's VecNormalize reward path written out: every discounted return seen is kept, and
    the variance is recomputed from all of them at each step."""

    def __init__(self, n, gamma, clip):
        self.ret, self.gamma, self.clip, self.seen = [0.0] * n, gamma, clip, []

    def __call__(self, rewards, ended):
        self.ret = [g * self.gamma + r for g, r in zip(self.ret, rewards, strict=True)]
        self.seen += self.ret
        _, var = pooled(self.seen)
        out = [max(-self.clip, min(self.clip, r / math.sqrt(var + 1e-8))) for r in rewards]
        self.ret = [0.0 if e else g for g, e in zip(self.ret, ended, strict=True)]
        return out


def test_running_statistics_are_the_pooled_mean_and_variance():
    rng = np.random.default_rng(0)
    rms, seen = RunningMeanStd(), []
    for size in (3, 1, 7, 2):
        x = rng.normal(5.0, 3.0, size)
        rms.update(x)
        seen += list(x)
        mean, var = pooled(seen)
        assert rms.mean == pytest.approx(mean, rel=1e-12)
        assert rms.var == pytest.approx(var, rel=1e-12)
    assert rms.count == pytest.approx(13 + 1e-4)


def test_the_normalizer_against_its_literal_form():
    rng = np.random.default_rng(1)
    norm, lit = ReturnNormalizer(3, 0.9, clip=2.0), LiteralNormalizer(3, 0.9, 2.0)
    clipped = 0
    for t in range(40):
        r = rng.normal(-2.0, 1.0, 3)
        ended = np.array([t % 10 == 9, t % 7 == 6, False])
        got, want = norm(r, ended), lit(r, ended)
        np.testing.assert_allclose(got, want, rtol=1e-9)
        clipped += int(np.sum(np.abs(want) == 2.0))
        np.testing.assert_allclose(norm.returns, lit.ret, rtol=1e-12)
    assert clipped > 0  # the clip was exercised (the first steps: a tiny variance)
    assert norm.returns[0] == 0.0  # env 0's episode ended at the last step


def test_hand_computed_values():
    # one env, gamma 0.5, rewards 2 then 4, no clip: returns 2, then 0.5 * 2 + 4 = 5
    norm = ReturnNormalizer(1, 0.5, clip=None)
    (a,) = norm([2.0], [False])
    mean1 = 2.0 / 1.0001
    var1 = (1e-4 * (1 + mean1**2) + (2.0 - mean1) ** 2) / 1.0001  # about 5.0e-4
    assert a == pytest.approx(2.0 / math.sqrt(var1 + 1e-8), rel=1e-9)
    assert var1 == pytest.approx(4.9995e-4, rel=1e-3)
    (b,) = norm([4.0], [True])
    mean2 = 7.0 / 2.0001
    var2 = (1e-4 * (1 + mean2**2) + (2 - mean2) ** 2 + (5 - mean2) ** 2) / 2.0001  # about 2.25
    assert b == pytest.approx(4.0 / math.sqrt(var2 + 1e-8), rel=1e-9)
    assert b == pytest.approx(4.0 / 1.5, rel=1e-3)
    assert norm.returns[0] == 0.0  # the episode ended: its return starts again from 0
    # n-step rewards: the clip bounds a sum of n
    norm = ReturnNormalizer(1, 0.5, clip=1.0)
    np.testing.assert_allclose(norm.normalize([10.0, 10.0, -10.0], [1.0, 1.5, 1.5]), [1, 1.5, -1.5])


def test_the_state_round_trips_exactly(tmp_path):
    rng = np.random.default_rng(2)
    a = ReturnNormalizer(2, 0.99)
    for _ in range(5):
        a(rng.normal(size=2), [False, True])
    C.save(tmp_path / "n.pt", {"norm": a.state_dict()})
    import torch

    state = torch.load(tmp_path / "n.pt", weights_only=True)["norm"]
    b = ReturnNormalizer(2, 0.99)
    b.load_state_dict(state)
    r = rng.normal(size=2)
    assert list(a(r, [False, False])) == list(b(r, [False, False]))
    with pytest.raises(ValueError, match="holds 2 environments, this run has 3"):
        ReturnNormalizer(3, 0.99).load_state_dict(state)


def test_settings_are_checked():
    with pytest.raises(ValueError, match="agent.reward_norm='yes': must be true or false"):
        AgentConfig.from_mapping({"reward_norm": "yes"})
    with pytest.raises(ValueError, match="agent.reward_norm_clip=-1: must be > 0 or null"):
        AgentConfig.from_mapping({"reward_norm_clip": -1})
    with pytest.raises(ValueError, match="agent.reward_norm=True: must be false with agent.rew"):
        AgentConfig.from_mapping({"reward_norm": True, "reward_centering": 0.01})
    with pytest.raises(ValueError, match="agent.reward_norm=1: must be true or false"):
        PPOConfig.from_mapping({"reward_norm": 1})


# ------------------------------------------------------------------------------ in PPO


def test_ppo_learns_on_the_scaled_rewards_and_logs_the_paper_reward(tmp_path):
    from test_ppo import Constant, ppo_agent, trainer

    tr = trainer(tmp_path, env=Constant, num_envs=2, agent=ppo_agent(gamma=0.9, reward_norm=True))
    tr.obs, _ = tr.envs.reset(seed=0)
    logs = TrainingLogs(tmp_path, False, 0)
    tr.collect(logs)
    logs.close()
    lit = LiteralNormalizer(2, 0.9, 10.0)
    ended = tr.rollout.ended.numpy().astype(bool)
    want = np.array([lit([1.0, 1.0], e) for e in ended])
    got, v = tr.rollout.rewards.numpy(), tr.rollout.values.numpy()
    np.testing.assert_allclose(got[~ended], want[~ended], rtol=1e-6)
    # the truncation bootstrap is added to the scaled reward
    np.testing.assert_allclose(got[ended], want[ended] + 0.9 * v[ended], rtol=1e-5)
    assert tr.return_norm.scale == pytest.approx(math.sqrt(pooled(lit.seen)[1] + 1e-8))
    import pandas as pd

    assert (pd.read_csv(tmp_path / "progress.csv")["return"] == 5.0).all()  # the env's reward


# ---------------------------------------------------------------- in the value learners


def test_the_value_learners_scale_each_sampled_batch_by_the_scale_of_then(tmp_path, monkeypatch):
    from test_training import ContextBandit, toy_agent, toy_run

    from attn_cli.agents.losses import LOSSES
    from attn_cli.agents.train import Trainer

    seen, scales, raw = [], [], []
    orig = LOSSES["dqn"]

    def spy(online, target, b, agent, out):
        seen.append(b.rewards.copy())
        return orig(online, target, b, agent, out)

    monkeypatch.setitem(LOSSES, "dqn", spy)
    gamma = 0.5
    agent = toy_agent(algo="dqn", reward_norm=True, gamma=gamma, n_step=2, learning_starts=50)
    env = ContextBandit()
    tr = Trainer(agent, toy_run(total_steps=200), env, tmp_path)
    rewards, ends = [], []
    orig_step = env.step

    def step(a):
        out = orig_step(a)
        rewards.append(out[1])
        ends.append(out[2] or out[3])
        return out

    monkeypatch.setattr(env, "step", step)
    orig_sample = tr.buffer.sample

    def sample(*a, **k):
        b = orig_sample(*a, **k)
        raw.append(b)
        scales.append(tr.return_norm.scale)
        return b

    monkeypatch.setattr(tr.buffer, "sample", sample)
    tr.train()
    lit = LiteralNormalizer(1, gamma, 10.0)
    for r, e in zip(rewards, ends, strict=True):
        lit([r], [e])
    assert tr.return_norm.scale == pytest.approx(math.sqrt(pooled(lit.seen)[1] + 1e-8))
    assert len(seen) == len(raw) > 0 and len(set(scales)) > 1
    for got, b, s in zip(seen, raw, scales, strict=True):
        bound = 10.0 * (1 - gamma ** b["horizons"]) / (1 - gamma)  # 10 per reward summed
        want = np.clip(b["rewards"] / s, -bound, bound)
        np.testing.assert_allclose(got, want, rtol=1e-6)
    # the replay keeps the env's rewards and the logs the paper's returns
    assert set(np.round(tr.buffer.rewards[: tr.step], 6)) <= {0.0, 1.0, 1.5, 0.5}


def test_value_learner_resume_with_the_return_scale_is_exact(tmp_path):
    import torch
    from test_training import ContextBandit, _toy_agent, toy_run

    from attn_cli.agents.train import Trainer

    agent = lambda: _toy_agent(reward_norm=True)  # noqa: E731
    run = lambda **kw: toy_run(total_steps=600, checkpoint_every=200, **kw)  # noqa: E731
    full = Trainer(agent(), run(), ContextBandit(), tmp_path / "full")
    full.train()
    part = Trainer(agent(), run(stop_at=300), ContextBandit(), tmp_path / "part")
    assert part.train()["status"] == "stopped"
    again = Trainer(agent(), run(), ContextBandit(), tmp_path / "part")
    again.load_state(C.load(tmp_path / "part" / "checkpoint.pt", expect=C.TRAIN_FORMAT))
    again.train()
    for k, v in full.online.state_dict().items():
        assert torch.equal(v, again.online.state_dict()[k]), k
    assert again.return_norm.stats.var == full.return_norm.stats.var != 1.0
