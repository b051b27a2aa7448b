"""What a scenario is: network, routes, the two cars, the colliding point, the goal, the settings.

A scenario is described by a small TOML file next to the routes (``routes/<name>.scenario.toml``;
format in docs/scenarios.md). Loading it reads the network with sumolib, checks that the routes fit the
network, and derives the colliding point from the geometry (:mod:`sumo_ipl.world.geometry`).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence
from xml.etree.ElementTree import ParseError
from xml.sax import SAXException

import numpy as np
import sumolib

from . import geometry, track
from .car import CarSpec
from .population import CriticalGaps, ReactionTimes
from ..errors import InputError, SimulationError
from ..files import check_input, read_toml
from .scenario_schema import OtherHumanSection, ScenarioFile
from ..parsing import parse
from .state import INTENTIONS, RobotAction

SETTINGS = ("safe", "unsafe")
STATE_KEYS = ("d_R_m", "v_R_mps", "d_H_m", "v_H_mps")


@dataclass(frozen=True)
class InitialState:
    """A sampled start: distances [m] to the colliding point and speeds [m/s]."""

    d_R_m: float
    v_R_mps: float
    d_H_m: float
    v_H_mps: float
    others: tuple[tuple[float, float], ...] = ()  # (d_H, v_H) of every further human, to its own point


@dataclass(frozen=True)
class Setting:
    """Ranges [low, high] of the initial state, one per quantity."""

    ranges: dict[str, tuple[float, float]]

    def sample(self, rng: np.random.Generator) -> InitialState:
        """Draw an initial state uniformly from the ranges."""
        return InitialState(**{k: float(rng.uniform(*self.ranges[k])) for k in STATE_KEYS})


@dataclass(frozen=True)
class Scenario:
    """Everything the co-simulation needs to know about one task."""

    name: str
    network_path: Path
    routes_path: Path
    conflict_kind: str
    goal: str
    goal_clearance_m: float
    step_length_s: float
    decision_period_s: float
    time_limit_s: float
    ego: CarSpec
    human: CarSpec
    human_vtype: str
    human_sumo_vtypes: dict[str, str]
    settings: dict[str, Setting]
    ego_path: geometry.Path
    human_path: geometry.Path
    conflict: geometry.Conflict
    #: The scenario description it was loaded from, and the models folder of its learned human
    #: (default: ``<scenario file dir>/../models``, i.e. models/ beside routes/).
    scenario_path: Path | None = None
    models_dir: Path | None = None
    ego_start_lanes: int = 1  # lanes of the ego's first edge (lane-switch: where it may switch)
    #: Distance d_R / d_H [m] at which each car's centreline first comes within half the two widths
    #: of the other's path: where side-by-side footprints can touch. At a merge that is metres before
    #: the point (the lanes converge); at a right-angle crossing just (W_R + W_H) / 2.
    ego_zone_entry_m: float = 0.0
    human_zone_entry_m: float = 0.0
    #: The ego's and the human's path as polylines (TMTC moves the footprints along them).
    tracks: tuple[track.Track, track.Track] | None = None
    #: One scenario per further human, each the (ego, that human) pair view of this one: its own car,
    #: path, colliding point and zone entries. Empty with one human; :attr:`pairs` is this and these.
    others: tuple["Scenario", ...] = ()
    models_of: str = ""  # the scenario whose learned models drive and predict its humans ("": this one)
    #: The synthetic participants' reaction times (``[participants]``; default: the role-play population).
    reaction: ReactionTimes = ReactionTimes()
    #: The synthetic participants' critical gaps (``[participants]``; default: the role-play population).
    critical_gaps: CriticalGaps = CriticalGaps()

    @property
    def model_name(self) -> str:
        """The name the learned models of this scenario's humans are stored under (models/<name>.*)."""
        return self.models_of or self.name

    @property
    def pairs(self) -> tuple["Scenario", ...]:
        """The (ego, human) pair view of every human, the first human's (this scenario) first."""
        return (self, *self.others)

    def sample(self, setting: str, rng: np.random.Generator) -> InitialState:
        """An initial state of ``setting``: the ego and the first human from this scenario's ranges,
        then (d_H, v_H) of every further human from its own."""
        first = self.settings[setting].sample(rng)
        if not self.others:
            return first
        return dataclasses.replace(first, others=tuple(
            (float(rng.uniform(*o.settings[setting].ranges["d_H_m"])),
             float(rng.uniform(*o.settings[setting].ranges["v_H_mps"]))) for o in self.others))

    def pair_state(self, state: InitialState, i: int) -> InitialState:
        """``state`` as the i-th pair view sees it: d_R to that human's point, that human's d_H, v_H."""
        if i == 0:
            return dataclasses.replace(state, others=())
        view = self.others[i - 1]
        d_h, v_h = state.others[i - 1]
        return InitialState(state.d_R_m + view.conflict.s_ego_m - self.conflict.s_ego_m, state.v_R_mps, d_h, v_h)

    @property
    def steps_per_decision(self) -> int:
        """SUMO steps per planner decision."""
        return round(self.decision_period_s / self.step_length_s)

    @property
    def lane_switch(self) -> bool:
        """True where the ego may switch lanes (its goal is the human's lane)."""
        return self.goal == "in_human_lane"

    @property
    def merges(self) -> bool:
        """Do the paths join (a lane of the human's path is one of the ego's, junctions aside)? Then past the
        point both cars drive on one lane, one behind the other."""
        return not self.lane_switch and bool({l for l in self.ego_path.lane_ids if not l.startswith(":")}
                                                 & set(self.human_path.lane_ids))

    @property
    def target_lane_index(self) -> int:
        """Lane index the ego must reach (lane-switch); its start lane elsewhere."""
        return self.human.depart_lane if self.lane_switch else self.ego.depart_lane

    @property
    def goal_switch(self) -> "RobotAction | None":
        """The lane switch towards the goal lane (lane-switch; None elsewhere)."""
        if not self.lane_switch:
            return None
        return RobotAction.SWITCH_LEFT if self.ego.depart_lane < self.target_lane_index else RobotAction.SWITCH_RIGHT

    def distances(self, ego_lane: str, ego_pos_m: float, human_lane: str, human_pos_m: float
                  ) -> tuple[float, float]:
        """(d_H, d_R) [m]: each car's front-bumper distance to the colliding point along its path."""
        d_r = self.conflict.s_ego_m - self.ego_path.s_of(ego_lane, ego_pos_m)
        d_h = self.conflict.s_human_m - self.human_path.s_of(human_lane, human_pos_m)
        return d_h, d_r

    def at_goal(self, d_r_m: float, ego_lane_index: int) -> bool:
        """Has the ego reached its goal? (docs/scenarios.md, "Scenarios", for each goal rule)."""
        if self.goal == "in_human_lane":
            return ego_lane_index == self.target_lane_index
        return d_r_m + self.ego.length_m <= -self.goal_clearance_m

    def human_passed(self, d_h_m: float, d_r_m: float) -> bool:
        """Is the human clear of the ego's way? Crossing/merge: its rear is past the colliding point.
        Lane-switch: its rear is ahead of the ego's front by the ego's minimum gap (2 m)."""
        rear_to_point = d_h_m + self.human.length_m
        if self.goal == "in_human_lane":
            return rear_to_point < d_r_m - 2.0
        return rear_to_point < 0.0

    def depart_pos_m(self, state: InitialState) -> tuple[float, float]:
        """(ego, human) lane positions [m] on their first edges that realise ``state``'s distances."""
        out = []
        for who, s_conf, d, car, path in (("ego", self.conflict.s_ego_m, state.d_R_m, self.ego, self.ego_path),
                                          ("human", self.conflict.s_human_m, state.d_H_m, self.human, self.human_path)):
            pos = s_conf - d
            first_len = _first_lane_length(path)
            if not car.length_m <= pos <= first_len:
                raise InputError(
                    f"initial distance {d:.1f} m of the {who} does not fit on its first edge "
                    f"{car.edges[0]} (allowed {s_conf - first_len:.1f}..{s_conf - car.length_m:.1f} m); "
                    "narrow the scenario's setting ranges"
                )
            out.append(pos)
        return out[0], out[1]


