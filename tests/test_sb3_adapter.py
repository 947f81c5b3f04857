"""SB3's VecEnv over the batched simulator: its contract, and a short SB3 PPO run that trains."""

from __future__ import annotations

import numpy as np
import pytest
from stable_baselines3 import PPO  # the [dev] extra installs it
from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

from attn_cli.env.sb3 import make_sb3_vec_env


def test_vec_env_contract_and_terminal_observation():
    venv = make_sb3_vec_env(num_envs=3, episode_length=4, info_keys=("discovered",))
    venv.seed(5)
    obs = venv.reset()
    assert obs["maps"].shape == (3, 5, 25, 25)
    for _ in range(4):
        obs, rew, done, infos = venv.step(np.array([0, 1, 2]))
        assert rew.dtype == np.float32 and done.shape == (3,)
        assert all("discovered" in i for i in infos)
    assert done.all()
    for i in range(3):
        term = infos[i]["terminal_observation"]
        assert infos[i]["TimeLimit.truncated"] is True
        assert term["maps"].shape == (5, 25, 25)
    # seed(5) seeds environment i with 5 + i, as the single env reset(seed=5 + i)
    import gymnasium as gym

    from attn_cli import ENV_ID

    venv.seed(5)
    first = venv.reset()
    single = gym.make(ENV_ID, episode_length=4)
    so, _ = single.reset(seed=6)
    np.testing.assert_array_equal(first["features"][1], so["features"])
    with pytest.raises(ValueError, match=r"info_keys: unknown \['nope'\]"):
        make_sb3_vec_env(num_envs=1, info_keys=("nope",))


def test_sb3_ppo_trains_on_the_batched_env():
    venv = VecNormalize(VecMonitor(make_sb3_vec_env(num_envs=4, episode_length=16)), norm_obs=False)
    model = PPO(
        "MultiInputPolicy",
        venv,
        n_steps=16,
        batch_size=32,
        n_epochs=1,
        seed=0,
        policy_kwargs={"net_arch": [32]},
        device="cpu",
    )
    before = [p.detach().clone() for p in model.policy.parameters()]
    model.learn(total_timesteps=128)
    assert model.num_timesteps == 128
    after = list(model.policy.parameters())
    assert any(
        not np.allclose(a.detach().numpy(), b.numpy()) for a, b in zip(after, before, strict=True)
    )
    assert len(model.ep_info_buffer) >= 4  # VecMonitor saw the 16-step episodes end
