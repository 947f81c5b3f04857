"""The ADFQ posterior update against independent computations."""

import math

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from attn_cli.agents.adfq import REW_VAR, posterior_adfq


def one(mu, var, next_mu, next_var, r, gamma=0.99, done=0.0, noise=1.0, var_floor=1e-10):
    m, v = posterior_adfq(
        np.array([mu]),
        np.array([var]),
        np.array([next_mu]),
        np.array([next_var]),
        np.array([r]),
        gamma,
        done=np.array([done]),
        noise=noise,
        var_floor=var_floor,
    )
    return float(m[0]), float(v[0])


@pytest.mark.parametrize(
    "r, mu_new, sd_new",
    [(-1.36, 0.312, 7.05), (0.0, 0.995, 7.05), (0.5, 1.453, 2.75), (2.0, 2.84, 2.75)],
)
def test_reference_fixtures(r, mu_new, sd_new):
    # The reference's `posterior_adfq` (coco66/ADFQ `classic_adfq/adfq_fun.py`) on an initial
    # network (all mu = 1, sigma = 10).
    m, v = one(1.0, 100.0, [1.0] * 12, [100.0] * 12, r)
    assert m == pytest.approx(mu_new, abs=1e-3)
    assert math.sqrt(v) == pytest.approx(sd_new, abs=1e-2)


def test_one_next_action_is_a_gaussian_product():
    # With A = 1 there is no max: the posterior is prior x N(r + g mu', g^2 var' + nu).
    mu, var, nmu, nvar, r, g, nu = 0.7, 2.5, 3.0, 0.4, -0.2, 0.9, 0.3
    lik_mu, lik_var = r + g * nmu, g * g * nvar + nu
    post_var = 1.0 / (1.0 / var + 1.0 / lik_var)
    post_mu = post_var * (mu / var + lik_mu / lik_var)
    m, v = one(mu, var, [nmu], [nvar], r, gamma=g, noise=nu)
    assert m == pytest.approx(post_mu, rel=1e-12)
    assert v == pytest.approx(post_var, rel=1e-12)


def reference_update(mu, var, next_mu, next_var, r, gamma, noise):
    """The ADFQ posterior of coco66/ADFQ `classic_adfq/adfq_fun.py` (`posterior_adfq`: each
    component's mode, then moment matching) with each component's mode found by numerical
    minimisation of f_b(q) (no interval search), one transition at a time."""
    m = r + gamma * np.asarray(next_mu)
    v = gamma**2 * np.asarray(next_var)
    A = len(m)
    comps = []
    for b in range(A):
        S = var + v[b] + noise
        bv = 1.0 / (1.0 / var + 1.0 / (v[b] + noise))
        bm = bv * (mu / var + m[b] / (v[b] + noise))
        others = [c for c in range(A) if c != b]

        def f(q, bm=bm, bv=bv, others=others):
            return (q - bm) ** 2 / bv + sum((q - m[c]) ** 2 / v[c] for c in others if q < m[c])

        lo, hi = min(bm, *m) - 1.0, max(bm, *m) + 1.0
        q = minimize_scalar(f, bounds=(lo, hi), method="bounded", options={"xatol": 1e-12}).x
        C = [c for c in others if m[c] > q]
        sv = 1.0 / (1.0 / bv + sum(1.0 / v[c] for c in C))
        # The exact minimiser of the piecewise quadratic, given the active set.
        q = sv * (bm / bv + sum(m[c] / v[c] for c in C))
        logc = 0.5 * (math.log(sv) - math.log(bv) - math.log(2 * math.pi) - math.log(S)) - 0.5 * (
            (m[b] - mu) ** 2 / S + (q - bm) ** 2 / bv + sum((m[c] - q) ** 2 / v[c] for c in C)
        )
        comps.append((q, sv, logc))
    qs, svs, lcs = (np.array(x) for x in zip(*comps, strict=False))
    w = np.exp(lcs - lcs.max())
    w /= w.sum()
    mean = float(w @ qs)
    return mean, float(w @ svs + w @ (qs - mean) ** 2)


