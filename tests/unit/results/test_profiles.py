"""Performance profiles and ECDF bands (voabench.results.profiles) against hand computations."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from voabench.results.profiles import ecdf_band, performance_profile, performance_ratios


def test_performance_profile_of_a_small_table_by_hand() -> None:
    # four problems; B fails p3, A fails p4, both fail p5
    times = pd.DataFrame(
        {"A": [1.0, 4.0, 3.0, np.nan, np.nan], "B": [2.0, 1.0, np.nan, 5.0, np.nan]},
        index=["p1", "p2", "p3", "p4", "p5"],
    )
    # best: p1 1 (A), p2 1 (B), p3 3 (A), p4 5 (B), p5 none
    # ratios A: 1, 4, 1, inf, inf   B: 2, 1, inf, 1, inf
    ratios = performance_ratios(times)
    assert ratios["A"].tolist() == [1.0, 4.0, 1.0, math.inf, math.inf]
    assert ratios["B"].tolist() == [2.0, 1.0, math.inf, 1.0, math.inf]
    rho = performance_profile(times, [1.0, 1.9, 2.0, 3.9, 4.0, 1e9])
    assert rho["A"].tolist() == [2 / 5, 2 / 5, 2 / 5, 2 / 5, 3 / 5, 3 / 5]
    assert rho["B"].tolist() == [2 / 5, 2 / 5, 3 / 5, 3 / 5, 3 / 5, 3 / 5]
    # without taus: the steps, starting at tau = 1
    steps = performance_profile(times)
    assert steps.index.tolist() == [1.0, 2.0, 4.0]
    assert steps.loc[4.0].tolist() == [3 / 5, 3 / 5]


def test_a_time_that_is_not_positive_counts_as_failed() -> None:
    times = pd.DataFrame({"A": [0.0, 2.0], "B": [1.0, -1.0]})
    ratios = performance_ratios(times)
    assert ratios["A"].tolist() == [math.inf, 1.0]
    assert ratios["B"].tolist() == [1.0, math.inf]


def test_ecdf_band_is_the_binomial_interval_without_censoring() -> None:
    values = [3.0, 1.0, 2.0, 2.0, np.nan, 5.0, 8.0, 2.5, 7.0, 6.0, 4.0]
    x, f, low, high = ecdf_band(values)
    n = 10  # the NaN is dropped
    assert x.tolist() == [1.0, 2.0, 2.5, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0]
    counts = np.array([1, 3, 4, 5, 6, 7, 8, 9, 10])
    assert f == pytest.approx(counts / n)
    z = 1.959963984540054  # the 97.5 % normal quantile
    half = z * np.sqrt(f * (1 - f) / n)
    assert low == pytest.approx(np.clip(f - half, 0, 1), abs=1e-12)
    assert high == pytest.approx(np.clip(f + half, 0, 1), abs=1e-12)
    assert low[-1] == high[-1] == 1.0  # F = 1: no spread
    assert ecdf_band([np.nan])[0].size == 0


def test_a_large_profile_is_the_direct_count_and_its_thinned_grid_keeps_the_last_step() -> None:
    """20,000 problems (a run's ticks): each rho is the direct count of ratios <= tau, and a
    grid thinned to 50 taus keeps tau = 1 and the largest ratio, where each curve reaches its
    solved fraction."""
    rng = np.random.default_rng(3)
    times = pd.DataFrame(rng.lognormal(0.0, 0.5, size=(20_000, 3)), columns=["a", "b", "c"])
    times.iloc[rng.choice(20_000, 700, replace=False), 1] = np.nan  # b fails some
    ratios = performance_ratios(times).to_numpy()
    taus = np.array([1.0, 1.3, 2.0, 5.0])
    rho = performance_profile(times, taus)
    for j, name in enumerate(times.columns):
        direct = [(ratios[:, j] <= t).mean() for t in taus]
        assert rho[name].tolist() == pytest.approx(direct, abs=0)
    thin = performance_profile(times, max_taus=50)
    assert len(thin) <= 50 and thin.index[0] == 1.0
    assert thin.index[-1] == np.nanmax(np.where(np.isfinite(ratios), ratios, np.nan))
    assert thin["b"].iloc[-1] == pytest.approx(1 - 700 / 20_000)
    assert thin["a"].iloc[-1] == 1.0