def _first_lane_length(path: geometry.Path) -> float:
    """Length [m] of the first lane of ``path`` (inf when the path has no other)."""
    first = path.lane_ids[0]
    nxt = [lid for lid in path.lane_ids if path.offsets_m[lid] > path.offsets_m[first]]
    return path.offsets_m[nxt[0]] if nxt else math.inf


def default_scenario_path(network: Path) -> Path:
    """The scenario file named like ``network`` (``.net.xml`` or gzipped ``.net.xml.gz``):
    ``<net dir>/../routes/<stem>.scenario.toml``."""
    stem = network.name.removesuffix(".gz").removesuffix(".xml").removesuffix(".net")
    return network.resolve().parent.parent / "routes" / f"{stem}.scenario.toml"


def default_models_dir(scenario_path: Path) -> Path:
    """The models folder of a scenario file: ``<its dir>/../models`` (models/ beside routes/)."""
    return Path(scenario_path).resolve().parent.parent / "models"


def model_sidecars(scenario_path: Path, models_dir: str | Path | None = None) -> list[Path]:
    """The learned models' sidecars (policy, safe, GP ``.json``, each holding its ``.npz``'s checksum) that a
    scenario of this file reads, found from the file alone, without loading the scenario (no SUMO): those of
    its ``models`` key's scenario, else of its ``name``, in ``models_dir`` or beside ``routes/``."""
    doc = read_toml(Path(scenario_path), "scenario file")
    folder = Path(models_dir) if models_dir is not None else default_models_dir(scenario_path)
    return [folder / f"{doc.get('models') or doc.get('name')}.{kind}.json" for kind in ("policy", "safe", "gp")]


