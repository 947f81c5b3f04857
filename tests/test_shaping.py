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


@pytest.mark.parametrize("key", ["count_bonus", "collision_shaping"])
def test_negative_terms_are_refused_by_name(key):
    with pytest.raises(ValueError, match=f"agent.{key}"):
        PPOConfig(**{key: -1.0}).validate()
