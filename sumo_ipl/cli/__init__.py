"""The ``sumo-ipl`` command line. The only place that turns our exceptions into exit codes."""

from __future__ import annotations

import argparse
import math
import os
import signal
import sys
import threading
from pathlib import Path
from typing import Sequence

from ..errors import InputError, SumoIplError

EXIT_USAGE = 2


class _Parser(argparse.ArgumentParser):
    """argparse, but a usage error is one line (and exit status 2), like every other bad input."""

    def error(self, message: str):  # noqa: D102
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message}; see --help\n")

    def _get_values(self, action, arg_strings):
        # Python 3.11's argparse turns `--seed --` into an empty list instead of a usage error
        if action.nargs is None and action.option_strings and arg_strings == ["--"]:
            self.error(f"argument {'/'.join(action.option_strings)}: expected one argument")
        return super()._get_values(action, arg_strings)


def _fmt_s(x: float) -> str:
    return "never" if math.isnan(x) else "inf" if math.isinf(x) else f"{x:.2f} s"


def cmd_run(args: argparse.Namespace) -> int:
    from . import run_views as cli_viz
    from .. import cosim
    from ..cosim import trace_file
    from ..world import scenario
    from ..humans import make_human
    from ..planners import make_planner
    from ..world.sumo import Sumo
    from ..world.state import human_column

    if args.trace:
        trace_file.check_path(args.trace)
    if scenario.is_scenario_file(args.network) and args.scenario:
        raise InputError("give the scenario file either as NETWORK or as --scenario, not both")
    if scenario.is_scenario_file(args.network):
        sc = scenario.load(None, args.routes, args.network, models_dir=args.models, humans=args.humans)
    else:
        sc = scenario.load(args.network, args.routes, args.scenario, models_dir=args.models, humans=args.humans)
    _check_humans(args.humans, sc)
    params = {} if args.beta is None else {"beta": args.beta}
    planner, human = make_planner(args.planner, **params), make_human(args.human)
    viz = cli_viz.prepare_run(args, sc)  # checks --rerun/--gui before SUMO starts
    extra = _sumo_args(args.sumo_args)
    sim = viz.setdefault("sim", Sumo())
    sim.check_options(str(sc.network_path), str(sc.routes_path), extra)
    viz["sumo_args"] = (*viz.get("sumo_args", ()), *extra)
    ep = cosim.run_episode(sc, planner, human, setting=args.setting, intention=args.intention, seed=args.seed,
                           ssm=args.ssm, **viz)
    if not args.gui:
        sim.close()  # SUMO completes its own output files (e.g. --sumo-args "--fcd-output FILE") on close
    m = ep.metrics
    who = f"{ep.intention} human" if len(ep.intentions) < 2 else f"humans {', '.join(ep.intentions)}"
    print(f"{sc.name}: setting {ep.setting}, {who} ({ep.human}), planner {args.planner}, seed {ep.seed}")
    print(f"  outcome    {ep.outcome}")
    beliefs = [(v.human.id, it, ep.trace[human_column("belief_conservative", i)].dropna())
               for i, (v, it) in enumerate(zip(sc.pairs, ep.intentions))
               if human_column("belief_conservative", i) in ep.trace]
    if beliefs:
        print("  belief     " + ", ".join(f"{hid} P(conservative) {b.iloc[-1]:.2f} (truth: {it})"
                                           for hid, it, b in beliefs if len(b)) + " at the last decision")
    print(f"  T(goal)    {_fmt_s(m.t_goal_s)}")
    print(f"  min TMTC   {_fmt_s(m.min_tmtc_s)}")
    if args.ssm:
        print(f"  SSM TTC    {_fmt_s(float(ep.trace['ssm_ttc_s'].min()))} (SUMO's SSM device, min; never: it saw no conflict)")
    print(f"  near-miss  {'yes' if m.near_miss else 'no'} (min TMTC < 1 s)")
    print(f"  collision  {'yes (with ' + ep.trace['collision_with'].iloc[-1] + ')' if m.collision else 'no'}")
    if args.trace:
        path = trace_file.save(ep.trace, args.trace, timing=args.timing)
        print(f"  trace      {path} ({len(ep.trace)} rows, one per SUMO step)")
    cli_viz.after_run(args, ep, sc, viz)
    return 0


