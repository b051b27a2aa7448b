"""``sumo-ipl run``: one episode and its summary, with what it may also write or show.

The parsed command line becomes a :class:`RunOptions` once (its view options a
:class:`ViewOptions`: ``--rerun``, ``--rerun-spawn``, ``--gui``, ``--gui-delay``); every output path
and the display are checked before SUMO starts; the episode runs in a :class:`Simulation` (SUMO or
sumo-gui, its extra options, the per-decision hook that colours the cars in sumo-gui).
"""

from __future__ import annotations

import argparse
import math
import shlex
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Callable

from ..errors import InputError, SimulationError
from . import options

if TYPE_CHECKING:
    from ..cosim.episode import Episode
    from ..world.scenario import Scenario, SumoConfig
    from ..world.sumo import Sumo


@dataclass(frozen=True)
class ViewOptions:
    """What ``run`` shows or records besides its summary and trace."""

    rerun: str | None = None  # write a rerun recording to this .rrd
    rerun_spawn: bool = False  # open the rerun viewer on the episode
    gui: bool = False  # run the episode in sumo-gui
    gui_delay_ms: int | None = None  # sumo-gui's pause per step (None: its default)


@dataclass(frozen=True)
class RunOptions:
    """The ``run`` command line, typed (see :func:`add_commands` for each option's meaning)."""

    network: str
    routes: str | None = None
    scenario: str | None = None
    models: str | None = None
    humans: str | None = None
    setting: str = "safe"
    intention: str | tuple[str, ...] = "random"
    planner: str = "ipl-g"
    beta: float | None = None
    human: str = "table"
    seed: int = 0
    trace: str | None = None
    timing: bool = False
    sumo_args: str | None = None  # as given: split (and refused) where run checks it
    ssm: bool = False
    begin: float | None = None  # warm-up [s]: the route file's other demand runs this long first (None: 0)
    load_state: str | None = None  # a state saved by SUMO's --save-state.times to start from
    views: ViewOptions = ViewOptions()

    @classmethod
    def from_args(cls, args: argparse.Namespace) -> RunOptions:
        """The options of a parsed ``run`` command line."""
        views = ViewOptions(rerun=args.rerun, rerun_spawn=args.rerun_spawn, gui=args.gui, gui_delay_ms=args.gui_delay)
        fields = {f for f in cls.__dataclass_fields__ if f != "views"}
        return cls(**{f: getattr(args, f) for f in fields}, views=views)


@dataclass(frozen=True)
class Simulation:
    """The SUMO an episode runs in: libsumo or sumo-gui, the options it starts with, a hook per decision."""

    sumo: Sumo
    sumo_args: tuple[str, ...] = ()
    on_decision: Callable[..., None] | None = None  # called after every decision


def add_commands(sub: argparse._SubParsersAction) -> None:
    """Add ``run`` to the command line's subcommands."""
    run = sub.add_parser("run", help="run one episode and print its summary", description=(
        "Run one episode on NETWORK and print its outcome, T(goal), min TMTC, near-miss and collision. "
        "Routes and the scenario description default to ../routes/<name>.rou.xml and "
        "../routes/<name>.scenario.toml next to the network."))
    _add_scenario_options(run)
    _add_episode_options(run)
    _add_output_options(run)
    _add_view_options(run)
    _add_traffic_options(run)
    run.set_defaults(func=cmd_run)


def _add_scenario_options(run: argparse.ArgumentParser) -> None:
    run.add_argument("network", help="SUMO network, e.g. networks/intersection.net.xml, or a scenario file "
                     "(NAME.scenario.toml, e.g. from `sumo-ipl scenario`; its network is the file's `network`)")
    run.add_argument("--models", help="models folder of the learned human and the planner's tables "
                     "(default: models/ beside the scenario file's folder, e.g. models/ for routes/)")
    run.add_argument("--routes", help="route file with the ego, the human and their vTypes (default: named like the network)")
    run.add_argument("--humans", metavar="ID,ID|auto",
                     help="further humans, each with its own belief (replaces the scenario file's [[other_humans]]): "
                          "vehicle ids of the route file, or 'auto' for every vehicle whose path crosses the ego's; "
                          "they start from the first human's d_H and v_H ranges (refused where they could overlap on its lane)")
    run.add_argument("--scenario", help="scenario description TOML (default: named like the network)")


