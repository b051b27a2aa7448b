"""Exporting a trace for other tools: SUMO's FCD XML (read by sumolib and traceExporter), a replay for
plain sumo / sumo-gui, Parquet, CSV.

FCD ("floating car data") is what ``sumo --fcd-output`` writes: one ``<timestep time="..">`` per
step holding one ``<vehicle id x y angle type speed pos lane slope/>`` per car, with SUMO's meaning
of every attribute (x, y = front-bumper centre [m]; angle = heading [deg], 0 = north, clockwise;
pos = front bumper along the lane [m]). A replay is a ``.sumocfg`` that plain ``sumo -c`` or
``sumo-gui -c`` runs: the FCD file driven by SUMO's fcd-replay device (``--device.fcd-replay.files``,
which moves every vehicle of the file along its recorded trajectory), the vehicle types in an
additional file beside it, and the episode's step length, end and collision options. Every write is atomic (temporary file + ``os.replace``), so
an error leaves no half-written file; :func:`export` is what ``sumo-ipl export`` and a study call.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Iterable, Mapping
from xml.sax.saxutils import quoteattr

import pandas as pd

from ..cosim import trace_file
from ..cosim.trace_file import require_columns
from ..errors import InputError
from ..files import atomic_file, check_output
from ..world.scenario import Scenario
from ..world.scenario_from_network import sumocfg_body
from ..world.sumo import COLLISION_OPTIONS, SUBLANE_RESOLUTION_M

CARS = ("ego", "human")
#: ``--format`` -> the file ending it writes.
FORMATS = {"fcd": ".fcd.xml", "replay": ".replay.sumocfg", "parquet": ".parquet", "csv": ".csv"}
#: How far a car's front bumper may lie from the centre line of the lane the trace names [m] (a lane's
#: width: a sublane switch moves it half a lane over before its lane changes).
OFF_LANE_M = 3.2
FCD_COLUMNS = ("time_s", *(f"{c}_{q}" for c in CARS for q in ("x_m", "y_m", "angle_deg", "speed_mps", "lane")))


def default_output(trace_path: str | Path, fmt: str) -> Path:
    """Where ``sumo-ipl export TRACE --format FMT`` writes without ``-o``: next to the trace."""
    trace_path = Path(trace_path)
    return trace_path.with_name(trace_path.name.removesuffix(trace_path.suffix) + _ending(fmt))


def export(trace: pd.DataFrame, path: str | Path, fmt: str, scenario: Scenario | None = None,
           meta: trace_file.TraceMeta | None = None) -> Path:
    """Write ``trace`` to ``path`` as ``fmt`` (fcd, replay, parquet or csv); ``scenario`` refines the FCD;
    ``meta`` (the trace's metadata) goes with a Parquet or CSV copy."""
    _ending(fmt)
    if fmt == "fcd":
        return to_fcd(trace, path, scenario=scenario)
    if fmt == "replay":
        return to_replay(trace, path, scenario)
    path = Path(path)
    if path.suffix.lower() != FORMATS[fmt]:
        raise InputError(f"output {str(path)!r} must end in {FORMATS[fmt]} for --format {fmt}")
    return trace_file.save(trace, path, timing=True, meta=meta)  # keep every column, plan_time_s included


def to_fcd(trace: pd.DataFrame, path: str | Path, *, scenario: Scenario | None = None,
           vehicle_ids: Mapping[str, str] | None = None, vtypes: Mapping[str, str] | None = None,
           precision: int = 2) -> Path:
    """Write ``trace`` as SUMO FCD XML (as ``sumo --fcd-output`` would, ``--precision`` digits).

    Vehicle ids and vTypes come from ``vehicle_ids``/``vtypes`` (role ``ego``/``human`` -> name),
    else from ``scenario`` (the human's vType is the SUMO-driven one of its intention when the
    trace shows SUMO drove it), else they are the role names. ``pos`` is the trace's
    ``{car}_lane_pos_m`` column when present, else it is measured on the scenario's network; without
    either it is left out (``sumolib.output.parse`` and traceExporter read the file without it).
    """
    path = check_xml_path(path)
    require_columns(trace, FCD_COLUMNS)
    ids = dict(vehicle_ids or ({"ego": scenario.ego.id, "human": scenario.human.id} if scenario else {c: c for c in CARS}))
    types = dict(vtypes or _vtypes(trace, scenario))
    measured = _on_network(trace, scenario) if scenario is not None else {}
    pos = {car: trace[f"{car}_lane_pos_m"].astype(float).tolist() if f"{car}_lane_pos_m" in trace
           else measured.get(car) for car in CARS}
    # a human that left the network after its conflict (``human_left``) is no longer listed, as in SUMO's own
    # FCD output of a vehicle that has arrived
    gone = {car: trace[f"{car}_left"].astype(bool).tolist() if f"{car}_left" in trace else None for car in CARS}
    f = f"{{:.{precision}f}}"
    fmt_time = "{:.2f}" if precision <= 2 else f  # SUMO writes times with 2 decimals at least

    def timesteps():
        yield '<?xml version="1.0" encoding="UTF-8"?>\n'
        yield "<!-- written by sumo-ipl export (sumo_ipl.views.export.to_fcd) from a co-simulation trace -->\n"
        yield ('<fcd-export xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" '
               'xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/fcd_file.xsd">\n')
        cols = {c: trace[c].tolist() for c in FCD_COLUMNS}
        for i, t in enumerate(cols["time_s"]):
            yield f'    <timestep time="{fmt_time.format(t)}">\n'
            for car in CARS:
                if gone[car] is not None and gone[car][i]:
                    continue
                attrs = [("id", ids[car]), ("x", f.format(cols[f"{car}_x_m"][i])),
                         ("y", f.format(cols[f"{car}_y_m"][i])), ("angle", f.format(cols[f"{car}_angle_deg"][i])),
                         ("type", types[car]), ("speed", f.format(cols[f"{car}_speed_mps"][i]))]
                if pos[car] is not None:
                    attrs.append(("pos", f.format(pos[car][i])))
                attrs += [("lane", str(cols[f"{car}_lane"][i])), ("slope", f.format(0.0))]
                yield "        <vehicle " + " ".join(f"{k}={quoteattr(str(v))}" for k, v in attrs) + "/>\n"
            yield "    </timestep>\n"
        yield "</fcd-export>\n"

    return _atomic_write(path, timesteps())


def replay_paths(config: str | Path) -> tuple[Path, Path, Path]:
    """(``X.sumocfg``, ``X.fcd.xml``, ``X.vtypes.add.xml``): the files a replay writes, all checked."""
    config = check_output(config, (".sumocfg",), "replay configuration")
    stem = config.name.removesuffix(config.suffix)
    fcd = check_output(config.with_name(f"{stem}.fcd.xml"), (".xml",), "replay FCD file")
    types = check_output(config.with_name(f"{stem}.vtypes.add.xml"), (".xml",), "replay vType file")
    return config, fcd, types


def to_replay(trace: pd.DataFrame, path: str | Path, scenario: Scenario | None) -> Path:
    """Write a replay of ``trace`` for plain SUMO: ``path`` (a ``.sumocfg``) plus the FCD file and the
    vType file beside it (:func:`replay_paths`); all three or none."""
    if scenario is None:
        raise InputError("a replay needs the trace's scenario and its metadata names none (an older trace); pass "
                         "--scenario FILE (e.g. routes/intersection.scenario.toml) or --network NET")
    config, fcd, types = replay_paths(path)
    require_columns(trace, ("time_s",))
    dt = scenario.step_length_s
    written: list[Path] = []
    try:
        # 4 digits, not 2: a car 1 mm past a junction's edge, rounded onto it, lies as near the internal lane
        # as the next one, and SUMO's moveToXY takes the one it meets first on the route
        written.append(to_fcd(_out_of_the_junction(trace, scenario, dt), fcd, scenario=scenario, precision=4))
        written.append(_atomic_write(types, _vtypes_file(scenario)))
        rel = lambda p: os.path.relpath(Path(p).resolve(), config.resolve().parent)  # noqa: E731  (SUMO reads paths relative to the config)
        options = [("net-file", rel(scenario.network_path)), ("additional-files", types.name),
                   ("begin", "0"), ("step-length", repr(dt)), ("end", f"{float(trace['time_s'].iloc[-1]) + dt:.2f}"),
                   ("device.fcd-replay.files", fcd.name), *COLLISION_OPTIONS]
        if scenario.lane_switch:
            options.append(("lateral-resolution", repr(SUBLANE_RESOLUTION_M)))
        lines = ['<?xml version="1.0" encoding="UTF-8"?>\n',
                 f"<!-- a replay of one sumo-ipl episode ({scenario.name}): `sumo -c {config.name}` or "
                 f"`sumo-gui -c {config.name}` moves the cars along the trace's trajectories ({fcd.name}) "
                 "with SUMO's fcd-replay device -->\n",
                 *sumocfg_body(options)]
        return _atomic_write(config, lines)
    except BaseException:
        for p in written:
            p.unlink(missing_ok=True)
        raise


def _out_of_the_junction(trace: pd.DataFrame, scenario: Scenario, dt: float) -> pd.DataFrame:
    """The trace for the replay's FCD file: ``trace`` itself, plus one row a step after its end when a car
    ends inside a junction (on an internal lane), which puts that car at the start of the lane the junction
    leads to (the other car repeats its last row).

    Why: the fcd-replay device gives each vehicle a route of the normal edges its FCD lanes lie on
    (internal ones left out) and moves it every step with ``moveToXY(..., keepRoute=7)``, which keeps
    the vehicle on that route. A car whose trace ends inside the junction (the human entering it as
    the ego reaches its goal) would have a route that stops at its approach edge; the internal lane
    leads off that route, so SUMO leaves the car at the end of the approach lane (lane and pos stuck
    there, x/y still the trace's) instead of on the internal lane; right of way plays no part (speed
    mode 0). The extra row adds the edge after the junction to the route. It lies at the replay's
    ``end``, so it is never replayed: the replay shows the trace's steps only.
    """
    require_columns(trace, FCD_COLUMNS)
    import sumolib

    net = sumolib.net.readNet(str(scenario.network_path), withInternal=True)
    last = trace.iloc[-1].copy()
    extended = False
    for car in CARS:
        try:
            lane = net.getLane(str(last[f"{car}_lane"]))
        except KeyError:
            continue  # to_fcd says which lane the network lacks
        while lane.getEdge().getFunction() == "internal" and lane.getOutgoing():
            lane = lane.getOutgoing()[0].getToLane()
        if lane.getID() == last[f"{car}_lane"]:
            continue
        (x0, y0), (x1, y1) = lane.getShape()[:2]
        last[[f"{car}_lane", f"{car}_x_m", f"{car}_y_m"]] = [lane.getID(), x0, y0]
        last[f"{car}_angle_deg"] = math.degrees(math.atan2(x1 - x0, y1 - y0)) % 360.0  # 0 = north, clockwise
        if f"{car}_lane_pos_m" in trace:
            last[f"{car}_lane_pos_m"] = 0.0
        extended = True
    if not extended:
        return trace
    last["time_s"] = round(float(last["time_s"]) + dt, 6)
    return pd.concat([trace, last.to_frame().T.astype(trace.dtypes.to_dict())], ignore_index=True)


def _vtypes_file(scenario: Scenario) -> list[str]:
    """The route file's vTypes (and nothing else: the replay brings its own vehicles) as an additional file."""
    import xml.etree.ElementTree as ET

    types = ET.parse(scenario.routes_path).getroot().iter("vType")
    return ['<?xml version="1.0" encoding="UTF-8"?>\n',
            f"<!-- the vTypes of {scenario.routes_path.name}, for a replay -->\n"
            '<additional xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" '
            'xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/additional_file.xsd">\n',
            *(f"    {ET.tostring(vt, encoding='unicode').strip()}\n" for vt in types), "</additional>\n"]


def check_xml_path(path: str | Path) -> Path:
    """Validate an FCD output path: ``.xml`` (``.fcd.xml`` by convention) in an existing folder."""
    return check_output(path, (".xml",), "FCD file")


def _ending(fmt: str) -> str:
    try:
        return FORMATS[fmt]
    except KeyError:
        raise InputError(f"unknown export format {fmt!r}; use one of {', '.join(FORMATS)}") from None


def _vtypes(trace: pd.DataFrame, scenario: Scenario | None) -> dict[str, str]:
    if scenario is None:
        return {c: c for c in CARS}
    human = scenario.human_vtype
    sumo_drove = "a_H_mps2" in trace and trace["a_H_mps2"].isna().all()  # cosim: a_H is NaN when SUMO drives
    if sumo_drove and "intention" in trace:
        human = scenario.human_sumo_vtypes.get(str(trace["intention"].iloc[0]), human)
    return {"ego": scenario.ego.vtype, "human": human}


def _on_network(trace: pd.DataFrame, scenario: Scenario) -> dict[str, list[float]]:
    """Each car's front bumper along its lane, measured on the scenario's network; a lane the network
    lacks, or a car more than :data:`OFF_LANE_M` from its lane, means the trace ran on another network
    (InputError), whether or not the trace has its own lane positions."""
    import sumolib

    net = sumolib.net.readNet(str(scenario.network_path), withInternal=True)
    where = f"network {scenario.network_path.name}"
    out = {}
    for car in CARS:
        out[car] = []
        for t, lane_id, x, y in zip(trace["time_s"], trace[f"{car}_lane"], trace[f"{car}_x_m"], trace[f"{car}_y_m"]):
            try:
                lane = net.getLane(str(lane_id))
            except KeyError:
                raise InputError(f"lane {lane_id!r} of the trace is not in {where}; give the network the trace "
                                 "was run on (--network)") from None
            s, off = lane.getClosestLanePosAndDist((x, y))
            if not off <= OFF_LANE_M:
                raise InputError(f"the trace's {car} is {off:.1f} m off lane {lane_id!r} of {where} at t = {t:g} s; "
                                 "give the network the trace was run on (--network)")
            out[car].append(min(max(s, 0.0), lane.getLength()))
    return out


def _atomic_write(path: Path, chunks: Iterable[str]) -> Path:
    with atomic_file(path) as tmp, open(tmp, "w", encoding="utf-8") as fh:
        for chunk in chunks:
            fh.write(chunk)
    return path


