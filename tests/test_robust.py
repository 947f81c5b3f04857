"""Robust aggregates against their definitions (Agarwal et al. 2021)."""

import math

import numpy as np
import pytest
from scipy import stats

from attn_cli.evaluation.robust import iqm, mean_band, stratified_bootstrap_ci


def literal_iqm(x):
    x = np.sort(np.asarray(x, dtype=float).ravel())
    k = len(x) // 4
    return float(x[k : len(x) - k].mean())


@pytest.mark.parametrize("n", [4, 7, 12, 30, 101])
def test_iqm_is_the_mean_of_the_middle_half(n):
    x = np.random.default_rng(n).normal(size=n) ** 3  # heavy tails
    assert iqm(x) == pytest.approx(literal_iqm(x), abs=1e-12)
    assert iqm(x.reshape(-1, 1)) == pytest.approx(literal_iqm(x), abs=1e-12)


def test_iqm_ignores_outliers_and_nan():
    x = np.array([0.4, 0.5, 0.5, 0.6, 100.0, -100.0, 0.5, 0.5, np.nan])
    assert iqm(x) == pytest.approx(0.5)
    assert math.isnan(iqm(np.array([np.nan])))


def test_stratified_bootstrap_keeps_each_task_s_runs_apart():
    # Each column is constant: if resampling mixed columns, means would vary.
    x = np.tile(np.array([0.1, 0.5, 0.9]), (5, 1))
    est, lo, hi = stratified_bootstrap_ci(x, np.mean, reps=300)
    assert est == lo == hi == pytest.approx(0.5)


def test_stratified_bootstrap_covers_the_true_mean():
    rng = np.random.default_rng(1)
    hits = 0
    trials = 100
    for t in range(trials):
        x = rng.normal(0.6, 0.1, size=(20, 2))
        _, lo, hi = stratified_bootstrap_ci(x, np.mean, reps=400, seed=t)
        hits += lo <= 0.6 <= hi
    assert 0.85 <= hits / trials <= 1.0  # nominal 0.95; the percentile method runs a bit narrow


def test_one_run_has_no_interval():
    est, lo, hi = stratified_bootstrap_ci(np.array([[0.3, 0.7]]), np.mean)
    assert est == pytest.approx(0.5) and math.isnan(lo) and math.isnan(hi)


def test_mean_band_is_the_t_interval():
    x = np.array([[0.2, 1.0], [0.4, 1.0], [0.9, 1.0]])
    mean, half = mean_band(x)
    sd = np.std(x[:, 0], ddof=1)
    assert mean[0] == pytest.approx(0.5)
    assert half[0] == pytest.approx(stats.t.ppf(0.975, 2) * sd / np.sqrt(3))
    assert half[1] == pytest.approx(0.0)


def test_mean_band_with_missing_values_by_hand():
    from scipy import stats

    x = np.array([[1.0, 2.0, np.nan], [3.0, np.nan, np.nan], [5.0, 4.0, np.nan]])
    mean, half = mean_band(x, axis=0)
    # column 0: 1, 3, 5 -> mean 3, sd 2; column 1: 2, 4 -> mean 3, sd sqrt(2); column 2: none
    assert mean[0] == 3.0 and half[0] == pytest.approx(stats.t.ppf(0.975, 2) * 2 / np.sqrt(3))
    assert mean[1] == 3.0
    assert half[1] == pytest.approx(stats.t.ppf(0.975, 1) * np.sqrt(2) / np.sqrt(2))
    assert np.isnan(mean[2]) and half[2] == 0.0
    one = np.array([[1.0, np.nan], [np.nan, np.nan]])
    m1, h1 = mean_band(one, axis=0)  # one value: its mean, no band, and no warning
    assert m1[0] == 1.0 and h1[0] == 0.0
