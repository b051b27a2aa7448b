"""How well does a predicted class's acceleration fit what the demonstrated humans did? Groupings compared.

The policy table gives each class one acceleration per role and distance and speed bin of the human
(``class_accel_mps2``: format 5), so that a predicted human's motion depends on its own states only and the
search's tree stays factored (docs/human_model.md). Given the class a held-out row really fell in, how far is
its a_H from that class's mean when the mean is taken per

- ``shipped``: what the table ships, the human's role and its distance and speed bins,
- ``bins``: the human's distance and speed bins, both roles pooled (what format 4 shipped),
- ``+ own history``: those bins and the human's own classes of the last k decisions (still the human's states
  only, so the tree would stay factored),
- ``cell``: the whole policy-table cell, the robot's state and last actions too (a predicted human would then
  move by the robot's node: the tree would no longer factor),

the last three means over the training split's rows (``sumo-ipl train``'s split), falling back to the shipped ones
where they have fewer than 5 rows? Reported: the mean squared error [(m/s^2)^2] over the held-out rows on the
approach, and over those right after a claim (the robot accelerated in the last decision but one, which the human
has seen). A few seconds, no SUMO::

    python eval/class_magnitude.py [--data data] [--models models]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import pandas as pd

from sumo_ipl.demos import schema
from sumo_ipl.demos.prediction import held_out
from sumo_ipl.demos.train import TrainConfig
from sumo_ipl.intention.tables import ROLES, is_past, load_policy, model_paths

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = ("intersection", "lane_merge", "lane_switch", "intersection_platoon", "lane_merge_dense")
MIN_ROWS = 5


def _group_means(key: np.ndarray, cls: np.ndarray, a: np.ndarray, n_keys: int, n_cls: int):
    total, count = np.zeros((n_keys, n_cls)), np.zeros((n_keys, n_cls))
    np.add.at(total, (key, cls), a)
    np.add.at(count, (key, cls), 1.0)
    return total / np.maximum(count, 1.0), count


def errors(df: pd.DataFrame, table, scenario: str, config: TrainConfig) -> list[dict]:
    """One row per intention: the mean squared errors of the module docstring; ``table``: the shipped policy table
    (its ``class_accel_mps2`` is ``bins``, and every other grouping's fallback)."""
    bins, k = config.bins, config.bins.history_len
    hist_cols = schema.history_columns(k)
    split = held_out(df, scenario, config)

    def keys(d: pd.DataFrame) -> dict[str, np.ndarray]:
        dv = bins.distance_bin(d["d_H_m"].to_numpy(float)) * bins.n_speed + bins.speed_bin(d["v_H_mps"].to_numpy(float))
        own = np.zeros(len(d), dtype=np.int64)
        for col in hist_cols[1::2]:  # the human's own classes, oldest first
            own = own * bins.n_accel + bins.accel_bin(d[col].to_numpy(float))
        cell = bins.cell(*(d[c].to_numpy(float) for c in schema.STATE_COLUMNS), d[hist_cols].to_numpy(float))
        return {"bins": dv, "+ own history": dv * bins.n_accel ** k + own, "cell": cell}

    sizes = {"bins": bins.n_distance * bins.n_speed, "+ own history": bins.n_distance * bins.n_speed * bins.n_accel ** k,
             "cell": bins.n_cells}
    train = pd.concat([tr for tr, _ in split.values()])
    train = train[~is_past(train["d_H_m"].to_numpy(float), train["d_R_m"].to_numpy(float)) & schema.answers(train)]
    a = train["a_H_mps2"].to_numpy(float)
    cls = bins.accel_bin(a)
    means = {name: _group_means(key, cls, a, sizes[name], bins.n_accel) for name, key in keys(train).items()}
    # the shipped means, (role, distance bin * n_speed + speed bin, class)
    shipped = table.class_accel_mps2.reshape(len(ROLES), -1, bins.n_accel)
    out = []
    for intention, (_, test) in split.items():
        y = test["a_H_mps2"].to_numpy(float)
        c = bins.accel_bin(y)
        claim = test[hist_cols[-2]].to_numpy(float) > bins.accel_mps2[-1] if k else np.zeros(len(y), bool)
        tk = keys(test)
        fallback = shipped[schema.follows(test).astype(np.int64), tk["bins"], c]  # (role: leads 0, follows 1)
        row = {"scenario": scenario, "intention": intention, "rows": len(y), "after a claim": int(claim.sum())}
        for name, (mean, count) in {"shipped": (None, None), **means}.items():
            pred = fallback if mean is None else np.where(count[tk[name], c] >= MIN_ROWS, mean[tk[name], c], fallback)
            row[f"{name}"] = float(np.mean((pred - y) ** 2))
            row[f"{name}, after a claim"] = float(np.mean((pred - y)[claim] ** 2)) if claim.any() else np.nan
        out.append(row)
    return out


def tasks(argv, description: str):
    """``--data`` and ``--models`` from ``argv``; then (scenario, demonstrations, shipped policy table) per task."""
    ap = argparse.ArgumentParser(description=description)
    ap.add_argument("--data", type=Path, default=ROOT / "data", help="folder of <scenario>.demos.parquet")
    ap.add_argument("--models", type=Path, default=ROOT / "models", help="folder of the trained models (their bins)")
    args = ap.parse_args(argv)
    for sc in SCENARIOS:
        yield sc, schema.read(args.data / f"{sc}.demos.parquet")[0], load_policy(model_paths(args.models, sc)[0])


def main(argv=None) -> int:
    rows = [row for sc, df, table in tasks(argv, __doc__.splitlines()[0])
            for row in errors(df, table, sc, TrainConfig(bins=table.bins))]
    frame = pd.DataFrame(rows)
    with pd.option_context("display.width", 200, "display.max_columns", 20):
        print(frame.round(3).to_string(index=False))
    mean = frame.mean(numeric_only=True)
    print(" ".join(f"{k.replace(' ', '_').replace(',', '')}_mse={mean[k]:.3f}"
                   for k in ("shipped", "bins", "+ own history", "cell", "shipped, after a claim",
                             "bins, after a claim", "+ own history, after a claim", "cell, after a claim")))
    return 0


if __name__ == "__main__":
    sys.exit(main())
