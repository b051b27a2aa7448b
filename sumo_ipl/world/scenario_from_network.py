"""A scenario for any network: route file, scenario file and .sumocfg from two paths (``sumo-ipl scenario``).

Given a ``.net.xml`` and the ego's and the human's edges, the colliding point comes from the same
geometry as every scenario's (:mod:`sumo_ipl.world.geometry`); the conflict kind, goal and setting ranges
follow from it by the rules below (docs/scenarios.md, "A scenario from any network"), and the written scenario is
loaded back (:func:`sumo_ipl.world.scenario.load`, SUMO reading the route file) before anything is kept.

- Conflict kind: ``lane_end`` when both cars start on the same edge in different lanes and the ego's
  lane has no connection onward (a lane drop); else ``path_crossing``.
- Goal: ``in_human_lane`` for a lane end; else ``past_conflict`` with a clearance of 1 m where the paths
  cross and 0 m where they merge (share a lane after the point).
- Ranges: speeds are fractions of the car's first-lane speed limit v_lim, distances are times to the
  point at v_lim (``RULE``, fitted on the shipped intersection); each distance range is fitted into the
  room the first edge leaves (the car starts on it: from the first edge's end to its start less the
  car's length): moved into it, keeping its width, where it sticks out; clipped where it is wider.
"""

from __future__ import annotations

import math
import tempfile
from dataclasses import dataclass
from pathlib import Path
import xml.etree.ElementTree as ET
from xml.etree.ElementTree import ParseError

import sumolib

from . import geometry
from ..errors import InputError
from ..files import atomic_text, check_output_in
from .scenario import STATE_KEYS, SETTINGS, _read_net, load, route_elements, unreadable_route_file
from .sumo import COLLISION_OPTIONS, SUBLANE_RESOLUTION_M

#: (low, high) per setting: speeds as fractions of v_lim, distances as seconds at v_lim (docs/scenarios.md).
RULE = {
    "safe": {"v_R_mps": (0.12, 0.36), "v_H_mps": (0.48, 0.72), "d_R_m": (3.4, 4.3), "d_H_m": (4.8, 6.0)},
    "unsafe": {"v_R_mps": (0.60, 0.84), "v_H_mps": (0.48, 0.72), "d_R_m": (1.45, 2.15), "d_H_m": (1.7, 2.4)},
}
CAR_LENGTH_M = 5.0  # the vTypes written below
CROSSING_CLEARANCE_M = 1.0
KEY_ALIASES = {k.rsplit("_", 1)[0]: k for k in STATE_KEYS}  # d_R -> d_R_m, ...


@dataclass(frozen=True)
class Made:
    """What ``sumo-ipl scenario`` writes, as text, and what it found."""

    name: str
    conflict: str
    point_m: tuple[float, float]  # the colliding point (network coordinates)
    goal: str
    goal_clearance_m: float
    ranges: dict[str, dict[str, tuple[float, float]]]
    routes_xml: str
    scenario_toml: str
    sumocfg_xml: str
    study_toml: str


def parse_ranges(text: str | None, setting: str) -> dict[str, tuple[float, float]]:
    """``"d_R_m=28:36,v_R=1:3"`` -> ``{"d_R_m": (28, 36), "v_R_mps": (1, 3)}`` (--safe / --unsafe)."""
    out: dict[str, tuple[float, float]] = {}
    for part in filter(None, (p.strip() for p in (text or "").split(","))):
        key, _, value = part.partition("=")
        key = KEY_ALIASES.get(key.strip(), key.strip())
        low, sep, high = value.partition(":")
        try:
            rng = (float(low), float(high))
        except ValueError:
            rng = None
        if key not in STATE_KEYS or not sep or rng is None or not all(map(math.isfinite, rng)) \
                or not 0 <= rng[0] <= rng[1]:
            raise InputError(f"--{setting} {part!r} is not KEY=LOW:HIGH with KEY one of {', '.join(STATE_KEYS)} "
                             "and 0 <= LOW <= HIGH (e.g. d_R_m=28:36)")
        if key in out:
            raise InputError(f"--{setting} gives {key} twice; give each range once")
        out[key] = rng
    return out


#: ``--ego route:ID`` names a route of ``--routes`` whatever the network's edges are called.
ROUTE_PREFIX = "route:"


