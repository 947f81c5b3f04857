"""PPO (attn_cli/agents/ppo.py) on toy problems: it learns, its pieces against independent
computations (GAE, the truncation bootstrap, the return's scale), exact resume, the training
environments (attn_cli/agents/envs.py) and its settings."""

import math

import gymnasium as gym
import numpy as np
import pandas as pd
import pytest
import torch
from gymnasium import spaces

from attn_cli.agents import checkpoint as C
from attn_cli.agents import envs as E
from attn_cli.agents.config import AgentConfig, RunConfig, check_together, resolve_device
from attn_cli.agents.ppo import PPO
from attn_cli.agents.ppo_config import PPOConfig, check_ppo
from attn_cli.agents.rollout import gae
from attn_cli.policies.learned import LearnedPolicy


def _space(k: int = 7):
    return spaces.Dict(
        {
            "maps": spaces.Box(-1, 1, (5, k, k), np.float32),
            "features": spaces.Box(-np.inf, np.inf, (8,), np.float32),
        }
    )


class Bandit(gym.Env):
    """features[0] = +-1 says which of 12 actions pays 1 (action 1 for +1, action 2 for -1);
    10 steps per episode, ended by truncation. Records each reset's options."""

    length = 10
    num_targets = 1

    def __init__(self):
        self.observation_space = _space()
        self.action_space = spaces.Discrete(12)
        self.options: list = []

    def _obs(self):
        f = np.zeros(8, np.float32)
        f[0] = self.context
        return {"maps": np.zeros((5, 7, 7), np.float32), "features": f}

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.options.append(options)
        self.t = 0
        self.context = float(self.np_random.choice([-1.0, 1.0]))
        return self._obs(), {}

    def step(self, action):
        r = 1.0 if int(action) == (1 if self.context > 0 else 2) else 0.0
        self.t += 1
        self.context = float(self.np_random.choice([-1.0, 1.0]))
        return self._obs(), r, False, self.t >= self.length, {"num_collisions": int(action == 0)}


class Constant(Bandit):
    """Reward 1 at every step, the same observation throughout, truncated after 5 steps: the
    return of any state is 1 / (1 - gamma) as the time limit is not the task's end."""

    length = 5

    def reset(self, *, seed=None, options=None):
        obs, info = super().reset(seed=seed, options=options)
        self.context = 1.0
        return self._obs(), info

    def step(self, action):
        obs, _, term, trunc, info = super().step(action)
        self.context = 1.0
        return self._obs(), 1.0, term, trunc, info


def ppo_agent(**kw) -> PPOConfig:
    base = dict(
        num_steps=10, num_minibatches=2, hiddens=[64], lr=3e-3, normalize_features=False, gamma=0.5
    )
    base.update(kw)
    return PPOConfig(**base)


def ppo_run(**kw) -> RunConfig:
    base = dict(
        seed=0,
        num_envs=4,
        total_steps=2000,
        eval_episodes=0,
        checkpoint_every=200,
        progress=False,
        tensorboard=False,
    )
    base.update(kw)
    return RunConfig(**base)


def trainer(tmp_path, env=Bandit, agent=None, **run_kw) -> PPO:
    run = ppo_run(**run_kw)
    envs = E.sync_vector_env([env] * run.num_envs)
    return PPO(agent or ppo_agent(), run, envs, tmp_path)


def late_return(tmp_path, env, agent: PPOConfig, total_steps: int) -> float:
    """Train ``agent`` on 4 envs of ``env`` to a finish; the mean return of the last 40
    episodes."""
    tr = trainer(tmp_path, env=env, num_envs=4, total_steps=total_steps, agent=agent)
    assert tr.train()["status"] == "finished"
    return pd.read_csv(tmp_path / "progress.csv")["return"][-40:].mean()


def logits_of(net, context: float) -> np.ndarray:
    f = torch.zeros(1, 8)
    f[0, 0] = context
    with torch.no_grad():
        return net(torch.zeros(1, 5, 7, 7), f)[0].numpy()


# ------------------------------------------------------------------------------ learning