def is_scenario_file(spec: str | Path) -> bool:
    """Does ``spec`` name a scenario description (``*.toml``) rather than a network or a name?"""
    return str(spec).endswith(".toml")


def resolve(spec: str | Path, networks_dir: str | Path = "networks", models_dir: str | Path | None = None
            ) -> Scenario:
    """The scenario ``spec`` names: a scenario file (``*.scenario.toml``, its network from its
    ``network`` key), a network (``*.net.xml[.gz]``, its scenario file named like it), or a bare name
    (``<networks_dir>/<name>.net.xml``)."""
    text = str(spec)
    if is_scenario_file(text):
        return load(None, scenario_file=text, models_dir=models_dir)
    if text.endswith((".net.xml", ".net.xml.gz")) or "/" in text:
        return load(text, models_dir=models_dir)
    net = Path(networks_dir) / f"{text}.net.xml"
    if not net.is_file():
        raise InputError(f"no scenario {text!r}: {str(net)!r} does not exist; give a scenario file "
                         "(NAME.scenario.toml, e.g. from `sumo-ipl scenario`), a network, or a name in --networks")
    return load(net, models_dir=models_dir)


def load(network: str | Path | None, routes: str | Path | None = None,
         scenario_file: str | Path | None = None, models_dir: str | Path | None = None,
         humans: "str | Sequence[str] | None" = None) -> Scenario:
    """Load the scenario of ``network``; routes and description default to the ones named like it.
    With ``network=None`` the network is the scenario file's ``network`` (relative to the file).

    ``humans`` replaces the scenario file's further humans (``[[other_humans]]``): vehicle ids of the
    route file, or ``"auto"`` for every ``<vehicle>`` of it (not the ego or the first human) whose path
    crosses the ego's. They start from the first human's d_H and v_H ranges.
    """
    files = _read_files(network, routes, scenario_file, humans)
    net = _read_net(files.network)
    doc = files.doc
    wanted = [(doc.ego.id, "ego"), (doc.human.id, "human"), *((o.id, "human") for o in doc.other_humans)]
    (ego, human, *other_cars), types = _cars(files.network, files.routes_path, wanted, files.where)
    sc = _zones(_first_pair(files, net, ego, human, types, models_dir))
    sc = dataclasses.replace(sc, others=_further_humans(sc, net, files, other_cars, types, auto=humans == "auto"))
    _check_ranges_fit(sc, net)
    _check_humans_apart(sc, replaced=humans is not None)
    return sc


