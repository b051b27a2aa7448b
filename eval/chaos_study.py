"""A study under chaos: a worker SIGKILLed every few seconds, against the same study undisturbed.

Runs a study of ``--runs`` runs per scenario and setting (myopic, IPL-G at beta 0.5, heuristic-2 and
go against the participants: 3 x 2 x 4 x runs episodes, 1,440 by default) twice with ``sumo-ipl
eval --workers 2``: once undisturbed (the baseline), once with one of its workers killed every
``--interval`` seconds. Prints how many kills there were and how many landed on a running episode
(the study's "running it again" lines), then lost, duplicated and error episodes, and whether
summary.csv, summary.md and report.md are byte-identical to the baseline's.

    python eval/chaos_study.py [--runs 60] [--interval 10] [--workers 2] [--keep DIR]
"""

from __future__ import annotations

import argparse
import random
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import psutil

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from sumo_ipl.study import load_config  # noqa: E402
from sumo_ipl.study.execute import live_workers  # noqa: E402
from sumo_ipl.study.records import read_records  # noqa: E402
from sumo_ipl.study.tasks import main_tasks  # noqa: E402

STUDY = """
name = "chaos"
networks = "{networks}"
scenarios = ["intersection", "lane_merge", "lane_switch"]
planners = ["myopic", "ipl-g", "heuristic", "go"]
runs = {runs}
seed = 18
humans = ["participant"]
[heuristic]
k = [2]
[beta]
value = 0.5
"""
OUTPUTS = ("summary.csv", "summary.md", "report.md")


def _eval(study: Path, out: Path, workers: int) -> subprocess.Popen:
    cmd = [sys.executable, "-m", "sumo_ipl", "eval", str(study), "--out", str(out), "--workers", str(workers),
           "--no-progress"]
    return subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)



def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=60)
    ap.add_argument("--interval", type=float, default=10.0, help="seconds between kills (default: 10)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--keep", help="keep both study folders in this folder")
    args = ap.parse_args()

    tmp = Path(args.keep or tempfile.mkdtemp(prefix="chaos_study."))
    tmp.mkdir(parents=True, exist_ok=True)
    study = tmp / "chaos.toml"
    study.write_text(STUDY.format(networks=ROOT / "networks", runs=args.runs))
    cfg = load_config(study)
    expected = {t.key for t in main_tasks(cfg, {sc: cfg.beta for sc in cfg.scenarios})}
    print(f"study: {len(expected)} episodes, {args.workers} workers, {tmp}")

    t0 = time.perf_counter()
    base = _eval(study, tmp / "base", args.workers)
    _, err = base.communicate()
    if base.returncode != 0:
        print(err, file=sys.stderr)
        return 1
    base_s = time.perf_counter() - t0
    print(f"baseline: {base_s:.0f} s undisturbed")

    rng, kills = random.Random(0), 0
    t0 = time.perf_counter()
    proc = _eval(study, tmp / "chaos", args.workers)
    next_kill = time.perf_counter() + args.interval
    while proc.poll() is None:
        time.sleep(0.1)
        if time.perf_counter() < next_kill:
            continue
        next_kill += args.interval
        workers = live_workers(proc.pid)
        if workers:
            try:
                rng.choice(workers).kill()
                kills += 1
            except psutil.Error:
                pass
    _, err = proc.communicate()
    chaos_s = time.perf_counter() - t0
    if proc.returncode != 0:
        print(err, file=sys.stderr)
        return 1
    recs = read_records(tmp / "chaos")
    keys = [r["key"] for r in recs]
    lost = len(expected - set(keys))
    duplicated = len(keys) - len(set(keys))
    errors = sum(r["outcome"] == "error" for r in recs)
    retried = err.count("running it again")
    same = all((tmp / "chaos" / n).read_bytes() == (tmp / "base" / n).read_bytes() for n in OUTPUTS)
    print(f"chaos:    {chaos_s:.0f} s, {kills} workers killed (every {args.interval:g} s), "
          f"{retried} of the kills landed on a running episode (run again)")
    print(f"records:  {len(keys)} of {len(expected)}; lost {lost}, duplicated {duplicated}, errors {errors}")
    print(f"outputs:  {', '.join(OUTPUTS)} {'byte-identical to' if same else 'DIFFER from'} the baseline's")
    if not args.keep:
        shutil.rmtree(tmp, ignore_errors=True)
    print(f"episodes={len(expected)} kills={kills} rerun={retried} lost={lost} duplicated={duplicated} "
          f"errors={errors} identical={same}")
    return 0 if (lost, duplicated, errors, same) == (0, 0, 0, True) else 1


if __name__ == "__main__":
    sys.exit(main())