def _check_humans(text: str | None, sc) -> None:
    """``--humans ID,ID`` names each further human once, and neither the ego nor the first human."""
    if not text or text == "auto":
        return
    ids = [h for h in text.split(",") if h]
    twice = next((h for h in ids if ids.count(h) > 1), None)
    if twice is not None:
        raise InputError(f"--humans names {twice!r} twice; name each further human once")
    for role, car in (("the ego", sc.ego), ("the first human", sc.human)):
        if car.id in ids:
            raise InputError(f"--humans names {car.id!r}, which is {role}; give only the further humans' ids")


def _sumo_args(text: str | None) -> tuple[str, ...]:
    """``--sumo-args "OPTIONS"`` split as a shell would; each option must start with ``-``."""
    import shlex

    if not text:
        return ()
    try:
        parts = tuple(shlex.split(text))
    except ValueError as exc:
        raise InputError(f"--sumo-args {text!r} cannot be split into options ({exc}); check its quotes") from None
    if parts and not parts[0].startswith("-"):
        raise InputError(f"--sumo-args {text!r} must start with a SUMO option (e.g. \"--fcd-output fcd.xml\")")
    return parts


def cmd_scenario(args: argparse.Namespace) -> int:
    from ..world import scenario_from_network as mk
    from ..files import check_input
    from ..world.scenario import _read_net
    from ..parsing import check_name

    network = check_input(Path(args.network), "network file")
    routes = check_input(Path(args.routes), "route file") if args.routes else None
    name = args.name or network.name.removesuffix(".gz").removesuffix(".xml").removesuffix(".net")
    check_name(name, "--name" if args.name else "the network's name", "pass --name NAME")
    overrides = {s: mk.parse_ranges(getattr(args, s), s) for s in ("safe", "unsafe")}
    net = _read_net(network)
    ego = mk.route_edges(net, args.ego, "ego", routes)
    human = mk.route_edges(net, args.human, "human", routes)
    made = mk.make(network, ego, human, name, args.ego_lane, args.human_lane, overrides, net=net)
    paths = mk.write(made, network, Path(args.out), overwrite=args.overwrite)
    print(f"{name}: {made.conflict} ({made.goal}), ego {' '.join(ego)}, human {' '.join(human)}, colliding point "
          f"{made.point_m[0]:.1f}, {made.point_m[1]:.1f} m")
    for setting, ranges in made.ranges.items():
        print(f"  {setting:<7} " + "  ".join(f"{k} {lo:g}..{hi:g}" for k, (lo, hi) in ranges.items()))
    for p in paths:
        print(f"  wrote    {p}")
    return 0


def _scenario_networks(args, models_dir: str | Path | None = None) -> dict:
    """The scenarios ``--scenarios`` names (names in --networks, networks or scenario files), by name;
    ``models_dir``: where their learned models are (default: each scenario's own)."""
    from ..world import scenario

    out = {}
    for spec in args.scenarios:
        sc = scenario.resolve(spec, args.networks, models_dir=models_dir)
        if sc.name in out:
            raise InputError(f"--scenarios names scenario {sc.name!r} twice; name each once")
        out[sc.name] = sc
    return out


