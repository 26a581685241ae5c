"""Statistics of a study: outcome rates with Wilson intervals, paired comparisons, worst cases.

Pure functions of the summary table (one row per run):

- :func:`outcome_rates`: per (scheme, solver) and outcome, the count, the rate and its Wilson
  95 % score interval (``rate_low``, ``rate_high``);
- :func:`paired`: for each pair of schemes under one solver, and each pair of solvers under one
  scheme, matched on the scene: both succeed / only A / only B / neither, with the exact
  McNemar p-value (two-sided binomial test of ``only_a`` out of ``only_a + only_b`` at 1/2),
  the difference in success rate ``diff`` = rate A - rate B with Newcombe's 95 % interval
  (:func:`newcombe_paired`) and the Holm-adjusted p-value over the table's comparisons;
- :func:`paired_metrics`: for the continuous metrics of :data:`PAIRED_METRICS`, the same pairs
  matched on the scene: the median of the per-scene differences A - B, its percentile bootstrap
  95 % interval (scenes resampled) and the Wilcoxon signed-rank p-value, Holm-adjusted over
  the table's comparisons (:func:`metric_difference`);
- :func:`worst_cases`: the scenes with the smallest obstacle distance per (scheme, solver);
- :func:`ecdf`: an empirical distribution function.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import pandas as pd

from voabench.results.summary import OUTCOMES

#: two-sided 95 % normal quantile
Z95 = 1.959963984540054

#: the columns that identify a scene across schemes and solvers
SCENE_KEYS = ("scenario", "seed", "repeat")

#: columns of a summary that are not a sampled scene's drawn values
_COORDS = {"sample_index"}


def wilson(k: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval of a proportion ``k / n`` (NaN, NaN for ``n == 0``).

    The closed form rather than ``binomtest(k, n).proportion_ci(method="wilson")``: scipy's
    bounds agree to 1e-16 (a test checks it) but differ in the last bit on some counts, which
    would rewrite the digits of the stored ``stats.csv`` files.
    """
    if n == 0:
        return math.nan, math.nan
    p = k / n
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z / denom * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    low = 0.0 if k == 0 else max(0.0, centre - half)  # exact at the ends (no rounding past p)
    high = 1.0 if k == n else min(1.0, centre + half)
    return low, high


def _ordered(values: pd.Series) -> list[str]:
    return list(dict.fromkeys(values.tolist()))


def outcome_rates(summary: pd.DataFrame) -> pd.DataFrame:
    """Per (scheme, solver, outcome): ``count``, ``n``, ``rate``, ``rate_low``, ``rate_high``.

    Every outcome of :data:`~voabench.results.summary.OUTCOMES` gets a row (count 0 included),
    in the order the schemes and solvers first appear.
    """
    rows = []
    for scheme in _ordered(summary["scheme"]):
        for solver in _ordered(summary["solver"]):
            df = summary[(summary["scheme"] == scheme) & (summary["solver"] == solver)]
            n = len(df)
            if n == 0:
                continue
            counts = df["outcome"].value_counts()
            for outcome in OUTCOMES:
                k = int(counts.get(outcome, 0))
                low, high = wilson(k, n)
                rows.append(
                    {
                        "scheme": scheme,
                        "solver": solver,
                        "outcome": outcome,
                        "count": k,
                        "n": n,
                        "rate": k / n,
                        "rate_low": low,
                        "rate_high": high,
                    }
                )
    return pd.DataFrame(
        rows, columns=["scheme", "solver", "outcome", "count", "n", "rate", "rate_low", "rate_high"]
    )


def mcnemar_p(only_a: int, only_b: int) -> float:
    """Exact two-sided McNemar p-value of the discordant counts (1 when there are none)."""
    m = only_a + only_b
    if m == 0:
        return 1.0
    from scipy.stats import binomtest  # half a second to import: only where a study tests

    return float(binomtest(only_a, m, 0.5, alternative="two-sided").pvalue)


