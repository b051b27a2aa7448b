"""Does a human model yield to a claim as the participants do? oracle-rule against a conservative first human.

    python eval/claim_answers.py [--runs 20] [--setting safe] [--humans participant table]
                                 [--scenarios intersection routes/intersection_platoon.scenario.toml ...]

Per scenario and human model, ``runs`` runs (seeds 1, 3, 5, ...; the first human conservative, every
further human's intention drawn as in ``sumo-ipl checks --value``, ``paired_intentions``) of ``oracle-rule``, which claims
against a conservative human it thinks can still yield: the share of runs in which the ego reached its goal
and passed the first human's point before that human did (the claim was answered), and the median over the
runs of the first human's hardest braking [m/s^2] (per SUMO step). A learned model that brakes more gently
than the participants cannot give the ego what they give it, whatever the planner does (issue 17, the
streams: docs/human_model.md, "The streams' own demonstrations"). Ends with one key=value line.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from sumo_ipl import cosim
from sumo_ipl.humans import make_human
from sumo_ipl.planners import make_planner
from sumo_ipl.study.value import paired_intentions
from sumo_ipl.world import scenario
from sumo_ipl.world.sumo import Sumo


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=20)
    ap.add_argument("--setting", default="safe", choices=("safe", "unsafe"))
    ap.add_argument("--humans", nargs="+", default=["participant", "table"])
    ap.add_argument("--scenarios", nargs="+", default=[
        "networks/intersection.net.xml", "routes/intersection_platoon.scenario.toml",
        "networks/lane_merge.net.xml", "routes/lane_merge_dense.scenario.toml"])
    args = ap.parse_args()
    sim, answered_all = Sumo(), {}
    print(f"{'scenario':22s} {'human':11s} | claim answered | first human's hardest braking, median [m/s^2]")
    for path in args.scenarios:
        sc = scenario.load(None, scenario_file=path) if path.endswith(".toml") else scenario.load(path)
        for human in args.humans:
            answered, hardest = 0, []
            for r in range(1, 2 * args.runs, 2):  # the odd runs: the first human conservative, as in checks
                ep = cosim.run_episode(sc, make_planner("oracle-rule"), make_human(human), setting=args.setting,
                                       intention=paired_intentions(r, r, len(sc.others)), seed=r, sim=sim)
                tr = ep.trace
                ego_past, human_past = tr.loc[tr["d_R_m"] < 0, "time_s"], tr.loc[tr["d_H_m"] < 0, "time_s"]
                answered += ep.outcome == "goal" and (human_past.empty or ego_past.min() < human_past.min())
                hardest.append(float(tr["human_accel_mps2"].min()))
            answered_all[(sc.name, human)] = answered / args.runs
            print(f"{sc.name:22s} {human:11s} | {answered:6d} of {args.runs:3d} | {np.median(hardest):+.2f}")
    print(" ".join(f"{name}_{human}_answered={share:.2f}" for (name, human), share in answered_all.items()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
