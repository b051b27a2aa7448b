"""The potential colliding point of a scenario and each car's distance to it, from the network's geometry.

Nothing here is typed-in coordinates: the point comes from the lane shapes and connections of the
``.net.xml`` (read with sumolib), so a rebuilt or edited network stays right. Two kinds exist:

- ``path_crossing`` (intersection, lane-merge): each car's path is the chain of lanes it drives,
  internal junction ("via") lanes included; the colliding point is the first point along the ego's
  path where the two paths' centrelines meet. For a crossing that is where they cross inside the
  junction; for a merge it is where the two via lanes join the common lane.
- ``lane_end`` (lane-switch): the ego's lane ends (a lane drop); the colliding point is the end of
  the ego's lane, projected onto the human's lane. d_R is then the distance the ego has left to switch
  and d_H - d_R the longitudinal gap to the human.

A path position ``s`` [m] is the distance along a path from its start (start of the first lane);
a car's distance to the colliding point is ``d = s_conflict - s_car`` (negative once past it).
"""

from __future__ import annotations

from dataclasses import dataclass

import sumolib
from sumolib import geomhelper

from ..errors import InputError

Point = tuple[float, float]


@dataclass(frozen=True)
class Path:
    """The lanes a car drives along its route, in order, with the path position where each starts."""

    lane_ids: tuple[str, ...]
    start_lane_id: str
    offsets_m: dict[str, float]
    shape: tuple[Point, ...]

    def s_of(self, lane_id: str, lane_pos_m: float) -> float:
        """Path position [m] of a point ``lane_pos_m`` along lane ``lane_id``."""
        try:
            return self.offsets_m[lane_id] + lane_pos_m
        except KeyError:
            raise InputError(
                f"lane {lane_id!r} is not on this car's path {self.lane_ids}; "
                "check that the route file matches the network"
            ) from None


@dataclass(frozen=True)
class Conflict:
    """The potential colliding point and its path position along the ego's and the human's path."""

    point: Point
    s_ego_m: float
    s_human_m: float


def route_path(net: sumolib.net.Net, edge_ids: list[str], first_lane_index: int) -> Path:
    """The lane chain (internal lanes included) a car follows along ``edge_ids`` from its start lane.

    Every lane of a route edge maps to that edge's offset, so a car that changes lanes on a straight
    multi-lane edge (lane-switch) keeps a valid path position.
    """
    try:
        edges = [net.getEdge(e) for e in edge_ids]
    except KeyError as exc:
        raise InputError(f"route edge {exc} is not in the network; fix the route file's edges") from None
    lane = start = _lane(edges[0], first_lane_index)
    chain = [lane]
    for nxt in edges[1:]:
        conns = [c for c in lane.getOutgoing() if c.getToLane().getEdge() is nxt]
        if not conns:  # the route needs a lane change first (lane-switch): use a lane that continues
            for sib in lane.getEdge().getLanes():
                conns = [c for c in sib.getOutgoing() if c.getToLane().getEdge() is nxt]
                if conns:
                    chain[-1] = sib
                    break
        if not conns:
            raise InputError(
                f"lane {lane.getID()} has no connection to edge {nxt.getID()}; the route "
                "does not fit the network (fix the route's edges or departLane)"
            )
        conn = conns[0]
        via_id = conn.getViaLaneID()
        while via_id:  # a connection may pass through several internal lanes
            via = net.getLane(via_id)
            chain.append(via)
            outs = via.getOutgoing()
            via_id = outs[0].getViaLaneID() if outs else ""
        lane = conn.getToLane()
        chain.append(lane)
    offsets: dict[str, float] = {}
    shape: list[Point] = []
    s = 0.0
    for ln in chain:
        siblings = ln.getEdge().getLanes() if not ln.getID().startswith(":") else [ln]
        for sib in siblings:
            offsets.setdefault(sib.getID(), s)
        shape.extend(ln.getShape() if not shape else ln.getShape()[1:])
        s += ln.getLength()
    return Path(tuple(ln.getID() for ln in chain), start.getID(), offsets, tuple(shape))