def newcombe_paired(
    both: int, only_a: int, only_b: int, neither: int, z: float = Z95
) -> tuple[float, float, float]:
    """Paired difference of proportions ``rate_a - rate_b`` and its 95 % interval.

    Newcombe's square-and-add score interval for paired data: R. G. Newcombe, "Improved
    confidence intervals for the difference between binomial proportions based on paired
    data", Statistics in Medicine 17 (1998) 2635-2650, method 10, with the correlation
    estimate as in M. W. Fagerland, S. Lydersen, P. Laake, Statistics in Medicine 33 (2014)
    2850-2875. With the Wilson intervals ``[l1, u1]`` of ``p1 = (both + only_a) / n`` and
    ``[l2, u2]`` of ``p2 = (both + only_b) / n``, ``D = p1 - p2``:

        low  = D - sqrt((p1 - l1)^2 - 2 phi (p1 - l1)(u2 - p2) + (u2 - p2)^2)
        high = D + sqrt((p2 - l2)^2 - 2 phi (p2 - l2)(u1 - p1) + (u1 - p1)^2)

    where, with ``A = both * neither - only_a * only_b`` and the product of the four margins
    ``M``, ``phi = (A - n/2) / sqrt(M)`` for ``A > n/2``, ``0`` for ``0 <= A <= n/2``,
    ``A / sqrt(M)`` for ``A < 0``, and ``0`` when a margin is zero. NaN for ``n == 0``.
    """
    n = both + only_a + only_b + neither
    if n == 0:
        return math.nan, math.nan, math.nan
    k1, k2 = both + only_a, both + only_b
    p1, p2 = k1 / n, k2 / n
    l1, u1 = wilson(k1, n, z)
    l2, u2 = wilson(k2, n, z)
    margins = k1 * (n - k1) * k2 * (n - k2)
    a = both * neither - only_a * only_b
    if margins == 0 or 0 <= a <= n / 2:
        phi = 0.0
    elif a > n / 2:
        phi = (a - n / 2) / math.sqrt(margins)
    else:
        phi = a / math.sqrt(margins)
    d = p1 - p2
    low = d - math.sqrt(max((p1 - l1) ** 2 - 2 * phi * (p1 - l1) * (u2 - p2) + (u2 - p2) ** 2, 0))
    high = d + math.sqrt(max((p2 - l2) ** 2 - 2 * phi * (p2 - l2) * (u1 - p1) + (u1 - p1) ** 2, 0))
    return d, max(low, -1.0), min(high, 1.0)


def holm(p_values: Sequence[float] | np.ndarray) -> np.ndarray:
    """Holm's step-down adjusted p-values (family-wise error), in the order given.

    Sorted ascending, the i-th of m (from 0) becomes ``max over j <= i of min(1, (m - j) p_j)``.
    NaN p-values (no test possible) stay NaN and are not counted in m.
    """
    p = np.asarray(p_values, dtype=float)
    out = np.full(p.shape, np.nan)
    ok = np.flatnonzero(np.isfinite(p))
    m = ok.size
    if m == 0:
        return out
    order = ok[np.argsort(p[ok], kind="stable")]
    out[order] = np.minimum(1.0, np.maximum.accumulate((m - np.arange(m)) * p[order]))
    return out


def _pair_row(
    factor: str, fixed: str, a: str, b: str, sa: pd.Series, sb: pd.Series
) -> dict[str, object]:
    both = pd.concat([sa.rename("a"), sb.rename("b")], axis=1, join="inner")
    ya, yb = both["a"].to_numpy(bool), both["b"].to_numpy(bool)
    counts = (
        int((ya & yb).sum()),
        int((ya & ~yb).sum()),
        int((~ya & yb).sum()),
        int((~ya & ~yb).sum()),
    )
    diff, low, high = newcombe_paired(*counts)
    return {
        "factor": factor,
        "fixed": fixed,
        "a": a,
        "b": b,
        "n": len(both),
        "both": counts[0],
        "only_a": counts[1],
        "only_b": counts[2],
        "neither": counts[3],
        "p_value": mcnemar_p(counts[1], counts[2]),
        "diff": diff,
        "diff_low": low,
        "diff_high": high,
    }


#: a paired comparison: what differs, the value held, A and B, and A's and B's (scheme, solver)
Pair = tuple[str, str, str, str, tuple[str, str], tuple[str, str]]


def _pairs(summary: pd.DataFrame) -> list[Pair]:
    """Every pair of schemes under one solver, then every pair of solvers under one scheme."""
    schemes, solvers = _ordered(summary["scheme"]), _ordered(summary["solver"])
    out: list[Pair] = []
    for solver in solvers:
        for i, a in enumerate(schemes):
            for b in schemes[i + 1 :]:
                out.append(("scheme", solver, a, b, (a, solver), (b, solver)))
    for scheme in schemes:
        for i, a in enumerate(solvers):
            for b in solvers[i + 1 :]:
                out.append(("solver", scheme, a, b, (scheme, a), (scheme, b)))
    return out