def _add_episode_options(run: argparse.ArgumentParser) -> None:
    from ..humans import HUMANS
    from ..planners import PLANNERS

    run.add_argument("--setting", choices=("safe", "unsafe"), default="safe",
                     help="initial-state ranges: 'safe' or 'unsafe' to explore (default: safe)")
    run.add_argument("--intention", type=options.intentions, default="random", metavar="INTENTION[,INTENTION...]",
                     help="the humans' intention: aggressive, conservative or random (drawn from the seed) for "
                          "every human, or one per human in the scenario's order, e.g. aggressive,conservative "
                          "(default: random)")
    run.add_argument("--planner", default="ipl-g",
                     help=f"ego planner: {', '.join(sorted(PLANNERS))}, or heuristic-K (default: ipl-g)")
    run.add_argument("--beta", type=options.beta,
                     help="exploration weight of ipl-g / ipl (default: 1.0; the paper study's sweep chose 0.5)")
    run.add_argument("--human", default="table", help=f"human driver: {HUMANS.choices()} (default: table, "
                     "the learned policy table in models/; table-R: the same with its class draws' AR(1) "
                     "correlation R/100 per decision instead of the one training fitted)")
    options.add_seed(run, "seed of the initial state, intention, drivers and SUMO")


def _add_output_options(run: argparse.ArgumentParser) -> None:
    run.add_argument("--trace", help="save the trace (one row per SUMO step) as .parquet or .csv")
    run.add_argument("--timing", action="store_true",
                     help="keep the planner's wall-clock time in the trace (then the file differs run to run)")
    run.add_argument("--sumo-args", metavar="OPTIONS", dest="sumo_args",
                     help='more options for SUMO, one quoted string, e.g. "--fcd-output fcd.xml --device.ssm.explicit ego" '
                          "(appended to sumo-ipl's own; an option SUMO does not know ends with one line)")
    run.add_argument("--ssm", action="store_true",
                     help="also record SUMO's own TTC (its SSM device) as the trace column ssm_ttc_s and print its "
                          "minimum (off by default: it costs a SUMO restart per episode)")


def _add_traffic_options(run: argparse.ArgumentParser) -> None:
    """The warm-up: the route file's other demand runs first (docs/episodes.md, "Traffic around the ego")."""
    run.add_argument("--begin", type=options.warmup, default=None, metavar="S",
                     help="warm-up [s]: run the route file's other vehicles and flows from 0 to S first, then insert "
                          "the ego and the humans into that live traffic at their sampled states (default: 0; "
                          "a .sumocfg's <begin> is taken the same way)")
    run.add_argument("--load-state", metavar="FILE", dest="load_state",
                     help="start from a state saved by SUMO (`sumo ... --save-state.times T --save-state.files FILE`), "
                          "then warm up (--begin) and insert the cars into its traffic")


def _add_view_options(run: argparse.ArgumentParser) -> None:
    """A rerun recording, the rerun viewer, sumo-gui."""
    run.add_argument("--rerun", metavar="OUT.rrd", help="write a rerun recording of the episode (open it with `rerun OUT.rrd`)")
    run.add_argument("--rerun-spawn", action="store_true", help="open the rerun viewer on the episode (needs a display)")
    run.add_argument("--gui", action="store_true",
                     help="run the episode in sumo-gui (needs a display; human coloured by the belief "
                          "red = aggressive .. green = conservative, grey = no belief; ego by its action)")
    run.add_argument("--gui-delay", type=_delay, default=None, metavar="MS",
                     help="with --gui: pause per SUMO step [ms] (default: 100, about real time)")


def cmd_run(args: argparse.Namespace) -> int:
    return run_and_report(RunOptions.from_args(args))


