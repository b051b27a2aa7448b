"""Paired statistics: the same runs (initial state, intention, human seed) met by two planners."""

from __future__ import annotations

import math
import warnings

import numpy as np
from scipy import stats


def mean_ci(d) -> tuple[float, float]:
    """Mean of the paired differences ``d`` and the half-width of its 95 % t-interval (NaN with fewer
    than 2 pairs)."""
    d = np.asarray(d, dtype=float)
    if len(d) < 2:
        return (float(d.mean()) if len(d) else math.nan), math.nan
    return float(d.mean()), float(stats.t.ppf(0.975, len(d) - 1) * d.std(ddof=1) / math.sqrt(len(d)))


def share_ci(gain, stake, seed: int = 0, n_resamples: int = 2000) -> tuple[float, float]:
    """95 % interval of the share mean(gain) / mean(stake) over paired runs (the gate's oracle share: gain =
    cost(yield) - cost(oracle-myopic), stake = cost(yield) - cost(oracle-rule), run by run): a percentile
    bootstrap that resamples the runs, both figures of a run together, seeded (the same runs give the same
    interval). NaN with fewer than 2 runs or without a stake."""
    gain, stake = np.asarray(gain, dtype=float), np.asarray(stake, dtype=float)
    if len(gain) < 2 or not stake.mean() > 0:
        return math.nan, math.nan

    def share(g, s, axis=-1):
        with np.errstate(divide="ignore", invalid="ignore"):
            return g.mean(axis=axis) / s.mean(axis=axis)

    with warnings.catch_warnings():  # (all runs alike: a zero-width interval, which scipy warns about)
        warnings.simplefilter("ignore")
        ci = stats.bootstrap((gain, stake), share, paired=True, vectorized=True, n_resamples=n_resamples,
                             method="percentile", random_state=np.random.default_rng(seed)).confidence_interval
    return float(ci.low), float(ci.high)


def signed_rank_p(d) -> float:
    """Two-sided Wilcoxon signed-rank p-value of the paired differences ``d`` (1 when there are fewer than 2
    or all are zero; zero differences split between the signs)."""
    d = np.asarray(d, dtype=float)
    if len(d) < 2 or (d == 0).all():
        return 1.0
    return float(stats.wilcoxon(d, zero_method="zsplit").pvalue)


def mcnemar_p(a, b) -> float:
    """Two-sided exact McNemar p-value of paired yes/no outcomes ``a`` and ``b``."""
    a, b = np.asarray(a, dtype=bool), np.asarray(b, dtype=bool)
    n01, n10 = int((~a & b).sum()), int((a & ~b).sum())
    if n01 + n10 == 0:
        return 1.0
    return float(stats.binomtest(n10, n01 + n10, 0.5).pvalue)