def _per_scene(summary: pd.DataFrame, column: pd.Series) -> dict[tuple[str, str], pd.Series]:
    """``column`` per (scheme, solver), indexed by the scene (its first run where repeated) and
    sorted by it, so that a seeded resampling of the scenes does not depend on the row order."""
    keys = [k for k in SCENE_KEYS if k in summary.columns]
    values = column.set_axis(pd.MultiIndex.from_frame(summary[[*keys, "scheme", "solver"]]))
    out = {}
    for (scheme, solver), s in values.groupby(level=["scheme", "solver"], sort=False):
        s = s.droplevel(["scheme", "solver"])
        out[(str(scheme), str(solver))] = s[~s.index.duplicated()].sort_index()
    return out


#: the columns of :func:`paired`
PAIRED_COLUMNS = (
    "factor",
    "fixed",
    "a",
    "b",
    "n",
    "both",
    "only_a",
    "only_b",
    "neither",
    "p_value",
    "diff",
    "diff_low",
    "diff_high",
    "p_holm",
)


def paired(summary: pd.DataFrame, outcome: str = "success") -> pd.DataFrame:
    """Paired comparisons of ``outcome`` (default success), matched on the scene.

    ``factor`` is what differs (``scheme`` or ``solver``), ``fixed`` the value of the other.
    ``diff`` is rate A - rate B with Newcombe's interval (``diff_low``, ``diff_high``);
    ``p_holm`` is the McNemar p-value Holm-adjusted over every row of the table (the study's
    comparisons of this outcome; a pair with no discordant scene counts, at p = 1).
    """
    series = _per_scene(summary, summary["outcome"] == outcome)
    rows = [
        _pair_row(f, fixed, a, b, series[ka], series[kb])
        for f, fixed, a, b, ka, kb in _pairs(summary)
        if ka in series and kb in series
    ]
    out = pd.DataFrame(rows, columns=list(PAIRED_COLUMNS[:-1]))
    out["p_holm"] = holm(out["p_value"].to_numpy(float))
    return out


#: the continuous metrics :func:`paired_metrics` compares (summary columns, one value per run)
PAIRED_METRICS = ("min_distance_m", "max_pos_err_m", "rms_pos_err_m", "solve_us_median")

#: bootstrap resamples per comparison: the percentile bounds then move by about 1 % of the
#: interval's width between seeds, and a comparison of 2000 scenes costs about 0.2 s
N_BOOTSTRAP = 1999

#: the bootstrap generator's seed, the same for every comparison: each row is reproducible
#: alone, whatever else the table holds
BOOTSTRAP_SEED = 0

#: resamples drawn at once (memory: N_BOOTSTRAP_BATCH x scenes indices)
_BATCH = 500


def metric_difference(a: np.ndarray, b: np.ndarray) -> dict[str, float]:
    """Paired comparison of one metric over matched scenes: ``a[i]`` and ``b[i]`` are scene i's.

    Scenes where either value is not finite are left out; ``n`` counts the others. With
    ``d = a - b``:

    - ``median_diff``: the median of ``d`` (``median_a``, ``median_b``: of ``a``, ``b``);
    - ``diff_low``, ``diff_high``: the percentile bootstrap 95 % interval of that median
      (``scipy.stats.bootstrap``, :data:`N_BOOTSTRAP` resamples of the scenes, generator seeded
      with :data:`BOOTSTRAP_SEED`); percentile rather than BCa because the median is not smooth
      (the jackknife behind BCa's acceleration is unreliable for it, and undefined on ties);
    - ``p_wilcoxon``: the two-sided Wilcoxon signed-rank p-value of ``d``
      (``scipy.stats.wilcoxon``, ``zero_method="wilcox"``: a zero difference has no sign and is
      dropped; ``method="auto"``: exact for up to 50 distinct nonzero differences, exhaustive
      sign permutations for up to 13 with ties, the normal approximation otherwise).

    ``n < 2``: median of what there is, NaN interval and p. Every difference equal (zero
    included, e.g. two solvers with identical runs): the interval is that value twice (every
    resample has it) and the p-value NaN, there being no spread to test.
    """
    from scipy.stats import bootstrap, wilcoxon  # half a second to import: only where used

    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    keep = np.isfinite(a) & np.isfinite(b)
    a, b = a[keep], b[keep]
    d = a - b
    n = int(d.size)
    out = {
        "n": n,
        "median_a": float(np.median(a)) if n else math.nan,
        "median_b": float(np.median(b)) if n else math.nan,
        "median_diff": float(np.median(d)) if n else math.nan,
        "diff_low": math.nan,
        "diff_high": math.nan,
        "p_wilcoxon": math.nan,
    }
    if n < 2:
        return out
    if np.all(d == d[0]):
        out["diff_low"] = out["diff_high"] = float(d[0])
        return out
    res = bootstrap(
        (d,),
        np.median,
        n_resamples=N_BOOTSTRAP,
        batch=_BATCH,
        vectorized=True,
        method="percentile",
        confidence_level=0.95,
        rng=np.random.default_rng(BOOTSTRAP_SEED),
    )
    out["diff_low"] = float(res.confidence_interval.low)
    out["diff_high"] = float(res.confidence_interval.high)
    if np.any(d != 0):
        out["p_wilcoxon"] = float(wilcoxon(d, zero_method="wilcox", method="auto").pvalue)
    return out


