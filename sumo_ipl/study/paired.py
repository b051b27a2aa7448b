"""Paired statistics: the same runs (initial state, intention, human seed) met by two planners."""

from __future__ import annotations

import math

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
    interval). A resample without a stake (its mean stake <= 0) has no share and is left out; where the
    stake's spread reaches 0 the ratio, and so the interval, is wide. NaN with fewer than 2 runs or without
    a stake. (Written out rather than ``scipy.stats.bootstrap``, which returns NaN for the whole interval
    when any one resample's ratio is undefined.)"""
    gain, stake = np.asarray(gain, dtype=float), np.asarray(stake, dtype=float)
    if len(gain) < 2 or not stake.mean() > 0:
        return math.nan, math.nan
    pick = np.random.default_rng(seed).integers(len(gain), size=(n_resamples, len(gain)))
    g, s = gain[pick].mean(axis=1), stake[pick].mean(axis=1)
    shares = g[s > 0] / s[s > 0]
    if not shares.size:  # (no resample has a stake)
        return math.nan, math.nan
    low, high = np.percentile(shares, [2.5, 97.5])
    return float(low), float(high)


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
