"""Is each scenario's conflict contested by the live participants? (issue 9, item 3; a world check)

For every scenario and setting, ``--runs`` seeds, each intention: the rule planners ``go`` (claim the
conflict at once) and ``yield`` (wait until the human has passed) against ``--human participant``.
A contested "safe" setting has go failing against aggressive humans (collision or near-miss) and
succeeding against conservative ones, and go much faster than yield there: that difference bounds
what knowing the intention can be worth. Prints one line per cell: the share of go's episodes with a
collision or near-miss, mean T(goal) of go and of yield (a failure counting as the time limit), and
the share of episodes over at the first decision.

    python eval/scenario_contest.py --runs 40
"""

from __future__ import annotations

import argparse

import numpy as np

from sumo_ipl import cosim
from sumo_ipl.world import scenario
from sumo_ipl.humans import make_human
from sumo_ipl.planners import make_planner
from sumo_ipl.world.sumo import Sumo


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=40)
    ap.add_argument("--scenarios", default="intersection,lane_merge,lane_switch",
                    help="comma-separated names in networks/, networks or scenario files")
    ap.add_argument("--human", default="participant")
    args = ap.parse_args()
    sim = Sumo()
    print(f"{'scenario':13s} {'setting':7s} {'intention':12s} {'go: bad':>8s} {'go T':>6s} {'yield T':>8s} {'first':>6s}")
    for name in args.scenarios.split(","):
        sc = scenario.resolve(name)  # a name in networks/, a network or a scenario file
        for setting in ("safe", "unsafe"):
            for intention in ("aggressive", "conservative"):
                res = {}
                for pl in ("go", "yield"):
                    eps = [cosim.run_episode(sc, make_planner(pl), make_human(args.human), setting=setting,
                                             intention=intention, seed=s, sim=sim) for s in range(args.runs)]
                    bad = np.mean([e.metrics.near_miss or e.metrics.collision for e in eps])
                    t = np.mean([e.metrics.t_goal_s if e.outcome == "goal" else sc.time_limit_s for e in eps])
                    first = np.mean([e.trace["decision"].iloc[-1] == 0 for e in eps])
                    res[pl] = (bad, t, first)
                print(f"{sc.name:13s} {setting:7s} {intention:12s} {res['go'][0]:8.2f} {res['go'][1]:6.1f} "
                      f"{res['yield'][1]:8.1f} {max(res['go'][2], res['yield'][2]):6.2f}")


if __name__ == "__main__":
    main()