#: the columns of :func:`paired_metrics`
PAIRED_METRICS_COLUMNS = (
    "metric",
    "factor",
    "fixed",
    "a",
    "b",
    "n",
    "median_a",
    "median_b",
    "median_diff",
    "diff_low",
    "diff_high",
    "p_wilcoxon",
    "p_holm",
)


def paired_metrics(summary: pd.DataFrame, metrics: Sequence[str] = PAIRED_METRICS) -> pd.DataFrame:
    """Paired comparisons of continuous metrics, matched on the scene (one row per metric and
    pair, the pairs of :func:`paired`); see :func:`metric_difference` for the columns.

    ``p_holm`` is ``p_wilcoxon`` Holm-adjusted over every row of the table (the study's metric
    comparisons; NaN p-values are not counted). Metrics the summary lacks are left out.
    """
    rows = []
    pairs = _pairs(summary)
    for metric in (m for m in metrics if m in summary.columns):
        series = _per_scene(summary, summary[metric].astype(float))
        for factor, fixed, a, b, ka, kb in pairs:
            if ka not in series or kb not in series:
                continue
            both = pd.concat([series[ka].rename("a"), series[kb].rename("b")], axis=1, join="inner")
            stats = metric_difference(both["a"].to_numpy(), both["b"].to_numpy())
            rows.append(
                {"metric": metric, "factor": factor, "fixed": fixed, "a": a, "b": b, **stats}
            )
    out = pd.DataFrame(rows, columns=list(PAIRED_METRICS_COLUMNS[:-1]))
    out["n"] = out["n"].astype(int)
    out["p_holm"] = holm(out["p_wilcoxon"].to_numpy(float))
    return out


def drawn_columns(summary: pd.DataFrame) -> list[str]:
    """The columns of a sampled scene's drawn values (dotted config keys)."""
    return [c for c in summary.columns if "." in c and c not in _COORDS]


#: the summary columns :func:`worst_cases` reads and lists first
WORST_COLUMNS = (
    "run_id",
    "scenario",
    "scheme",
    "solver",
    "outcome",
    "min_distance_m",
    "max_pos_err_m",
)


def worst_cases(summary: pd.DataFrame, n: int = 5, by: str = "min_distance_m") -> pd.DataFrame:
    """The ``n`` runs with the smallest ``by`` per (scheme, solver), with their drawn values.

    Columns: ``rank`` (1 = worst), run_id, scenario, scheme, solver, outcome, min distance,
    max position error, then the drawn values. ``voabench run CONFIG --only RUN_ID`` reruns
    one of them alone with every tick stored.
    """
    lead = list(WORST_COLUMNS)
    extra = (["sample_index"] if "sample_index" in summary.columns else []) + drawn_columns(summary)
    parts = []
    for (scheme, solver), df in summary.groupby(["scheme", "solver"], sort=False):
        del scheme, solver
        top = df.sort_values([by, "run_id"], kind="stable").head(n)
        parts.append(top[lead + extra].assign(rank=np.arange(1, len(top) + 1)))
    if not parts:
        return pd.DataFrame(columns=["rank", *lead, *extra])
    out = pd.concat(parts, ignore_index=True)
    return out[["rank", *lead, *extra]]


def ecdf(values: Sequence[float] | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(x, F(x))`` of the finite values: x sorted, F = i / n at the i-th value."""
    v = np.asarray(values, dtype=float)
    v = np.sort(v[np.isfinite(v)])
    return v, np.arange(1, v.size + 1) / max(v.size, 1)
