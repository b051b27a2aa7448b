"""Does a demonstrated human go on with the class it took, or return to "keep"? What the search holds below its
human levels.

The search branches on the human's class in its first levels only (``SearchConfig.human_levels``); below them
every human state moves by one class (docs/benchmarks.md, "Five levels, the human branching in three"). Which
class predicts the demonstrations better, 1, 2 and 3 decisions later: the class the human took last, or keep?
Over the rows of each interaction on the approach whose a_H is the human's own (not held back by a car ahead),
the share in which the class j decisions later equals the class now ("held"), and the share in which it is
keep; also over the rows whose class now is not keep (a human that brakes or speeds up). A few seconds, no
SUMO::

    python eval/class_persistence.py [--data data] [--models models]
"""

from __future__ import annotations

import sys
from pathlib import Path

import pandas as pd

from sumo_ipl.demos import schema
from sumo_ipl.intention.tables import is_past

sys.path.insert(0, str(Path(__file__).resolve().parent))
from class_magnitude import tasks  # noqa: E402  (the five tasks' demonstrations and tables, --data and --models)

LAGS = (1, 2, 3)
KEEP = 1  # the class index of keep (decelerate, keep, accelerate)


def persistence(df: pd.DataFrame, bins) -> dict:
    """The shares of the module docstring for one scenario's demonstrations (validated by ``schema.read``)."""
    df = df.sort_values(schema.interaction_keys(df) + ["decision"])
    cls = pd.Series(bins.accel_bin(df["a_H_mps2"].to_numpy(float)), index=df.index).where(schema.answers(df))
    now = cls.where(~is_past(df["d_H_m"].to_numpy(float), df["d_R_m"].to_numpy(float)))
    by = cls.groupby([df[c] for c in schema.interaction_keys(df)])
    out = {}
    for j in LAGS:
        later = by.shift(-j)
        ok = now.notna() & later.notna()
        moving = ok & (now != KEEP)
        out |= {f"held +{j}": float((later[ok] == now[ok]).mean()), f"keep +{j}": float((later[ok] == KEEP).mean()),
                f"held +{j}, not keep now": float((later[moving] == now[moving]).mean()),
                f"keep +{j}, not keep now": float((later[moving] == KEEP).mean())}
    return {"rows": int(now.notna().sum())} | out


def main(argv=None) -> int:
    rows = [{"scenario": sc} | persistence(df, table.bins) for sc, df, table in tasks(argv, __doc__.splitlines()[0])]
    frame = pd.DataFrame(rows)
    with pd.option_context("display.width", 250, "display.max_columns", 20):
        print(frame.round(2).to_string(index=False))
    mean = frame.mean(numeric_only=True)
    print(" ".join(f"{k.replace(' ', '_').replace(',', '').replace('+', 'plus')}={mean[k]:.2f}"
                   for k in frame.columns if k.startswith(("held +", "keep +")) and "not keep" not in k))
    return 0


if __name__ == "__main__":
    sys.exit(main())