def route_edges(net: sumolib.net.Net, text: str, role: str, routes: Path | None = None) -> tuple[str, ...]:
    """The edges ``--ego`` / ``--human`` name: edge ids (space- or comma-separated), or the id of a
    route in ``routes``; consecutive edges must be connected in the network (per sumolib).

    Which one a single name means: ``route:ID`` is always the route ``ID``; a text with a separator
    (``"a b"``, ``"onramp,"``) is always edges; a single bare name is the edge or the route of that name,
    and one that is both is refused (the fix: ``route:NAME`` or ``"NAME,"``)."""
    explicit = text.strip().startswith(ROUTE_PREFIX)
    bare = text.strip().removeprefix(ROUTE_PREFIX) if explicit else text
    ids = tuple(bare.replace(",", " ").split())
    single = len(ids) == 1 and (explicit or bare.strip() == ids[0])
    if explicit and routes is None:
        raise InputError(f"--{role} {text!r} names a route, and no route file is given; pass --routes FILE "
                         "or give edge ids")
    if explicit and not single:
        raise InputError(f"--{role} {text!r}: {ROUTE_PREFIX} takes one route id (e.g. {ROUTE_PREFIX}ego_route)")
    if single and routes is not None and (explicit or not net.hasEdge(ids[0]) or _route_ids(routes, ids[0])):
        named = _route_ids(routes, ids[0])
        if not explicit and net.hasEdge(ids[0]) and named:
            raise InputError(f"--{role} {text!r} is both an edge of the network and a route of {str(routes)!r}; "
                             f"give --{role} {ROUTE_PREFIX}{ids[0]} for the route or --{role} \"{ids[0]},\" "
                             "for the edge")
        if not named:
            raise InputError(f"--{role} {text!r} is neither an edge of the network nor a route of "
                             f"{str(routes)!r}; give edge ids or a route id" if not explicit else
                             f"--{role} {text!r}: no route {ids[0]!r} in {str(routes)!r}; give a route id of it")
        ids = tuple(named[0])
    if not ids:
        raise InputError(f"--{role} names no edges; give the edges of the {role}'s path, e.g. --{role} \"a b c\"")
    unknown = [e for e in ids if not net.hasEdge(e)]
    if unknown:
        raise InputError(f"--{role}: edge(s) {unknown} are not in the network; give edge ids of the network "
                         "(e.g. from sumo-gui or the .net.xml)")
    for a, b in zip(ids, ids[1:]):
        ea, eb = net.getEdge(a), net.getEdge(b)
        if eb not in ea.getOutgoing():
            path, _ = net.getShortestPath(ea, eb)
            hint = f"; the shortest path per sumolib is {' '.join(e.getID() for e in path)}" if path else \
                "; no path leads from one to the other"
            raise InputError(f"--{role}: edge {a} does not lead to edge {b} in the network{hint}")
    return ids


def check_route_file(routes: Path) -> Path:
    """``routes`` if it is a SUMO route file (XML, gzipped or not, whose root element is ``<routes>``); else
    a one-line InputError naming what it is."""
    try:
        with sumolib.miscutils.openz(str(routes), "rb") as f:
            root = next((elem.tag.rsplit("}", 1)[-1] for _, elem in ET.iterparse(f, events=("start",))), None)
    except (UnicodeDecodeError, ParseError, ValueError, LookupError, OSError, EOFError) as exc:
        raise unreadable_route_file(routes, exc) from None
    if root != "routes":
        raise InputError(f"{str(routes)!r} is not a SUMO route file: its root element is <{root}>, not <routes>"
                         " (a network or a .sumocfg?); give the route file")
    return routes


def _route_ids(routes: Path, route_id: str) -> list[list[str]]:
    """The edges of the route ``route_id`` in ``routes`` (``[edges]``; ``[]`` when it has none of that id)."""
    named = {r.id: (r.edges or "").split() for r in route_elements(routes, "route") if r.hasAttribute("id")}
    return [named[route_id]] if route_id in named else []


