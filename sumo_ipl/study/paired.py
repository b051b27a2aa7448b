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
