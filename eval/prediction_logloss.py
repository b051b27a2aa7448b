"""Held-out log-loss of the learned human model against its references (docs/human_model.md, "Prediction").

    python eval/prediction_logloss.py [--data data] [--models models] [--out eval/prediction_logloss.csv]

Per scenario, intention and subset (all decisions on the approach; those right after a claim): the
participants' own distribution (floor), the policy table, the GP, the table with the intention unknown
(blind) and the class frequencies (marginal), in nats per decision. Prints the table, writes it as CSV
and ends with one key=value line.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import pandas as pd

from sumo_ipl.files import atomic_text
from sumo_ipl.demos.collect import SCENARIOS
from sumo_ipl.demos.prediction import log_loss
from sumo_ipl.demos.schema import read


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", default="data", help="folder of <scenario>.demos.parquet (default: data)")
    ap.add_argument("--models", default="models", help="models folder (default: models)")
    ap.add_argument("--out", default="eval/prediction_logloss.csv", help="CSV to write (default: %(default)s)")
    args = ap.parse_args()
    out = pd.concat([log_loss(read(Path(args.data) / f"{s}.demos.parquet")[0], args.models, s) for s in SCENARIOS],
                    ignore_index=True)
    print(out.round(3).to_string(index=False))
    atomic_text(Path(args.out), out.round(6).to_csv(index=False))
    alls = out[out.subset == "all"]
    print(f"table_mean={alls.table.mean():.3f} floor_mean={alls.floor.mean():.3f} gp_mean={alls.gp.mean():.3f} "
          f"blind_mean={alls.blind.mean():.3f} marginal_mean={alls.marginal.mean():.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
