"""Run cells of a committed study again with the code on the path, on the study's own runs, and compare.

    python eval/replay_study.py [--study eval/paper.toml] [--records eval/paper/episodes.jsonl.gz]
                                [--scenarios NAME ...] [--settings safe|unsafe ...] [--humans participant|table ...]
                                [--planners oracle-myopic ...] [--runs N]

What a planner or model change does to a study, without running the whole study again. For every chosen cell
(scenario, setting, human, planner), each committed main-phase record is run again as the study ran it: the
same task (seed, intentions, parameters, models folder and warm-up from the study file), through the study's
own ``sumo_ipl.study.episode.run_task``. Printed per cell: the runs, how many came out identical to their
record (outcome, T(goal) and min TMTC, to the bit), the mean time cost before and after (a failure counted as
the time limit, as the adequacy gate counts it), the share of the cell's stake the planner realises,
(cost(yield) - cost) / (cost(yield) - cost(oracle-rule)) over the same runs' committed yield and oracle-rule
records, and the near-misses and collisions before and after. Ends with one key=value line.

To measure a change against the committed study, run it from a copy of the code holding the change (for
example a git worktree put first on PYTHONPATH): the records stay as committed, nothing is written.
A cell of 100 runs takes seconds (one human) to a minute (five); one core: pin it with ``taskset -c 0``.
"""

from __future__ import annotations

import argparse
import gzip
import json
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np
from pydantic import ValidationError

from sumo_ipl.errors import SumoIplError
from sumo_ipl.parsing import describe
from sumo_ipl.study.config import load_config
from sumo_ipl.study.episode import run_task
from sumo_ipl.study.records import EpisodeRecord
from sumo_ipl.study.tasks import Task, _task
from sumo_ipl.study.value import episode_cost_s, oracle_share

ROOT = Path(__file__).resolve().parent.parent
RULES = ("yield", "oracle-rule")  # the stake's two ends


def fail(message: str):
    """Bad input: one line on stderr, exit status 2 (as the CLI's)."""
    print(f"error: {message}", file=sys.stderr)
    raise SystemExit(2)