def test_ppo_learns_the_toy_problem(tmp_path):
    tr = trainer(tmp_path, num_envs=4, total_steps=2400, agent=ppo_agent(num_steps=20))
    s = tr.train()
    assert s["status"] == "finished" and s["steps"] == 2400 and s["updates"] == 30
    prog = pd.read_csv(tmp_path / "progress.csv")
    assert len(prog) == 240 and (prog["length"] == 10).all()
    assert prog["return"][:20].mean() < 3  # chance: 10 / 12 per episode
    assert prog["return"][-40:].mean() >= 9.5
    assert logits_of(tr.net, 1.0).argmax() == 1 and logits_of(tr.net, -1.0).argmax() == 2
    # The saved model acts as attn eval runs it: greedy (test_eps 0) on the logits.
    policy = LearnedPolicy(name="ppo", checkpoint=str(tmp_path / "model.pt"), test_eps=0.0)
    env = Bandit()
    policy.reset(env, 0)
    obs, info = env.reset(seed=1)
    for _ in range(10):
        want = 1 if obs["features"][0] > 0 else 2
        assert policy.act(obs, info) == want
        obs, *_ = env.step(want)
    upd = pd.read_csv(tmp_path / "updates.csv")
    assert list(upd["update"]) == list(range(1, 31)) and list(upd["step"]) == [
        80 * u for u in range(1, 31)
    ]
    # the learning rate falls linearly to 0 over the run (CleanRL's anneal)
    assert upd["learning_rate"].iloc[0] == pytest.approx(3e-3)
    assert upd["learning_rate"].iloc[-1] == pytest.approx(3e-3 / 30)
    assert upd["entropy"].iloc[-1] < upd["entropy"].iloc[0]


def test_gae_against_its_definition():
    """A_t = sum_l (gamma lam)^l delta_{t+l} up to the episode's end, delta_t = r_t + gamma
    V(s_{t+1}) [not ended at t] - V(s_t): summed term by term, not by the recursion."""
    g = torch.Generator().manual_seed(0)
    T, N, gamma, lam = 7, 3, 0.9, 0.8
    r = torch.randn(T, N, generator=g, dtype=torch.float64)
    v = torch.randn(T, N, generator=g, dtype=torch.float64)
    last = torch.randn(N, generator=g, dtype=torch.float64)
    ended = (torch.rand(T, N, generator=g) < 0.3).double()
    adv, ret = gae(r, v, ended, last, gamma, lam)
    for n in range(N):
        for t in range(T):
            want = 0.0
            for k in range(t, T):
                nxt = last[n] if k == T - 1 else v[k + 1, n]
                delta = r[k, n] + gamma * nxt * (1 - ended[k, n]) - v[k, n]
                want += (gamma * lam) ** (k - t) * float(delta)
                if ended[k, n]:
                    break
            assert float(adv[t, n]) == pytest.approx(want, abs=1e-12)
    assert torch.equal(ret, adv + v)


def test_a_truncated_step_bootstraps_with_the_value_of_its_final_observation(tmp_path):
    tr = trainer(tmp_path, env=Constant, num_envs=2, total_steps=20, agent=ppo_agent(gamma=0.9))
    tr.obs, _ = tr.envs.reset(seed=0)
    from attn_cli.agents.logs import TrainingLogs

    logs = TrainingLogs(tmp_path, False, 0)
    tr.collect(logs)
    logs.close()
    r, v = tr.rollout.rewards.numpy(), tr.rollout.values.numpy()
    ended = tr.rollout.ended.numpy().astype(bool)
    assert ended[[4, 9]].all() and ended.sum() == 4
    # the observation never changes, so V(final obs) is V at any step of the rollout
    np.testing.assert_allclose(r[~ended], 1.0)
    np.testing.assert_allclose(r[ended], 1.0 + 0.9 * v[ended], rtol=1e-5)


def test_the_value_of_a_time_limited_task_is_its_infinite_return(tmp_path):
    """With the bootstrap, V learns 1 / (1 - gamma) = 10, not the mean return left before
    the time limit (about 4.1 at gamma 0.9 and 5 steps)."""
    agent = ppo_agent(gamma=0.9, lr=1e-2, num_steps=5, num_minibatches=1, anneal_lr=False)
    tr = trainer(tmp_path, env=Constant, num_envs=4, total_steps=2000, agent=agent)
    tr.train()
    with torch.no_grad():
        _, value = tr.net.policy_value(torch.zeros(1, 5, 7, 7), torch.tensor([[1.0] + [0] * 7]))
    assert float(value) == pytest.approx(10.0, abs=0.5)


# ------------------------------------------------------------------------------ resume


