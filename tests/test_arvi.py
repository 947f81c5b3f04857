"""ARVI: the covariance recursion, the tie-break plan, tracking, pruning and the budgets."""

import math

import numpy as np
import pytest

from attn_cli.env.dynamics import TAU, noise_covariance, se2_step, transition_matrix
from attn_cli.env.kalman import kf_predict, kf_update, logdet, range_bearing
from attn_cli.env.tracking_env import TargetTrackingEnv
from attn_cli.policies import make_policy
from attn_cli.policies.arvi import ARVIConfig, ARVIPlanner, ARVIPolicy


def empty_env(agent, belief, target=None, **kw):
    env = TargetTrackingEnv(map="empty", frozen=True, **kw)
    target = belief if target is None else target
    _, info = env.reset(
        seed=0, options={"episode": {"agent": agent, "beliefs": [belief], "targets": [target]}}
    )
    return env, info


def planner(env, **kw):
    cfg = ARVIConfig(**kw)
    return ARVIPlanner(cfg, env.grid, env.is_collision, env.q_b, env.sensor_range, env.fov)


def start(info):
    return info["agent_pose"], info["belief_mean"], info["belief_cov"]


def test_covariance_recursion_matches_the_simulators_filter():
    """Along one action sequence, the planner's posteriors equal the environment's Kalman
    filter fed zero-innovation measurements (so its mean follows A^t m, the planner's
    linearisation point), and pure predictions where the mean is out of view."""
    env, info = empty_env([30.0, 36.2, 0.3], [34.0, 38.0, 0.6, -0.4])
    p = planner(env, range_offset=0.0)
    actions = [1, 0, 4, 10, 2, 9, 7, 11, 3, 1, 5, 6]
    cost, covs = p.rollout(*start(info), actions)

    a, w = transition_matrix(TAU), noise_covariance(env.q_b, TAU)
    pose, m, c = info["agent_pose"].copy(), info["belief_mean"][0].copy(), info["belief_cov"][0]
    total, seen = 0.0, 0
    for t, act in enumerate(actions):
        if t:
            m, c = kf_predict(m, c, a, w)
        v, om = env.actions[act]
        pose = se2_step(pose, v, om, TAU)
        r, b = range_bearing(m[:2], pose)
        if r < env.sensor_range and abs(b) < env.fov / 2:
            m, c = kf_update(m, c, np.array([r, b]), pose, env.R)
            seen += 1
        np.testing.assert_allclose(covs[t, 0], c, rtol=1e-9, atol=1e-12)
        total += float(logdet(c))
    assert 0 < seen < len(actions)  # both branches of the recursion were exercised
    assert cost == pytest.approx(total, rel=1e-12)


def test_the_searched_cost_is_the_rollout_cost_of_the_plan():
    env, info = empty_env([30.0, 36.2, 0.0], [36.0, 37.2, 0.5, -0.3])
    p = planner(env, budget_s=None, budget_nodes=20000)
    plan = p.plan(*start(info))
    assert len(plan.actions) == 12
    assert plan.cost == pytest.approx(p.rollout(*start(info), plan.actions)[0], rel=1e-12)


@pytest.mark.parametrize("budget", [dict(budget_s=None, budget_nodes=30000), dict(budget_s=0.2)])
def test_far_belief_gives_the_tie_break_plan(budget):
    """Nothing visible anywhere in the tree: every path costs the same and insertion order
    wins, so the plan is the first primitive (3 m/s, +pi/2) twelve times (InfoPlanner
    `PlanARVI` keeps insertion order on ties; paper Sec. V-D: ARVI "fails to find a path to the
    target ... when target is located far from the agent")."""
    env, info = empty_env([16.0, 36.2, 0.0], [56.0, 36.2])
    assert np.hypot(*(info["belief_mean"][0, :2] - info["agent_pose"][:2])) == pytest.approx(40)
    assert planner(env, **budget).plan(*start(info)).actions == [0] * 12


def test_a_target_ahead_is_kept_in_view():
    """A target 6 m ahead driving away at 2 m/s along a straight recorded path: ARVI follows
    it and keeps it in view every step, without a collision."""
    k = np.arange(1, 101)
    path = np.stack([20 + 1.0 * k, 36.2 + 0 * k, 2.0 + 0 * k, 0 * k], -1)[None]
    env = TargetTrackingEnv(map="empty", frozen=True, q=0.2, nu_max=3.0)
    _, info = env.reset(
        seed=0,
        options={
            "episode": {
                "agent": [14.0, 36.2, 0.0],
                "beliefs": [[20.0, 36.2]],
                "targets": [[20.0, 36.2]],
                "target_paths": path,
            }
        },
    )
    pol = ARVIPolicy(budget_s=None, budget_nodes=8000)
    pol.reset(env, 0)
    seen, obs = [], None
    for _ in range(40):
        obs, _, _, _, info = env.step(pol.act(obs, info))
        seen.append(bool(info["observed"][0]))
    assert all(seen)
    assert info["num_collisions"] == 0
    assert len(pol.plans) == 40 // 5  # re-planned every 5 steps


