"""The map-aware baselines: the cost-to-go field, the oracle and the searcher."""

import math

import numpy as np
import pytest

from attn_cli.cli import main
from attn_cli.env.tracking_env import TargetTrackingEnv
from attn_cli.evaluation import runner
from attn_cli.evaluation.episodes import stored_set
from attn_cli.evaluation.tasks import load_task
from attn_cli.policies.baselines import GreedyPolicy
from attn_cli.policies.search import OraclePolicy, SearchPolicy, WatchPolicy


def octile(a, b, res):
    """The 8-connected grid distance between cells a and b, by hand."""
    dy, dx = abs(a[0] - b[0]), abs(a[1] - b[1])
    return res * (max(dx, dy) + (math.sqrt(2) - 1) * min(dx, dy))


def test_cost_to_go_is_the_grid_distance_and_walls_only_lengthen_it():
    env = TargetTrackingEnv(map="empty")
    env.reset(seed=0)
    pol = OraclePolicy()
    pol.reset(env, 0)
    goal = np.array([36.2, 36.2])
    field = pol._field_to(goal)
    g = pol._cell(goal)
    for xy in ([46.2, 40.2], [20.0, 55.0], [36.2, 30.0]):
        c = pol._cell(np.array(xy))
        assert field[c] == pytest.approx(octile(g, c, env.grid.res))

    env = TargetTrackingEnv(map="dynamic")
    env.reset(seed=3)
    pol.reset(env, 0)
    free = np.argwhere(~pol._blocked)
    goal_cell = tuple(free[len(free) // 2])
    field = pol._field_to(pol._centres[goal_cell])
    rng = np.random.default_rng(0)
    for c in free[rng.choice(len(free), 200, replace=False)]:
        if np.isfinite(field[tuple(c)]):
            # Geodesic >= straight-line grid distance, cell costs >= 1 everywhere.
            assert field[tuple(c)] >= octile(goal_cell, c, env.grid.res) - 1e-9
    assert field[goal_cell] == 0.0
    assert np.isinf(field[pol._blocked]).all()  # no path through a wall's margin


def _rates(task_name, policies, n=10):
    task = load_task(task_name)
    episodes = stored_set(task)  # its first 10 episodes are the paper set
    env = TargetTrackingEnv(**task.env_args())
    out = {}
    for name, pol in policies.items():
        recs = [runner.run_episode(env, pol, episodes, k, task, 0) for k in range(n)]
        found = [bool(np.any(r.observed)) for r in recs]
        out[name] = (np.mean(found), np.mean([r.collisions for r in recs]))
    return out


def test_the_oracle_reaches_every_navigation_target_that_greedy_does_not():
    rates = _rates("navigation", {"oracle": OraclePolicy(), "greedy": GreedyPolicy()})
    assert rates["oracle"] == (1.0, 0.0)  # found in every episode, never hit a wall
    assert rates["greedy"][0] <= 0.3  # greedy stalls behind obstacles (0.08 on 100)


def test_the_searcher_finds_discovery_targets_that_greedy_never_sees():
    rates = _rates("discovery", {"search": SearchPolicy(), "greedy": GreedyPolicy()})
    assert rates["search"][0] >= 0.8 and rates["search"][1] == 0.0
    assert rates["greedy"][0] == 0.0  # greedy parks at the stale belief


@pytest.mark.parametrize(
    "args, message",
    [
        (["agent=search", "agent.search_sd=-1"], "agent.search_sd=-1: must be a finite number > 0"),
        (["agent=search", "agent.edge_cost=-1"], "agent.edge_cost=-1: must be a finite number"),
        (["agent=search", "agent.view_cells=2.5"], "agent.view_cells=2.5: must be an integer"),
        (["agent=oracle", "agent.heading_weight=abc"], "agent.heading_weight='abc': must be a"),
        (["agent=watch", "agent.view_fov_deg=0"], "agent.view_fov_deg=0: must be a finite number"),
    ],
)
def test_bad_settings_are_named(args, message, tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["eval", *args, f"hydra.run.dir={out}"]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    assert not out.exists()


def test_the_searchers_advice_is_what_a_searcher_new_to_the_state_does():
    # A searcher drives discovery episodes; a twin asks for advice before each of its own
    # actions. The advice must be what a searcher that has never seen the episode does at
    # that state (a fresh reset: no search goal), the twin's own actions must stay those of
    # the driver (advice leaves its goal memory alone), and somewhere the remembered goal
    # must make the driver act otherwise than the advice. replan_dist 0: every field is
    # exact, so the only state a fresh searcher lacks is the goal.
    task = load_task("discovery")
    episodes = stored_set(task)
    env = TargetTrackingEnv(**task.env_args())
    driver, twin, new = (SearchPolicy(replan_dist=0.0) for _ in range(3))
    compared = differ = 0
    for k in range(3):
        obs, info = env.reset(seed=k, options={"episode": episodes.episode(k)})
        driver.reset(env, k)
        twin.reset(env, k)
        done, t = False, 0
        while not done:
            advice = twin.advise(obs, info)
            action = driver.act(obs, info)
            assert twin.act(obs, info) == action
            if t % 4 == 0:  # a fresh reset is slow; every fourth step is enough
                new.reset(env, k)
                assert new.act(obs, info) == advice
                compared += 1
            differ += int(advice != action)
            obs, _, term, trunc, info = env.step(action)
            done, t = term or trunc, t + 1
    assert compared > 50 and differ > 0


def test_asking_for_advice_leaves_the_searchers_own_fields_alone():
    # With the default replan_dist the searcher reuses a cost-to-go field while its goal moves
    # less than 2 m. Advice must keep its own fields apart: a twin that asks for advice before
    # each action acts exactly as a driver that never does, step for step.
    task = load_task("discovery")
    episodes = stored_set(task)
    env = TargetTrackingEnv(**task.env_args())
    driver, twin = SearchPolicy(), SearchPolicy()
    steps = differ = 0
    for k in range(4):
        obs, info = env.reset(seed=k, options={"episode": episodes.episode(k)})
        driver.reset(env, k)
        twin.reset(env, k)
        done = False
        while not done:
            advice = twin.advise(obs, info)
            action = driver.act(obs, info)
            assert twin.act(obs, info) == action, f"episode {k}, step {steps}"
            # The field it acted on is the driver's (a goal advised within 2 m of its own
            # would otherwise have left the advice's field in its place).
            assert np.array_equal(twin._field_goal, driver._field_goal)
            differ += int(advice != action)
            obs, _, term, trunc, info = env.step(action)
            done, steps = term or trunc, steps + 1
    assert steps > 300 and differ > 0


def test_the_watchers_viewing_cells_are_those_that_see_both_beliefs_at_once():
    # A literal check of every cell: both beliefs within range, at most the cone apart as seen
    # from the cell (for two beliefs, each is within half the cone of their mean direction
    # exactly when the angle between them is at most the cone), in line of sight, and the
    # cell clear of the wall margin.
    env = TargetTrackingEnv(map="dynamic", num_targets=2)
    env.reset(seed=4)
    pol = WatchPolicy(view_range=8.0, view_fov_deg=90.0, pair_range=9.0, min_range=1.5)
    pol.reset(env, 0)
    rng = np.random.default_rng(0)
    free = np.argwhere(pol._cost == 1.0)
    checked = found = 0
    for _ in range(4):
        centre = pol._centres[tuple(free[rng.integers(len(free))])]
        means = centre + rng.uniform(-5.0, 5.0, (2, 2))
        for cone in (True, False):
            mask = pol._view_mask(means, cone)
            far = 8.0 if cone else 9.0
            near = free[np.hypot(*(pol._centres[tuple(free.T)] - centre).T) < 10.0]
            for cy, cx in near[rng.choice(len(near), 300, replace=False)]:
                p = pol._centres[cy, cx]
                r = [math.dist(p, m) for m in means]
                a0, a1 = (math.atan2(m[1] - p[1], m[0] - p[0]) for m in means)
                apart = abs((a0 - a1 + math.pi) % (2 * math.pi) - math.pi)
                want = all(1.5 <= x <= far for x in r) and (not cone or apart <= math.pi / 2)
                want = want and not env.grid.line_of_sight_blocked(p, means).any()
                assert mask[cy, cx] == want, (cone, cy, cx)
                checked, found = checked + 1, found + int(want)
            # the wall margin's cells never qualify
            assert not mask[pol._cost != 1.0].any()
    assert checked == 2400 and found > 300


def test_the_watcher_sees_both_targets_more_often_than_greedy_and_is_the_searcher_alone():
    task = load_task("two_target")
    episodes = stored_set(task)
    env = TargetTrackingEnv(**task.env_args())
    both = {}
    for name, pol in {"watch": WatchPolicy(), "greedy": GreedyPolicy()}.items():
        recs = [runner.run_episode(env, pol, episodes, k, task, 0) for k in range(6)]
        both[name] = np.mean([r.observed[1:].all(axis=1).mean() for r in recs])
        assert sum(r.collisions for r in recs) == 0
    # greedy follows one belief at a time: 0.05 of these steps see both, the watcher's 0.17
    assert both["watch"] >= both["greedy"] + 0.08, both

    task = load_task("discovery")  # one target: every action is the searcher's (with its settings)
    episodes = stored_set(task)
    env = TargetTrackingEnv(**task.env_args())
    for k in range(2):
        recs = [
            runner.run_episode(env, pol, episodes, k, task, 0)
            for pol in (WatchPolicy(), SearchPolicy(lost_sd=WatchPolicy().lost_sd))
        ]
        assert np.array_equal(recs[0].agent_pose, recs[1].agent_pose)


def _next_to_margin(env, xy):
    """Whether the cell holding ``xy`` is free but one of its 8 neighbours is in the
    collision margin, by the env's own collision test of the cell centres."""
    res = env.grid.res
    c = np.floor((np.asarray(xy) - env.grid.mapmin) / res)
    centre = env.grid.mapmin + (c + 0.5) * res
    around = [centre + res * np.array([dx, dy]) for dx in (-1, 0, 1) for dy in (-1, 0, 1)]
    return not env.is_collision(centre) and any(env.is_collision(p) for p in around)


def test_edge_cost_keeps_the_searcher_a_cell_away_from_the_collision_margin():
    task = load_task("navigation")
    episodes = stored_set(task)
    env = TargetTrackingEnv(**task.env_args())
    out = {}
    for cost in (0.0, 2.0):
        pol, near, steps, found = SearchPolicy(edge_cost=cost), 0, 0, []
        for k in range(10):
            rec = runner.run_episode(env, pol, episodes, k, task, 0)
            assert rec.collisions == 0
            near += sum(_next_to_margin(env, p[:2]) for p in rec.agent_pose[1:])
            steps += len(rec.agent_pose) - 1
            found.append(bool(np.any(rec.observed)))
        out[cost] = (near / steps, np.mean(found))
    # these 10 episodes: 2.6 % of the poses by the margin without the cost, 0.2 % with it
    assert out[0.0][0] > 0.02 and out[2.0][0] < 0.25 * out[0.0][0]
    assert out[0.0][1] == out[2.0][1] == 1.0  # and it still reaches every target


def test_the_watcher_takes_the_searchers_settings_with_its_own_lost_sd():
    from attn_cli.policies.registry import make_policy

    pol = make_policy({"name": "watch", "edge_cost": 0.5, "discount_dist": 5.0})
    assert (pol.edge_cost, pol.discount_dist, pol.lost_sd) == (0.5, 5.0, 4.0)
    assert SearchPolicy().lost_sd == 1.5 and WatchPolicy(lost_sd=2.0).lost_sd == 2.0
    with pytest.raises(ValueError, match=r"agent 'watch': bad key.*valid: .*'standoff'"):
        make_policy({"name": "watch", "standof": 2.0})
    with pytest.raises(ValueError, match="agent.edge_cost=-1"):
        make_policy({"name": "watch", "edge_cost": -1})
