"""Training-only reward terms (attn_cli.agents.shaping), by hand on vector-env infos."""

import numpy as np
import pytest

from attn_cli.agents.ppo_config import PPOConfig
from attn_cli.agents.shaping import Shaping


def _infos():
    # env 1's episode ended this step: its step's info is in final_info, the top level holds
    # the next episode's first info (whose values must not be used)
    return {
        "new_cells": np.array([40, 999, 0]),
        "_new_cells": np.ones(3, bool),
        "collision": np.array([False, True, True]),
        "_collision": np.ones(3, bool),
        "final_info": {
            "new_cells": np.array([0, 7, 0]),
            "_new_cells": np.array([False, True, False]),
            "collision": np.array([False, False, False]),
            "_collision": np.array([False, True, False]),
        },
    }


def test_count_bonus_and_collision_shaping_by_hand():
    reward = np.array([-2.0, -1.5, -3.0])
    ended = np.array([False, True, False])
    out = Shaping(count_bonus=0.01, collision_shaping=4.0)(reward, _infos(), ended)
    np.testing.assert_allclose(out, [-2.0 + 0.40, -1.5 + 0.07, -3.0 - 4.0], rtol=0, atol=1e-12)
    assert reward[0] == -2.0  # the paper's reward is left as it was


def test_no_shaping_is_the_paper_reward():
    s = Shaping()
    assert not s.active
    reward = np.array([-2.0, -1.5, -3.0])
    np.testing.assert_array_equal(s(reward, _infos(), np.zeros(3, bool)), reward)


@pytest.mark.parametrize("key", ["count_bonus", "collision_shaping", "geodesic_shaping"])
def test_negative_terms_are_refused_by_name(key):
    with pytest.raises(ValueError, match=f"agent.{key}"):
        PPOConfig(**{key: -1.0}).validate()


def test_geodesic_shaping_telescopes_over_an_episode():
    """Potential-based shaping (Ng et al. 1999): over an episode the discounted sum of the
    added terms is gamma^T Phi(s_T) - Phi(s_0), whatever happened in between; here on the
    batched simulator itself, with the first state's Phi from the reset and the last one's
    from final_info."""
    import gymnasium as gym

    from attn_cli import ENV_ID

    n, gamma, coef = 3, 0.9, 0.5
    envs = gym.make_vec(
        ENV_ID, num_envs=n, vectorization_mode="vector_entry_point", geodesic_info=True,
        episode_length=12,
    )  # fmt: skip
    shaping = Shaping(geodesic_shaping=coef, gamma=gamma, num_envs=n)
    _, info = envs.reset(seed=3)
    shaping.begin(info, np.ones(n, bool))
    d0 = info["geodesic_to_belief"].copy()
    rng = np.random.default_rng(0)
    total, moved = np.zeros(n), False
    for t in range(12):
        _, reward, _, truncated, info = envs.step(rng.integers(0, 12, n))
        added = shaping(reward, info, truncated) - reward
        total += gamma**t * added
        d = info["geodesic_to_belief"]
        moved |= bool((d != d0).any())
    assert truncated.all() and moved
    d_final = info["final_info"]["geodesic_to_belief"]
    np.testing.assert_allclose(total, gamma**12 * -coef * d_final + coef * d0, atol=1e-9)
    assert np.isnan(shaping.phi).all()  # the next episodes' Phi waits for their reset
    with pytest.raises(RuntimeError, match="first state"):
        shaping(reward, info, np.zeros(n, bool))


def test_geodesic_shaping_needs_the_envs_distance():
    s = Shaping(geodesic_shaping=1.0, num_envs=3)
    with pytest.raises(ValueError, match="geodesic_info=True"):
        s.begin(_infos(), np.ones(3, bool))


def test_count_bonus_scope_undiscovered_stops_once_every_target_was_seen():
    # 2 targets per env. Env 0: one target still unseen, so the bonus is paid. Env 1 ended:
    # its final info says both seen (no bonus), the next episode's first info (all unseen)
    # must not count. Env 2: both seen, no bonus although it scanned new cells.
    infos = _infos()
    infos["new_cells"] = np.array([40, 999, 25])
    infos["discovered"] = np.array([[True, False], [False, False], [True, True]])
    infos["_discovered"] = np.ones(3, bool)
    infos["final_info"]["discovered"] = np.array([[False, False], [True, True], [False, False]])
    infos["final_info"]["_discovered"] = np.array([False, True, False])
    reward = np.array([-2.0, -1.5, -3.0])
    ended = np.array([False, True, False])
    out = Shaping(count_bonus=0.01, count_bonus_scope="undiscovered")(reward, infos, ended)
    np.testing.assert_allclose(out, [-2.0 + 0.40, -1.5, -3.0], rtol=0, atol=1e-12)
    # the default scope pays every env's new cells (the simulator counts only scans with no
    # target in sight)
    out = Shaping(count_bonus=0.01)(reward, infos, ended)
    np.testing.assert_allclose(out, [-2.0 + 0.40, -1.5 + 0.07, -3.0 + 0.25], rtol=0, atol=1e-12)


def test_count_bonus_scope_is_refused_by_name():
    with pytest.raises(ValueError, match=r"agent.count_bonus_scope.*out_of_sight or undiscovered"):
        PPOConfig(count_bonus_scope="always").validate()
    with pytest.raises(ValueError, match=r"agent.count_bonus_scope='always'"):
        Shaping(count_bonus=0.01, count_bonus_scope="always")
    with pytest.raises(ValueError, match=r"needs info\['discovered'\]"):
        Shaping(count_bonus=0.01, count_bonus_scope="undiscovered")(
            np.zeros(3), _infos(), np.zeros(3, bool)
        )


def test_count_bonus_scope_undiscovered_on_the_batched_env():
    # targets frozen until seen: in-sight starts (envs 0, 1) see theirs at once, discovery
    # starts (envs 2, 3) search; the bonus is paid only before each env's first sighting
    import gymnasium as gym

    import attn_cli.env  # noqa: F401  (registers the env)
    from attn_cli.evaluation.tasks import load_task

    n = 4
    envs = gym.make_vec(
        "attn/TargetTracking-v0", num_envs=n, vectorization_mode="vector_entry_point"
    )
    starts = [
        load_task(t).start_options() for t in ("in_sight", "in_sight", "discovery", "discovery")
    ]
    envs.reset(seed=3, options={"reset_mask": np.ones(n, bool), "per_env": starts})
    shaping = Shaping(count_bonus=0.01, count_bonus_scope="undiscovered", num_envs=n)
    rng = np.random.default_rng(0)
    seen = np.zeros(n, bool)
    steps_after = paid_after = paid_before = 0.0
    for _ in range(60):
        _, reward, term, trunc, infos = envs.step(rng.integers(0, 12, size=n))
        ended = term | trunc
        assert not ended.any()  # the episodes are longer than this loop
        bonus = shaping(reward, infos, ended) - reward
        paid_after += bonus[seen].sum()
        paid_before += bonus[~seen].sum()
        steps_after += seen.sum()
        seen |= infos["discovered"].all(axis=1)
    envs.close()
    assert seen[:2].all() and steps_after > 0
    assert paid_after == 0.0
    assert paid_before > 0.0