@pytest.mark.parametrize(
    "agent_kw",
    [{}, {"reward_norm": True}, {"lstm": 8, "num_minibatches": 3}],  # lstm: tests/test_ppo_lstm.py
    ids=["plain", "reward_norm", "lstm"],
)
def test_resume_continues_bit_for_bit(agent_kw, tmp_path):
    reward_norm = agent_kw.get("reward_norm", False)
    agent = lambda: ppo_agent(**agent_kw)  # noqa: E731
    kw = dict(num_envs=3, total_steps=240, checkpoint_every=60, frozen_fraction=0.5)
    full = trainer(tmp_path / "full", agent=agent(), **kw)
    full.train()
    part = trainer(tmp_path / "part", agent=agent(), stop_at=90, **kw)
    assert part.train()["status"] == "stopped"
    ckpt = C.load(tmp_path / "part" / "checkpoint.pt", expect=C.TRAIN_FORMAT)
    assert ckpt["step"] == 90 and ckpt["update"] == 3 and not ckpt["mid_episode"]
    again = trainer(tmp_path / "part", agent=agent(), **kw)
    again.load_state(ckpt)
    assert again.train()["status"] == "finished"
    for k, v in full.net.state_dict().items():
        assert torch.equal(v, again.net.state_dict()[k]), k
    for a, b in zip(
        full.optimizer.state_dict()["state"].values(),
        again.optimizer.state_dict()["state"].values(),
        strict=True,
    ):
        assert all(torch.equal(a[k], b[k]) for k in a)
    for name in ("progress.csv", "updates.csv"):
        cols = lambda p: pd.read_csv(p).drop(columns=["sps", "wall_s"])  # noqa: E731
        pd.testing.assert_frame_equal(
            cols(tmp_path / "full" / name), cols(tmp_path / "part" / name)
        )
    if reward_norm:
        assert again.return_norm.stats.var == full.return_norm.stats.var
        assert full.return_norm.scale != 1.0


def test_checkpoints_wait_for_an_update_that_ends_between_episodes(tmp_path):
    """7-step rollouts of 10-step episodes end between episodes every 10 updates (70 steps
    of each env): a stop asked for after the first update is made there."""
    tr = trainer(tmp_path, agent=ppo_agent(num_steps=7), num_envs=2, total_steps=700, stop_at=14)
    s = tr.train()
    assert s["status"] == "stopped" and s["step"] == 140
    assert C.load(tmp_path / "checkpoint.pt")["update"] == 10


# ----------------------------------------------------------------------- training envs


def test_each_env_starts_its_episodes_with_its_own_draw_of_options(tmp_path):
    tr = trainer(tmp_path, num_envs=3, total_steps=60, frozen_fraction=0.5)
    tr.train()
    # one draw of the trainer's generator per episode, in env order, at the first step of
    # each update's rollout here (10-step episodes, 10-step rollouts); the minibatch order
    # draws after each rollout
    rng = np.random.default_rng([0, 0x50504F])
    starts = E.EpisodeStarts({}, 0.5)
    want: list[list] = [[], [], []]
    for _ in range(2):
        for i in range(3):
            want[i].append(starts.draw(rng))
        for _ in range(tr.agent.update_epochs):
            rng.permutation(tr.batch_size)
    # what each env was reset with (the seeded reset and the autoresets take no options)
    got = [[o for o in e.unwrapped.options if o is not None] for e in tr.envs.envs]
    assert got == want and len(want[0]) == 2


def test_the_vector_env_of_the_simulator():
    from attn_cli.env.tracking_env import TargetTrackingEnv

    envs = E.make_vector_env({"episode_length": 2}, 2, native=False)
    assert envs.metadata["autoreset_mode"] == gym.vector.AutoresetMode.SAME_STEP
    with pytest.raises(ValueError, match="the first reset must reset every env"):
        E.reset_where(envs, np.array([True, False]), [None, None])
    # a resumed run's first reset: every env, each with its own options
    obs, _ = E.reset_where(envs, np.array([True, True]), [{"frozen": True}, {"frozen": False}])
    assert obs["maps"].shape == (2, 5, 25, 25)
    assert [e.unwrapped.params.frozen for e in envs.envs] == [True, False]
    obs, _ = envs.reset(seed=5)
    single, _ = TargetTrackingEnv(episode_length=2).reset(seed=6)
    np.testing.assert_array_equal(obs["features"][1], single["features"])  # env i: seed + i
    # per-env options through masked resets
    from attn_cli.evaluation.tasks import load_task

    start = load_task("discovery").start_options()
    E.reset_where(envs, np.array([True, True]), [{"frozen": False}, start])
    p0, p1 = (e.unwrapped.params for e in envs.envs)
    assert not p0.frozen and p1.frozen and list(p1.b2t_dist) == [15.0, 20.0]
    envs.step(np.array([0, 0]))
    obs, _, _, trunc, infos = envs.step(np.array([3, 3]))
    assert trunc.all()
    final = E.final_observations(infos, np.array([0, 1]), obs)
    assert final["maps"].shape == (2, 5, 25, 25)
    assert not np.array_equal(final["features"], obs["features"])  # obs: the next episode's
    coll = E.step_values(infos, "num_collisions", trunc, default=0)
    assert list(coll) == [int(infos["final_info"]["num_collisions"][i]) for i in range(2)]
    states = E.rng_states(envs)
    a = [e.unwrapped.np_random.random() for e in envs.envs]
    E.set_rng_states(envs, states)
    assert [e.unwrapped.np_random.random() for e in envs.envs] == a
    with pytest.raises(ValueError, match="holds 1 environment generator"):
        E.set_rng_states(envs, states[:1])