def test_pruning_keeps_the_exhaustive_optimum_with_far_fewer_nodes():
    """Horizon 4, belief 6 m behind the robot: greedy lookahead is suboptimal; the pruned
    anytime search finds the exhaustive optimum with a fraction of its nodes."""
    env, info = empty_env([30.0, 36.2, 0.0], [24.0, 36.2])
    exhaustive = planner(env, horizon=4, n_controls=1, delta=0.5, first_arrival=False,
                         budget_s=None).plan(*start(info))  # fmt: skip
    assert exhaustive.nodes == 1 + sum(12**t for t in range(1, 5))  # open space: all feasible
    greedy = planner(env, horizon=4, n_controls=1, budget_s=0.0).plan(*start(info))
    pruned = planner(env, horizon=4, n_controls=1, budget_s=None, budget_nodes=1000).plan(
        *start(info)
    )
    assert greedy.cost > exhaustive.cost + 1.0
    assert pruned.nodes < exhaustive.nodes / 10
    assert pruned.cost == pytest.approx(exhaustive.cost, abs=1e-9)
    # The cost of any plan is at least the exhaustive minimum.
    for plan in (greedy, pruned):
        assert plan.cost >= exhaustive.cost - 1e-9


def test_first_passes_open_nothing_in_open_space():
    """After the greedy pass every depth holds one open node and its siblings within 1.5 m, so
    passes with crossing radius above 1.5 m (delta >= 1.81) open nothing (children of one node
    lie within 1.5 m, and InfoPlanner's `ComputeStateMetric` makes the crossing radius
    sqrt(delta^2 - 1))."""
    env, info = empty_env([30.0, 36.2, 0.0], [56.0, 36.2])
    p = planner(env, budget_s=None, budget_nodes=0)
    greedy = p.plan(*start(info))
    assert greedy.opened_per_depth[:12] == [1] * 12
    p._node_limit = math.inf  # lift the budget to drive the passes by hand
    for delta in np.arange(3.0, 1.8, -0.05):
        assert not p._improve(math.inf, float(delta))
    assert p._improve(math.inf, 1.2)


def test_node_budget_is_deterministic_and_wall_budget_is_respected():
    env, info = empty_env([30.0, 36.2, 0.0], [36.0, 37.2, 0.5, -0.3])
    a = planner(env, budget_s=None, budget_nodes=15000).plan(*start(info))
    b = planner(env, budget_s=None, budget_nodes=15000).plan(*start(info))
    assert (a.actions, a.cost, a.nodes) == (b.actions, b.cost, b.nodes)
    for budget in (0.1, 0.3):
        plan = planner(env, budget_s=budget).plan(*start(info))
        assert plan.elapsed_s - plan.greedy_s <= 1.1 * budget
        assert plan.elapsed_s - plan.greedy_s >= budget  # anytime: it uses all it is given


def test_paper_mode_plans_and_never_does_worse_than_greedy():
    env, info = empty_env([30.0, 36.2, 0.0], [24.0, 36.2])
    cfg = ARVIConfig.for_mode("paper", budget_s=None, budget_nodes=20000)
    p = ARVIPlanner(cfg, env.grid, env.is_collision, env.q_b, env.sensor_range, env.fov)
    plan = p.plan(*start(info))
    greedy = ARVIPlanner(
        ARVIConfig.for_mode("paper", budget_s=0.0), env.grid, env.is_collision, env.q_b
    ).plan(*start(info))
    assert plan.cost <= greedy.cost + 1e-9


def test_replans_instead_of_colliding_after_a_refused_move():
    """When the environment has refused a move (say within 1 m of a target), the robot is not
    where its plan put it; if the next queued move would then collide, ARVI re-plans instead
    of executing it. Here the queue holds 'full speed ahead' while the robot faces a wall."""
    env, info = empty_env([2.0, 36.2, math.pi], [10.0, 36.2])
    pol = ARVIPolicy(budget_s=None, budget_nodes=3000)
    pol.reset(env, 0)
    pol.queue, pol.step = [1, 1, 1], 2  # a stale plan, mid-way between re-plans
    assert pol._blocked(info["agent_pose"])
    a = pol.act(None, info)
    assert len(pol.plans) == 1
    _, _, _, _, info = env.step(a)
    assert info["num_collisions"] == 0
    # A queued move that is still free is executed without re-planning.
    pol.queue, pol.step = [10], 2
    assert pol.act(None, info) == 10 and len(pol.plans) == 1


def test_plans_avoid_what_the_environment_calls_a_collision():
    """A wall ahead: the robot follows the plan into no collision."""
    env = TargetTrackingEnv(map="dynamic", frozen=True)
    _, info = env.reset(seed=3)
    pol = ARVIPolicy(budget_s=None, budget_nodes=5000)
    pol.reset(env, 0)
    obs = None
    for _ in range(30):
        obs, _, _, _, info = env.step(pol.act(obs, info))
    assert info["num_collisions"] == 0


def test_bad_configuration_is_refused():
    with pytest.raises(ValueError, match="unknown ARVI key"):
        make_policy({"name": "arvi", "depth": 3})
    with pytest.raises(ValueError, match="mode="):
        make_policy({"name": "arvi", "mode": "fast"})
    with pytest.raises(ValueError, match="n_controls"):
        ARVIConfig(n_controls=13)
    with pytest.raises(ValueError, match="metric"):
        ARVIConfig(metric="l1")


def test_zero_budget_is_one_step_greedy_lookahead():
    """With no budget only the greedy pass runs: at each depth the child with the lowest
    cumulative cost, ties to the lowest action index (computed here by brute force with the
    planner's own one-sequence recursion)."""
    env, info = empty_env([30.0, 36.2, 0.5], [33.0, 40.0, -0.8, 0.4])
    p = planner(env, budget_s=0.0, first_arrival=False)
    prefix: list[int] = []
    for _ in range(12):
        costs = [p.rollout(*start(info), [*prefix, a])[0] for a in range(12)]
        prefix.append(int(np.argmin(costs)))
    assert p.plan(*start(info)).actions == prefix