def run_and_report(opts: RunOptions) -> int:
    """Run one episode as ``opts`` say and print its summary; every input is checked before SUMO starts."""
    from .. import cosim
    from ..cosim import trace_file
    from ..humans import make_human
    from ..planners import make_planner

    if opts.trace:
        trace_file.check_path(opts.trace)
    sc, extra, warmup_s = _traffic(opts, *_load_scenario_and_config(opts))
    planner = make_planner(opts.planner, **({} if opts.beta is None else {"beta": opts.beta}))
    human = make_human(opts.human)
    simulation = _with_sumo_args(_simulation(opts.views, sc), extra, sc, opts.ssm)
    ep = cosim.run_episode(sc, planner, human, setting=opts.setting, intention=opts.intention, seed=opts.seed,
                           ssm=opts.ssm, sim=simulation.sumo, sumo_args=simulation.sumo_args,
                           on_decision=simulation.on_decision, warmup_s=warmup_s)
    if not opts.views.gui:
        simulation.sumo.close()  # SUMO completes its own output files (e.g. --sumo-args "--fcd-output FILE") on close
    _print_summary(opts, ep, sc)
    if opts.trace:
        meta = trace_file.describe_episode(sc, ep, opts.planner, {} if opts.beta is None else {"beta": opts.beta},
                                           warmup_s)
        path = trace_file.save(ep.trace, opts.trace, timing=opts.timing, meta=meta)
        print(f"  trace      {path} ({len(ep.trace)} rows, one per SUMO step)")
    if opts.views.gui:
        simulation.sumo.close()  # (sumo-gui's window stays open until the summary is out)
    _show(opts.views, ep, sc)
    return 0


def _load_scenario_and_config(opts: RunOptions) -> tuple[Scenario, SumoConfig | None]:
    """NETWORK's scenario, or a ``.sumocfg``'s (its network and route file, the scenario description beside
    it or --scenario) with the configuration read."""
    from ..world import scenario

    if not scenario.is_sumocfg(opts.network):
        return _load_scenario(opts), None
    cfg = scenario.read_sumocfg(opts.network)
    if opts.routes:
        raise InputError(f"{opts.network} names its route files itself; leave --routes out (or edit <route-files>)")
    scenario_file = Path(opts.scenario) if opts.scenario else scenario.sumocfg_scenario(cfg)
    routes = cfg.routes[0] if len(cfg.routes) == 1 else scenario.scenario_routes(scenario_file)
    if routes not in cfg.routes:
        raise InputError(f"{opts.network}'s route files ({', '.join(p.name for p in cfg.routes)}) do not include "
                         f"{routes.name}, the one of scenario {scenario_file}; add it to <route-files>")
    sc = scenario.load(cfg.network, routes, scenario_file, models_dir=opts.models, humans=opts.humans)
    return sc, cfg


def _traffic(opts: RunOptions, sc: Scenario, cfg: SumoConfig | None) -> tuple[Scenario, tuple[str, ...], float]:
    """The scenario (its time limit shortened by an --end), the extra SUMO options and the warm-up [s] from
    --begin, --load-state, ``--sumo-args`` and a .sumocfg: ``--begin`` is the warm-up, ``--end`` the episode's
    end (SUMO time: warm-up + time limit), ``--step-length`` must be the scenario's; every clash one line."""
    from ..cosim.stepper import check_warmup
    from ..files import check_input

    extra, found = _time_args(_split_sumo_args(opts.sumo_args))
    given: dict[str, tuple[float, str]] = {}  # option -> (value, where it came from)
    for key, val in (("begin", opts.begin), ("load-state", opts.load_state)):
        if val is not None:
            given[key] = (val, f"--{key}")
    for key, (val, where) in found.items():
        if key in given and given[key][0] != val:
            raise InputError(f"--sumo-args {where} {val} and {given[key][1]} {given[key][0]} disagree; give it once")
        given.setdefault(key, (val, f"--sumo-args {where}"))
    if cfg is not None:
        name = cfg.path.name
        for key, val in (("begin", cfg.begin_s), ("end", cfg.end_s), ("step-length", cfg.step_length_s)):
            if val is not None:  # (the command line wins over the configuration, as in SUMO)
                given.setdefault(key, (val, f"{name}'s <{key}>"))
        if len(cfg.routes) > 1 or cfg.additional:  # the user's other demand and additionals, as SUMO would load them
            more = [str(p) for p in (*cfg.routes, *cfg.additional) if p != sc.routes_path.resolve()]
            extra = ("--additional-files", ",".join(more), *extra)
    if "step-length" in given and abs(given["step-length"][0] - sc.step_length_s) > 1e-9:
        val, where = given["step-length"]
        raise InputError(f"{where} {val:g} s differs from scenario {sc.name}'s step_length_s = {sc.step_length_s:g} s "
                         f"({sc.scenario_path}); change step_length_s there (decision_period_s a multiple of it), "
                         "or leave the step length out")
    warmup_s = check_warmup(given.get("begin", (0.0, ""))[0], sc)
    if "load-state" in given:
        check_input(Path(str(given["load-state"][0])), "SUMO state file")
        extra = ("--load-state", str(given["load-state"][0]), *extra)
    if "end" in given:
        end, where = given["end"]
        if "load-state" in given:
            raise InputError(f"{where} {end:g} with a loaded state: SUMO's clock starts at the state's time; "
                             f"give the episode's length as time_limit_s in {sc.scenario_path} instead")
        limit = end - warmup_s
        if limit <= 0:
            raise InputError(f"{where} {end:g} s is not after the warm-up's {warmup_s:g} s; give a later end "
                             "(the warm-up plus the episode's time limit)")
        if limit > sc.time_limit_s + 1e-9:
            raise InputError(f"{where} {end:g} s lies past the end of scenario {sc.name}'s episode (warm-up "
                             f"{warmup_s:g} s + time_limit_s {sc.time_limit_s:g} s); raise time_limit_s in "
                             f"{sc.scenario_path}, or give an end of at most {warmup_s + sc.time_limit_s:g} s")
        if limit < sc.time_limit_s - 1e-9:
            sc = replace(sc, time_limit_s=limit)
    return sc, extra, warmup_s