# ---------------------------------------------------------------------------- settings


def test_ppo_settings_are_checked():
    with pytest.raises(ValueError, match="agent.num_steps=0: must be an integer >= 1"):
        PPOConfig.from_mapping({"num_steps": 0})
    with pytest.raises(ValueError, match=r"agent.gae_lambda=1.5: must be in \[0, 1\]"):
        PPOConfig.from_mapping({"gae_lambda": 1.5})
    with pytest.raises(ValueError, match="agent.clip_coef=0: must be > 0"):
        PPOConfig.from_mapping({"clip_coef": 0})
    with pytest.raises(ValueError, match="agent.target_kl=-1: must be > 0 or null"):
        PPOConfig.from_mapping({"target_kl": -1})
    with pytest.raises(ValueError, match="agent.reward_norm_clip=0: must be > 0 or null"):
        PPOConfig.from_mapping({"reward_norm_clip": 0})
    with pytest.raises(ValueError, match="agent.anneal_lr='yes': must be true or false"):
        PPOConfig.from_mapping({"anneal_lr": "yes"})
    with pytest.raises(ValueError, match=r"unknown agent key\(s\) \['n_steps'\]"):
        PPOConfig.from_mapping({"n_steps": 128})
    with pytest.raises(ValueError, match="num_envs=0: must be null or an integer >= 1"):
        RunConfig.from_mapping({"num_envs": 0})
    with pytest.raises(ValueError, match="device='gpu': must be cpu, cuda, cuda:N or auto"):
        RunConfig.from_mapping({"device": "gpu"})
    with pytest.raises(
        ValueError, match=r"agent.num_minibatches=3: must be a divisor of .* 2 x 10 = 20"
    ):
        check_ppo(ppo_agent(num_minibatches=3), RunConfig(num_envs=2))
    with pytest.raises(ValueError, match="teacher='search': must be null with agent=ppo"):
        check_ppo(ppo_agent(), RunConfig(teacher="search", teacher_fraction=0.5))
    assert check_ppo(ppo_agent(num_minibatches=8), RunConfig()) == 8  # null: 8 envs
    check_together(AgentConfig(), RunConfig(num_envs=2))  # the value learners take more envs
    with pytest.raises(ValueError, match="teacher='search': must be null with num_envs=2"):
        check_together(AgentConfig(), RunConfig(num_envs=2, teacher="search"))
    with pytest.raises(ValueError, match="device='cuda': must be cpu for agent.algo=dqn"):
        check_together(AgentConfig(algo="dqn"), RunConfig(device="cuda"))


def test_device():
    assert resolve_device("cpu") == torch.device("cpu")
    assert resolve_device("auto").type == ("cuda" if torch.cuda.is_available() else "cpu")
    if not torch.cuda.is_available():
        with pytest.raises(ValueError, match="device='cuda': no CUDA device is available"):
            resolve_device("cuda")
    else:
        with pytest.raises(ValueError, match="device='cuda:99': there are"):
            resolve_device("cuda:99")


@pytest.mark.skipif(not torch.cuda.is_available(), reason="no CUDA device")
def test_ppo_on_cuda_learns_and_saves_cpu_loadable_models(tmp_path):
    tr = trainer(tmp_path, device="cuda", total_steps=2400, agent=ppo_agent(num_steps=20))
    assert next(tr.net.parameters()).is_cuda
    tr.train()
    net = C.network_from(C.load(tmp_path / "model.pt"))
    assert logits_of(net, 1.0).argmax() == 1 and logits_of(net, -1.0).argmax() == 2


def test_a_rollout_counts_collisions_and_returns_per_env(tmp_path):
    tr = trainer(tmp_path, num_envs=2, total_steps=40)
    tr.train()
    prog = pd.read_csv(tmp_path / "progress.csv")
    assert list(prog["step"]) == [20, 20, 40, 40] and list(prog["episode"]) == [1, 2, 3, 4]
    assert prog["collisions"].between(0, 10).all() and math.isnan(prog["loss"][0])


