"""The command line's seeing-and-exporting part: ``run --rerun/--rerun-spawn/--gui``, ``export`` and ``plot``.

:mod:`sumo_ipl.cli` calls :func:`add_run_options` and :func:`add_commands` while building its
parser, :func:`prepare_run` before the episode (every output path and the display are checked
before SUMO starts) and :func:`after_run` once it is done.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..errors import InputError

if TYPE_CHECKING:
    from ..cosim.episode import Episode
    from ..world.scenario import Scenario


def add_run_options(run: argparse.ArgumentParser) -> None:
    """``sumo-ipl run`` options: a rerun recording, the rerun viewer, sumo-gui."""
    run.add_argument("--rerun", metavar="OUT.rrd", help="write a rerun recording of the episode (open it with `rerun OUT.rrd`)")
    run.add_argument("--rerun-spawn", action="store_true", help="open the rerun viewer on the episode (needs a display)")
    run.add_argument("--gui", action="store_true",
                     help="run the episode in sumo-gui (needs a display; human coloured by the belief "
                          "red = aggressive .. green = conservative, grey = no belief; ego by its action)")
    run.add_argument("--gui-delay", type=_delay, default=None, metavar="MS",
                     help="with --gui: pause per SUMO step [ms] (default: 100, about real time)")


def prepare_run(args: argparse.Namespace, scenario: Scenario) -> dict[str, Any]:
    """Check outputs and display before any simulation; return extra keyword arguments for
    :func:`sumo_ipl.cosim.episode.run_episode` (the sumo-gui simulation and its colouring hook)."""
    from ..views import rerun_recording as viz

    if args.rerun:
        viz.check_rrd_path(args.rerun)
    if args.rerun_spawn and not viz.has_display():
        raise InputError("the rerun viewer needs a display and none is set (no DISPLAY); drop --rerun-spawn "
                         "and open the --rerun OUT.rrd file where there is one (`rerun OUT.rrd`)")
    if args.gui_delay is not None and not args.gui:
        raise InputError("--gui-delay only applies with --gui")
    if not args.gui:
        return {}
    from ..views import gui
    from ..world.sumo import Sumo

    gui.check_display()
    delay = gui.DEFAULT_DELAY_MS if args.gui_delay is None else args.gui_delay
    return {"sim": Sumo(gui=True), "on_decision": gui.colour_cars(scenario), "sumo_args": gui.sumo_gui_args(delay)}


def after_run(args: argparse.Namespace, episode: Episode, scenario: Scenario, hooks: dict[str, Any]) -> None:
    """Close sumo-gui, write the rerun recording and open the viewer, as asked."""
    if "sim" in hooks:
        hooks["sim"].close()
    if not (args.rerun or args.rerun_spawn):
        return
    from ..views import rerun_recording as viz

    if args.rerun:
        path = viz.write_rrd(episode.trace, scenario, args.rerun)
        print(f"  rerun      {path} (open with `rerun {path}`)")
    if args.rerun_spawn:
        viz.spawn_viewer(episode.trace, scenario)


def add_commands(sub: argparse._SubParsersAction) -> None:
    """The ``export`` and ``plot`` subcommands."""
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
    from ..views import export
    from ..world import scenario
    from ..cosim import trace_file

    out = Path(args.output) if args.output else export.default_output(args.trace, args.format)
    _check_output(out, args.format)
    sc = scenario.load(args.network) if args.network else None
    df = trace_file.load(args.trace)
    path = export.export(df, out, args.format, scenario=sc)
    print(f"{path} ({args.format}, {len(df)} steps)")
    return 0


def cmd_plot(args: argparse.Namespace) -> int:
    from ..views import plot
    from ..cosim import trace_file

    out = plot.check_png_path(args.output or Path(args.trace).with_suffix(".png"))
    df = trace_file.load(args.trace)
    plot.require_columns(df, plot.COLUMNS)
    title = args.title or f"{Path(args.trace).name}: {plot.describe(df)}"
    print(plot.write_png(df, out, title=title))
    return 0


def _check_output(out: Path, fmt: str) -> None:
    from ..views import export
    from ..cosim import trace_file

    if fmt == "fcd":
        export.check_xml_path(out)
    elif fmt == "replay":
        export.replay_paths(out)
    else:
        if out.suffix.lower() != export.FORMATS[fmt]:
            raise InputError(f"output {str(out)!r} must end in {export.FORMATS[fmt]} for --format {fmt}")
        trace_file.check_path(out)


def _delay(text: str) -> int:
    try:
        val = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"delay {text!r} is not a whole number of milliseconds") from None
    if not 0 <= val <= 10_000:
        raise argparse.ArgumentTypeError(f"delay {val} ms is out of range 0..10000")
    return val

