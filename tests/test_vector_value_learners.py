"""The value learners on N envs stepped together (attn_cli/agents/vector_trainer.py): runs that
count the steps of all envs, the replay ratio's gradient steps, each env's own n-step window,
exact resume, and the settings refused with more than one env."""

import json
from functools import partial

import gymnasium as gym
import numpy as np
import pandas as pd
import pytest
import torch
from gymnasium import spaces
from test_training import ContextBandit, toy_agent, toy_run

from attn_cli.agents import checkpoint as C
from attn_cli.agents import envs as E
from attn_cli.agents.train import Trainer
from attn_cli.agents.vector_trainer import VectorTrainer
from attn_cli.cli import main

SMOKE = [  # the real simulator, 100 steps per episode
    "num_envs=4",
    "total_steps=800",
    "eval_every=400",
    "eval_episodes=1",
    "eval_tasks=navigation",
    "checkpoint_every=400",
    "agent.learning_starts=100",
    "agent.buffer_size=500",
    "agent.batch_size=8",
    "agent.hiddens=[32]",
    "agent.replay_ratio=0.05",
    "progress=false",
    "tensorboard=false",
]


def vector_trainer(tmp_path, n: int = 4, env=ContextBandit, agent=None, **run_kw):
    run = toy_run(num_envs=n, **run_kw)
    envs = E.sync_vector_env([env] * n if isinstance(env, type) else env)
    return VectorTrainer(agent or toy_agent(hiddens=[32]), run, envs, tmp_path)


# --------------------------------------------------------------------------------- runs


def smoke_run(out, agent: str = "attn", *extra: str):
    assert main(["train", f"agent={agent}", *SMOKE, *extra, f"hydra.run.dir={out}"]) == 0
    return out


@pytest.fixture(scope="module")
def attn_dir(tmp_path_factory):
    return smoke_run(tmp_path_factory.mktemp("attn") / "run")


@pytest.mark.parametrize("agent", ["attn", "dqn"])
def test_a_run_on_four_simulators_counts_the_steps_of_all_envs(agent, attn_dir, tmp_path):
    out = attn_dir if agent == "attn" else smoke_run(tmp_path / "run", agent)
    prog = pd.read_csv(out / "progress.csv")  # one row per episode of each env
    assert list(prog["step"]) == [400] * 4 + [800] * 4 and (prog["length"] == 100).all()
    assert prog["loss"].iloc[4:].notna().all()  # learning from step 100 on
    assert sorted(set(pd.read_csv(out / "eval.csv")["step"])) == [0, 400, 800]
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "finished" and s["num_envs"] == 4
    assert s["steps"] == 800 and s["episodes"] == 8
    state = C.load(out / "checkpoint.pt", expect=C.TRAIN_FORMAT)
    assert len(state["env_rngs"]) == 4 and not state["mid_episode"]
    assert len(state["replay"]["actions"]) == 500  # 800 transitions through a buffer of 500
    # 0.05 gradient steps per env step past step 100: floor(0.05 * 699) = 34
    adam = {int(v["step"]) for v in state["optimizer"]["state"].values()}
    assert adam == {34}
    algo = {"attn": "adfq"}.get(agent, agent)
    assert C.load(out / "model.pt", expect=C.MODEL_FORMAT)["algo"] == algo


def test_a_stopped_run_on_the_simulators_resumes_bit_for_bit(attn_dir, tmp_path):
    out = smoke_run(tmp_path / "part", "attn", "stop_at=400")
    assert C.load(out / "checkpoint.pt")["step"] == 400
    resume = ["train", f"resume={out}", "progress=false", f"hydra.run.dir={tmp_path / 'h'}"]
    assert main(resume) == 0
    a = C.load(attn_dir / "last.pt")["state_dict"]
    b = C.load(out / "last.pt")["state_dict"]
    assert all(torch.equal(a[k], b[k]) for k in a)
    assert (out / "eval.csv").read_text() == (attn_dir / "eval.csv").read_text()
    drop = lambda p: pd.read_csv(p).drop(columns=["sps", "wall_s"])  # noqa: E731
    pd.testing.assert_frame_equal(drop(out / "progress.csv"), drop(attn_dir / "progress.csv"))


def test_the_vector_learner_learns_the_toy_problem(tmp_path):
    from test_training import greedy_accuracy

    agent = toy_agent(algo="dqn", hiddens=[32], replay_ratio=0.5)
    tr = vector_trainer(tmp_path, agent=agent, total_steps=1200)
    tr.train()
    assert greedy_accuracy(tr.online) == 1.0


# ------------------------------------------------------------------ gradient steps


