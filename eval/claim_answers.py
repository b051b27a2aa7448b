"""Does a human model yield to a claim as the participants do? oracle-rule against a conservative first human.

    python eval/claim_answers.py [--runs 20] [--setting safe] [--humans participant table table-0 ...]
                                 [--scenarios intersection routes/intersection_platoon.scenario.toml ...]

Per scenario and human model, ``runs`` runs (seeds 1, 3, 5, ...; the first human conservative, every
further human's intention drawn as in ``sumo-ipl checks --value``, ``paired_intentions``) of ``oracle-rule``, which claims
against a conservative human it thinks can still yield: the share of runs in which the ego reached its goal
and passed the first human's point before that human did (the claim was answered), and the median over the
runs of the first human's hardest braking [m/s^2] (per SUMO step). A learned model that brakes more gently
than the participants cannot give the ego what they give it, whatever the planner does (issue 17, the
streams: docs/human_model.md, "The streams' own demonstrations").

Then, on the participants' runs: is the table calibrated on the states such claims lead to? At each decision
of the first human before its point (its cell rebuilt from the trace as the demonstrations' rows are), the
table's class probabilities for a conservative human beside the class the participant realised over the
period, split by when the robot claimed (accelerated over a period): in the cell's memory (one of its last
two periods), before but no longer in it, or not yet; with the table's log-loss there [nats per decision],
and the mean acceleration the search predicts from those probabilities (each class moving the human by the
table's ``class_accel_mps2``) beside the mean the participants realised. A table can be calibrated decision
by decision and still yield less surely than the people: a participant who has decided to yield brakes until
it stops, where the table draws its class afresh at every decision from its k = 2 decisions of memory. Ends
with one key=value line.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from sumo_ipl import cosim
from sumo_ipl.humans import make_human
from sumo_ipl.demos import schema
from sumo_ipl.demos.collect import episode_rows
from sumo_ipl.humans.learned import policy_for
from sumo_ipl.intention.tables import PolicyTable, is_past
from sumo_ipl.planners import make_planner
from sumo_ipl.study.value import paired_intentions
from sumo_ipl.world import scenario
from sumo_ipl.world.sumo import Sumo


def calibration(ep, sc, table: PolicyTable) -> tuple[np.ndarray, ...]:
    """At each decision of the first human before its point, its cell as the demonstrations' rows give it
    (``episode_rows``, ``with_history``): the table's P(decelerate, keep, accelerate) for a conservative human,
    the class realised, when the robot claimed (accelerated over a period): 0 in the cell's memory (one
    of its last two periods), 1 before but not in it, 2 not yet; and the acceleration the search predicts
    there (those probabilities times ``class_accel_mps2`` in the human's role and bins) beside the
    one realised [m/s^2]."""
    rows = schema.with_history(episode_rows(ep, sc).assign(scenario=sc.name, episode=0), table.bins.history_len)
    bins = table.bins
    # the robot's entries of h^k (a lane switch in front of the human as the claim it is): a claim over the
    # period before each decision, and whether one is in its memory
    last = bins.accel_bin(rows["a_R_lag1"].to_numpy(float)) == 2
    in_memory = last | (bins.accel_bin(rows["a_R_lag2"].to_numpy(float)) == 2)
    rows = rows.assign(when=np.where(in_memory, 0, np.where(np.cumsum(last) > 0, 1, 2)))
    rows = rows[~is_past(rows["d_H_m"].to_numpy(float), rows["d_R_m"].to_numpy(float))]
    cell = bins.cell(*(rows[c].to_numpy(float) for c in schema.STATE_COLUMNS),
                     rows[schema.history_columns(bins.history_len)].to_numpy(float))
    probs = table.probs[table.intention_index("conservative"), cell]
    means = table.class_accel(rows["d_H_m"].to_numpy(float), rows["v_H_mps"].to_numpy(float),
                              rows["leader_gap_m"].to_numpy(float))
    a_h = rows["a_H_mps2"].to_numpy(float)
    return probs, bins.accel_bin(a_h), rows["when"].to_numpy(), np.einsum("nc,nc->n", probs, means), a_h


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=20)
    ap.add_argument("--setting", default="safe", choices=("safe", "unsafe"))
    ap.add_argument("--humans", nargs="+", default=["participant", "table"],
                    help="human drivers (table-R: the table human with its AR(1) correlation R/100)")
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
                ep = cosim.run_episode(sc, make_planner("oracle-rule"), make_human(human), setting=args.setting,
                                       intention=paired_intentions(r, r, len(sc.others)), seed=r, sim=sim)
                tr = ep.trace
                ego_past, human_past = tr.loc[tr["d_R_m"] < 0, "time_s"], tr.loc[tr["d_H_m"] < 0, "time_s"]
                answered += ep.outcome == "goal" and (human_past.empty or ego_past.min() < human_past.min())
                hardest.append(float(tr["human_accel_mps2"].min()))
                if human == "participant":
                    calibrated[sc.name].append(calibration(ep, sc, policy_for(sc)))
            answered_all[(sc.name, human)] = answered / args.runs
            print(f"{sc.name:22s} {human:11s} | {answered:6d} of {args.runs:3d} | {np.median(hardest):+.2f}")
    if any(calibrated.values()):
        print(f"\n{'scenario':22s} {'robot claimed':22s} |     n | P(decelerate / keep / accelerate): table | "
              f"participants | table log-loss | a_H predicted / realised, mean [m/s^2]")
    for name, parts in calibrated.items():
        if not parts:
            continue
        p, y, when, a_pred, a_real = (np.concatenate(x) for x in zip(*parts))
        for k, label in enumerate(("in the cell's memory", "before, not in memory", "not yet")):
            pick = when == k
            if pick.any():
                loss = -np.mean(np.log(np.maximum(p[pick][np.arange(pick.sum()), y[pick]], 1e-12)))
                share = np.bincount(y[pick], minlength=3) / pick.sum()
                print(f"{name:22s} {label:22s} | {pick.sum():5d} | {' / '.join(f'{v:.2f}' for v in p[pick].mean(0))}"
                      f"         | {' / '.join(f'{v:.2f}' for v in share)}  | {loss:.3f}          | "
                      f"{a_pred[pick].mean():+.2f} / {a_real[pick].mean():+.2f}")
    print(" ".join(f"{name}_{human}_answered={share:.2f}" for (name, human), share in answered_all.items()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