@dataclass(frozen=True)
class _Files:
    """What a scenario is read from: its description (parsed), the network and the route file."""

    scenario_path: Path
    where: str  # the description, for messages
    doc: ScenarioFile
    network: Path
    routes_path: Path


def _read_files(network: str | Path | None, routes: str | Path | None, scenario_file: str | Path | None,
                humans: "str | Sequence[str] | None") -> _Files:
    """Find and check the files of :func:`load` and parse the description (its further humans replaced
    by ``humans`` when given)."""
    if scenario_file is not None and not str(scenario_file).strip():  # ("" would mean the default file)
        raise InputError("the scenario file name is empty; give its path")
    if network is None and scenario_file is None:
        raise InputError("give a network or a scenario file")
    if network is not None:
        check_input(network, "network file")  # (an empty name too)
    scenario_path = Path(scenario_file) if scenario_file else default_scenario_path(Path(network))
    if not scenario_file and not scenario_path.exists():
        raise InputError(f"no scenario description {str(scenario_path)!r} for network {Path(network).name}; "
                         "write one with `sumo-ipl scenario` (docs/scenarios.md, 'Scenario files') "
                         "or pass --scenario FILE")
    where = f"scenario file {str(scenario_path)!r}"
    doc = parse(ScenarioFile, read_toml(scenario_path, "scenario file"), where,
                "see docs/scenarios.md, 'Scenario files'")
    if network is None:
        if doc.network is None:
            raise InputError(f"{where} names no network; add network = \"PATH.net.xml\" (relative to the "
                             "file) or give the network")
        network = scenario_path.parent / doc.network
    network = Path(network)
    check_input(network, "network file")
    routes_path = Path(routes) if routes else scenario_path.parent / doc.routes
    check_input(routes_path, "route file")
    if humans is not None:
        doc = _with_humans(doc, routes_path, where, humans)
    return _Files(scenario_path, where, doc, network, routes_path)


def _check_vtypes(vtypes, types: tuple[str, ...], files: _Files) -> None:
    """Every vType of ``vtypes`` (named in the description) is one the route file defines."""
    for vt in vtypes:
        if vt not in types:
            raise InputError(f"vType {vt!r} named in {files.where} is not defined in {str(files.routes_path)!r}; "
                             "add it to the route file or fix the name")


def _first_pair(files: _Files, net, ego: CarSpec, human: CarSpec, types: tuple[str, ...],
                models_dir: str | Path | None) -> Scenario:
    """The scenario of the ego and the first human (no further humans, no zone entries yet)."""
    doc = files.doc
    sumo_vtypes = {i: getattr(doc.human, f"vtype_{i}") for i in INTENTIONS}
    _check_vtypes((doc.human.vtype, *sumo_vtypes.values()), types, files)
    ego_path = geometry.route_path(net, list(ego.edges), ego.depart_lane)
    human_path = geometry.route_path(net, list(human.edges), human.depart_lane)
    conflict = geometry.CONFLICT_KINDS[doc.conflict](net, ego_path, human_path)
    settings = {name: Setting({k: tuple(v) for k, v in getattr(doc.settings, name).model_dump().items()})
                for name in SETTINGS}
    return Scenario(
        name=doc.name, network_path=files.network, routes_path=files.routes_path,
        conflict_kind=doc.conflict, goal=doc.goal, goal_clearance_m=doc.goal_clearance_m,
        step_length_s=doc.step_length_s, decision_period_s=doc.decision_period_s,
        time_limit_s=doc.time_limit_s,
        ego=ego, human=human, human_vtype=doc.human.vtype, human_sumo_vtypes=sumo_vtypes,
        settings=settings, ego_path=ego_path, human_path=human_path, conflict=conflict,
        scenario_path=files.scenario_path,
        models_dir=Path(models_dir) if models_dir is not None else default_models_dir(files.scenario_path),
        ego_start_lanes=len(net.getEdge(ego.edges[0]).getLanes()), models_of=doc.models or "",
        reaction=ReactionTimes() if doc.participants is None else ReactionTimes(
            doc.participants.reaction_median_s, doc.participants.reaction_p75_s, doc.participants.reaction_max_s),
        critical_gaps=CriticalGaps() if doc.participants is None else CriticalGaps(
            doc.participants.critical_gap_mean_s, doc.participants.critical_gap_sd_s),
        tracks=(track.track(net, ego_path), track.track(net, human_path)),
    )


