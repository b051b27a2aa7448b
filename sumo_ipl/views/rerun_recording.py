"""A rerun recording of one episode: the network, both cars on the ``time_s`` timeline, and its time series.

Entity tree (rerun's conventions: ``world/...`` is space, ``plots/...`` are series; static data once):

| entity | archetype | what |
|---|---|---|
| ``world`` | ViewCoordinates (static) | SUMO's frame: x east, y north, z up [m] |
| ``world/lanes`` | LineStrips3D (static) | every lane's centreline from the .net.xml, lane-wide |
| ``world/conflict`` | Points3D (static) | the potential colliding point |
| ``world/ego``, ``world/human`` | Boxes3D | each car's footprint, turned to its heading; label = id and action / intention; the human coloured by the belief when there is one (as in sumo-gui) |
| ``plots/speed/{ego,human}`` | Scalars | speed [m/s] |
| ``plots/distance/{d_H,d_R}`` | Scalars | distance to the colliding point [m] |
| ``plots/tmtc/{tmtc,near_miss}`` | Scalars | TMTC [s] (finite values only) and the 1 s near-miss line |
| ``plots/accel/a_R`` | Scalars | the ego's commanded acceleration [m/s^2] |
| ``plots/action`` | StateChange | the ego's chosen action at each decision |
| ``plots/belief/{conservative,p_G}`` | Scalars | P(conservative) and p_G (when the planner reports them) |
| ``plots/bonus``, ``plots/plan_time`` | Scalars | exploration bonus, planner wall time [s] (when present) |

Boxes3D is used because Boxes2D has no rotation in rerun-sdk 0.41; the default blueprint shows the
world in a 3D view looking straight down (north up), next to the time-series panels.
The recording is built from a finished trace, so the same code writes a file, feeds a spawned
viewer, or records a trace loaded from disk.
"""

from __future__ import annotations

import functools
import math
import os
import sys
import uuid
from pathlib import Path
from typing import Mapping

import numpy as np
import pandas as pd
import rerun as rr
import rerun.blueprint as rrb
import sumolib

from ..errors import InputError
from ..cosim.trace_file import require_columns
from ..files import atomic_file, check_output
from .gui import belief_rgba
from ..cosim.metrics import NEAR_MISS_THRESHOLD_S
from ..world.scenario import Scenario
from ..world.state import human_column, human_role

APPLICATION_ID = "sumo-ipl"
TIMELINE = "time_s"
CARS = ("ego", "human")
#: Planner columns that get their own series when the trace has them (IPL planners).
PLANNER_SERIES = {
    "belief_conservative": "plots/belief/conservative",
    "p_G": "plots/belief/p_G",
    "bonus": "plots/bonus",
    "plan_time_s": "plots/plan_time",
}
REQUIRED_COLUMNS = ("time_s", "decision", "action_R", "intention", "d_H_m", "d_R_m", "tmtc_s", "a_R_mps2",
                    *(f"{c}_{q}" for c in CARS for q in ("x_m", "y_m", "angle_deg", "speed_mps",
                                                          "length_m", "width_m")))
CAR_HEIGHT_M = 1.5  # box height [m]; only for the look of the 3D view
EGO_RGB = (0, 160, 255)
HUMAN_RGB = (255, 120, 0)
LANE_RGBA = (90, 90, 90, 255)
CONFLICT_RGB = (230, 0, 0)


def box_pose(x_m: float, y_m: float, angle_deg: float, length_m: float) -> tuple[tuple[float, float], float]:
    """(centre, counter-clockwise rotation from +x [deg]) of a car's footprint.

    SUMO's position is the front-bumper centre and its angle the heading (0 = north, clockwise), so
    the heading vector is (sin a, cos a), the centre lies half a length behind the bumper, and the
    box's length axis (+x) must be turned by 90 - a degrees.
    """
    rad = math.radians(angle_deg)
    hx, hy = math.sin(rad), math.cos(rad)
    return (x_m - 0.5 * length_m * hx, y_m - 0.5 * length_m * hy), 90.0 - angle_deg


@functools.lru_cache(maxsize=8)
def lane_shapes(network_path: str | Path) -> dict[str, tuple[list[tuple[float, float]], float]]:
    """Every lane of a network (internal lanes included): id -> (centreline [m], width [m])."""
    net = sumolib.net.readNet(str(network_path), withInternal=True)
    return {lane.getID(): ([tuple(p[:2]) for p in lane.getShape()], lane.getWidth())
            for edge in net.getEdges(withInternal=True) for lane in edge.getLanes()}