@pytest.mark.skipif(not E.native_vector_env(), reason="the simulator registers no batched env")
def test_ppo_on_the_batched_simulator_is_ppo_on_single_envs(tmp_path):
    agent = PPOConfig(num_steps=20, num_minibatches=2, hiddens=[16])
    run = ppo_run(num_envs=2, total_steps=80, episode_mix={"discovery": 0.5})
    nets = []
    for native in (True, False):
        envs = E.make_vector_env({"episode_length": 20}, 2, native=native)
        assert isinstance(envs.unwrapped, gym.vector.SyncVectorEnv) != native
        tr = PPO(agent, run, envs, tmp_path / str(native))
        tr.train()
        nets.append(tr.net.state_dict())
    assert all(torch.equal(nets[0][k], nets[1][k]) for k in nets[0])
    logs = [(tmp_path / str(n) / "progress.csv").read_text() for n in (True, False)]
    assert logs[0] == logs[1] and len(logs[0].splitlines()) == 1 + 4


def test_entropy_schedule_and_layer_norm(tmp_path):
    """ent_coef_end: the entropy weight falls linearly over the run (by hand at three steps);
    layer_norm: a LayerNorm before each hidden ReLU, which the saved model rebuilds."""
    agent = ppo_agent(ent_coef=0.05, ent_coef_end=0.01, layer_norm=True)
    tr = trainer(tmp_path, agent=agent, num_envs=4, total_steps=400)
    for step, want in ((0, 0.05), (200, 0.03), (400, 0.01), (800, 0.01)):
        tr.step = step
        assert tr.ent_coef() == pytest.approx(want)
    tr.step = 0
    norms = [m for m in tr.net.mlp if isinstance(m, torch.nn.LayerNorm)]
    assert len(norms) == 1 and norms[0].normalized_shape == (64,)
    assert tr.train()["status"] == "finished"
    from attn_cli.agents import checkpoint as C

    net = C.network_from(C.load(tmp_path / "model.pt"))
    assert net.layer_norm and np.allclose(logits_of(net, 1.0), logits_of(tr.net.eval(), 1.0))
    assert ppo_agent().ent_coef_end is None and not ppo_agent().layer_norm
    with pytest.raises(ValueError, match="agent.ent_coef_end"):
        PPOConfig(ent_coef_end=-1.0).validate()


class CollisionCue(Bandit):
    """The observation says nothing; info["collision"] (a coin each step, False at a reset)
    says which action pays 1 at the next step: action 1 after a collision, else action 2.
    Only a network that takes the collision flag (agent.collision_input) can learn it."""

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed, options=options)
        self.hit = False
        self.context = 0.0
        return self._obs(), {"collision": False}

    def step(self, action):
        r = 1.0 if int(action) == (1 if self.hit else 2) else 0.0
        self.t += 1
        self.hit = bool(self.np_random.random() < 0.5)
        info = {"collision": self.hit, "num_collisions": 0}
        return self._obs(), r, False, self.t >= self.length, info


def test_collision_input_lets_the_policy_see_its_last_collision(tmp_path):
    """With agent.collision_input the policy learns what the collision flag alone tells it
    (a return near 10 per episode, where without the flag 1 in 2 steps is the best), and the
    saved model acts on the flag as attn eval gives it (info["collision"])."""
    agent = ppo_agent(num_steps=20, collision_input=True)
    # above the 5.5 that ignoring the flag allows
    assert late_return(tmp_path, CollisionCue, agent, 6000) >= 9.0
    policy = LearnedPolicy(name="ppo", checkpoint=str(tmp_path / "model.pt"), test_eps=0.0)
    env = CollisionCue()
    policy.reset(env, 0)
    obs, info = env.reset(seed=1)
    for _ in range(10):
        want = 1 if info["collision"] else 2
        assert policy.act(obs, info) == want
        obs, _, _, _, info = env.step(want)
    # Without the flag the same training cannot separate the two cases.
    assert late_return(tmp_path / "blind", CollisionCue, ppo_agent(num_steps=20), 6000) < 7.0


def test_a_checkpoint_from_before_collision_input_resumes_without_it(tmp_path):
    """A PPO run saved before agent.collision_input existed reads as collision_input=False
    (what it ran with), so that `resume` accepts it and rebuilds the same network."""
    import json

    tr = trainer(tmp_path, num_envs=2, total_steps=40)
    tr.train()
    ckpt = C.load(tmp_path / "checkpoint.pt")
    old = {"agent": {k: v for k, v in vars(ppo_agent()).items() if k != "collision_input"}}
    ckpt["config"] = json.dumps(old)
    cfg = C.config_of(ckpt)
    assert cfg["agent"]["collision_input"] is False
    assert PPOConfig.from_mapping(cfg["agent"]).collision_input is False
