"""How jerky is each human? Mean |change of a_H| between consecutive decisions [m/s^2], in SUMO.

The learned table human with independent draws (correlation 0, the former behaviour) and with the
AR(1) noise (correlation 0.8, the default), beside the live participants it was learned from.
Episodes: heuristic-2 against each human, both settings, ``--runs`` seeds per scenario.

    python eval/human_noise.py --runs 40
"""

from __future__ import annotations

import argparse

import numpy as np

from sumo_ipl import cosim
from sumo_ipl.world import scenario
from sumo_ipl.humans import make_human
from sumo_ipl.humans.learned import TableHuman
from sumo_ipl.planners import make_planner
from sumo_ipl.world.sumo import Sumo


def jerk(ep, spd: int) -> list[float]:
    a = ep.trace.loc[ep.trace["step"] % spd == 0, "a_H_mps2"].dropna().to_numpy()
    return list(np.abs(np.diff(a)))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=40)
    args = ap.parse_args()
    sim = Sumo()
    humans = {"table, independent (rho 0)": lambda: TableHuman(correlation=0.0),
              "table, AR(1) (rho 0.8)": lambda: TableHuman(),
              "participant": lambda: make_human("participant")}
    print(f"{'scenario':13s} " + "  ".join(f"{h:>28s}" for h in humans))
    for name in ("intersection", "lane_merge", "lane_switch"):
        sc = scenario.load(f"networks/{name}.net.xml")
        cells = []
        for make in humans.values():
            d = []
            for setting in ("safe", "unsafe"):
                for s in range(args.runs):
                    d += jerk(cosim.run_episode(sc, make_planner("heuristic-2"), make(), setting=setting,
                                                seed=s, sim=sim), sc.steps_per_decision)
            cells.append(f"{np.mean(d):28.2f}")
        print(f"{name:13s} " + "  ".join(cells))


if __name__ == "__main__":
    main()