def check_rrd_path(path: str | Path) -> Path:
    """Validate a recording path before any simulation: ``.rrd`` in an existing folder."""
    return check_output(path, (".rrd",), "rerun recording")


def has_display() -> bool:
    """Can a window open here? Linux/BSD need an X or Wayland display; macOS and Windows always can."""
    if not sys.platform.startswith(("linux", "freebsd")):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def blueprint(trace: pd.DataFrame, scenario: Scenario | None = None) -> rrb.Blueprint:
    """The default layout: the top-down map and the action timeline left, the time series right."""
    eye = None
    if scenario is not None:
        (x0, y0), (x1, y1) = _bounds(scenario)
        cx, cy = 0.5 * (x0 + x1), 0.5 * (y0 + y1)
        height = 0.9 * max(x1 - x0, y1 - y0, 20.0)
        # an orbital eye straight above the network, a hair south so that "up" (north) is defined
        eye = rrb.EyeControls3D(kind=rrb.Eye3DKind.Orbital, position=[cx, cy - 1e-3 * height, height],
                                look_target=[cx, cy, 0.0], eye_up=[0.0, 0.0, 1.0])
    series = [
        rrb.TimeSeriesView(origin="plots/speed", name="speed [m/s]"),
        rrb.TimeSeriesView(origin="plots/distance", name="distance to colliding point [m]"),
        rrb.TimeSeriesView(origin="plots/tmtc", name="TMTC [s]"),
    ]
    if "belief_conservative" in trace or "p_G" in trace:
        series.append(rrb.TimeSeriesView(origin="plots/belief", name="belief / p_G",
                                         axis_y=rrb.ScalarAxis(range=(0.0, 1.0))))
    extra = [rrb.TimeSeriesView(origin="plots/accel", name="a_R [m/s^2]")]
    extra += [rrb.TimeSeriesView(origin=PLANNER_SERIES[c], name=c) for c in ("bonus", "plan_time_s") if c in trace]
    series.append(rrb.Tabs(*extra))
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(
                rrb.Spatial3DView(origin="world", name="map (top-down)", eye_controls=eye, line_grid=False),
                rrb.StateTimelineView(origin="plots/action", name="ego action"),
                row_shares=[4, 1],
            ),
            rrb.Vertical(*series),
            column_shares=[3, 2],
        ),
        collapse_panels=True,
    )


def human_roles(trace: pd.DataFrame) -> list[str]:
    """The humans of a trace: ``human``, then ``human2``, ``human3``, ... as far as their columns go."""
    roles = ["human"]
    while f"{human_role(len(roles))}_x_m" in trace:
        roles.append(human_role(len(roles)))
    return roles


def record(trace: pd.DataFrame, scenario: Scenario | None, rec: rr.RecordingStream,
           ids: Mapping[str, str] | None = None) -> None:
    """Log one episode's trace (and, given its scenario, the network) into ``rec``: every human's car,
    speed, distance, TMTC and the planner's belief about it."""
    require_columns(trace, REQUIRED_COLUMNS)
    roles = human_roles(trace)
    cars = ("ego", *roles)
    if ids is None:
        ids = ({"ego": scenario.ego.id, **{r: v.human.id for r, v in zip(roles, scenario.pairs)}} if scenario
               else {c: c for c in cars})
    ids = {**{c: c for c in cars}, **ids}
    times = rr.TimeColumn(TIMELINE, duration=trace["time_s"].to_numpy(dtype=float))
    rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    if scenario is not None:
        _log_network(rec, scenario)
    for car, rgb in zip(cars, (EGO_RGB, *(HUMAN_RGB,) * len(roles))):
        _log_car(rec, trace, car, rgb, roles, ids[car], times)
    _log_series(rec, trace, roles)
    _log_actions(rec, trace)


