"""Does a human model yield to a claim as the participants do? oracle-rule against a conservative first human.

    python eval/claim_answers.py [--runs 20] [--setting safe] [--humans participant table] [--table-correlation 0.8]
                                 [--scenarios intersection routes/intersection_platoon.scenario.toml ...]

Per scenario and human model, ``runs`` runs (seeds 1, 3, 5, ...; the first human conservative, every
further human's intention drawn as in ``sumo-ipl checks --value``, ``paired_intentions``) of ``oracle-rule``, which claims
against a conservative human it thinks can still yield: the share of runs in which the ego reached its goal
and passed the first human's point before that human did (the claim was answered), and the median over the
runs of the first human's hardest braking [m/s^2] (per SUMO step). A learned model that brakes more gently
than the participants cannot give the ego what they give it, whatever the planner does (issue 17, the
streams: docs/human_model.md, "The streams' own demonstrations").

Then, on the participants' runs: is the table calibrated on the states such claims lead to? At each decision
of the first human before its point (its cell rebuilt from the trace, as the stepper builds the history: the
realised mean accelerations between decision rows), the table's class probabilities for a conservative
human beside the class the participant realised over the period, after a claim (the robot's last period in
the "accelerate" class) and otherwise, with the table's log-loss there [nats per decision]. A table can be
calibrated decision by decision and still yield less surely than the people: a participant who has decided
to yield brakes until it stops, where the table draws its class afresh at every decision from its k = 2
decisions of memory. Ends with one key=value line.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from sumo_ipl import cosim
from sumo_ipl.humans import make_human
from sumo_ipl.humans.learned import DEFAULT_CORRELATION, TableHuman, policy_for
from sumo_ipl.intention.tables import PolicyTable, is_past
from sumo_ipl.planners import make_planner
from sumo_ipl.study.value import paired_intentions
from sumo_ipl.world import scenario
from sumo_ipl.world.sumo import Sumo


def calibration(trace, table: PolicyTable, period_s: float) -> list[tuple[np.ndarray, int, bool]]:
    """(the table's P(decelerate, keep, accelerate) for a conservative human, the class realised, claimed)
    at each decision of the first human before its point, from one episode's trace."""
    first = trace.groupby("decision").head(1)
    d_h, d_r = first["d_H_m"].to_numpy(), first["d_R_m"].to_numpy()
    v_h, v_r = first["human_speed_mps"].to_numpy(), first["ego_speed_mps"].to_numpy()
    a_h, a_r = np.diff(v_h) / period_s, np.diff(v_r) / period_s  # [j]: over the period from decision j
    bins, i = table.bins, table.intention_index("conservative")
    out = []
    for j in range(1, len(first) - 1):
        if is_past(d_h[j], d_r[j]):
            break
        history = list(zip(a_r[max(j - bins.history_len, 0):j], a_h[max(j - bins.history_len, 0):j]))
        cell = int(bins.cell(d_h[j], d_r[j], v_h[j], v_r[j], bins.padded_history(history)))
        out.append((table.probs[i, cell], int(bins.accel_bin(a_h[j])), bool(bins.accel_bin(a_r[j - 1]) == 2)))
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=20)
    ap.add_argument("--setting", default="safe", choices=("safe", "unsafe"))
    ap.add_argument("--humans", nargs="+", default=["participant", "table"])
    ap.add_argument("--table-correlation", type=float, default=DEFAULT_CORRELATION,
                    help="the table human's AR(1) correlation per decision (default: the shipped %(default)s)")
    ap.add_argument("--scenarios", nargs="+", default=[
        "networks/intersection.net.xml", "routes/intersection_platoon.scenario.toml",
        "networks/lane_merge.net.xml", "routes/lane_merge_dense.scenario.toml"])
    args = ap.parse_args()
    sim, answered_all, calibrated = Sumo(), {}, {}
    print(f"{'scenario':22s} {'human':11s} | claim answered | first human's hardest braking, median [m/s^2]")
    for path in args.scenarios:
        sc = scenario.load(None, scenario_file=path) if path.endswith(".toml") else scenario.load(path)
        calibrated[sc.name] = []
        for human in args.humans:
            answered, hardest = 0, []
            for r in range(1, 2 * args.runs, 2):  # the odd runs: the first human conservative, as in checks
                driver = TableHuman(correlation=args.table_correlation) if human == "table" else make_human(human)
                ep = cosim.run_episode(sc, make_planner("oracle-rule"), driver, setting=args.setting,
                                       intention=paired_intentions(r, r, len(sc.others)), seed=r, sim=sim)
                tr = ep.trace
                ego_past, human_past = tr.loc[tr["d_R_m"] < 0, "time_s"], tr.loc[tr["d_H_m"] < 0, "time_s"]
                answered += ep.outcome == "goal" and (human_past.empty or ego_past.min() < human_past.min())
                hardest.append(float(tr["human_accel_mps2"].min()))
                if human == "participant":
                    calibrated[sc.name] += calibration(tr, policy_for(sc), sc.decision_period_s)
            answered_all[(sc.name, human)] = answered / args.runs
            print(f"{sc.name:22s} {human:11s} | {answered:6d} of {args.runs:3d} | {np.median(hardest):+.2f}")
    rows = {name: rows for name, rows in calibrated.items() if rows}
    if rows:
        print(f"\n{'scenario':22s} {'decisions':14s} |     n | P(decelerate / keep / accelerate): table | "
              f"participants | table log-loss")
    for name, got in rows.items():
        p, y, claimed = np.array([g[0] for g in got]), np.array([g[1] for g in got]), np.array([g[2] for g in got])
        for label, pick in (("after a claim", claimed), ("otherwise", ~claimed)):
            if pick.any():
                loss = -np.mean(np.log(np.maximum(p[pick][np.arange(pick.sum()), y[pick]], 1e-12)))
                share = np.bincount(y[pick], minlength=3) / pick.sum()
                print(f"{name:22s} {label:14s} | {pick.sum():5d} | {' / '.join(f'{v:.2f}' for v in p[pick].mean(0))}"
                      f"         | {' / '.join(f'{v:.2f}' for v in share)}  | {loss:.3f}")
    print(" ".join(f"{name}_{human}_answered={share:.2f}" for (name, human), share in answered_all.items()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
