"""A trace's other forms: ``export`` (SUMO FCD XML, a sumo-gui replay, Parquet, CSV) and ``plot`` (a PNG)."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..errors import InputError


def add_commands(sub: argparse._SubParsersAction) -> None:
    """Add ``export`` and ``plot`` to the command line's subcommands."""
    from ..views.export import FORMATS

    exp = sub.add_parser("export", help="convert a trace to SUMO FCD XML, a replay for sumo/sumo-gui, Parquet or CSV",
                         description=(
        "Convert a trace written by `sumo-ipl run --trace` to SUMO's FCD XML (what `sumo --fcd-output` "
        "writes; read by sumolib and SUMO's tools such as traceExporter.py), to a replay (--format replay, "
        "needs --network: X.replay.sumocfg with X.replay.fcd.xml and X.replay.vtypes.add.xml beside it; "
        "`sumo-gui -c X.replay.sumocfg` shows the episode, the cars moved by SUMO's fcd-replay device), "
        "or to Parquet or CSV with every column."))
    exp.add_argument("trace", help="trace file (.parquet or .csv)")
    exp.add_argument("--format", choices=tuple(FORMATS), default="fcd", help="output format (default: fcd)")
    exp.add_argument("-o", "--output", help="output file (default: next to the trace, .fcd.xml/.replay.sumocfg/.parquet/.csv)")
    exp.add_argument("--network", help="the trace's SUMO network (e.g. networks/lane_switch.net.xml): FCD then "
                                       "gets the route file's vehicle ids and vTypes and the lane position 'pos'")
    exp.set_defaults(func=cmd_export)

    plot = sub.add_parser("plot", help="draw one episode's trace as a PNG", description=(
        "Draw a trace: speeds, distances to the potential colliding point, TMTC with the 1 s near-miss "
        "line, and the planner's belief that the human is conservative (when the planner reports one)."))
    plot.add_argument("trace", help="trace file (.parquet or .csv)")
    plot.add_argument("-o", "--output", help="PNG file (default: the trace's name with .png)")
    plot.add_argument("--title", default="", help="figure title (default: file name, intention and outcome)")
    plot.set_defaults(func=cmd_plot)


def cmd_export(args: argparse.Namespace) -> int:
    """Write the trace in ``--format``; print where, and how many steps."""
    from ..cosim import trace_file
    from ..views import export
    from ..world import scenario

    out = Path(args.output) if args.output else export.default_output(args.trace, args.format)
    _check_output(out, args.format)
    sc = scenario.load(args.network) if args.network else None
    df = trace_file.load(args.trace)
    path = export.export(df, out, args.format, scenario=sc)
    print(f"{path} ({args.format}, {len(df)} steps)")
    return 0


def cmd_plot(args: argparse.Namespace) -> int:
    """Draw the trace to a PNG; print its path."""
    from ..cosim import trace_file
    from ..views import plot

    out = plot.check_png_path(args.output or Path(args.trace).with_suffix(".png"))
    df = trace_file.load(args.trace)
    plot.require_columns(df, plot.COLUMNS)
    title = args.title or f"{Path(args.trace).name}: {plot.describe(df)}"
    print(plot.write_png(df, out, title=title))
    return 0


def _check_output(out: Path, fmt: str) -> None:
    """The output path fits ``fmt`` (its suffix, its folder), checked before the trace is read."""
    from ..cosim import trace_file
    from ..views import export

    if fmt == "fcd":
        export.check_xml_path(out)
    elif fmt == "replay":
        export.replay_paths(out)
    else:
        if out.suffix.lower() != export.FORMATS[fmt]:
            raise InputError(f"output {str(out)!r} must end in {export.FORMATS[fmt]} for --format {fmt}")
        trace_file.check_path(out)