def _log_network(rec: rr.RecordingStream, scenario: Scenario) -> None:
    """The static map: every lane's centreline, lane-wide, and each pair's potential colliding point."""
    lanes = lane_shapes(scenario.network_path)
    rec.log("world/lanes", rr.LineStrips3D(
        [[(x, y, 0.0) for x, y in shape] for shape, _ in lanes.values()],
        radii=[0.5 * w for _, w in lanes.values()], colors=LANE_RGBA, labels=list(lanes),
        show_labels=False), static=True)
    points = [v.conflict.point for v in scenario.pairs]
    rec.log("world/conflict", rr.Points3D([(px, py, 0.05) for px, py in points], radii=0.6, colors=CONFLICT_RGB,
                                         labels=["potential colliding point"] * len(points)), static=True)


def _log_car(rec: rr.RecordingStream, trace: pd.DataFrame, car: str, rgb: tuple[int, int, int],
             roles: list[str], car_id: str, times: rr.TimeColumn) -> None:
    """One car's footprint box over the timeline: the ego labelled by its action, a human by its
    intention and coloured by the belief about it when the trace has one (as in sumo-gui)."""
    poses = [box_pose(x, y, a, ln) for x, y, a, ln in zip(
        trace[f"{car}_x_m"], trace[f"{car}_y_m"], trace[f"{car}_angle_deg"], trace[f"{car}_length_m"])]
    centres = np.array([(cx, cy, 0.5 * CAR_HEIGHT_M) for (cx, cy), _ in poses])
    half = np.column_stack([0.5 * trace[f"{car}_length_m"], 0.5 * trace[f"{car}_width_m"],
                            np.full(len(trace), 0.5 * CAR_HEIGHT_M)])
    colours = None
    if car == "ego":
        labels = [f"{car_id}: {a}" if a else car_id for a in trace["action_R"].fillna("").astype(str)]
    else:
        i = roles.index(car)
        labels = [f"{car_id} ({it})" for it in trace[human_column("intention", i)].astype(str)]
        belief = human_column("belief_conservative", i)
        if belief in trace:  # coloured as in sumo-gui: red aggressive .. green conservative
            held = pd.to_numeric(trace[belief], errors="coerce").ffill()
            colours = [belief_rgba(None if math.isnan(p) else p) for p in held]
    static = {"colors": rgb} if colours is None else {}  # a static colour would hide the temporal ones
    rec.log(f"world/{car}", rr.Boxes3D.from_fields(fill_mode="solid", show_labels=True, **static), static=True)
    rec.send_columns(f"world/{car}", indexes=[times], columns=rr.Boxes3D.columns(
        centers=centres, half_sizes=half,
        rotation_axis_angles=[rr.RotationAxisAngle(axis=(0, 0, 1), degrees=deg) for _, deg in poses],
        labels=labels, **({"colors": colours} if colours is not None else {})))


def _log_series(rec: rr.RecordingStream, trace: pd.DataFrame, roles: list[str]) -> None:
    """The time series: speeds, distances, TMTC with the near-miss line, a_R and the planner's columns."""
    _series(rec, trace, "plots/speed/ego", "ego_speed_mps", "ego", EGO_RGB)
    _series(rec, trace, "plots/distance/d_R", "d_R_m", "d_R (ego)", EGO_RGB)
    for i, role in enumerate(roles):
        _series(rec, trace, f"plots/speed/{role}", f"{role}_speed_mps", role, HUMAN_RGB)
        _series(rec, trace, f"plots/distance/d_H{'' if i == 0 else i + 1}", human_column("d_H_m", i),
                f"d_H ({role})", HUMAN_RGB)
        _series(rec, trace, f"plots/tmtc/{human_column('tmtc', i)}", human_column("tmtc_s", i),
                "TMTC" if i == 0 else f"TMTC ({role})", (120, 0, 200))
        if i and human_column("belief_conservative", i) in trace:
            _series(rec, trace, f"plots/belief/conservative_{role}", human_column("belief_conservative", i),
                    f"belief_conservative ({role})", None)
    t = trace["time_s"].to_numpy(dtype=float)
    rec.log("plots/tmtc/near_miss", rr.SeriesLines(names=f"near miss ({NEAR_MISS_THRESHOLD_S:g} s)",
                                                   colors=CONFLICT_RGB), static=True)
    rec.send_columns("plots/tmtc/near_miss", indexes=[rr.TimeColumn(TIMELINE, duration=[t[0], t[-1]])],
                     columns=rr.Scalars.columns(scalars=[NEAR_MISS_THRESHOLD_S] * 2))
    _series(rec, trace, "plots/accel/a_R", "a_R_mps2", "a_R", EGO_RGB)
    for column, entity in PLANNER_SERIES.items():
        if column in trace:
            _series(rec, trace, entity, column, column, None)