def _first_lane(net, edges, lane_index: int | None, role: str):
    """The lane the car starts on: ``lane_index`` of its first edge, by default the rightmost lane that
    leads to its next edge; and the indices of the lanes that do."""
    lanes = net.getEdge(edges[0]).getLanes()
    leads = [ln.getIndex() for ln in lanes
             if len(edges) == 1 or any(c.getToLane().getEdge().getID() == edges[1] for c in ln.getOutgoing())]
    if lane_index is None:
        return lanes[leads[0]], leads
    if not 0 <= lane_index < len(lanes):
        raise InputError(f"--{role}-lane {lane_index}: edge {edges[0]} has lanes 0..{len(lanes) - 1}")
    return lanes[lane_index], leads


def fitted_ranges(v_lim: dict[str, float], room: dict[str, tuple[float, float]],
                  overrides: dict[str, dict[str, tuple[float, float]]]) -> dict[str, dict[str, tuple[float, float]]]:
    """The rule's ranges (module docstring) for first-lane speed limits ``v_lim`` and distance rooms
    ``room`` [m] per car ("R", "H"), with ``overrides`` per setting taking precedence."""
    for setting, given in overrides.items():
        for key, (lo, hi) in given.items():
            car = key[2]
            who = "ego" if car == "R" else "human"
            bound = room[car] if key.startswith("d_") else (0.0, math.floor(v_lim[car] * 100) / 100)
            if lo < bound[0] - 1e-9 or hi > bound[1] + 1e-9:
                why = ("the room its first edge leaves" if key.startswith("d_")
                       else "its top speed, the speed limit of its first lane")
                raise InputError(f"--{setting} {key}={lo:g}:{hi:g} is outside {bound[0]:.2f}..{bound[1]:.2f} "
                                 f"({why} for the {who}); give a range within it")
    out = {}
    for setting in SETTINGS:
        ranges = {}
        for key in STATE_KEYS:
            car = key[2]
            raw = tuple(f * v_lim[car] for f in RULE[setting][key])
            if key.startswith("d_"):
                lo, hi = _into_room(raw, room[car])
            else:
                lo, hi = round(raw[0], 1), round(raw[1], 1)
            ranges[key] = overrides.get(setting, {}).get(key, (lo, hi))
        out[setting] = ranges
    return out


def _into_room(raw: tuple[float, float], room: tuple[float, float]) -> tuple[float, float]:
    """A distance range moved into the room where it sticks out, keeping its width (clipped only where
    the room is narrower than the range), to 0.1 m inwards."""
    lo, hi = raw
    shift = max(room[0] - lo, 0.0) or min(room[1] - hi, 0.0)
    lo, hi = lo + shift, hi + shift
    return math.ceil(max(lo, room[0]) * 10 - 1e-6) / 10, math.floor(min(hi, room[1]) * 10 + 1e-6) / 10


def paths_merge(ego_path, human_path) -> bool:
    """Do the two paths share a lane outside the junctions (a merge), rather than cross?"""
    return bool({ln for ln in ego_path.lane_ids if not ln.startswith(":")} & set(human_path.lane_ids))


def goal_clearance_m(ego_path, human_path) -> float:
    """How far past the colliding point the ego's goal lies: at the point of a merge (the cars then share
    a lane), CROSSING_CLEARANCE_M past a crossing."""
    return 0.0 if paths_merge(ego_path, human_path) else CROSSING_CLEARANCE_M