def _further_humans(sc: Scenario, net, files: _Files, cars: Sequence[CarSpec], types: tuple[str, ...],
                    auto: bool) -> tuple[Scenario, ...]:
    """The pair view of every further human of the description. A named human must meet the ego;
    one found by ``auto`` that does not is no human and is left out."""
    views = []
    for o, car in zip(files.doc.other_humans, cars):
        try:
            views.append(_other_human(sc, net, o, car, types, files))
        except InputError as exc:
            if not auto:
                raise InputError(f"human {car.id!r}: {exc}") from None
    return tuple(views)


def _check_ranges_fit(sc: Scenario, net) -> None:
    """The extremes of every setting's ranges, in every pair view, fit the network, and its speeds are ones
    SUMO lets each car start with: up to the maxSpeed of every vType it may be inserted with and its first
    lane's speed limit (an InputError if not)."""
    top_of = _vtype_max_speeds(sc.routes_path)
    for view in sc.pairs:
        human_types = {view.human_vtype, *view.human_sumo_vtypes.values()}
        for name, setting in view.settings.items():
            for pick in (0, 1):
                view.depart_pos_m(InitialState(**{k: setting.ranges[k][pick] for k in STATE_KEYS}))
            for key, car, path, types in (("v_R_mps", view.ego, view.ego_path, ()),
                                          ("v_H_mps", view.human, view.human_path, human_types)):
                top = min(car.max_speed_mps, net.getLane(path.start_lane_id).getSpeed(),
                          *(top_of[t] for t in types if t in top_of))
                hi = setting.ranges[key][1]
                if hi > top + 1e-9:
                    raise InputError(f"setting {name!r}: {key} up to {hi:g} m/s is not a speed {car.id!r} can "
                                     f"start with in SUMO (at most {top:g} m/s: the maxSpeed of its vTypes and the "
                                     "speed limit of its first lane); narrow the scenario's range")


def _vtype_max_speeds(routes: Path) -> dict[str, float]:
    """The maxSpeed [m/s] of each vType of a route file that sets one."""
    return {t.id: float(t.maxSpeed) for t in route_elements(routes, "vType")
            if t.hasAttribute("id") and t.hasAttribute("maxSpeed")}