def read(path: Path) -> list[dict]:
    """The records of a study's episodes file (``.jsonl`` or ``.jsonl.gz``), each validated as the study
    validates its own (``EpisodeRecord``); the main phase's, errors left out."""
    opener = gzip.open if path.suffix == ".gz" else open
    rows = []
    try:
        with opener(path, "rt", encoding="utf-8") as fh:
            for n, line in enumerate(fh, 1):
                if line.strip():
                    rows.append(EpisodeRecord.model_validate(json.loads(line)).model_dump())
    except ValidationError as exc:
        fail(f"{str(path)!r} line {n} is not an episode record ({describe(exc)}); give a study's episodes file")
    except (OSError, EOFError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        why = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
        fail(f"cannot read the study records {str(path)!r} ({why}); give --records FILE, a study's "
             "episodes.jsonl[.gz]")
    return [r for r in rows if r["phase"] == "main" and r["outcome"] != "error"]


def task_of(rec: dict, cfg) -> Task:
    """The study's own task of one record (``sumo_ipl.study.tasks``; a main-phase record's label is its registered
    planner's name); refused unless the study file gives it the record's seed and intention."""
    task = _task(cfg, None, "main", rec["scenario"], rec["setting"], rec["human"], rec["planner"], rec["planner"],
                 tuple(rec["params"].items()), rec["run"])
    if (task.seed, task.intention) != (rec["seed"], rec["intention"]):
        fail(f"record {rec['key']!r} was not made by the study file given (its seed or intention differs); give "
             "the study file the records came from (--study)")
    return task


def cost(recs: list[dict]) -> np.ndarray:
    """The gate's cost of each record's episode [s] (``episode_cost_s``)."""
    t_goal = [np.nan if r["t_goal_s"] is None else r["t_goal_s"] for r in recs]
    return episode_cost_s([r["outcome"] for r in recs], t_goal, [r["time_limit_s"] for r in recs]).astype(float)


def same(a: dict, b: dict) -> bool:
    """Did the episode come out as its record says, to the bit? (A NaN, e.g. the T(goal) of a run that never
    reached its goal, is the same as a NaN.)"""
    def bits(x):
        return "nan" if isinstance(x, float) and np.isnan(x) else x

    return (all(bits(a.get(k)) == bits(b.get(k)) for k in ("outcome", "t_goal_s", "min_tmtc_s"))
            and list(a.get("other_intentions") or []) == list(b.get("other_intentions") or []))


def share(yield_cost: np.ndarray, rule_cost: np.ndarray, cost: np.ndarray) -> float:
    """The share of the stake a planner of these costs realises: the gate's formula (``oracle_share``), with the
    planner in oracle-myopic's place."""
    means = {"yield": yield_cost.mean(), "oracle-rule": rule_cost.mean(), "oracle-myopic": cost.mean()}
    return float(oracle_share(means))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--study", type=Path, default=ROOT / "eval" / "paper.toml", help="the study file (its scenarios' "
                    "files, models folder and warm-up; default: eval/paper.toml)")
    ap.add_argument("--records", type=Path, default=None, help="the study's episodes.jsonl[.gz] (default: "
                    "eval/paper/episodes.jsonl.gz beside the default study file)")
    ap.add_argument("--scenarios", nargs="+", help="scenario names as the records give them (default: every one)")
    ap.add_argument("--settings", nargs="+", choices=("safe", "unsafe"), help="default: both")
    ap.add_argument("--humans", nargs="+", help="default: every human of the records")
    ap.add_argument("--planners", nargs="+", default=["oracle-myopic"], help="planners as the records name them "
                    "(e.g. ipl-g, heuristic-2; default: oracle-myopic)")
    ap.add_argument("--runs", type=int, default=None, help="only the first N runs of each cell (default: all)")
    args = ap.parse_args(argv)
    if args.runs is not None and args.runs < 1:
        ap.error(f"--runs {args.runs}: give at least 1")
    records_path = args.records or args.study.parent / args.study.stem / "episodes.jsonl.gz"
    try:
        cfg = load_config(args.study)
    except SumoIplError as exc:
        fail(str(exc))
    recs = read(records_path)
    cells: dict[tuple, dict[int, dict]] = defaultdict(dict)
    for r in recs:
        cells[(r["scenario"], r["setting"], r["human"], r["planner"])][int(r["run"])] = r
    chosen = sorted(k for k in cells if k[3] in args.planners
                    and (args.scenarios is None or k[0] in args.scenarios)
                    and (args.settings is None or k[1] in args.settings)
                    and (args.humans is None or k[2] in args.humans))
    if not chosen:
        fail(f"no committed records in {str(records_path)!r} match those cells; the records hold scenarios "
             f"{sorted({k[0] for k in cells})}, planners {sorted({k[3] for k in cells})}")
    unknown = [k[0] for k in chosen if k[0] not in cfg.scenarios]
    if unknown:
        fail(f"the study file {str(args.study)!r} has no scenario {unknown[0]!r}; give the study file the records "
             "came from (--study)")
    picked = {key: [cells[key][r] for r in sorted(cells[key])[:args.runs]] for key in chosen}
    tasks = {key: [task_of(rec, cfg) for rec in rs] for key, rs in picked.items()}  # all checked first
    width = max(len("/".join(k)) for k in chosen)
    print(f"{'cell':{width}s} {'runs':>4s} {'same':>4s} | cost [s] before -> after | share of the stake | "
          f"near-misses | collisions")
    totals = defaultdict(int)
    for key in chosen:
        scn, setting, human, planner = key
        old = picked[key]
        runs = [int(r["run"]) for r in old]
        new = [run_task(task)[0] for task in tasks[key]]
        errors = [n for n in new if n["outcome"] == "error"]
        if errors:
            print(f"error: run {errors[0]['run']} of {'/'.join(key)} failed: {errors[0]['error']}", file=sys.stderr)
            return 3
        cost_old, cost_new = (cost(rs) for rs in (old, new))
        rules = [[cells.get((scn, setting, human, p), {}).get(r) for r in runs] for p in RULES]
        shares = ""
        if all(x is not None for rs in rules for x in rs):
            y, o = (cost(rs) for rs in rules)
            before, after = share(y, o, cost_old), share(y, o, cost_new)
            shares = "no stake" if np.isnan(before) else f"{before * 100:5.0f}% -> {after * 100:4.0f}%"
        n_same = sum(same(a, b) for a, b in zip(old, new))
        nm = [sum(bool(r["near_miss"]) for r in rs) for rs in (old, new)]
        col = [sum(bool(r["collision"]) for r in rs) for rs in (old, new)]
        print(f"{'/'.join(key):{width}s} {len(runs):4d} {n_same:4d} | {cost_old.mean():6.2f} -> {cost_new.mean():6.2f}"
              f"          | {shares:18s} | {nm[0]:4d} -> {nm[1]:3d} | {col[0]:3d} -> {col[1]:3d}", flush=True)
        totals["runs"] += len(runs)
        totals["same"] += n_same
        totals["near_misses_before"] += nm[0]
        totals["near_misses_after"] += nm[1]
        totals["collisions_before"] += col[0]
        totals["collisions_after"] += col[1]
    print(" ".join(f"{k}={v}" for k, v in totals.items()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
