"""Where in each policy-table cell the GP is queried: one representative value per bin and column.

A cell is a box of the 8-D input (:mod:`sumo_ipl.intention.bins`); the table stores the GP's prediction at
one point of it. For a bin bounded on both sides the point is its midpoint (distance "near"
[0, 5) -> 2.5 m and "middle" [5, 20) -> 12.5 m, speed "low" [0, 1) -> 0.5 m/s and "middle" [1, 5)
-> 3 m/s, acceleration "keep" [-0.2, 0.2] -> 0, which is also the value of the zero padding).
"near" is queried as the paper defines it, [0, 5) before the point: a negative distance (past the
point) also falls in it at run time, but the cell's point is not taken from those rows. A bin open
on one side -- distance "far", speed "high", acceleration "decelerate" and "accelerate" -- has no
midpoint, so its point is the median of the training inputs of that column that fall in
the bin: the typical state the cell stands for in the data (e.g. a_R "decelerate" -> -2 m/s^2, the
robot's braking action). If no training value falls in an open bin, the point is the edge moved
half the width of the neighbouring closed bin outwards (e.g. "far" with no data -> 27.5 m).

The history columns of one quantity (a_R at every lag, a_H at every lag) share their points, since
they hold the same quantity at different times.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from ..intention.bins import Bins
from .schema import STATE_COLUMNS, history_columns


def _quantity(col: str) -> str:
    return col.split("_lag")[0] + "_mps2" if "_lag" in col else col


def _edges(bins: Bins, col: str) -> tuple[float, ...]:
    q = _quantity(col)
    return bins.distance_m if q.startswith("d_") else bins.speed_mps if q.startswith("v_") else bins.accel_mps2


def bin_points(values: np.ndarray, edges: tuple[float, ...], lower_open: bool) -> list[float]:
    """The representative value of each bin for one column (see the module docstring)."""
    edges = list(edges)
    n = len(edges) + 1
    values = np.asarray(values, float)
    which = np.searchsorted(edges, values, side="right")
    out = []
    for b in range(n):
        lo = edges[b - 1] if b > 0 else (-np.inf if lower_open else 0.0)
        hi = edges[b] if b < len(edges) else np.inf
        if np.isfinite(lo) and np.isfinite(hi):
            out.append(0.5 * (lo + hi))
            continue
        inside = values[which == b]
        if len(inside):
            out.append(float(np.median(inside)))
        else:
            width = (edges[1] - edges[0]) if len(edges) > 1 else 2.0
            out.append(float(hi - 0.5 * width) if not np.isfinite(lo) else float(lo + 0.5 * width))
    return out


def cell_points(bins: Bins, data: pd.DataFrame) -> dict[str, list[float]]:
    """Per GP input column, the query value of each of its bins, from the training rows ``data``
    (which must hold the state columns and a_R_mps2, a_H_mps2)."""
    points = {}
    for col in STATE_COLUMNS:
        points[col] = bin_points(data[col].to_numpy(float), _edges(bins, col), lower_open=False)
    for q in ("a_R_mps2", "a_H_mps2"):
        points[q] = bin_points(data[q].to_numpy(float), bins.accel_mps2, lower_open=True)
    # accelerations' closed "keep" bin: its midpoint, 0, equals the padding; the bins' accel rule keeps
    # both edges of "keep" closed, which does not move a midpoint.
    return points


def query_grid(bins: Bins, points: dict[str, list[float]]) -> np.ndarray:
    """The GP input of every policy-table cell, shape (n_cells, 4 + 2k), in the table's flat order."""
    cols = list(STATE_COLUMNS) + history_columns(bins.history_len)
    axes = [np.asarray(points[_quantity(c)], float) for c in cols]
    mesh = np.meshgrid(*axes, indexing="ij")
    grid = np.stack([m.reshape(-1) for m in mesh], axis=1)
    return grid