@pytest.mark.parametrize("noise", [0.0, 1.0])
def test_agrees_with_numerical_minimisation(noise):
    rng = np.random.default_rng(3)
    B, A = 40, 5
    mu = rng.normal(0, 2, B)
    var = rng.uniform(0.05, 5, B)
    next_mu = rng.normal(0, 2, (B, A))
    next_var = rng.uniform(0.05, 5, (B, A))
    r = rng.normal(0, 1, B)
    m, v = posterior_adfq(mu, var, next_mu, next_var, r, 0.95, noise=noise)
    for i in range(B):
        em, ev = reference_update(mu[i], var[i], next_mu[i], next_var[i], r[i], 0.95, noise)
        assert m[i] == pytest.approx(em, rel=1e-7, abs=1e-9)
        assert v[i] == pytest.approx(ev, rel=1e-7)


def test_terminal_is_a_fusion_with_the_reward():
    mu, var, r, nu = 2.0, 4.0, -1.0, 1.0
    lv = REW_VAR + nu
    want_var = 1.0 / (1.0 / var + 1.0 / lv)
    want_mu = want_var * (mu / var + r / lv)
    m, v = one(mu, var, [50.0, -3.0], [1.0, 1.0], r, done=1.0, noise=nu)
    assert m == pytest.approx(want_mu) and v == pytest.approx(want_var)


def test_q_learning_limit():
    # Small variances, nu = 0, one dominant next action: the update moves halfway
    # (alpha = var / (var + v)) from the prior to r + gamma max mu'.
    g = 0.99
    s2 = 1e-4
    m, v = one(0.0, s2, [10.0] + [0.0] * 11, [s2 / g**2] * 12, 0.0, gamma=g, noise=0.0)
    assert m == pytest.approx(0.5 * g * 10.0, rel=1e-6)
    assert v == pytest.approx(s2 / 2, rel=1e-3)


def test_floor_and_no_nan_at_extreme_scales():
    rng = np.random.default_rng(0)
    B, A = 64, 12
    mu = rng.normal(100, 5, B)
    var = np.full(B, 1e-10)
    next_mu = rng.normal(100, 5, (B, A))
    next_mu[:8] = 100.0  # exact ties
    next_var = np.full((B, A), 1e-10)
    m, v = posterior_adfq(mu, var, next_mu, next_var, rng.normal(size=B), 0.99, noise=0.0)
    assert np.all(np.isfinite(m)) and np.all(v >= 1e-10)
    lo = np.minimum(mu, 0.99 * next_mu.min(axis=1) - 5)
    hi = np.maximum(mu, 0.99 * next_mu.max(axis=1) + 5)
    assert np.all((m >= lo) & (m <= hi))


def test_rejects_non_positive_variance():
    with pytest.raises(ValueError, match="positive"):
        one(0.0, 0.0, [1.0], [1.0], 0.0)


def test_per_transition_discounts_equal_scalar_calls():
    # n-step transitions carry gamma**n each; a (B,) gamma must equal B scalar calls.
    rng = np.random.default_rng(3)
    B, A = 6, 4
    mu, var = rng.normal(size=B), rng.uniform(0.1, 2.0, B)
    nmu, nvar = rng.normal(size=(B, A)), rng.uniform(0.1, 2.0, (B, A))
    r = rng.normal(size=B)
    g = 0.99 ** rng.integers(1, 6, B)
    m, v = posterior_adfq(mu, var, nmu, nvar, r, g, noise=0.01, var_floor=0.01)
    for i in range(B):
        mi, vi = posterior_adfq(
            mu[i : i + 1],
            var[i : i + 1],
            nmu[i : i + 1],
            nvar[i : i + 1],
            r[i : i + 1],
            g[i],
            noise=0.01,
            var_floor=0.01,
        )
        assert m[i] == pytest.approx(mi[0], rel=1e-12) and v[i] == pytest.approx(vi[0], rel=1e-12)
