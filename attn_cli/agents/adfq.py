"""The ADFQ posterior update (Assumed Density Filtering Q-learning), vectorized over a batch.

Each Q(s, a) has a Gaussian belief N(mu, var). A transition (s, a, r, s') gives the target
r + gamma * max_b Q(s', b); ADFQ multiplies the prior by the density of that maximum
(with each CDF factor replaced by its small-variance tail), finds the mode and curvature of
each of the A mixture components in closed form, and projects the mixture back onto one
Gaussian by moment matching. The formulas are those of coco66/ADFQ `classic_adfq/adfq_fun.py`
(`posterior_adfq`, `iter_search`) as `deep_adfq/build_graph.py` calls it; Jeong, Zhang, Pappas,
Lee, "Assumed Density Filtering Q-learning", IJCAI 2019.

Everything runs in float64: variances reach 1e-10 and Q-values reach ~100.
"""

from __future__ import annotations

import numpy as np

REW_VAR = 1e-3  # variance of the reward observation at a terminal transition
_LOG_2PI = float(np.log(2.0 * np.pi))


def posterior_adfq(
    mu: np.ndarray,
    var: np.ndarray,
    next_mu: np.ndarray,
    next_var: np.ndarray,
    reward: np.ndarray,
    gamma: float | np.ndarray,
    done: np.ndarray | None = None,
    noise: float = 1.0,
    var_floor: float = 1e-10,
) -> tuple[np.ndarray, np.ndarray]:
    """The ADFQ posterior (mean, variance) of Q(s, a) for a batch of transitions.

    Args:
        mu, var: (B,) prior mean and variance of Q(s, a).
        next_mu, next_var: (B, A) beliefs of Q(s', b) for every next action b.
        reward: (B,) rewards.
        gamma: discount, a scalar or (B,) per transition (gamma**n for n-step transitions).
        done: (B,) 1 for terminal transitions (target = reward, variance REW_VAR + noise).
        noise: nu, added to the variance of the "b is the maximum" likelihood only.
        var_floor: the posterior variance is at least this (varTH).

    Returns:
        (B,) posterior means and (B,) posterior variances.
    """
    mu = np.asarray(mu, dtype=np.float64)
    var = np.asarray(var, dtype=np.float64)
    next_mu = np.atleast_2d(np.asarray(next_mu, dtype=np.float64))
    next_var = np.atleast_2d(np.asarray(next_var, dtype=np.float64))
    r = np.asarray(reward, dtype=np.float64)
    if np.any(var <= 0) or np.any(next_var <= 0):
        raise ValueError("posterior_adfq: variances must be positive")
    B, A = next_mu.shape

    # Targets of every next action, sorted in descending order of their mean: components are
    # summed over at the end, so they can be handled in sorted order.
    g = np.asarray(gamma, dtype=np.float64)
    g = g[:, None] if g.ndim else g
    m = r[:, None] + g * next_mu
    v = g * g * next_var
    order = np.argsort(-m, axis=1, kind="stable")
    m = np.take_along_axis(m, order, axis=1)
    v = np.take_along_axis(v, order, axis=1)

    lik_var = v + noise
    S = var[:, None] + lik_var  # evidence variance of component b
    bar_var = 1.0 / (1.0 / var[:, None] + 1.0 / lik_var)
    bar_mu = bar_var * (mu[:, None] / var[:, None] + m / lik_var)

    if A == 1:
        mu_star, var_star = bar_mu, bar_var
        logc = np.zeros((B, 1))
    else:
        # others[p] = the sorted positions other than p, still in descending order.
        others = np.array([[k if k < p else k + 1 for k in range(A - 1)] for p in range(A)])
        om = m[:, others]  # (B, A, A-1)
        ov = v[:, others]
        prec = 1.0 / ov
        zero = np.zeros((B, A, 1))
        cum_prec = np.concatenate([zero, np.cumsum(prec, axis=2)], axis=2)  # (B, A, A)
        cum_pm = np.concatenate([zero, np.cumsum(om * prec, axis=2)], axis=2)
        # Candidate k: the mode when the top-k other actions penalize (q below their mean).
        cand = (bar_mu[..., None] / bar_var[..., None] + cum_pm) / (
            1.0 / bar_var[..., None] + cum_prec
        )
        inf = np.full((B, A, 1), np.inf)
        upper = np.concatenate([inf, om], axis=2)
        lower = np.concatenate([om, -inf], axis=2)
        valid = (cand <= upper) & (cand >= lower)
        # The first consistent interval; if rounding leaves none, the least violated one.
        violation = np.maximum(cand - upper, 0.0) + np.maximum(lower - cand, 0.0)
        k = np.where(valid.any(axis=2), valid.argmax(axis=2), violation.argmin(axis=2))
        mu_star = np.take_along_axis(cand, k[..., None], axis=2)[..., 0]
        var_star = 1.0 / (
            1.0 / bar_var + np.take_along_axis(cum_prec, k[..., None], axis=2)[..., 0]
        )
        used = np.arange(A - 1)[None, None, :] < k[..., None]
        penalty = np.where(used, (om - mu_star[..., None]) ** 2 * prec, 0.0).sum(axis=2)
        logc = 0.5 * (np.log(var_star) - np.log(bar_var) - _LOG_2PI - np.log(S)) - 0.5 * (
            (m - mu[:, None]) ** 2 / S + (mu_star - bar_mu) ** 2 / bar_var + penalty
        )

    logc = logc - logc.max(axis=1, keepdims=True)
    w = np.exp(logc)
    w /= w.sum(axis=1, keepdims=True)
    mu_new = (w * mu_star).sum(axis=1)
    # Centred form of the mixture variance (the uncentred one cancels badly at small var).
    var_new = (w * var_star).sum(axis=1) + (w * (mu_star - mu_new[:, None]) ** 2).sum(axis=1)

    if done is not None:
        d = np.asarray(done, dtype=np.float64)
        var_t = 1.0 / (1.0 / var + 1.0 / (REW_VAR + noise))
        mu_t = var_t * (mu / var + r / (REW_VAR + noise))
        mu_new = (1.0 - d) * mu_new + d * mu_t
        var_new = (1.0 - d) * var_new + d * var_t
    return mu_new, np.maximum(var_new, var_floor)
