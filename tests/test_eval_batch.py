"""`attn eval` on the batched simulator: the same episodes.csv (every column but the decision
time), positions and traces as the per-episode path, for every agent that acts on a batch."""

import numpy as np
import pandas as pd
import pytest

from attn_cli.cli import main
from attn_cli.policies import make_policy


def _run(tmp_path, name, *overrides):
    out = tmp_path / name
    args = ["eval", "episode_set=large", "episodes=4", "progress=false", f"hydra.run.dir={out}"]
    assert main([*args, *overrides]) == 0
    return out


@pytest.mark.parametrize(
    "agent",
    [
        ["agent=random"],
        ["agent=greedy", "task=in_sight"],
        ["agent=attn", "agent.test_eps=0.05", "task=discovery"],
        ["agent=attn", "task=two_target", "env=two_target"],
    ],
)
def test_batch_path_gives_the_same_episodes(tmp_path, agent):
    one = _run(tmp_path, "one", *agent, "num_envs=1")
    batch = _run(tmp_path, "batch", *agent, "num_envs=3")  # a batch of 3, then 1
    a, b = pd.read_csv(one / "episodes.csv"), pd.read_csv(batch / "episodes.csv")
    cols = [c for c in a.columns if not c.startswith("decision")]
    assert len(cols) < len(a.columns)  # the decision time is the one column left out
    pd.testing.assert_frame_equal(a[cols], b[cols])
    with np.load(one / "positions.npz") as za, np.load(batch / "positions.npz") as zb:
        assert sorted(za.files) == sorted(zb.files) and "trace_pose" in za.files
        for k in za.files:
            np.testing.assert_array_equal(za[k], zb[k], err_msg=k)


def test_planners_keep_the_per_episode_path():
    assert make_policy({"name": "random"}).batchable
    assert make_policy({"name": "greedy"}).batchable
    assert make_policy({"name": "attn"}).batchable
    assert not make_policy({"name": "arvi"}).batchable
    assert not make_policy({"name": "search"}).batchable


def test_bad_num_envs_is_a_clear_error(tmp_path, capsys):
    code = main(["eval", "agent=random", "num_envs=0", f"hydra.run.dir={tmp_path / 'x'}"])
    assert code == 2
    err = capsys.readouterr().err
    assert "num_envs=0" in err and "Traceback" not in err
    assert not (tmp_path / "x").exists()
