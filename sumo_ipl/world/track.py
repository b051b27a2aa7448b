"""A car's path as a polyline it can be moved along: where it is, and its footprint a distance further on.

A :class:`Track` is the chain of lane shapes of a car's route (internal "via" lanes included, as
:func:`sumo_ipl.world.geometry.route_path` finds it), read from the network with sumolib, extended by a
straight line at both ends. Arc positions ``s`` [m] are measured along the drawn shape (not in SUMO's
lane-length units, which may differ slightly); :meth:`Track.locate` converts a SUMO lane position.

A footprint on a track is SUMO's: the front bumper on the track (plus a lateral offset), the heading
the direction of the chord from the rear (``length`` back along the track) to the front. SUMO itself
orients a car that way in a bend (checked on a left turn: the angle it reports equals the chord's to
0.01 deg, not the lane's tangent), so a footprint moved along a track is what SUMO would draw.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import sumolib

from ..errors import TraceError
from .geometry import Path

#: Straight extension [m] of the track before its first and after its last point (and it goes on
#: straight beyond): a car that drives off its route's end keeps going straight.
EXTENSION_M = 100.0
#: A vertex where the shape turns by less than this [rad] (0.06 deg) is not a bend: netconvert's
#: coordinates are rounded to 1 cm, so "straight" shapes carry kinks of that order.
BEND_TOLERANCE_RAD = 1e-3


@dataclass(frozen=True, eq=False)
class Track:
    """A car's path as a polyline: vertices ``x``, ``y`` [m] at arc positions ``s`` [m]."""

    x: np.ndarray
    y: np.ndarray
    s: np.ndarray
    #: Arc position [m] where each lane starts, and its shape length over its SUMO length.
    lane_start_m: dict[str, float]
    lane_scale: dict[str, float]
    #: Arc positions [m] of the vertices where the track bends (sorted).
    bends_m: np.ndarray

    def locate(self, lane_ids, lane_pos_m) -> np.ndarray:
        """Arc positions [m] of SUMO lane positions (front bumpers) on this track."""
        lanes = [str(u) for u in lane_ids]
        missing = next((u for u in lanes if u not in self.lane_start_m), None)
        if missing is not None:
            raise TraceError(f"lane {missing!r} of the trace is not on the car's path; compute "
                             "TMTC along the paths of the scenario the trace was run in")
        start = np.array([self.lane_start_m[u] for u in lanes], dtype=np.float64)
        scale = np.array([self.lane_scale[u] for u in lanes], dtype=np.float64)
        return start + np.asarray(lane_pos_m, dtype=np.float64) * scale

    def point(self, s_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The track's point at arc positions ``s_m`` (straight on beyond either end)."""
        s, x, y = self.s, self.x, self.y
        if s_m.size and s_m.min() >= s[0] and s_m.max() <= s[-1]:
            before = after = 0.0  # (what the arrays below hold then: the same sums, fewer operations)
        else:
            before, after = np.minimum(s_m - s[0], 0.0), np.maximum(s_m - s[-1], 0.0)
        px = np.interp(s_m, s, x) + before * (x[1] - x[0]) / (s[1] - s[0]) + after * (x[-1] - x[-2]) / (s[-1] - s[-2])
        py = np.interp(s_m, s, y) + before * (y[1] - y[0]) / (s[1] - s[0]) + after * (y[-1] - y[-2]) / (s[-1] - s[-2])
        return px, py

    def pose(self, s_m: np.ndarray, length_m: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The track's point at ``s_m`` and the chord there, the unit vector from the track's point
        ``length_m`` behind ``s_m`` to the one at ``s_m``: (x, y, ux, uy)."""
        fx, fy = self.point(s_m)
        rx, ry = self.point(s_m - length_m)
        dx, dy = fx - rx, fy - ry
        norm = np.hypot(dx, dy)
        return fx, fy, dx / norm, dy / norm


def track(net: sumolib.net.Net, path: Path) -> Track:
    """The :class:`Track` of ``path`` in ``net``."""
    lanes = []
    for lane_id in path.lane_ids:
        lane = net.getLane(lane_id)
        # A car that moved to a neighbouring lane of a route edge (lane-switch) is located on it.
        siblings = [lane] if lane_id.startswith(":") else lane.getEdge().getLanes()
        lanes.append((lane_id, lane.getShape(), {s.getID(): (s.getShape(), s.getLength()) for s in siblings}))
    return from_shapes(lanes)


def from_shapes(lanes) -> Track:
    """A :class:`Track` from ``(lane_id, shape, {lane id: (shape, SUMO length)})`` per lane in driving
    order, the dict holding the lane itself and the lanes a car on it may be found on instead."""
    pts: list[tuple[float, float]] = []
    lane_start: dict[str, float] = {}
    lane_scale: dict[str, float] = {}
    s = 0.0
    for _, shape, siblings in lanes:
        pts.extend(shape if not pts else shape[1:])  # consecutive lanes share their end and start point
        for sib_id, (sib_shape, sib_len) in siblings.items():
            lane_start.setdefault(sib_id, s + EXTENSION_M)
            lane_scale.setdefault(sib_id, sumolib.geomhelper.polyLength(sib_shape) / sib_len if sib_len > 0 else 1.0)
        s += sumolib.geomhelper.polyLength(shape)
    xy = np.array(pts, dtype=np.float64)
    xy = xy[np.r_[True, np.hypot(*np.diff(xy, axis=0).T) > 1e-9]]  # drop repeated points
    head = xy[0] - EXTENSION_M * _unit(xy[1] - xy[0])
    tail = xy[-1] + EXTENSION_M * _unit(xy[-1] - xy[-2])
    xy = np.vstack([head, xy, tail])
    seg = np.diff(xy, axis=0)
    arc = np.r_[0.0, np.cumsum(np.hypot(seg[:, 0], seg[:, 1]))]
    heading = np.arctan2(seg[:, 0], seg[:, 1])
    turn = np.abs(np.angle(np.exp(1j * np.diff(heading))))
    return Track(xy[:, 0].copy(), xy[:, 1].copy(), arc, lane_start, lane_scale, arc[1:-1][turn > BEND_TOLERANCE_RAD])


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.hypot(v[0], v[1])
