"""A trace's other forms: ``export`` (SUMO FCD XML, a sumo-gui replay, Parquet, CSV) and ``plot`` (a PNG)."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..errors import InputError
from ..files import check_input


def add_commands(sub: argparse._SubParsersAction) -> None:
    """Add ``export`` and ``plot`` to the command line's subcommands."""
    from ..views.export import FORMATS

    exp = sub.add_parser("export", help="convert a trace to SUMO FCD XML, a replay for sumo/sumo-gui, Parquet or CSV",
                         description=(
        "Convert a trace written by `sumo-ipl run --trace` to SUMO's FCD XML (what `sumo --fcd-output` "
        "writes; read by sumolib and SUMO's tools such as traceExporter.py), to a replay (--format replay, "
        "X.replay.sumocfg with X.replay.fcd.xml and X.replay.vtypes.add.xml beside it; "
        "`sumo-gui -c X.replay.sumocfg` shows the episode, the cars moved by SUMO's fcd-replay device), "
        "or to Parquet or CSV with every column (and the trace's metadata). The scenario (network, route "
        "file, vehicle ids) comes from the trace's own metadata (docs/formats.md, 'Trace metadata'); "
        "--scenario and --network give it for a trace without, or replace it."))
    exp.add_argument("trace", help="trace file (.parquet or .csv)")
    exp.add_argument("--format", choices=tuple(FORMATS), default="fcd", help="output format (default: fcd)")
    exp.add_argument("-o", "--output", help="output file (default: next to the trace, .fcd.xml/.replay.sumocfg/.parquet/.csv)")
    exp.add_argument("--network", help="the trace's SUMO network (e.g. networks/lane_switch.net.xml), replacing the "
                                       "one the trace's metadata names: FCD then gets the route file's vehicle ids "
                                       "and vTypes and the lane position 'pos'")
    _add_scenario_option(exp)
    exp.set_defaults(func=cmd_export)

    plot = sub.add_parser("plot", help="draw one episode's trace as a PNG", description=(
        "Draw a trace: speeds, distances to the potential colliding point, TMTC with the 1 s near-miss "
        "line, and the planner's belief that the human is conservative (when the planner reports one)."))
    plot.add_argument("trace", help="trace file (.parquet or .csv)")
    plot.add_argument("-o", "--output", help="PNG file (default: the trace's name with .png)")
    plot.add_argument("--title", default="", help="figure title (default: file name, scenario, planner, human, "
                                                  "seed, intention and outcome, as the trace's metadata says)")
    _add_scenario_option(plot)
    plot.set_defaults(func=cmd_plot)


def _add_scenario_option(p: argparse.ArgumentParser) -> None:
    p.add_argument("--scenario", metavar="FILE", help="the trace's scenario file (NAME.scenario.toml), for a trace "
                   "whose metadata names none (written before traces described themselves) or to replace it")


def cmd_export(args: argparse.Namespace) -> int:
    """Write the trace in ``--format``; print where, and how many steps."""
    from ..cosim import trace_file
    from ..views import export

    out = Path(args.output) if args.output else export.default_output(args.trace, args.format)
    _check_output(out, args.format)
    meta = trace_file.read_metadata(args.trace)
    sc = trace_scenario(args.trace, meta, args.network, args.scenario) if args.format in ("fcd", "replay") else None
    df = trace_file.load(args.trace)
    path = export.export(df, out, args.format, scenario=sc, meta=meta)
    print(f"{path} ({args.format}, {len(df)} steps)")
    return 0


def cmd_plot(args: argparse.Namespace) -> int:
    """Draw the trace to a PNG; print its path."""
    from ..cosim import trace_file
    from ..views import plot

    out = plot.check_png_path(args.output or Path(args.trace).with_suffix(".png"))
    meta = trace_file.read_metadata(args.trace)
    sc = trace_scenario(args.trace, meta, None, args.scenario) if args.scenario else None
    df = trace_file.load(args.trace)
    trace_file.require_columns(df, plot.COLUMNS)
    title = args.title or f"{Path(args.trace).name}: {plot.describe(df, meta=meta, scenario=sc)}"
    print(plot.write_png(df, out, title=title))
    return 0


def trace_scenario(trace: str | Path, meta, network: str | None, scenario_file: str | None):
    """The scenario a trace ran on: ``--scenario`` where given; else the files the trace's metadata names
    (:meth:`TraceMeta.find`), ``--network`` replacing its network file where it is the same network; for
    another network, or a trace without metadata, ``--network``'s own scenario file
    (``../routes/<name>.scenario.toml``); else None."""
    from ..world import scenario

    found = {}
    if meta is not None:
        found = {k: meta.find(k, trace) for k in ("scenario_file", "network", "routes", "models")}
        if scenario_file is None and network is None and found["scenario_file"] is None:
            named = meta.scenario_file.path if meta.scenario_file else "(none)"
            raise InputError(f"the scenario file the trace's metadata names, {named!r}, is not found (neither beside "
                             f"the trace nor at that path); pass --scenario FILE (or --network NET)")
    if scenario_file is not None:
        return scenario.load(network, scenario_file=scenario_file)
    if network is not None:
        check_input(network, "network file")  # (a missing or unnamable --network in one line, before comparing)
        if found.get("scenario_file") is None or not _same_file(network, found.get("network")):
            # an old trace, or another network than the trace's: that network's own scenario file (named like
            # it), against which the trace's lanes and positions are then checked
            return scenario.load(network)
        return scenario.load(network, found["routes"], found["scenario_file"], models_dir=found["models"])
    if meta is None:
        return None
    net = found["network"] if found["network"] is not None else None
    return scenario.load(net, found["routes"], found["scenario_file"], models_dir=found["models"])


def _same_file(a: str | Path, b: str | Path | None) -> bool:
    try:
        return b is not None and Path(a).samefile(b)
    except OSError:
        return False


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