def make(network: Path, ego_edges: tuple[str, ...], human_edges: tuple[str, ...], name: str,
         ego_lane: int | None = None, human_lane: int | None = None,
         overrides: dict[str, dict[str, tuple[float, float]]] | None = None, net=None) -> Made:
    """The texts of NAME.rou.xml, NAME.scenario.toml and NAME.sumocfg (network path left as a placeholder)."""
    net = net or _read_net(network)
    (e_lane, e_leads), (h_lane, h_leads) = _first_lane(net, ego_edges, ego_lane, "ego"), \
        _first_lane(net, human_edges, human_lane, "human")
    lane_drop = ego_edges[0] == human_edges[0] and e_lane is not h_lane and not e_lane.getOutgoing()
    for role, lane, leads, edges in (("ego", e_lane, e_leads, ego_edges), ("human", h_lane, h_leads, human_edges)):
        if lane.getIndex() not in leads and not (lane_drop and role == "ego"):
            raise InputError(f"lane {lane.getID()} does not lead to edge {edges[1]}; give --{role}-lane "
                             f"{' or '.join(map(str, leads))} (the lanes of {edges[0]} that do)")
    kind = "lane_end" if lane_drop else "path_crossing"
    ego_lane, human_lane = e_lane.getIndex(), h_lane.getIndex()
    ego_path = geometry.route_path(net, list(ego_edges), ego_lane)
    human_path = geometry.route_path(net, list(human_edges), human_lane)
    conflict = geometry.CONFLICT_KINDS[kind](net, ego_path, human_path)  # raises when the paths never meet
    goal, clearance = ("in_human_lane", 0.0) if lane_drop else ("past_conflict", goal_clearance_m(ego_path, human_path))
    room = {}
    for car, s_conf, lane in (("R", conflict.s_ego_m, e_lane), ("H", conflict.s_human_m, h_lane)):
        if s_conf <= CAR_LENGTH_M:
            raise InputError(f"the colliding point lies within a car's length of the start of the "
                             f"{'ego' if car == 'R' else 'human'}'s route; start it an edge earlier")
        room[car] = (max(s_conf - lane.getLength(), 0.0), s_conf - CAR_LENGTH_M)
        if room[car][1] - room[car][0] < 0.2:
            raise InputError(f"the {'ego' if car == 'R' else 'human'}'s first edge {lane.getEdge().getID()} is "
                             "too short for a car to start on; start the route on a longer edge")
    v_lim = {"R": e_lane.getSpeed(), "H": h_lane.getSpeed()}
    ranges = fitted_ranges(v_lim, room, overrides or {})
    safe = ranges["safe"]
    depart = {car: (s_conf - sum(safe[f"d_{car}_m"]) / 2, sum(safe[f"v_{car}_mps"]) / 2)
              for car, s_conf in (("R", conflict.s_ego_m), ("H", conflict.s_human_m))}
    return Made(name, kind, conflict.point, goal, clearance, ranges,
                _routes_xml(name, ego_edges, human_edges, ego_lane, human_lane, v_lim, depart),
                _scenario_toml(name, kind, goal, clearance, ranges),
                _sumocfg_xml(name, lane_drop), _study_toml(name))


def write(made: Made, network: Path, out_dir: Path, overwrite: bool = False) -> list[Path]:
    """Check the scenario by loading it (SUMO reads the route file), then write its files (route file,
    scenario file, .sumocfg, a small study) into ``out_dir`` atomically; existing files are refused
    unless ``overwrite``."""
    out_dir = Path(out_dir)
    if not out_dir.is_dir():
        raise InputError(f"output folder {str(out_dir)!r} does not exist; create it or pass --out DIR")
    paths = [check_output_in(out_dir, f"{made.name}{ext}", (ext[ext.rfind("."):],), "scenario file")
             for ext in (".rou.xml", ".scenario.toml", ".sumocfg", ".study.toml")]
    for p in paths:
        if p.exists() and not overwrite:
            raise InputError(f"{str(p)} exists; pass --overwrite to replace it, or --out DIR / --name NAME")
    texts = (made.routes_xml, made.scenario_toml, made.sumocfg_xml, made.study_toml)
    with tempfile.TemporaryDirectory(prefix="sumo-ipl-scenario-") as tmp:
        for p, text in zip(paths, texts):
            (Path(tmp) / p.name).write_text(text.replace("@NETWORK@", str(network.resolve())), encoding="utf-8")
        load(network, scenario_file=Path(tmp) / paths[1].name)
    rel = Path(_relpath(network, out_dir))
    for p, text in zip(paths, texts):
        atomic_text(p, text.replace("@NETWORK@", rel.as_posix()))
    return paths


def _relpath(path: Path, start: Path) -> str:
    import os

    return os.path.relpath(Path(path).resolve(), Path(start).resolve())


def _routes_xml(name, ego_edges, human_edges, ego_lane, human_lane, v_lim, depart) -> str:
    common = 'vClass="passenger" length="5.00" width="1.80" accel="2.60" decel="4.50" emergencyDecel="9.00"'
    fixed = 'sigma="0" speedFactor="1" speedDev="0"'
    v_r, v_h = f"{v_lim['R']:.2f}", f"{v_lim['H']:.2f}"
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<!-- {name}: the ego and the human car with their vTypes, written by `sumo-ipl scenario`. Plain SUMO runs
     this file as it is (sumo -c {name}.sumocfg); sumo-ipl reads the vehicles as SUMO builds them and
     re-inserts both cars at each episode's sampled initial state. maxSpeed is each car's first-lane
     speed limit; the two SUMO-driven human types are the shipped scenarios' (docs/scenarios.md, "Scenario files"). -->
