"""Benchmark: the full paper study (eval/paper.toml) on this machine, from nothing.

    python eval/bench_study.py [--workers N] [--study eval/paper.toml]

Runs the whole study (beta sweep, every heuristic k, the reported planners and the oracle control x
both humans x 3 scenarios x 2 settings x 200 runs) into a temporary folder and reports the wall time
and episodes per second, for the reported episodes and for everything run. The last line holds the
figures as key=value.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

from sumo_ipl.study import load_config, run_study

ROOT = Path(__file__).resolve().parent.parent


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--study", default=str(ROOT / "eval" / "paper.toml"))
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--runs", type=int, help="override runs (for a quick check)")
    args = ap.parse_args()
    cfg = load_config(args.study, runs=args.runs)
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        recs = run_study(cfg, Path(tmp) / "out", workers=args.workers, bar=True)
        wall = time.perf_counter() - t0
    main_recs = [r for r in recs if r["phase"] == "main"]
    reported = [r for r in main_recs if not r["planner"].startswith("heuristic-")]
    n_heur_one_k = sum(r["planner"] == f"heuristic-{cfg.heuristic_k[0]}" for r in main_recs)
    n_reported = len(reported) + n_heur_one_k
    errors = sum(r["outcome"] == "error" for r in recs)
    print(f"{len(recs)} episodes run ({n_reported} reported, {len(recs) - len(main_recs)} in the beta sweep, "
          f"{len(main_recs) - n_reported} for the other heuristic k), {errors} errors, {args.workers} workers")
    print(f"episodes={len(recs)} reported_episodes={n_reported} wall_s={wall:.1f} "
          f"episodes_per_s={len(recs) / wall:.1f} workers={args.workers} errors={errors}")


if __name__ == "__main__":
    main()
