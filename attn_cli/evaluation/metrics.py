"""The paper's evaluation metrics as pure functions (paper, Sec. V-D: J̄ is Eq. (16), η and the
discovery rate are defined in the text; J̄ bounds as in coco66/ttenv `ttenv/util.py`,
`get_nlogdetcov_bounds`).

Conventions. An episode record holds the state after the reset (index 0) and after each of the
T steps (indices 1..T). J sums the predicted covariances of the states after steps 1..T (the
paper's Σ_{t+1|t}, t = 1..T); the reset state is excluded. With nothing ever observed those
states are X_2..X_{T+1} of the prediction-only recursion X_1 = A P0 Aᵀ + W, X_{k+1} = A X_k Aᵀ + W
(the reset state holds X_1), so ``j_bounds`` sums exactly those and an episode without an
observation scores J̄ = 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from attn_cli.env.dynamics import TAU, noise_covariance, transition_matrix


def _logdet(m: np.ndarray) -> float:
    sign, ld = np.linalg.slogdet(m)
    if sign <= 0:
        raise ValueError("covariance is not positive definite")
    return float(ld)


def j_bounds(
    q_b: float, horizon: int = 100, init_cov: float = 30.0, tau: float = TAU
) -> tuple[float, float]:
    """(J_min, J_max) for a belief model with noise constant ``q_b``.

    J_max = -T log det W(q_b): every step observed perfectly leaves the predicted covariance at
    its floor W. J_min = -Σ_{k=2}^{T+1} log det X_k with the prediction-only recursion from
    P0 = init_cov·I (see the module docstring for why these indices).
    """
    if not q_b > 0:
        raise ValueError(f"q_b={q_b!r} must be > 0")
    if horizon < 1:
        raise ValueError(f"horizon={horizon!r} must be >= 1")
    a = transition_matrix(tau)
    w = noise_covariance(q_b, tau)
    x = a @ (init_cov * np.eye(4)) @ a.T + w  # X_1: the reset state's prediction
    j_min = 0.0
    for _ in range(horizon):
        x = a @ x @ a.T + w
        j_min -= _logdet(x)
    j_max = -horizon * _logdet(w)
    return j_min, j_max


def objective(logdet_pred: np.ndarray) -> float:
    """J = Σ_t -mean_i log det Σ_pred over the given steps; ``logdet_pred`` is (T, N)."""
    ld = np.asarray(logdet_pred, dtype=np.float64)
    if ld.ndim != 2:
        raise ValueError(f"logdet_pred must be (T, N), got shape {ld.shape}")
    return float(-ld.mean(axis=1).sum())


def normalize(j: float | np.ndarray, j_min: float, j_max: float) -> float | np.ndarray:
    """J̄ = (J - J_min) / (J_max - J_min)."""
    return (j - j_min) / (j_max - j_min)


def per_target_j_bar(logdet_pred: np.ndarray, j_min: float, j_max: float) -> np.ndarray:
    """J̄ of each target alone, (N,); their mean is the episode's J̄."""
    ld = np.asarray(logdet_pred, dtype=np.float64)
    return normalize(-ld.sum(axis=0), j_min, j_max)


@dataclass(frozen=True)
class Resilience:
    """Resilience η = rediscoveries / losses, with the counts it is made of."""

    eta: float
    losses: int
    rediscoveries: int


def resilience(observed: np.ndarray) -> Resilience:
    """η for one target's observed flags o_0..o_T (paper, Sec. V-D defines η in words only; the
    reference's `resilience_rate`, imported by coco66/ttenv `pub/eval_anytime_planner.py` (branch
    dev) from a `pub/test_util.py` that was never published, is unavailable, so the edge cases
    are this project's).

    A loss is a step t >= 1 with o_{t-1} = 1 and o_t = 0; a rediscovery is a step with
    o_{t-1} = 0 and o_t = 1 after at least one loss. η = D / L; if the target is never lost,
    η = 1 when it was ever observed and NaN (undefined) when it never was.
    """
    o = np.asarray(observed, dtype=bool)
    if o.ndim != 1:
        raise ValueError(f"observed must be one target's flags (T+1,), got shape {o.shape}")
    lost = o[:-1] & ~o[1:]
    found = ~o[:-1] & o[1:]
    losses = int(lost.sum())
    # A rediscovery needs a loss strictly before it: a loss at transition k ends at t = k + 1,
    # so a find at transition j counts when some loss has index < j.
    losses_before = np.concatenate([[0], np.cumsum(lost)[:-1]])
    rediscoveries = int((found & (losses_before > 0)).sum())
    if losses > 0:
        eta = rediscoveries / losses
    else:
        eta = 1.0 if o.any() else math.nan
    return Resilience(eta, losses, rediscoveries)