def _check_humans_apart(sc: Scenario, replaced: bool) -> None:
    """No two humans that start on the same lane can be drawn on top of each other: in every setting their
    ranges of start positions are at least the front car's length apart (an InputError if not)."""
    views = sc.pairs
    for name, _ in sc.settings.items():
        spans = []
        for v in views:
            lo, hi = v.settings[name].ranges["d_H_m"]
            s_conf = v.conflict.s_human_m
            spans.append(((v.human.edges[0], v.human.depart_lane), s_conf - hi, s_conf - lo, v.human))
        for i, (lane_i, a_lo, a_hi, car_i) in enumerate(spans):
            for lane_j, b_lo, b_hi, car_j in spans[i + 1:]:
                front = car_i if a_lo >= b_lo else car_j
                if lane_i == lane_j and max(b_lo - a_hi, a_lo - b_hi) < front.length_m:
                    fix = ("--humans starts every further human from the first human's ranges: name humans on "
                           "other lanes, or leave out --humans and give each its own d_H_m range in "
                           "[[other_humans]]" if replaced else
                           f"give them d_H_m ranges at least {front.length_m:g} m apart ([[other_humans]])")
                    raise InputError(
                        f"humans {car_i.id!r} and {car_j.id!r} can start on top of each other on lane "
                        f"{lane_i[0]}_{lane_i[1]} in setting {name!r} (start positions {a_lo:.1f}..{a_hi:.1f} "
                        f"and {b_lo:.1f}..{b_hi:.1f} m); {fix}")


def _with_humans(doc: ScenarioFile, routes_path: Path, where: str, humans) -> ScenarioFile:
    """``doc`` with its further humans replaced by ``humans`` (ids, or "auto": every vehicle of the route
    file but the ego and the first human), each starting from the first human's ranges."""
    if doc.conflict != "path_crossing":
        raise InputError(f"further humans need a path_crossing scenario; {where} is {doc.conflict}")
    if humans == "auto":
        ids = [e.id for e in route_elements(routes_path, "vehicle") if e.hasAttribute("id")]
    else:
        ids = [h for h in ((humans.split(",") if isinstance(humans, str) else humans)) if h]
        if not ids:
            raise InputError("--humans names no vehicle; give ID,ID or auto")
        known = {e.id for e in route_elements(routes_path, ["vehicle", "trip"]) if e.hasAttribute("id")}
        unknown = [i for i in ids if i not in known]
        if unknown:
            raise InputError(f"--humans: {unknown[0]!r} is not a vehicle of route file {str(routes_path)!r} "
                             f"(it has {sorted(known)[:20]}); give its vehicles' ids, or auto")
        twice = next((h for h in ids if ids.count(h) > 1), None)
        if twice is not None:
            raise InputError(f"--humans names {twice!r} twice; name each further human once")
        for role, car_id in (("the ego", doc.ego.id), ("the first human", doc.human.id)):
            if car_id in ids:
                raise InputError(f"--humans names {car_id!r}, which is {role}; give only the further humans' ids")
    ids = [i for i in ids if i not in (doc.ego.id, doc.human.id)]  # auto: every vehicle but those two
    own = {s: {"d_H_m": getattr(doc.settings, s).d_H_m, "v_H_mps": getattr(doc.settings, s).v_H_mps} for s in SETTINGS}
    return doc.model_copy(update={"other_humans": [OtherHumanSection(id=i, settings=own) for i in ids]})


def _zones(sc: Scenario) -> Scenario:
    """``sc`` with the zone entries of its crossing (where side-by-side footprints can first touch)."""
    if sc.conflict_kind != "path_crossing":
        return sc
    reach = (sc.ego.width_m + sc.human.width_m) / 2
    return dataclasses.replace(
        sc, ego_zone_entry_m=geometry.zone_entry_m(sc.ego_path, sc.human_path, sc.conflict.s_ego_m, reach),
        human_zone_entry_m=geometry.zone_entry_m(sc.human_path, sc.ego_path, sc.conflict.s_human_m, reach))


