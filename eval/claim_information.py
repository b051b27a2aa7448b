"""When do the participants show their intention? Measured on demonstrations, not on a model.

For each demonstration file: the KL divergence [nats per decision] between the conservative and the
aggressive participants' action classes (a_H in the policy table's three bins), on the approach (both cars
more than 5 m from the point, as check (b)), in three kinds of decision:

- **right after a claim**: the robot's last action was a claim (its realised acceleration over the period
  in the "accelerate" bin, or a lane switch begun);
- **waiting 1.5-2 s after a claim**: no claim in the last two decisions (the policy table's history,
  k = 2), a claim in the two before -- an answer here is one the table credits to waiting;
- **waiting, no claim for 2 s**.

Check (b) (docs/human_model.md) compares the table's cells by the robot's last action only, so it
counts the second kind as "after waiting" although what shows there is the answer to a claim (or the
lasting effect of one); the third kind says what waiting alone reveals. docs/human_model.md, "The
population beside published driver data", compares the shipped population with one whose reaction times
are Johansson & Rumar's (a scenario's ``[participants]`` section).

With ``--by-role`` the decisions of a stream are split by the human's place in it: the **head** (of the
humans of its run not yet past their point, the nearest to it: the one a claim reaches first) and the
**followers** (another human between it and the point). The streams' humans share one lane and one point;
in a single-human task every decision is the head's.

    .venv/bin/python eval/claim_information.py [--by-role] [DEMOS.parquet ...]   # default: data/*.demos.parquet

A few seconds; no SUMO. Prints one line per file (per file and role with ``--by-role``).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import pandas as pd

from sumo_ipl.demos import schema
from sumo_ipl.demos.premises import kl
from sumo_ipl.intention.bins import Bins

ROOT = Path(__file__).resolve().parent.parent
APPROACH_M = 5.0


def roles(d: pd.DataFrame) -> tuple[np.ndarray, np.ndarray]:
    """Per row, (is its human the head of its run's stream at that moment, is it a follower) (module
    docstring); a human past its point is neither. The moment is the row's time ``t_s`` in its run."""
    run = [c for c in schema.interaction_keys(d) if c != "human"]
    coming = d["d_H_m"] >= 0
    nearest = d["d_H_m"].where(coming).groupby([d[c] for c in run] + [d["t_s"]]).transform("min")
    head = coming & (d["d_H_m"] <= nearest)
    return head.to_numpy(), (coming & ~head).to_numpy()


def kinds(d: pd.DataFrame, bins: Bins = Bins(), rows=None) -> dict[str, tuple[float, int]]:
    """(KL, rows) of each kind of decision of the module docstring, of the rows ``rows`` (bool per row of
    ``d``; None: all)."""
    d = d.assign(_rows=True if rows is None else rows)
    keys = schema.interaction_keys(d)
    d = d.sort_values([*keys, "decision"]).copy()
    claim = (d["a_R_mps2"] > bins.accel_mps2[-1]) | d["action_R"].str.startswith("switch")
    shifted = {j: claim.groupby([d[c] for c in keys]).shift(j) for j in (1, 2, 3, 4)}  # j decisions back
    back = {j: s.fillna(False).astype(bool) for j, s in shifted.items()}  # (none before the first decision)
    d["h"] = np.digitize(d["a_H_mps2"], [bins.accel_mps2[0], bins.accel_mps2[-1]])
    # (the human's own answers: a row its leader held back is not one)
    near = (d["d_R_m"] > APPROACH_M) & (d["d_H_m"] > APPROACH_M) & schema.answers(d) & d["_rows"]
    recent, earlier = back[1] | back[2], back[3] | back[4]
    masks = {"right after a claim": back[1],
             "waiting 1.5-2 s after a claim": ~recent & earlier,
             "waiting, no claim for 2 s": ~recent & ~earlier & shifted[4].notna()}
    out = {}
    for name, m in masks.items():
        s = d[near & m]
        freq = [np.bincount(s.loc[s["intention"] == i, "h"], minlength=3) / max((s["intention"] == i).sum(), 1)
                for i in ("conservative", "aggressive")]
        out[name] = (float(kl(*freq)), len(s))  # KL(conservative || aggressive), as check (b)
    return out


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("demos", nargs="*", type=Path, help="demonstration files (default: data/*.demos.parquet)")
    ap.add_argument("--by-role", action="store_true", help="split a stream's decisions: head and followers")
    args = ap.parse_args(argv)
    files = args.demos or sorted((ROOT / "data").glob("*.demos.parquet"))
    missing = [str(f) for f in files if not f.is_file()]
    if missing:
        print(f"claim_information: {', '.join(missing)} not found; give .demos.parquet files "
              "(`sumo-ipl collect` writes them)", file=sys.stderr)
        return 2
    for f in files:
        d = pd.read_parquet(f)
        split = [("", None)]
        if args.by_role:
            head, follower = roles(d)
            split = [("head", head)] + ([("followers", follower)] if follower.any() else [])  # (none alone)
        for role, rows in split:
            res = kinds(d, rows=rows)
            label = f"{f.name:34s} " + (f"{role:10s}" if role else "")
            print(label + "; ".join(f"{k}: {kl:.3f} nats ({n} rows)" for k, (kl, n) in res.items()))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
