"""``sumo-ipl eval``: run a study (many paired episodes) and write its records, table, figures and report."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from . import options


def add_commands(sub: argparse._SubParsersAction) -> None:
    """Add ``eval`` to the command line's subcommands."""
    from ..study.execute import DEFAULT_EPISODE_TIMEOUT_S

    p = sub.add_parser("eval", help="run a study (many paired episodes) and write its table, figures and report",
                       description=(
                           "Run the study described by STUDY (a TOML, e.g. eval/paper.toml): every planner on "
                           "the same initial states, intentions and human seeds, against every human listed. "
                           "One record per episode is appended to OUT/episodes.jsonl as it finishes, so an "
                           "interrupted study loses nothing; --resume completes it. Writes summary.csv/.md, "
                           "timings.csv, fig7_performance.png, fig8_lane_switch_trajectories.png and report.md "
                           "into OUT."))
    p.add_argument("study", help="study description (TOML), e.g. eval/paper.toml")
    p.add_argument("--runs", type=options.positive_int, help="runs per scenario and setting (overrides the file)")
    p.add_argument("--scenarios", type=options.names,
                   help="comma-separated scenario names or scenario files (overrides the file)")
    p.add_argument("--models", help="models folder of every scenario (overrides the file's 'models')")
    p.add_argument("--planners", type=options.names, help="comma-separated planners, e.g. myopic,heuristic,ipl,ipl-g")
    p.add_argument("--settings", type=options.names, help="comma-separated settings: safe,unsafe")
    p.add_argument("--humans", type=options.names,
                   help="comma-separated human drivers, e.g. table,sumo (overrides the file)")
    p.add_argument("--workers", type=options.workers, default=os.cpu_count() or 1,
                   help="worker processes, one SUMO each; at most one per episode (default: all cores)")
    p.add_argument("--episode-timeout", type=options.number(float, "time limit", 1, 86_400, "1..86400 s"),
                   default=DEFAULT_EPISODE_TIMEOUT_S, metavar="S",
                   help=f"wall-clock limit of one episode in a worker process, then it is recorded as an error "
                        f"(default: {DEFAULT_EPISODE_TIMEOUT_S:g})")
    p.add_argument("--scheduler", help="address of a Dask distributed scheduler (e.g. tcp://10.0.0.1:8786); "
                   "its workers must run one thread each")
    p.add_argument("--out", help="output folder (default: beside the study file, named after the study)")
    p.add_argument("--resume", action="store_true", help="complete an interrupted study in OUT")
    p.add_argument("--repair", action="store_true",
                   help="with --resume: move bad lines of OUT/episodes.jsonl to episodes.quarantine.jsonl and "
                        "run their episodes again")
    options.add_overwrite(p, "delete OUT's records and run the study again from nothing (e.g. the committed eval/paper)")
    p.add_argument("--keep-traces", action="store_true", help="also save every episode's trace in OUT/traces/")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_eval)


def cmd_eval(args: argparse.Namespace) -> int:
    """Run (or resume) the study, write its outputs under the folder's lock, print where they are."""
    from ..study.config import load_config
    from ..study.execute import check_dask_address
    from ..study.outputs import write_outputs
    from ..study.runner import run_study
    from ..world.scenario import is_scenario_file

    if args.scheduler is not None:  # (also "", which names no scheduler)
        check_dask_address(args.scheduler)
    # paths on the command line are relative to the working directory, those in the file to the file
    scenarios = args.scenarios and [str(Path(s).resolve()) if is_scenario_file(s) else s for s in args.scenarios]
    cfg = load_config(args.study, runs=args.runs, scenarios=scenarios, planners=args.planners,
                      settings=args.settings, humans=args.humans, keep_traces=args.keep_traces or None,
                      models=args.models and str(Path(args.models).resolve()))
    out = Path(args.out) if args.out else Path(args.study).resolve().parent / cfg.name
    paths: dict = {}
    records = run_study(cfg, out, workers=args.workers, scheduler=args.scheduler, resume=args.resume,
                        overwrite=args.overwrite, repair=args.repair, bar=not args.no_progress,
                        episode_timeout_s=args.episode_timeout,
                        notify=lambda msg: print(f"sumo-ipl: {msg}", file=sys.stderr),
                        finish=lambda recs: paths.update(write_outputs(recs, out)))  # under the folder's lock
    errors = sum(r.get("outcome") == "error" for r in records)
    print(f"{len(records)} episodes in {out} ({errors} errors)")
    for name, path in paths.items():
        print(f"  {name:<11} {path}")
    return 0