def first_discovery(observed: np.ndarray) -> float:
    """The first step index at which any target is observed ((T+1,) or (T+1, N)); NaN if never."""
    o = np.asarray(observed, dtype=bool)
    if o.ndim == 2:
        o = o.any(axis=1)
    hits = np.flatnonzero(o)
    return float(hits[0]) if hits.size else math.nan


def mean_target_distance(target_xy: np.ndarray) -> float:
    """Mean over steps of the mean pairwise distance between targets ((T+1, N, 2)); NaN for N=1."""
    p = np.asarray(target_xy, dtype=np.float64)
    n = p.shape[1]
    if n < 2:
        return math.nan
    i, j = np.triu_indices(n, k=1)
    return float(np.linalg.norm(p[:, i] - p[:, j], axis=-1).mean())


def to_agent_frame(points: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """Points (..., N, 2) in the frame of poses (..., 3): x forward along the heading, y left."""
    p = np.asarray(points, dtype=np.float64)
    pose = np.asarray(pose, dtype=np.float64)
    d = p - pose[..., None, :2]
    c, s = np.cos(pose[..., 2])[..., None], np.sin(pose[..., 2])[..., None]
    return np.stack([c * d[..., 0] + s * d[..., 1], -s * d[..., 0] + c * d[..., 1]], axis=-1)


@dataclass
class EpisodeRecord:
    """What the evaluation runner records in one episode: index 0 is the reset state and
    index t the state after step t. Shapes: T+1 states, N targets."""

    observed: np.ndarray  # (T+1, N) bool
    logdet_pred: np.ndarray  # (T+1, N)
    std_nlogdetcov: np.ndarray  # (T+1,)
    agent_pose: np.ndarray  # (T+1, 3)
    target_xy: np.ndarray  # (T+1, N, 2)
    belief_xy: np.ndarray  # (T+1, N, 2)
    collisions: int
    ret: float
    decision_s: np.ndarray  # (T,) seconds per action


def episode_metrics(rec: EpisodeRecord, j_min: float, j_max: float) -> dict[str, float]:
    """Every per-episode metric of the paper (and the counts behind them) for one record."""
    n = rec.observed.shape[1]
    steps = rec.logdet_pred[1:]
    j = objective(steps)
    per = per_target_j_bar(steps, j_min, j_max)
    res = [resilience(rec.observed[:, i]) for i in range(n)]
    etas = [r.eta for r in res if not math.isnan(r.eta)]
    row: dict[str, float] = {
        "j": j,
        "j_min": j_min,
        "j_max": j_max,
        "j_bar": float(normalize(j, j_min, j_max)),
    }
    row.update({f"j_bar_t{i}": float(per[i]) for i in range(n)})
    row["sd_j_bar"] = float(per.std()) if n > 1 else math.nan
    # The reference code's "SD" (mean over steps of -std over targets of the posterior log
    # det); kept under its own name next to the paper text's SD of per-target J̄.
    row["mean_std_nlogdetcov"] = float(np.mean(rec.std_nlogdetcov[1:]))
    # η averaged over targets whose η is defined, as the paper's script averages over targets.
    row["eta"] = float(np.mean(etas)) if etas else math.nan
    row["losses"] = sum(r.losses for r in res)
    row["rediscoveries"] = sum(r.rediscoveries for r in res)
    row["discovered"] = bool(rec.observed.any(axis=0).all())
    row["steps_to_discovery"] = first_discovery(rec.observed)
    row["collisions"] = int(rec.collisions)
    row["return"] = float(rec.ret)
    row["observed_fraction"] = float(rec.observed[1:].mean())
    row["mean_target_distance"] = mean_target_distance(rec.target_xy)
    row["decision_ms"] = float(np.mean(rec.decision_s) * 1e3) if len(rec.decision_s) else 0.0
    return row


def mean_ci95(values: np.ndarray) -> tuple[float, float]:
    """Mean and the half-width of its 95% t confidence interval (non-finite values dropped)."""
    from scipy import stats

    x = np.asarray(values, dtype=np.float64)
    x = x[np.isfinite(x)]
    if x.size == 0:
        return math.nan, math.nan
    if x.size < 2:
        return float(x[0]), math.nan
    half = stats.t.ppf(0.975, x.size - 1) * x.std(ddof=1) / math.sqrt(x.size)
    return float(x.mean()), float(half)
