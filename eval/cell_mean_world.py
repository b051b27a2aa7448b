"""Would the stake against the table grow if a predicted class braked by its cell's mean? A world, measured.

The table human moves by what its class means at its distance and speed bins (``class_accel_mps2``), which
keeps the search's tree factored; ``eval/class_magnitude.py`` finds that the whole cell's mean fits the
demonstrations better, most after a claim (docs/human_model.md, "Would a richer class mean help?"). Before
building a search that could use it, this asks whether it would matter to the gate: it registers a human
``table-cell``, the table human with each (cell, class) acceleration replaced by the mean a_H of the training
rows (train's split, on the approach, the humans' own answers) in that cell and class where there are at least
``--min-rows`` of them (default 5, as class_magnitude), and runs ``yield`` and ``oracle-rule`` (neither uses the
search) against ``participant`` (the reference), ``table`` and ``table-cell``, with the runs, seeds and intentions
of ``sumo-ipl checks --value``. Printed per scenario and world: the mean costs, the stake cost(yield) -
cost(oracle-rule) with its 95 % interval, oracle-rule's collisions, and the share of the table-cell human's
decisions on the approach that took a cell's mean. Minutes::

    python eval/cell_mean_world.py [--runs 40] [--setting safe]
                                   [--scenarios routes/intersection_platoon.scenario.toml ...]
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np
import pandas as pd

from sumo_ipl import cosim
from sumo_ipl.demos import schema
from sumo_ipl.demos.prediction import held_out
from sumo_ipl.demos.train import TrainConfig
from sumo_ipl.humans import HUMANS, make_human, register_human
from sumo_ipl.humans.learned import TableHuman, policy_for
from sumo_ipl.intention.tables import is_past
from sumo_ipl.planners import make_planner
from sumo_ipl.study.paired import mean_ci
from sumo_ipl.study.value import paired_intentions
from sumo_ipl.world import scenario
from sumo_ipl.world.sumo import Sumo

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "eval"))
from class_magnitude import MIN_ROWS, _group_means  # noqa: E402

STREAMS = ("routes/intersection_platoon.scenario.toml", "routes/lane_merge_dense.scenario.toml")


def cell_means(sc, data_dir: Path, models_dir: Path) -> tuple[np.ndarray, np.ndarray]:
    """(mean a_H, rows) per (cell, class) [m/s^2] over the training split's rows on the approach."""
    df, _ = schema.read(data_dir / f"{sc.model_name}.demos.parquet")  # the demonstrations its models learned from
    config = TrainConfig(bins=policy_for(sc, models_dir).bins)
    bins = config.bins
    rows = pd.concat([tr for tr, _ in held_out(df, sc.model_name, config).values()])
    rows = rows[~is_past(rows["d_H_m"].to_numpy(float), rows["d_R_m"].to_numpy(float)) & schema.answers(rows)]
    cell = bins.cell(*(rows[c].to_numpy(float) for c in schema.STATE_COLUMNS),
                     rows[schema.history_columns(bins.history_len)].to_numpy(float))
    a = rows["a_H_mps2"].to_numpy(float)
    return _group_means(cell, bins.accel_bin(a), a, bins.n_cells, bins.n_accel)


class CellMeanTableHuman(TableHuman):
    """The table human, its class's acceleration the cell's mean where the cell has ``min_rows`` of the class."""

    name = "table-cell"
    means: dict[str, tuple[np.ndarray, np.ndarray]] = {}  # per scenario name, set by main
    min_rows = MIN_ROWS
    used = [0, 0]  # decisions on the approach that took a cell's mean, all decisions on the approach

    def act(self, obs) -> float:
        a = super().act(obs)
        if is_past(obs.d_h_m, obs.d_r_m):
            return a
        bins = self.table.bins
        cell = int(bins.cell(obs.d_h_m, obs.d_r_m, obs.v_h_mps, obs.v_r_mps, bins.padded_history(obs.history)))
        c = int(bins.accel_bin(a))  # the class drawn (class_accel_mps2 holds each class inside its bin)
        mean, rows = self.means[self.scenario.name]
        CellMeanTableHuman.used[1] += 1
        if rows[cell, c] >= self.min_rows:
            CellMeanTableHuman.used[0] += 1
            return float(mean[cell, c])
        return a


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=40)
    ap.add_argument("--setting", default="safe", choices=("safe", "unsafe"))
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--scenarios", nargs="+", default=list(STREAMS))
    ap.add_argument("--data", type=Path, default=ROOT / "data")
    ap.add_argument("--models", type=Path, default=ROOT / "models")
    ap.add_argument("--min-rows", type=int, default=MIN_ROWS,
                    help=f"rows of a (cell, class) for its mean to be taken (default {MIN_ROWS}, as class_magnitude)")
    args = ap.parse_args(argv)
    CellMeanTableHuman.min_rows = max(args.min_rows, 1)
    if "table-cell" not in HUMANS:  # (main may run twice in one process)
        register_human("table-cell", CellMeanTableHuman, "the table human braking by its cell's class mean")
    sim = Sumo()
    figures = {}
    for path in args.scenarios:
        sc = scenario.resolve(ROOT / path if not Path(path).is_absolute() else path, models_dir=args.models)
        CellMeanTableHuman.means[sc.name] = cell_means(sc, args.data, args.models)
        for human in ("participant", "table", "table-cell"):
            CellMeanTableHuman.used = [0, 0]
            cost, collisions = {}, {}
            for planner in ("yield", "oracle-rule"):
                c, n = np.full(args.runs, sc.time_limit_s), 0
                for r in range(args.runs):
                    ep = cosim.run_episode(sc, make_planner(planner), make_human(human), setting=args.setting,
                                           intention=paired_intentions(args.seed + r, r, len(sc.others)),
                                           seed=args.seed + r, sim=sim)
                    if ep.outcome == "goal":
                        c[r] = ep.metrics.t_goal_s
                    n += int(ep.outcome == "collision")
                cost[planner], collisions[planner] = c, n
            stake, half = mean_ci(cost["yield"] - cost["oracle-rule"])
            used = CellMeanTableHuman.used[0] / CellMeanTableHuman.used[1] if human == "table-cell" else math.nan
            print(f"{sc.name} {args.setting} {human:11s}: cost yield {cost['yield'].mean():.2f} s, oracle-rule "
                  f"{cost['oracle-rule'].mean():.2f} s; stake {stake:.2f} +- {half:.2f} s; oracle-rule collisions "
                  f"{collisions['oracle-rule']}" + ("" if math.isnan(used) else f"; cell means taken in {used:.0%} "
                                                                                  "of the decisions on the approach"),
                  flush=True)
            figures[f"{sc.name}_{human.replace('-', '_')}_stake_s"] = f"{stake:.2f}"
    print(" ".join(f"{k}={v}" for k, v in figures.items()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
