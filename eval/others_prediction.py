"""How well is another human's position predicted a few seconds ahead? Constant speed against held accelerations.

With several humans, each pair's search moves every *other* human at its current speed
(``IntentionPlanner.block_windows`` / ``merge_others``, docs/planners.md). Here the demonstrated humans (every
human of every run, on the approach: d_H > 0) are predicted from each decision ``T`` seconds ahead by

- ``speed``: its current speed held (what the search does);
- ``hold S``: its last acceleration (over the decision period before) held for S seconds, clipped to [0, top
  speed], then the speed it has then (``hold inf``: for good, a constant-acceleration prediction);

and the root mean squared error of the predicted distance to its point [m] is printed per scenario and horizon,
with the median absolute error. A few seconds, no SUMO::

    python eval/others_prediction.py [--data data] [--horizons 1,2.5,4] [--holds 0.25,0.5,1,inf]
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np
import pandas as pd

from sumo_ipl.demos import schema

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = ("intersection", "lane_merge", "intersection_platoon", "lane_merge_dense")
TOP_SPEED_MPS = 8.33  # the human vTypes' maxSpeed in the shipped route files (a clip only; it seldom binds)


def held_accel_distance_m(v_mps, a_mps2, t_s: float, v_max_mps: float, hold_s: float) -> np.ndarray:
    """The distance covered in ``t_s`` holding acceleration ``a`` for ``hold_s`` (its speed kept in [0,
    ``v_max_mps``]), then the speed reached."""
    v, a = np.asarray(v_mps, dtype=float), np.asarray(a_mps2, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        t_lim = np.where(a > 0, (v_max_mps - v) / a, np.where(a < 0, v / -a, np.inf))
    tc = np.minimum(min(t_s, hold_s), np.maximum(t_lim, 0.0))  # accelerating (or braking) until then
    v_c = np.clip(v + a * tc, 0.0, np.maximum(v_max_mps, v))
    return v * tc + 0.5 * a * tc * tc + v_c * (t_s - tc)


def _floats(text: str) -> list[float]:
    try:
        out = [float(t) for t in text.split(",") if t.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not comma-separated numbers") from None
    if not out or any(math.isnan(x) or x < 0 for x in out):
        raise argparse.ArgumentTypeError(f"{text!r}: give numbers >= 0 (inf allowed)")
    return out


def errors(df: pd.DataFrame, horizon_s: float, holds: list[float], period_s: float) -> dict[str, np.ndarray]:
    """Per predictor (``speed``, ``hold S``): actual minus predicted distance [m] ``horizon_s`` after every
    decision of every human on the approach whose decisions are consecutive that far on."""
    k = round(horizon_s / period_s)
    out: dict[str, list[np.ndarray]] = {"speed": [], **{f"hold {h:g}": [] for h in holds}}
    for _, g in df.sort_values(["episode", "human", "decision"]).groupby(["episode", "human"], sort=False):
        d, v, a, dec = (g[c].to_numpy() for c in ("d_H_m", "v_H_mps", "a_H_mps2", "decision"))
        i = np.arange(1, len(g) - k)  # (the last acceleration: the row before's)
        i = i[(dec[i + k] - dec[i] == k) & (d[i] > 0)]
        if not i.size:
            continue
        out["speed"].append(d[i + k] - (d[i] - v[i] * horizon_s))
        for h in holds:
            out[f"hold {h:g}"].append(d[i + k] - (d[i] - held_accel_distance_m(v[i], a[i - 1], horizon_s,
                                                                                  TOP_SPEED_MPS, h)))
    return {name: np.concatenate(e) if e else np.zeros(0) for name, e in out.items()}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, default=ROOT / "data", help="folder of <scenario>.demos.parquet")
    ap.add_argument("--horizons", type=_floats, default=[1.0, 2.5, 4.0], help="how far ahead [s] (default: 1,2.5,4)")
    ap.add_argument("--holds", type=_floats, default=[0.25, 0.5, 1.0, math.inf],
                    help="how long the last acceleration is held [s] (default: 0.25,0.5,1,inf)")
    args = ap.parse_args(argv)
    rows = []
    for sc in SCENARIOS:
        df, _ = schema.read(args.data / f"{sc}.demos.parquet")
        period = float(np.median(np.diff(np.sort(df["t_s"].unique()))))
        for t in args.horizons:
            for name, e in errors(df, t, args.holds, period).items():
                rows.append({"scenario": sc, "ahead_s": t, "predictor": name, "rows": e.size,
                             "rmse_m": float(np.sqrt(np.mean(e * e))) if e.size else math.nan,
                             "median_abs_m": float(np.median(np.abs(e))) if e.size else math.nan})
    frame = pd.DataFrame(rows)
    table = frame.pivot_table(index=["scenario", "ahead_s"], columns="predictor", values="rmse_m", sort=False)
    with pd.option_context("display.width", 200, "display.max_columns", 20):
        print("RMSE of the predicted distance to the point [m]")
        print(table.round(2).to_string())
        print("\nmedian absolute error [m]")
        print(frame.pivot_table(index=["scenario", "ahead_s"], columns="predictor", values="median_abs_m",
                                sort=False).round(2).to_string())
    return 0


if __name__ == "__main__":
    sys.exit(main())