def _other_human(sc: Scenario, net, doc: OtherHumanSection, car: CarSpec, types: tuple[str, ...],
                 files: _Files) -> Scenario:
    """The (ego, further human) pair view of ``sc``: that human's car, path, point and ranges, the ego's
    ranges shifted to that point."""
    vtype = doc.vtype or sc.human_vtype
    sumo_vtypes = {i: getattr(doc, f"vtype_{i}") or sc.human_sumo_vtypes[i] for i in INTENTIONS}
    _check_vtypes((vtype, *sumo_vtypes.values()), types, files)
    path = geometry.route_path(net, list(car.edges), car.depart_lane)
    conflict = geometry.CONFLICT_KINDS[sc.conflict_kind](net, sc.ego_path, path)
    shift = conflict.s_ego_m - sc.conflict.s_ego_m
    settings = {}
    for name, first in sc.settings.items():
        own = getattr(doc.settings, name)
        lo, hi = first.ranges["d_R_m"]
        settings[name] = Setting({"d_R_m": (lo + shift, hi + shift), "v_R_mps": first.ranges["v_R_mps"],
                                  "d_H_m": tuple(own.d_H_m), "v_H_mps": tuple(own.v_H_mps)})
    return _zones(dataclasses.replace(sc, human=car, human_vtype=vtype, human_sumo_vtypes=sumo_vtypes,
                                      human_path=path, conflict=conflict, settings=settings, others=(),
                                      tracks=(sc.tracks[0], track.track(net, path))))


def _read_net(path: Path) -> sumolib.net.Net:
    try:
        return sumolib.net.readNet(str(path), withInternal=True)
    except Exception as exc:  # sumolib raises SAX errors, KeyError, ... on a bad file
        raise InputError(f"network {str(path)!r} could not be read ({type(exc).__name__}: "
                         f"{str(exc).splitlines()[0] if str(exc) else 'malformed'}); give a .net.xml "
                         "written by netconvert") from None


def _cars(network: Path, routes_path: Path, wanted: list[tuple[str, str]], where: str
          ) -> tuple[list[CarSpec], tuple[str, ...]]:
    """The cars (id, role) as SUMO reads the route file (vClass defaults, vType distributions, named
    or embedded routes), and every vType id it defines."""
    from .sumo import Sumo

    try:
        found, types = Sumo().vehicles(str(network), str(routes_path), [vid for vid, _ in wanted])
    except SimulationError as exc:  # SUMO's own message: an unknown edge, vType, route, bad XML ...
        raise InputError(str(exc)) from None
    cars = []
    for vid, role in wanted:
        if vid not in found:
            raise InputError(f"vehicle {vid!r} ({role}) never departs in route file {str(routes_path)!r} "
                             f"(it defines {_defined_ids(routes_path) or 'no vehicles'}; a flow's vehicles are "
                             "FLOW.0, FLOW.1, ...); fix the id in " + where)
        flow = next((f for f in _flow_ids(routes_path) if vid.startswith(f + ".")), None)
        if flow is not None:
            raise InputError(f"vehicle {vid!r} ({role}) is made by flow {flow!r} of {str(routes_path)!r}, which would "
                             "make it again in every episode; give it a <vehicle> of its own (the flow's type and "
                             "route) and keep the flow for the background")
        cars.append(found[vid])
    return cars, types


def route_elements(path: Path, names: str | list[str]) -> list:
    """The elements ``names`` of a route file (sumolib), or a one-line InputError if Python's XML reader
    cannot read all of it (SUMO may have run a file with bytes after its root element that it cannot)."""
    try:
        return list(sumolib.xml.parse(str(path), names))
    except (UnicodeDecodeError, ParseError, SAXException, ValueError, LookupError) as exc:  # (an unknown encoding)
        raise unreadable_route_file(path, exc) from None


def unreadable_route_file(path: Path, exc: Exception) -> InputError:
    reason = " ".join(str(exc).split()) or type(exc).__name__
    return InputError(f"route file {str(path)!r} cannot be read as XML ({reason}); give a SUMO route "
                      "file (UTF-8 XML)")


def _flow_ids(path: Path) -> list[str]:
    return [e.id for e in route_elements(path, "flow") if e.hasAttribute("id")]


def _defined_ids(path: Path) -> list[str]:
    """Ids of the vehicles, trips and flows (``FLOW.*``) a route file defines (for messages)."""
    ids = [f"{e.id}{'.*' if e.name == 'flow' else ''}"
           for e in route_elements(path, ["vehicle", "trip", "flow"]) if e.hasAttribute("id")]
    return sorted(ids)[:20]


