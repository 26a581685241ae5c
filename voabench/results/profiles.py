"""Performance profiles of solve times and ECDFs with confidence bands, for the figures.

A performance profile (Dolan and Moré, 2002, as qpbenchmark reports it) compares solvers over
a set of problems: with ``t[p, s]`` the time solver ``s`` took on problem ``p`` and
``r[p, s] = t[p, s] / min_s t[p, s]`` its ratio to the best solver's time on ``p``,
``rho_s(tau)`` is the fraction of the problems with ``r[p, s] <= tau``. A problem a solver
failed (no time, NaN) counts as never solved by it: its ratio is infinite. A problem every
solver failed counts in the denominator and is solved by none.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence

import numpy as np
import pandas as pd

#: confidence level of the ECDF bands
ECDF_CONFIDENCE = 0.95


def performance_ratios(times: pd.DataFrame) -> pd.DataFrame:
    """``r[p, s]``: each time over the smallest time of its row (problem); a failed problem
    (NaN, or a time that is not positive and finite) is ``inf``; a row failed by every
    solver is ``inf`` throughout."""
    t = times.astype(float)
    t = t.where(np.isfinite(t) & (t > 0))
    best = t.min(axis=1, skipna=True)
    return t.div(best, axis=0).fillna(np.inf)


def performance_profile(
    times: pd.DataFrame,
    taus: Sequence[float] | np.ndarray | None = None,
    max_taus: int | None = None,
) -> pd.DataFrame:
    """``rho_s(tau)``: one column per solver of ``times`` (rows: problems), one row per tau.

    Without ``taus``, the rows are 1 and every finite ratio (the profile's steps), sorted; with
    ``max_taus``, at most that many of them, evenly spaced in rank (a figure's worth: the
    largest step is always kept, so the curves end at their solved fraction). Each solver's
    ratios are sorted once and every tau looked up in them, so the cost is ``O(P log P)`` in
    the number of problems, not ``O(P^2)``.
    """
    ratios = performance_ratios(times)
    r = ratios.to_numpy()
    if taus is None:
        finite = r[np.isfinite(r)]
        taus = np.unique(np.concatenate([[1.0], finite]))
        if max_taus is not None and taus.size > max_taus:
            taus = taus[np.unique(np.linspace(0, taus.size - 1, max_taus).round().astype(int))]
    tau = np.asarray(taus, dtype=float)
    n = max(len(ratios), 1)
    rho = np.empty((tau.size, r.shape[1]))
    for j in range(r.shape[1]):
        rho[:, j] = np.searchsorted(np.sort(r[:, j]), tau, side="right") / n
    return pd.DataFrame(rho, index=pd.Index(tau, name="tau"), columns=ratios.columns)


def ecdf_band(
    values: Sequence[float] | np.ndarray, confidence: float = ECDF_CONFIDENCE
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(x, F, low, high)`` at the distinct finite values ``x`` of ``values``: the empirical
    CDF and its pointwise confidence interval (:func:`scipy.stats.ecdf`'s, Greenwood's
    formula, which without censoring is ``F +- z sqrt(F (1 - F) / n)`` clipped to [0, 1])."""
    from scipy import stats

    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    if v.size == 0:
        empty = np.zeros(0)
        return empty, empty, empty, empty
    res = stats.ecdf(v).cdf
    x, f = res.quantiles, res.probabilities
    with warnings.catch_warnings(), np.errstate(invalid="ignore", divide="ignore"):
        # at F = 1 the variance is 0 and scipy gives NaN: the interval is the point itself
        warnings.simplefilter("ignore", RuntimeWarning)
        band = res.confidence_interval(confidence)
        low, high = band.low.evaluate(x), band.high.evaluate(x)
    low, high = np.where(np.isnan(low), f, low), np.where(np.isnan(high), f, high)
    return x, f, np.clip(low, 0.0, 1.0), np.clip(high, 0.0, 1.0)