def _log_actions(rec: rr.RecordingStream, trace: pd.DataFrame) -> None:
    """The ego's chosen action as a state change at each decision that chose one."""
    t = trace["time_s"].to_numpy(dtype=float)
    changed = trace["decision"].ne(trace["decision"].shift()) & trace["action_R"].fillna("").astype(bool)
    if changed.any():
        rec.send_columns("plots/action", indexes=[rr.TimeColumn(TIMELINE, duration=t[changed.to_numpy()])],
                         columns=rr.StateChange.columns(state=trace.loc[changed, "action_R"].astype(str).tolist()))


def write_rrd(trace: pd.DataFrame, scenario: Scenario | None, path: str | Path) -> Path:
    """Write the recording to ``path`` (.rrd) atomically: a failed write leaves nothing behind."""
    path = check_rrd_path(path)
    require_columns(trace, REQUIRED_COLUMNS)
    with atomic_file(path) as tmp:
        rec = _stream()
        try:
            rec.save(tmp, default_blueprint=blueprint(trace, scenario))
            record(trace, scenario, rec)
            rec.flush()
        finally:
            rec.disconnect()  # closes the file
    return path


def spawn_viewer(trace: pd.DataFrame, scenario: Scenario | None) -> None:
    """Open the rerun viewer (a separate process) and send it the recording."""
    if not has_display():
        raise InputError("the rerun viewer needs a display and none is set (no DISPLAY); drop --rerun-spawn "
                         "and open the --rerun OUT.rrd file where there is one (`rerun OUT.rrd`)")
    require_columns(trace, REQUIRED_COLUMNS)
    rec = _stream()
    try:
        rr.spawn(recording=rec, default_blueprint=blueprint(trace, scenario), executable_path=viewer_executable())
    except RuntimeError as exc:
        raise InputError(f"the rerun viewer could not be started ({str(exc).strip().splitlines()[0]}); "
                         "write --rerun OUT.rrd and open it with `rerun OUT.rrd`") from None
    try:
        record(trace, scenario, rec)
        rec.flush(timeout_sec=20.0)
    except RuntimeError as exc:  # e.g. the viewer started but could not open a window (no GPU)
        raise InputError(f"the rerun viewer did not take the recording ({str(exc).strip().splitlines()[0]}); "
                         "write --rerun OUT.rrd and open it with `rerun OUT.rrd`") from None
    finally:
        rec.disconnect()


def viewer_executable() -> str | None:
    """The viewer binary of the installed rerun-sdk (its ``rerun_cli`` package), found even when the
    virtualenv's ``bin`` is not on PATH; None: search PATH."""
    try:
        import rerun_cli
    except ImportError:
        return None
    exe = Path(rerun_cli.__file__).parent / ("rerun.exe" if sys.platform.startswith("win") else "rerun")
    return str(exe) if exe.is_file() else None


def _stream() -> rr.RecordingStream:
    # not the global recording: each episode its own stream, so tests and studies can make many
    return rr.RecordingStream(APPLICATION_ID, recording_id=uuid.uuid4())


def _series(rec: rr.RecordingStream, trace: pd.DataFrame, entity: str, column: str, name: str,
            rgb: tuple[int, int, int] | None) -> None:
    values = pd.to_numeric(trace[column], errors="coerce").to_numpy(dtype=float)
    keep = np.isfinite(values)  # NaN: not a decision row; inf: TMTC "never touch" (no point to plot)
    rec.log(entity, rr.SeriesLines(names=name, **({"colors": rgb} if rgb else {})), static=True)
    if keep.any():
        rec.send_columns(entity, indexes=[rr.TimeColumn(TIMELINE, duration=trace["time_s"].to_numpy(float)[keep])],
                         columns=rr.Scalars.columns(scalars=values[keep]))


def _bounds(scenario: Scenario) -> tuple[tuple[float, float], tuple[float, float]]:
    pts = [p for shape, _ in lane_shapes(scenario.network_path).values() for p in shape]
    xs, ys = [p[0] for p in pts], [p[1] for p in pts]
    return (min(xs), min(ys)), (max(xs), max(ys))