def _count_gradient_steps(tr, monkeypatch) -> list[int]:
    """The env steps t that each gradient step followed (the loss itself skipped)."""
    calls: list[int] = []
    monkeypatch.setattr(tr, "learn", lambda t: calls.append(t) or {"loss": 0.0})
    tr.train()
    return calls


@pytest.mark.parametrize(("ratio", "per_vector_step"), [(0.25, 4), (0.0625, 1), (2.0, 32)])
def test_the_replay_ratio_sets_the_gradient_steps_of_each_vector_step(
    ratio, per_vector_step, tmp_path, monkeypatch
):
    # 16 envs, learning past env step 95: vector steps 0-5 (env steps 0-95) learn nothing,
    # each of the 24 others makes 16 * ratio gradient steps.
    agent = toy_agent(replay_ratio=ratio, learning_starts=95)
    tr = vector_trainer(tmp_path, n=16, agent=agent, total_steps=480, checkpoint_every=480)
    calls = _count_gradient_steps(tr, monkeypatch)
    per_step = np.bincount(np.array(calls) // 16, minlength=30)
    assert list(per_step) == [0] * 6 + [per_vector_step] * 24


def test_a_fractional_replay_ratio_is_exact_over_the_run(tmp_path, monkeypatch):
    # 4 envs, 400 env steps, learning past step 95: 304 steps at 0.3 make floor(91.2) = 91
    # gradient steps, the first after step 99 (0.3 * 4 >= 1), 1 or 2 per vector step, never
    # ahead of 0.3 per step.
    agent = toy_agent(replay_ratio=0.3, learning_starts=95)
    tr = vector_trainer(tmp_path, agent=agent, total_steps=400, checkpoint_every=400)
    calls = np.array(_count_gradient_steps(tr, monkeypatch))
    assert len(calls) == 91 and calls.min() == 99
    per_step = np.bincount(calls // 4)[24:]
    assert set(per_step) == {1, 2}
    assert np.all(np.cumsum(per_step) <= 0.3 * 4 * np.arange(1, len(per_step) + 1))


def test_without_a_replay_ratio_train_freq_counts_env_steps(tmp_path, monkeypatch):
    # train_freq 3, gradient_steps 2 on 4 envs: the env steps t > 100 with t % 3 == 0 of 0-399
    agent = toy_agent(train_freq=3, gradient_steps=2)
    tr = vector_trainer(tmp_path, agent=agent, total_steps=400, checkpoint_every=400)
    calls = _count_gradient_steps(tr, monkeypatch)
    want = [t for t in range(101, 400) if t % 3 == 0]
    assert calls == sorted(want * 2)


def test_a_replay_ratio_of_one_is_the_default_schedule_on_one_env(tmp_path):
    runs = []
    for name, ratio in (("default", None), ("ratio", 1.0)):
        tr = Trainer(
            toy_agent(replay_ratio=ratio, hiddens=[32]),
            toy_run(total_steps=200),
            ContextBandit(),
            tmp_path / name,
        )
        tr.train()
        runs.append(tr.online.state_dict())
    for k, v in runs[0].items():
        assert torch.equal(v, runs[1][k]), k


# --------------------------------------------------------------------------- n-step


class Clock(gym.Env):
    """features = (env index, t); reward 10 * index + t + 1 at step t; 5 steps per episode."""

    def __init__(self, index: int):
        self.index = index
        self.observation_space = spaces.Dict(
            {
                "maps": spaces.Box(-1, 1, (5, 7, 7), np.float32),
                "features": spaces.Box(-np.inf, np.inf, (8,), np.float32),
            }
        )
        self.action_space = spaces.Discrete(4)

    def _obs(self):
        f = np.zeros(8, np.float32)
        f[:2] = self.index, self.t
        return {"maps": np.zeros((5, 7, 7), np.float32), "features": f}

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.t = 0
        return self._obs(), {}

    def step(self, action):
        r = 10.0 * self.index + self.t + 1
        self.t += 1
        return self._obs(), r, False, self.t >= 5, {}


def test_each_env_has_its_own_n_step_window(tmp_path):
    # 3 envs, two episodes of 5 steps each, n = 3, gamma = 0.5, no learning.
    envs = [partial(Clock, i) for i in range(3)]
    agent = toy_agent(n_step=3, gamma=0.5, learning_starts=1000, prioritized=False)
    tr = vector_trainer(tmp_path, n=3, env=envs, agent=agent, total_steps=30, checkpoint_every=30)
    tr.train()
    buf = tr.buffer
    assert len(buf) == 30 and not any(tr.windows)
    env_of, t = buf.features[:30, 0], buf.features[:30, 1]
    reward = lambda i, s: 10 * i + s + 1  # noqa: E731
    for j in range(30):
        i, s = int(env_of[j]), int(t[j])
        h = min(3, 5 - s)  # the window's steps left in the episode
        assert buf.rewards[j] == pytest.approx(sum(0.5**k * reward(i, s + k) for k in range(h)))
        assert buf.horizons[j] == h
        # s' is this env's, n steps on; the episode's last observation (t = 5) at its end
        assert tuple(buf.next_features[j, :2]) == (i, min(s + 3, 5))
    assert np.bincount(env_of.astype(int)).tolist() == [10, 10, 10]
    assert not buf.dones[:30].any()  # time limits, not terminals


class Bumper(Clock):
    """Clock whose action 0 collides (``info["collision"]``, agent.collision_input's flag)."""

    def reset(self, *, seed=None, options=None):
        obs, _ = super().reset(seed=seed, options=options)
        return obs, {"collision": False}

    def step(self, action):
        obs, r, term, trunc, _ = super().step(action)
        return obs, r, term, trunc, {"collision": int(action) == 0}


def test_the_collision_flag_follows_each_envs_moves(tmp_path):
    envs = [partial(Bumper, i) for i in range(2)]
    agent = toy_agent(collision_input=True, learning_starts=1000, prioritized=False)
    tr = vector_trainer(tmp_path, n=2, env=envs, agent=agent, total_steps=40, checkpoint_every=40)
    tr.train()
    buf = tr.buffer
    assert tr.online.num_features == 9 and len(buf) == 40
    assert 0 < (buf.actions[:40] == 0).sum() < 40  # some moves collide, some do not
    # s' carries whether the move from s collided (an episode's last one too); a start, 0
    np.testing.assert_array_equal(buf.next_features[:40, -1], buf.actions[:40] == 0)
    start = buf.features[:40, 1] == 0
    assert start.sum() == 8 and not buf.features[:40, -1][start].any()


# --------------------------------------------------------------------------- resume


def test_resume_continues_exactly(tmp_path):
    agent = lambda: toy_agent(n_step=2, hiddens=[32], replay_ratio=0.5)  # noqa: E731
    run = dict(total_steps=400, checkpoint_every=120, frozen_fraction=0.5)  # a draw per start
    full = vector_trainer(tmp_path / "full", agent=agent(), **run)
    full.train()
    part = vector_trainer(tmp_path / "part", agent=agent(), stop_at=200, **run)
    assert part.train()["status"] == "stopped"
    ckpt = C.load(tmp_path / "part" / "checkpoint.pt", expect=C.TRAIN_FORMAT)
    assert ckpt["step"] == 200 and len(ckpt["env_rngs"]) == 4
    again = vector_trainer(tmp_path / "part", agent=agent(), **run)
    again.load_state(ckpt)
    again.train()
    for k, v in full.online.state_dict().items():
        assert torch.equal(v, again.online.state_dict()[k]), k
    strip = lambda p: [ln.rsplit(",", 2)[0] for ln in p.read_text().splitlines()]  # noqa: E731
    rows = strip(tmp_path / "full" / "progress.csv")
    assert rows == strip(tmp_path / "part" / "progress.csv") and len(rows) == 1 + 40
    for k, v in full.buffer.state_dict().items():
        np.testing.assert_array_equal(v, again.buffer.state_dict()[k], err_msg=k)


# ------------------------------------------------------------------------- refusals


def test_settings_that_need_one_env_are_refused(tmp_path, capsys):
    out = tmp_path / "refused"
    cases = [
        (["teacher=search", "teacher_fraction=0.5"], "teacher='search': must be null with"),
        (["teacher=search", "demo_steps=100"], "need num_envs=1"),
        (["agent.replay_ratio=0"], "agent.replay_ratio=0: must be > 0"),
        (["agent.replay_ratio=-0.5"], "agent.replay_ratio=-0.5: must be > 0"),
        (["agent.replay_ratio=fast"], "agent.replay_ratio='fast': must be a number or null"),
        (["device=auto"], "device='auto': must be cpu for agent.algo=adfq"),
    ]
    for extra, message in cases:
        assert main(["train", "num_envs=2", *extra, f"hydra.run.dir={out}"]) == 2, extra
        err = capsys.readouterr().err
        assert message in err and "Traceback" not in err, (extra, err)
        assert not out.exists() or not any(out.iterdir()), extra  # nothing written
    with pytest.raises(ValueError, match="num_envs=4: Trainer steps one env"):
        Trainer(toy_agent(), toy_run(num_envs=4), ContextBandit(), tmp_path / "one")
    with pytest.raises(ValueError, match="num_envs=3: the vector env has 2"):
        VectorTrainer(
            toy_agent(), toy_run(num_envs=3), E.sync_vector_env([ContextBandit] * 2), tmp_path
        )
