"""Does myopic already probe? The first actions of myopic and IPL-G on paired runs (issue 17).

    python eval/first_actions.py [--runs 40] [--human participant] [--scenarios intersection lane_merge ...]

Per scenario and setting, ``runs`` paired runs (seed r, the human aggressive on even runs): the share of
runs whose first action is a claim (accelerate; in lane-switch also the switch) for myopic and for IPL-G
(beta 0.5), and the share in which IPL-G's first six actions equal myopic's. Ends with one key=value line.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from sumo_ipl import cosim
from sumo_ipl.world import scenario
from sumo_ipl.humans import make_human
from sumo_ipl.planners import make_planner
from sumo_ipl.world.sumo import Sumo

CLAIMS = ("accelerate", "switch_left", "switch_right")


def first_actions(ep: cosim.Episode, n: int = 6) -> list[str]:
    rows = ep.trace.dropna(subset=["plan_time_s"]) if "plan_time_s" in ep.trace else ep.trace
    return list(rows.groupby("decision")["action_R"].first().iloc[:n])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=40)
    ap.add_argument("--human", default="participant")
    ap.add_argument("--scenarios", nargs="+", default=["networks/intersection.net.xml", "networks/lane_merge.net.xml",
                                                       "networks/lane_switch.net.xml"])
    args = ap.parse_args()
    sim, shares = Sumo(), []
    print(f"{'scenario':22s} {'setting':7s} | myopic first = claim | IPL-G first = claim | IPL-G's first 6 = myopic's")
    for path in args.scenarios:
        sc = _load(path)
        for setting in ("safe", "unsafe"):
            my_claim = g_claim = same = 0
            for r in range(args.runs):
                intention = ("aggressive", "conservative")[r % 2]
                a = {name: first_actions(cosim.run_episode(sc, make_planner(name, **kw), make_human(args.human),
                                                           setting=setting, intention=intention, seed=r, sim=sim))
                     for name, kw in (("myopic", {}), ("ipl-g", {"beta": 0.5}))}
                my_claim += a["myopic"][0] in CLAIMS
                g_claim += a["ipl-g"][0] in CLAIMS
                same += a["myopic"] == a["ipl-g"]
            n = args.runs
            shares.append(my_claim / n)
            print(f"{sc.name:22s} {setting:7s} | {my_claim / n:20.2f} | {g_claim / n:19.2f} | {same / n:26.2f}")
    print(f"myopic_first_claim_median={float(np.median(shares)):.2f}")
    return 0


def _load(path: str):
    """A network (its own scenario file beside it) or a scenario file (its network named inside)."""
    return scenario.load(None, scenario_file=path) if path.endswith(".toml") else scenario.load(path)


if __name__ == "__main__":
    sys.exit(main())