#: The SUMO time options ``--sumo-args`` may give, as run's own (see :func:`_traffic`).
_TIME_ARGS = {"-b": "begin", "--begin": "begin", "-e": "end", "--end": "end", "--step-length": "step-length",
              "--load-state": "load-state"}


def _time_args(extra: tuple[str, ...]) -> tuple[tuple[str, ...], dict[str, tuple[float | str, str]]]:
    """``extra`` without its time options, and those as {name: (value, the option as given)}."""
    rest, found, i = [], {}, 0
    while i < len(extra):
        opt, _, inline = extra[i].partition("=")
        key = _TIME_ARGS.get(opt)
        if key is None:
            rest.append(extra[i])
            i += 1
            continue
        if inline:
            text, i = inline, i + 1
        elif i + 1 < len(extra):
            text, i = extra[i + 1], i + 2
        else:
            raise InputError(f"--sumo-args {opt} needs a value; give e.g. \"{opt} 60\"")
        if key == "load-state":
            found[key] = (text, opt)
            continue
        try:
            found[key] = (float(text), opt)
        except ValueError:
            raise InputError(f"--sumo-args {opt} {text!r} is not a number of seconds; give e.g. \"{opt} 60\"") from None
    return tuple(rest), found


def _load_scenario(opts: RunOptions) -> Scenario:
    """NETWORK's scenario (or NETWORK as a scenario file), its further humans checked."""
    from ..world import scenario

    if scenario.is_scenario_file(opts.network) and opts.scenario:
        raise InputError("give the scenario file either as NETWORK or as --scenario, not both")
    if scenario.is_scenario_file(opts.network):
        sc = scenario.load(None, opts.routes, opts.network, models_dir=opts.models, humans=opts.humans)
    else:
        sc = scenario.load(opts.network, opts.routes, opts.scenario, models_dir=opts.models, humans=opts.humans)
    return sc


def _simulation(views: ViewOptions, sc: Scenario) -> Simulation:
    """Check the view options' outputs and display before any simulation; the SUMO to run in."""
    from ..views import rerun_recording
    from ..world.sumo import Sumo

    if views.rerun:
        rerun_recording.check_rrd_path(views.rerun)
    if views.rerun_spawn and not rerun_recording.has_display():
        raise InputError("the rerun viewer needs a display and none is set (no DISPLAY); drop --rerun-spawn "
                         "and open the --rerun OUT.rrd file where there is one (`rerun OUT.rrd`)")
    if views.gui_delay_ms is not None and not views.gui:
        raise InputError("--gui-delay only applies with --gui")
    if not views.gui:
        return Simulation(Sumo())
    from ..views import gui

    gui.check_display()
    delay = gui.DEFAULT_DELAY_MS if views.gui_delay_ms is None else views.gui_delay_ms
    return Simulation(Sumo(gui=True), gui.sumo_gui_args(delay), gui.colour_cars(sc))