# -- a SUMO configuration (``run X.sumocfg``) ---------------------------------------------------------


@dataclass(frozen=True)
class SumoConfig:
    """What sumo-ipl takes from a ``.sumocfg``: its network, route files and additional files (paths
    resolved against the file), and its time options (None: not set). The rest of its options are
    SUMO's to apply in plain SUMO; sumo-ipl sets its own (docs/episodes.md, "Traffic around the ego")."""

    path: Path
    network: Path
    routes: tuple[Path, ...]
    additional: tuple[Path, ...] = ()
    begin_s: float | None = None
    end_s: float | None = None
    step_length_s: float | None = None


def is_sumocfg(spec: str | Path) -> bool:
    """Does ``spec`` name a SUMO configuration (``*.sumocfg``)?"""
    return str(spec).endswith(".sumocfg")


def read_sumocfg(path: str | Path) -> SumoConfig:
    """Read a ``.sumocfg`` (root ``configuration`` or ``sumoConfiguration``; options as
    ``<net-file value="..."/>`` in any section): its files and time options, or an InputError in one line."""
    import xml.etree.ElementTree as ET

    path = Path(path)
    check_input(path, "SUMO configuration")
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise InputError(f"SUMO configuration {str(path)!r} is not XML ({exc}); give a file written by "
                         "`sumo --save-configuration`") from None
    opts = {el.tag: el.get("value") for section in root for el in section if el.get("value") is not None}

    def files(key: str) -> tuple[Path, ...]:
        return tuple((path.parent / f.strip()).resolve() for f in (opts.get(key) or "").split(",") if f.strip())

    def seconds(key: str) -> float | None:
        if opts.get(key) is None:
            return None
        try:
            return float(opts[key])
        except ValueError:
            raise InputError(f"{str(path)!r}: <{key} value={opts[key]!r}/> is not a number of seconds "
                             "(sumo-ipl reads times in seconds); fix it") from None

    net = files("net-file")
    if len(net) != 1:
        raise InputError(f"SUMO configuration {str(path)!r} names {len(net)} networks (<net-file>); give it one")
    routes = files("route-files")
    if not routes:
        raise InputError(f"SUMO configuration {str(path)!r} names no route file (<route-files>); add the one "
                         "with the ego and the human (e.g. from `sumo-ipl scenario`)")
    return SumoConfig(path, net[0], routes, files("additional-files"), seconds("begin"), seconds("end"),
                      seconds("step-length"))


def sumocfg_scenario(cfg: SumoConfig) -> Path:
    """The scenario description of a ``.sumocfg``: ``X.scenario.toml`` beside ``X.sumocfg``, else the one
    scenario file beside it whose routes are one of the configuration's route files; an InputError if none."""
    own = cfg.path.with_name(cfg.path.name.removesuffix(".sumocfg") + ".scenario.toml")
    if own.is_file():
        return own
    matches = []
    for candidate in sorted(cfg.path.parent.glob("*.scenario.toml")):
        try:
            routes = scenario_routes(candidate)
        except InputError:
            continue
        if routes in cfg.routes:
            matches.append(candidate)
    if len(matches) == 1:
        return matches[0]
    why = "none of the scenario files beside it uses its route files" if not matches else \
        f"{len(matches)} scenario files beside it use its route files ({', '.join(m.name for m in matches)})"
    raise InputError(f"no scenario description for {str(cfg.path)!r}: no {own.name} and {why}; give one with "
                     "--scenario FILE (write one with `sumo-ipl scenario NET --routes ROUTES`)")


def scenario_routes(scenario_file: str | Path) -> Path:
    """The route file a scenario description names (its ``routes``, default ``NAME.rou.xml`` beside it), resolved."""
    scenario_file = Path(scenario_file)
    doc = read_toml(scenario_file, "scenario file")
    name = scenario_file.name.removesuffix(".scenario.toml").removesuffix(".toml")
    return (scenario_file.parent / str(doc.get("routes", f"{name}.rou.xml"))).resolve()