<routes xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/routes_file.xsd">
    <vType id="ego" {common} minGap="2.00" maxSpeed="{v_r}" {fixed} color="0,160,255"/>
    <vType id="human" {common} minGap="2.00" maxSpeed="{v_h}" {fixed} color="255,120,0"/>
    <vType id="human_aggressive" {common} minGap="1.00" maxSpeed="{v_h}" {fixed} tau="0.6"
           jmTimegapMinor="0.5" impatience="1.0" jmIgnoreFoeProb="1.0" jmIgnoreFoeSpeed="20"
           lcCooperative="0.0" lcAssertive="5" lcImpatience="1.0" color="255,0,0"/>
    <vType id="human_conservative" {common.replace('accel="2.60"', 'accel="1.50"')} minGap="2.50" maxSpeed="{v_h}" {fixed} tau="1.5"
           jmTimegapMinor="3.0" impatience="0.0" jmIgnoreFoeProb="0.0"
           lcCooperative="1.0" lcAssertive="1" lcImpatience="0.0" color="0,200,0"/>
    <route id="ego_route" edges="{' '.join(ego_edges)}"/>
    <route id="human_route" edges="{' '.join(human_edges)}"/>
    <vehicle id="ego" type="ego" route="ego_route" depart="0" departLane="{ego_lane}" departPos="{depart['R'][0]:.1f}" departSpeed="{depart['R'][1]:.1f}"/>
    <vehicle id="human" type="human" route="human_route" depart="0" departLane="{human_lane}" departPos="{depart['H'][0]:.1f}" departSpeed="{depart['H'][1]:.1f}"/>
</routes>
"""


def _scenario_toml(name, kind, goal, clearance, ranges) -> str:
    def block(setting):
        return "\n".join(f"{k} = [{lo!r}, {hi!r}]" for k, (lo, hi) in ranges[setting].items()
                         for lo, hi in [(float(lo), float(hi))])
    return f"""# Scenario description written by `sumo-ipl scenario` (format: docs/scenarios.md, "Scenario files"; the rule that
# chose the conflict kind, goal and ranges: docs/scenarios.md, "A scenario from any network"). Paths are relative
# to this file; distances [m] are to the colliding point, computed from the network's geometry.
name = "{name}"
network = "@NETWORK@"
routes = "{name}.rou.xml"
conflict = "{kind}"
goal = "{goal}"
goal_clearance_m = {float(clearance)!r}
step_length_s = 0.1         # SUMO step
decision_period_s = 0.5     # one planner decision, held for 5 SUMO steps
time_limit_s = 40.0         # an episode still running then ends as a timeout

[ego]
id = "ego"

[human]
id = "human"
vtype = "human"                              # when a learned policy drives it
vtype_aggressive = "human_aggressive"        # when SUMO drives it (--human sumo)
vtype_conservative = "human_conservative"

# Initial states are drawn uniformly from these ranges [low, high].
[settings.safe]
{block("safe")}

[settings.unsafe]
{block("unsafe")}
"""


def _study_toml(name) -> str:
    return f"""# A small study over scenario {name}, written by `sumo-ipl scenario` (format: sumo_ipl/study/config.py):
# `sumo-ipl eval {name}.study.toml --out DIR` once the models are trained into ../models
# (`sumo-ipl train --scenarios {name}.scenario.toml --out ../models`).
name = "{name}"
scenarios = ["{name}.scenario.toml"]
models = "../models"
settings = ["safe", "unsafe"]
planners = ["myopic", "heuristic", "ipl-g"]
runs = 20
seed = 2018
humans = ["table"]

[heuristic]
k = [1, 2]