def cmd_collect(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from ..files import check_output_in
    from ..demos import schema
    from ..demos.collect import collect_scenario

    out = Path(args.out)
    if not out.is_dir():
        raise InputError(f"output folder {str(out)!r} does not exist; create it or pass --out DIR")
    scenarios = _scenario_networks(args)
    paths = {name: check_output_in(out, f"{name}.demos.parquet", (".parquet",), "demonstration file")
             for name in scenarios}
    _refuse_overwrite(args, list(paths.values()))
    total = len(scenarios) * args.participants * args.runs * 2
    with tqdm(total=total, desc="collect", unit="episode", file=sys.stderr) as bar:
        for name, sc in scenarios.items():
            bar.set_postfix_str(name)
            df, meta = collect_scenario(sc, args.participants, args.runs, args.seed, progress=bar)
            path = schema.write(df, paths[name], meta)
            tqdm.write(f"{path}: {df['episode'].nunique()} synthetic interactions, {len(df)} decisions "
                       f"({', '.join(f'{k} {v}' for k, v in meta['outcomes'].items())})", file=sys.stderr)
    return 0


def _read_demos(args, names: list[str]) -> tuple[dict, dict]:
    from ..demos import schema

    src = Path(args.data)
    data, metas = {}, {}
    if src.is_dir():
        for name in names:
            cands = [src / f"{name}.demos{ext}" for ext in schema.FORMATS]
            found = [c for c in cands if c.is_file()]
            if not found:
                raise InputError(f"no demonstrations for {name} in {str(src)!r} (looked for {cands[0].name} or "
                                 f"{cands[1].name}); run `sumo-ipl collect --scenarios {name} --out {src}` "
                                 "or pass --data FILE")
            df, meta = schema.read(found[0])
            data[name], metas[name] = df[df["scenario"] == name], meta
    else:
        df, meta = schema.read(src)
        for name in names:
            rows = df[df["scenario"] == name]
            if len(rows):
                data[name], metas[name] = rows, meta
        if not data:
            raise InputError(f"{str(src)!r} holds scenarios {sorted(set(df['scenario']))}, none of "
                             f"{', '.join(names)}; pass --scenarios NAME")
    for name, df in data.items():
        if df.empty:
            raise InputError(f"the demonstrations for {name} have no rows of scenario {name!r}; fix the scenario column")
    return data, metas


def cmd_train(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from ..intention.bins import Bins
    from ..files import atomic_write, check_output_dir, check_output_in
    from ..demos.train import TrainConfig, plot_fig3, train
    from ..world.state import LANE_SWITCH_ACTIONS, SPEED_ACTIONS

    if args.out:
        args.models = args.eval = args.out
    check_output_dir(args.models, "models folder")
    check_output_dir(args.eval, "Fig. 3 folder")
    scenarios = _scenario_networks(args)
    data, metas = _read_demos(args, list(scenarios))
    scenarios = {n: sc for n, sc in scenarios.items() if n in data}
    args.scenarios = list(scenarios)
    _refuse_overwrite(args, [check_output_in(args.models, f"{n}.{kind}.{ext}", (f".{ext}",), "model file")
                             for n in scenarios for kind in ("policy", "safe", "gp") for ext in ("npz", "json")]
                      + [check_output_in(args.eval, f"fig3_mse.{ext}", (f".{ext}",), "Fig. 3 file")
                         for ext in ("csv", "png")])
    actions = {n: LANE_SWITCH_ACTIONS if sc.lane_switch else SPEED_ACTIONS for n, sc in scenarios.items()}
    config = TrainConfig(tuple(args.ks), args.n_fit, 0.2, args.seed, Bins())
    models_dir, eval_dir = Path(args.models), Path(args.eval)
    with tqdm(desc="train GPs", unit="fit", file=sys.stderr, delay=1) as bar:  # (a refusal: one line)
        mse = train(data, actions, models_dir, config, workers=args.workers, progress=bar, data_meta=metas)
    eval_dir.mkdir(parents=True, exist_ok=True)  # (only now: data that train refuses leaves no folder)

    csv = eval_dir / "fig3_mse.csv"
    atomic_write(csv, lambda tmp: mse.to_csv(tmp, index=False, float_format="%.6f"))
    plot_fig3(mse, eval_dir / "fig3_mse.png")
    print(mse.to_string(index=False, float_format=lambda x: f"{x:.4f}"))
    print(f"models written to {models_dir}/ ({', '.join(args.scenarios)}); Fig. 3 to {csv} and {eval_dir / 'fig3_mse.png'}")
    return 0


def _refuse_overwrite(args, paths: list[Path]) -> None:
    """Existing files (e.g. the committed models/ and eval/fig3_mse.*) are replaced only with --overwrite."""
    existing = [p for p in paths if p.exists()]
    if existing and not args.overwrite:
        raise InputError(f"{existing[0]} exists (and {len(existing) - 1} more output file(s)); pass --overwrite "
                         "to replace them, or --out DIR to write elsewhere")


def cmd_checks(args: argparse.Namespace) -> int:
    from ..demos.premises import check_scenario, report

    models = Path(args.models)
    if not models.is_dir():
        raise InputError(f"models folder {str(models)!r} does not exist; pass --models DIR (e.g. models)")
    if args.value == 1:
        raise InputError("--value 1 cannot give a confidence interval; pass at least 2 runs (e.g. --value 40)")
    scenarios = _scenario_networks(args, models_dir=models)  # a learned --value-human reads --models too
    if args.value:
        from ..humans import make_human

        make_human(args.value_human)  # an unknown human is refused before anything runs
    results = [check_scenario(sc, models) for sc in scenarios.values()]
    print(report(results))
    failed = [r.scenario for r in results if not r.ok]
    if args.value:
        failed += _value_check(args, scenarios, models)
    else:
        print("(c) and the adequacy gate need episodes: add --value 40 (about 1 min for the three scenarios)")
    print("all checks pass" if not failed else f"checks FAIL for {', '.join(dict.fromkeys(failed))}")
    return 0 if not failed else 1


def _value_check(args: argparse.Namespace, scenarios: dict, models: Path) -> list[str]:
    """Check (c) and the gate by episodes (``checks --value RUNS``); returns the scenarios failing the gate."""
    from tqdm import tqdm

    from ..study.value import PLANNERS, report, value_of_information

    results = []
    with tqdm(total=len(scenarios) * 2 * len(PLANNERS) * args.value, desc="(c) value of information",
              unit="episode", file=sys.stderr, disable=not sys.stderr.isatty()) as bar:
        for sc in scenarios.values():
            results += value_of_information(sc, models, args.value_human, args.value, seed=args.seed, progress=bar)
    print()
    print(report(results))
    return [r.scenario for r in results if not r.ok]


def _number(kind: type, what: str, lo: float, hi: float, shown: str):
    """An argparse type: a ``kind`` (int or float) in [lo, hi], with a one-line message otherwise."""
    def parse(text: str):
        try:
            val = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"{what} {text!r} is not {'an integer' if kind is int else 'a number'}") from None
        if not (math.isfinite(val) and lo <= val <= hi):
            raise argparse.ArgumentTypeError(f"{what} {val} is out of range {shown}")
        return val
    return parse


_positive_int = _number(int, "value", 1, 100_000, "1..100000")
_count = _number(int, "count", 1, 1000, "1..1000")
_workers = _number(int, "workers", 1, 512, "1..512")
_k = _number(int, "history length", 0, 8, "0..8")
_beta = _number(float, "beta", 0.0, math.inf, "0.. (a finite number >= 0)")
_seed = _number(int, "seed", 0, 2**31 - 1, "0..2**31-1")


def build_parser() -> argparse.ArgumentParser:
    from . import run_views as cli_viz
    from ..humans import HUMANS
    from ..planners import PLANNERS

    parser = _Parser(prog="sumo-ipl", description=(
        "SUMO co-simulation of intention-aware driving: an ego car planned by intention POMDP-lite "
        "with guided exploration (Chen, Hsu, Lee, WAFR 2018) meets a human driver whose intention "
        "(aggressive or conservative) it cannot see."))
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    run = sub.add_parser("run", help="run one episode and print its summary", description=(
        "Run one episode on NETWORK and print its outcome, T(goal), min TMTC, near-miss and collision. "
        "Routes and the scenario description default to ../routes/<name>.rou.xml and "
        "../routes/<name>.scenario.toml next to the network."))
    run.add_argument("network", help="SUMO network, e.g. networks/intersection.net.xml, or a scenario file "
                     "(NAME.scenario.toml, e.g. from `sumo-ipl scenario`; its network is the file's `network`)")
    run.add_argument("--models", help="models folder of the learned human and the planner's tables "
                     "(default: models/ beside the scenario file's folder, e.g. models/ for routes/)")
    run.add_argument("--routes", help="route file with the ego, the human and their vTypes (default: named like the network)")
    run.add_argument("--humans", metavar="ID,ID|auto",
                     help="further humans, each with its own belief (replaces the scenario file's [[other_humans]]): "
                          "vehicle ids of the route file, or 'auto' for every vehicle whose path crosses the ego's; "
                          "they start from the first human's d_H and v_H ranges")
    run.add_argument("--scenario", help="scenario description TOML (default: named like the network)")
    run.add_argument("--setting", choices=("safe", "unsafe"), default="safe",
                     help="initial-state ranges: 'safe' or 'unsafe' to explore (default: safe)")
    run.add_argument("--intention", choices=("aggressive", "conservative", "random"), default="random",
                     help="the human's intention (default: random, drawn from the seed)")
    run.add_argument("--planner", default="ipl-g",
                     help=f"ego planner: {', '.join(sorted(PLANNERS))}, or heuristic-K (default: ipl-g)")
    run.add_argument("--beta", type=_beta, help="exploration weight of ipl-g / ipl (default: 1.0; the paper study's sweep chose 0.5)")
    run.add_argument("--human", default="table", help=f"human driver: {', '.join(sorted(HUMANS))} (default: table, "
                     "the learned policy table in models/)")
    run.add_argument("--seed", type=_seed, default=0, help="seed of the initial state, intention, drivers and SUMO (default: 0)")
    run.add_argument("--trace", help="save the trace (one row per SUMO step) as .parquet or .csv")
    run.add_argument("--timing", action="store_true",
                     help="keep the planner's wall-clock time in the trace (then the file differs run to run)")
    run.add_argument("--sumo-args", metavar="OPTIONS", dest="sumo_args",
                     help='more options for SUMO, one quoted string, e.g. "--fcd-output fcd.xml --device.ssm.explicit ego" '
                          "(appended to sumo-ipl's own; an option SUMO does not know ends with one line)")
    run.add_argument("--ssm", action="store_true",
                     help="also record SUMO's own TTC (its SSM device) as the trace column ssm_ttc_s and print its "
                          "minimum (off by default: it costs a SUMO restart per episode)")
    cli_viz.add_run_options(run)
    run.set_defaults(func=cmd_run)

    sc = sub.add_parser("scenario", help="write a scenario (route file, scenario file, .sumocfg) for any network",
                        description=(
        "Write OUT/NAME.rou.xml, OUT/NAME.scenario.toml and OUT/NAME.sumocfg for NETWORK from the ego's and the "
        "human's paths, after checking that the paths meet (the colliding point from the network's geometry). "
        "The conflict kind, goal and safe/unsafe ranges follow documented rules (docs/reference.md, 'A scenario from any "
        "network'); --safe/--unsafe override single ranges. The scenario is loaded back (SUMO reading the "
        "route file) before anything is written."))
    sc.add_argument("network", help="SUMO network (.net.xml or .net.xml.gz)")
    sc.add_argument("--ego", required=True, metavar="EDGES_OR_ROUTE",
                    help='the ego\'s path: edge ids ("a b c" or a,b,c), or a route id of --routes')
    sc.add_argument("--human", required=True, metavar="EDGES_OR_ROUTE", help="the human's path, likewise")
    sc.add_argument("--routes", help="a route file whose route ids --ego/--human may name")
    sc.add_argument("--ego-lane", type=_number(int, "lane index", 0, 64, "0..64"), dest="ego_lane",
                    help="the ego's lane index on its first edge (default: the rightmost lane that leads to its next edge)")
    sc.add_argument("--human-lane", type=_number(int, "lane index", 0, 64, "0..64"), dest="human_lane",
                    help="the human's lane index on its first edge (default: likewise); both cars on one edge, "
                         "the ego on a lane that drops, make a lane-switch scenario")
    sc.add_argument("--name", help="scenario name (default: the network's name)")
    sc.add_argument("--out", default="routes", help="output folder; models are then looked for in OUT/../models "
                    "(default: routes)")
    sc.add_argument("--safe", metavar="KEY=LOW:HIGH,...", help="override ranges of the safe setting, e.g. d_R_m=28:36,v_R_mps=1:3")
    sc.add_argument("--unsafe", metavar="KEY=LOW:HIGH,...", help="override ranges of the unsafe setting")
    sc.add_argument("--overwrite", action="store_true", help="replace existing files of the same name")
    sc.set_defaults(func=cmd_scenario)

    all_scenarios = ("intersection", "lane_merge", "lane_switch")
    col = sub.add_parser("collect", help="generate synthetic demonstrations in SUMO (D_H and D_G)", description=(
        "Generate SYNTHETIC demonstrations in SUMO: a gap-acceptance participant model drives the human car "
        "(each synthetic person plays both intentions, which overlap between people; see "
        "sumo_ipl/humans/participants.py), a careful rule-based expert drives the robot car. Writes <out>/<scenario>.demos.parquet in the public schema "
        "(docs/human_model.md), one row per decision, with how it was made in the file's metadata."))
    col.add_argument("--scenarios", nargs="+", default=list(all_scenarios), metavar="SCENARIO",
                     help="scenarios to record: names in --networks, networks or scenario files (NAME.scenario.toml) "
                          "(default: the three shipped)")
    col.add_argument("--participants", type=_count, default=40,
                     help="synthetic participants (default: 40; the paper had 10 people, but each policy-table "
                          "cell's class frequencies need more interactions than 10 people give)")
    col.add_argument("--runs", type=_count, default=8, help="runs per participant and intention (default: 8, as the paper)")
    col.add_argument("--seed", type=_seed, default=0, help="seed of participants, initial states and SUMO (default: 0)")
    col.add_argument("--networks", default="networks", help="folder of the scenarios' .net.xml (default: networks)")
    col.add_argument("--out", default="data", help="output folder (default: data)")
    col.add_argument("--overwrite", action="store_true",
                     help="replace existing demonstration files (e.g. the committed data/); without it they are kept")
    col.set_defaults(func=cmd_collect)

    tr = sub.add_parser("train", help="fit the GP human models and write the policy and safe-probability tables",
                        description=(
        "Fit a GP per intention and scenario on demonstrations (ours from `sumo-ipl collect`, or your own "
        "file in the documented schema), sweep the history length k for the paper's Fig. 3, and write "
        "models/<scenario>.{policy,safe,gp}.npz + .json and eval/fig3_mse.{csv,png} (or into --out DIR). "
        "Existing files are never replaced without --overwrite."))
    tr.add_argument("--data", default="data", help="folder with <scenario>.demos.parquet|csv, or one demonstration "
                    "file (Parquet or CSV, any scenarios) (default: data)")
    tr.add_argument("--scenarios", nargs="+", default=list(all_scenarios), metavar="SCENARIO",
                    help="scenarios to train: names in --networks, networks or scenario files (default: the three "
                         "shipped; with a single --data file, those of them it holds)")
    tr.add_argument("--networks", default="networks", help="folder of the scenarios' .net.xml (default: networks)")
    tr.add_argument("--models", default="models", help="output folder of the models (default: models)")
    tr.add_argument("--eval", default="eval", help="output folder of the Fig. 3 CSV and PNG (default: eval)")
    tr.add_argument("--out", help="one output folder for the models and the Fig. 3 files (sets --models and --eval)")
    tr.add_argument("--overwrite", action="store_true",
                    help="replace existing model and Fig. 3 files (without it, train refuses to touch them)")
    tr.add_argument("--seed", type=_seed, default=0, help="seed of the 80/20 split, subsample and GP (default: 0)")
    tr.add_argument("--n-fit", type=_positive_int, default=800, dest="n_fit",
                    help="training rows per GP fit, a seeded subsample (GP fitting is O(n^3)) (default: 800)")
    tr.add_argument("--ks", type=_k, nargs="+", default=[0, 1, 2, 3, 4],
                    help="history lengths of the Fig. 3 sweep; the model uses k = 2 (default: 0 1 2 3 4)")
    tr.add_argument("--workers", type=_workers, default=1, help="processes fitting GPs in parallel (default: 1)")
    tr.set_defaults(func=cmd_train)

    ck = sub.add_parser("checks", help="can these models show the paper's effect? (sign, information, guidance)",
                        description=(
        "Print the checks of docs/human_model.md for a models folder: (a) after a probe the conservative "
        "mean a_H is below the aggressive one's, (b) a probe tells the intentions apart more than waiting "
        "(KL per decision), (d) p_G of the probe is lower in the unsafe setting's cells than in the safe "
        "one's. With --value RUNS also, by episodes, RUNS paired runs per setting of myopic, oracle-myopic "
        "(told the true intention), prior-myopic (belief never updated), yield and oracle-rule (claims "
        "against a conservative human, waits for an aggressive one) against --value-human: (c) the value "
        "of perfect information (myopic - oracle-myopic, mean T(goal)) and what updating the belief is "
        "worth (prior-myopic - myopic), and the adequacy gate: the world's stake cost(yield) - "
        "cost(oracle-rule) (a failure costs the time limit), the share of it oracle-myopic realises "
        "(>= 80 %% where the stake is >= 1 s) and its collisions (no more than yield's, none when safe). "
        "Exit status 0 when all pass, 1 when one fails, 2 on bad input."))
    ck.add_argument("--models", default="models", help="models folder (default: models)")
    ck.add_argument("--value", type=_number(int, "runs", 0, 100_000, "0..100000"), default=0,
                    metavar="RUNS", help="also run check (c) and the gate with RUNS (>= 2) paired runs per setting "
                    "(default: 0, off; 40 take about 20 s per scenario)")
    ck.add_argument("--value-human", default="participant",
                    help="the human of check (c): participant (the live population), table, gp, ... "
                         "(default: participant)")
    ck.add_argument("--seed", type=_seed, default=0,
                    help="first seed of check (c)'s runs (default: 0)")
    ck.add_argument("--scenarios", nargs="+", default=list(all_scenarios), metavar="SCENARIO",
                    help="scenarios: names in --networks, networks or scenario files (default: the three shipped)")
    ck.add_argument("--networks", default="networks", help="folder of the scenarios' .net.xml (default: networks)")
    ck.set_defaults(func=cmd_checks)
    from .study import add_command as add_eval_command

    add_eval_command(sub)
    cli_viz.add_commands(sub)
    return parser


def _terminate(signum, frame):
    """SIGTERM ends a command like Ctrl-C: one line, no traceback, records intact."""
    signal.signal(signal.SIGTERM, signal.SIG_IGN)  # once: a second TERM must not interrupt the cleanup
    raise KeyboardInterrupt


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``sumo-ipl`` console script."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help (0) or a usage error (2): already printed
        return int(exc.code or 0)
    on_main_thread = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, _terminate) if on_main_thread else None
    try:
        return args.func(args)
    except SumoIplError as exc:
        print(f"sumo-ipl: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:  # Ctrl-C, or SIGTERM (below): what is written stays whole
        print("sumo-ipl: interrupted; finished files are complete (a study resumes with --resume)", file=sys.stderr)
        return 130
    except BrokenPipeError:  # the output was piped into e.g. `head`, which stopped reading: not an error
        sys.stdout = open(os.devnull, "w")  # (so that Python's exit flush does not raise again)
        return 0
    finally:
        if on_main_thread:
            signal.signal(signal.SIGTERM, previous)


if __name__ == "__main__":
    sys.exit(main())
