"""The ``sumo-ipl`` command line. The only place that turns our exceptions into exit codes."""

from __future__ import annotations

import argparse
import math
import sys
from typing import Sequence

from .errors import SumoIplError

EXIT_USAGE = 2


class _Parser(argparse.ArgumentParser):
    """argparse, but a usage error is one line (and exit status 2), like every other bad input."""

    def error(self, message: str):  # noqa: D102
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message}; see --help\n")


def _fmt_s(x: float) -> str:
    return "never" if math.isnan(x) else "inf" if math.isinf(x) else f"{x:.2f} s"


def cmd_run(args: argparse.Namespace) -> int:
    from . import cosim, scenario, trace
    from .human import make_human
    from .planning import make_planner

    if args.trace:
        trace.check_path(args.trace)
    sc = scenario.load(args.network, args.routes, args.scenario)
    planner, human = make_planner(args.planner), make_human(args.human)
    ep = cosim.run_episode(sc, planner, human, setting=args.setting, intention=args.intention, seed=args.seed)
    m = ep.metrics
    print(f"{sc.name}: setting {ep.setting}, {ep.intention} human ({ep.human}), planner {args.planner}, seed {ep.seed}")
    print(f"  outcome    {ep.outcome}")
    print(f"  T(goal)    {_fmt_s(m.t_goal_s)}")
    print(f"  min TMTC   {_fmt_s(m.min_tmtc_s)}")
    print(f"  near-miss  {'yes' if m.near_miss else 'no'} (min TMTC < 1 s)")
    print(f"  collision  {'yes' if m.collision else 'no'}")
    if args.trace:
        path = trace.save(ep.trace, args.trace, timing=args.timing)
        print(f"  trace      {path} ({len(ep.trace)} rows, one per SUMO step)")
    return 0


def _seed(text: str) -> int:
    try:
        val = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"seed {text!r} is not an integer") from None
    if not 0 <= val < 2**31:
        raise argparse.ArgumentTypeError(f"seed {val} is out of range 0..2**31-1")
    return val


def build_parser() -> argparse.ArgumentParser:
    from .human import HUMANS
    from .planning import PLANNERS

    parser = _Parser(prog="sumo-ipl", description=(
        "SUMO co-simulation of intention-aware driving: an ego car planned by intention POMDP-lite "
        "with guided exploration (Chen, Hsu, Lee, WAFR 2018) meets a human driver whose intention "
        "(aggressive or conservative) it cannot see."))
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    run = sub.add_parser("run", help="run one episode and print its summary", description=(
        "Run one episode on NETWORK and print its outcome, T(goal), min TMTC, near-miss and collision. "
        "Routes and the scenario description default to ../routes/<name>.rou.xml and "
        "../routes/<name>.scenario.toml next to the network."))
    run.add_argument("network", help="SUMO network, e.g. networks/intersection.net.xml")
    run.add_argument("--routes", help="route file with the ego, the human and their vTypes (default: named like the network)")
    run.add_argument("--scenario", help="scenario description TOML (default: named like the network)")
    run.add_argument("--setting", choices=("safe", "unsafe"), default="safe",
                     help="initial-state ranges: 'safe' or 'unsafe' to explore (default: safe)")
    run.add_argument("--intention", choices=("aggressive", "conservative", "random"), default="random",
                     help="the human's intention (default: random, drawn from the seed)")
    run.add_argument("--planner", default="heuristic",
                     help=f"ego planner: {', '.join(sorted(PLANNERS))}, or heuristic-K (default: heuristic = heuristic-2)")
    run.add_argument("--human", default="sumo", help=f"human driver: {', '.join(sorted(HUMANS))} (default: sumo)")
    run.add_argument("--seed", type=_seed, default=0, help="seed of the initial state, intention, drivers and SUMO (default: 0)")
    run.add_argument("--trace", help="save the trace (one row per SUMO step) as .parquet or .csv")
    run.add_argument("--timing", action="store_true",
                     help="keep the planner's wall-clock time in the trace (then the file differs run to run)")
    run.set_defaults(func=cmd_run)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``sumo-ipl`` console script."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help (0) or a usage error (2): already printed
        return int(exc.code or 0)
    try:
        return args.func(args)
    except SumoIplError as exc:
        print(f"sumo-ipl: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("sumo-ipl: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