[beta]
value = 0.5                 # the paper study's sweep chose 0.5 at the intersection and the merge
"""


#: The topic (``<input>``, ``<time>``, ...) of each option the written ``.sumocfg`` files hold, as SUMO's
#: schema (``data/xsd/sumoConfiguration.xsd``) and its ``--save-configuration`` group them; any other
#: option is a processing one (``collision.*``, ``time-to-teleport``, ``lateral-resolution``).
SUMOCFG_TOPICS = {"net-file": "input", "route-files": "input", "additional-files": "input",
                  "begin": "time", "end": "time", "step-length": "time",
                  "device.fcd-replay.files": "fcd_replay_device"}
SUMOCFG_ROOT = ('<sumoConfiguration xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" '
                'xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/sumoConfiguration.xsd">')


def sumocfg_body(options) -> list[str]:
    """The lines of a ``.sumocfg`` from its root on: ``options`` ((name, value) pairs) grouped under their
    topics in the schema's order (input, time, processing, devices), as SUMO's schema wants them."""
    from xml.sax.saxutils import quoteattr

    order = ("input", "time", "processing", "fcd_replay_device")
    groups: dict[str, list[str]] = {t: [] for t in order}
    for k, v in options:
        groups[SUMOCFG_TOPICS.get(k, "processing")].append(f"        <{k} value={quoteattr(str(v))}/>\n")
    lines = [SUMOCFG_ROOT + "\n"]
    for topic in order:
        if groups[topic]:
            lines += [f"    <{topic}>\n", *groups[topic], f"    </{topic}>\n"]
    return [*lines, "</sumoConfiguration>\n"]


def _sumocfg_xml(name, sublane) -> str:
    lateral = f'\n        <lateral-resolution value="{SUBLANE_RESOLUTION_M!r}"/>' if sublane else ""
    collision = "\n".join(f'        <{k} value="{v}"/>' for k, v in COLLISION_OPTIONS)
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<!-- {name} for plain SUMO: `sumo -c {name}.sumocfg` or `sumo-gui -c {name}.sumocfg` runs the route file's two
     cars with SUMO's own driver models, at the scenario's step length and with the collision settings
     sumo-ipl uses (docs/episodes.md, "Co-simulation"). Written by `sumo-ipl scenario`. -->
{SUMOCFG_ROOT}
    <input>
        <net-file value="@NETWORK@"/>
        <route-files value="{name}.rou.xml"/>
    </input>
    <time>
        <step-length value="0.1"/>
        <end value="40"/>
    </time>
    <processing>
{collision}
        <time-to-teleport value="-1"/>{lateral}
    </processing>
</sumoConfiguration>
"""


#: What a route file's demand is made of (``scenario --routes R`` keeps these elements of R).
DEMAND_TAGS = ("vType", "vTypeDistribution", "route", "routeDistribution", "vehicle", "trip", "flow", "person",
               "personFlow", "container", "containerFlow", "interval")
#: The ids the written route file gives its own elements, per kind.
OWN_IDS = {"vType": ("ego", "human", "human_aggressive", "human_conservative"),
           "route": ("ego_route", "human_route"), "vehicle": ("ego", "human")}


def with_demand(made: Made, routes: Path) -> Made:
    """``made`` with the demand of ``routes`` (its vTypes, routes, vehicles, trips, flows, ...) copied into
    the written route file after the ego and the human: plain SUMO and a warm-up (``run --begin S``) run the
    user's own traffic around them. An id of R that the written file uses for its own cars is refused."""
    import dataclasses

    try:
        root = ET.parse(routes).getroot()
    except ET.ParseError as exc:
        raise InputError(f"route file {str(routes)!r} is not XML ({exc}); fix it") from None
    kept = []
    for el in root:
        if el.tag not in DEMAND_TAGS:
            continue
        kind = "vehicle" if el.tag in ("vehicle", "trip", "flow") else el.tag
        if el.get("id") in OWN_IDS.get(kind, ()):
            raise InputError(f"route file {str(routes)!r} has a {el.tag} {el.get('id')!r}, an id the scenario's "
                             f"route file gives its own {kind}; rename it in {routes.name} (ids taken: "
                             f"{', '.join(OWN_IDS[kind])})")
        el.tail = None
        kept.append("    " + ET.tostring(el, encoding="unicode").strip())
    if not kept:
        return made
    demand = (f"    <!-- the demand of {routes.name} (SUMO-driven background traffic), copied by sumo-ipl scenario -->\n"
              + "\n".join(kept) + "\n")
    return dataclasses.replace(made, routes_xml=made.routes_xml.replace("</routes>\n", demand + "</routes>\n"))