def _lane(edge, index: int):
    lanes = edge.getLanes()
    if not 0 <= index < len(lanes):
        raise InputError(
            f"edge {edge.getID()} has {len(lanes)} lane(s), no lane index {index}; fix departLane"
        )
    return lanes[index]


def _s_along(net: sumolib.net.Net, path: Path, point: Point) -> float:
    """Path position of the point of ``path`` nearest to ``point``, in SUMO lane-length units."""
    best = None
    for lane_id in path.lane_ids:
        lane = net.getLane(lane_id)
        shape = lane.getShape()
        pos, dist = geomhelper.polygonOffsetAndDistanceToPoint(point, shape, perpendicular=False)
        if best is None or dist < best[0] - 1e-9:
            shape_len = geomhelper.polyLength(shape)
            # SUMO positions are in units of the lane's length attribute, not its drawn shape.
            scale = lane.getLength() / shape_len if shape_len > 0 else 1.0
            best = (dist, path.offsets_m[lane_id] + pos * scale)
    return best[1]


def _segment_intersection(p1: Point, p2: Point, q1: Point, q2: Point) -> Point | None:
    (x1, y1), (x2, y2), (x3, y3), (x4, y4) = p1, p2, q1, q2
    den = (x2 - x1) * (y4 - y3) - (y2 - y1) * (x4 - x3)
    if abs(den) < 1e-12:
        return None
    t = ((x3 - x1) * (y4 - y3) - (y3 - y1) * (x4 - x3)) / den
    u = ((x3 - x1) * (y2 - y1) - (y3 - y1) * (x2 - x1)) / den
    eps = 1e-9
    if -eps <= t <= 1 + eps and -eps <= u <= 1 + eps:
        return (x1 + t * (x2 - x1), y1 + t * (y2 - y1))
    return None


def path_crossing(net: sumolib.net.Net, ego: Path, human: Path) -> Conflict:
    """The first point along the ego's path where its centreline meets the human's."""
    for a, b in zip(ego.shape, ego.shape[1:]):
        hits = [
            p for c, d in zip(human.shape, human.shape[1:])
            if (p := _segment_intersection(a, b, c, d)) is not None
        ]
        if hits:
            point = min(hits, key=lambda p: (p[0] - a[0]) ** 2 + (p[1] - a[1]) ** 2)
            return Conflict(point, _s_along(net, ego, point), _s_along(net, human, point))
    raise InputError(
        "the ego's and the human's paths never meet in this network; a crossing or merge "
        "scenario needs routes whose lanes cross or join (check the routes or the scenario's conflict kind)"
    )


def lane_end(net: sumolib.net.Net, ego: Path, human: Path) -> Conflict:
    """The end of the ego's first lane, projected onto the human's path (a lane drop)."""
    lane = net.getLane(ego.start_lane_id)
    if lane.getOutgoing():
        raise InputError(
            f"the ego's lane {lane.getID()} does not end (it has connections); a lane-switch "
            "scenario needs the ego to start in a lane that drops"
        )
    point = lane.getShape()[-1]
    return Conflict(point, ego.offsets_m[lane.getID()] + lane.getLength(), _s_along(net, human, point))


CONFLICT_KINDS = {"path_crossing": path_crossing, "lane_end": lane_end}


def zone_entry_m(path: Path, other: Path, s_conflict_m: float, reach_m: float, step_m: float = 0.1,
                 look_back_m: float = 80.0) -> float:
    """How far before the colliding point [m] a car on ``path`` first comes within ``reach_m`` of the
    other path's centreline (``reach_m`` = half the sum of the two cars' widths: from there on two
    cars side by side can touch). Where two lanes converge into a merge this is metres before the
    point, since the cars touch before the lanes join; at a right-angle crossing it is ``reach_m``.
    """
    shape = list(path.shape)
    other_shape = list(other.shape)
    total = geomhelper.polyLength(shape)
    s = max(s_conflict_m - look_back_m, 0.0)
    while s < s_conflict_m:
        x, y = geomhelper.positionAtShapeOffset(shape, min(s, total))
        if geomhelper.distancePointToPolygon((x, y), other_shape, perpendicular=False) < reach_m:
            return s_conflict_m - s
        s += step_m
    return 0.0