def _split_sumo_args(text: str | None) -> tuple[str, ...]:
    """``--sumo-args "OPTIONS"`` split as a shell would; each option must start with ``-``."""
    if not text:
        return ()
    try:
        parts = tuple(shlex.split(text))
    except ValueError as exc:
        raise InputError(f"--sumo-args {text!r} cannot be split into options ({exc}); check its quotes") from None
    if parts and not parts[0].startswith("-"):
        raise InputError(f"--sumo-args {text!r} must start with a SUMO option (e.g. \"--fcd-output fcd.xml\")")
    return parts


def _with_sumo_args(simulation: Simulation, extra: tuple[str, ...], sc: Scenario, ssm: bool) -> Simulation:
    """``simulation`` with the user's ``--sumo-args`` appended, once a separate SUMO has taken them."""
    try:
        simulation.sumo.check_options(str(sc.network_path), str(sc.routes_path), extra, ssm=ssm,
                                      sublane=sc.lane_switch)
    except SimulationError as exc:  # options the user gave, refused before anything ran: a usage error
        raise InputError(str(exc)) from None
    return replace(simulation, sumo_args=(*simulation.sumo_args, *extra))


def _fmt_s(x: float) -> str:
    return "never" if math.isnan(x) else "inf" if math.isinf(x) else f"{x:.2f} s"


def _print_summary(opts: RunOptions, ep: Episode, sc: Scenario) -> None:
    """The lines ``run`` prints: who met whom, the outcome, the belief, T(goal), TMTC, near-miss, collision."""
    from ..world.state import human_column

    m = ep.metrics
    who = f"{ep.intention} human" if len(ep.intentions) < 2 else f"humans {', '.join(ep.intentions)}"
    print(f"{sc.name}: setting {ep.setting}, {who} ({ep.human}), planner {opts.planner}, seed {ep.seed}")
    print(f"  outcome    {ep.outcome}")
    beliefs = [(v.human.id, it, ep.trace[human_column("belief_conservative", i)].dropna())
               for i, (v, it) in enumerate(zip(sc.pairs, ep.intentions))
               if human_column("belief_conservative", i) in ep.trace]
    if beliefs:
        print("  belief     " + ", ".join(f"{hid} P(conservative) {b.iloc[-1]:.2f} (truth: {it})"
                                           for hid, it, b in beliefs if len(b)) + " at the last decision")
    print(f"  T(goal)    {_fmt_s(m.t_goal_s)}")
    print(f"  min TMTC   {_fmt_s(m.min_tmtc_s)}")
    if opts.ssm:
        print(f"  SSM TTC    {_fmt_s(float(ep.trace['ssm_ttc_s'].min()))} (SUMO's SSM device, min; never: it saw no conflict)")
    print(f"  near-miss  {'yes' if m.near_miss else 'no'} (min TMTC < 1 s)")
    if m.collision:
        from ..cosim.stepper import LANE_END

        other = ep.trace["collision_with"].iloc[-1]
        what = "ran out of road at the end of its lane" if other == LANE_END else f"with {other}"
        print(f"  collision  yes ({what})")
    else:
        print("  collision  no")


def _show(views: ViewOptions, ep: Episode, sc: Scenario) -> None:
    """Write the rerun recording and open the viewer, as asked."""
    if not (views.rerun or views.rerun_spawn):
        return
    from ..views import rerun_recording

    if views.rerun:
        path = rerun_recording.write_rrd(ep.trace, sc, views.rerun)
        print(f"  rerun      {path} (open with `rerun {path}`)")
    if views.rerun_spawn:
        rerun_recording.spawn_viewer(ep.trace, sc)


def _delay(text: str) -> int:
    try:
        val = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"delay {text!r} is not a whole number of milliseconds") from None
    if not 0 <= val <= 10_000:
        raise argparse.ArgumentTypeError(f"delay {val} ms is out of range 0..10000")
    return val
