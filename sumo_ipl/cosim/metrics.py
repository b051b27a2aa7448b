"""Episode metrics computed from a co-simulation trace: TMTC, near miss, collision and time to goal.

A trace is a pandas DataFrame with one row per SUMO step. Everything here is a
pure function of that table (and, for TMTC along the paths, of the cars' paths
as :class:`~sumo_ipl.world.track.Track`); nothing runs SUMO.

Conventions are SUMO's:

* A car's position ``(x, y)`` [m] is the centre of its *front* bumper.
* Its angle [deg] is SUMO's heading: 0 = north (+y), 90 = east (+x),
  clockwise. Velocity = ``speed * (sin(angle), cos(angle))``.
* Its footprint is a rectangle ``length`` long along the heading, extending
  backwards from the front bumper, and ``width`` wide, centred on the heading
  line.

TMTC (time-measured-to-collision, Hayward 1972) is the time until the two
footprints first touch if both cars keep their current velocity: along their
current heading (:func:`tmtc_s`), or along their own paths at their current
speed (:func:`tmtc_along_tracks_s`, what the co-simulation records for the
human). The episode's minimum counts the human (``tmtc_s``) and every other car
in reach of the ego (``nearest_tmtc_s``, :func:`nearest_tmtc`, along headings).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass

import numpy as np
import pandas as pd

from ..errors import TraceError
from ..world.track import Track

__all__ = [
    "NEAR_MISS_THRESHOLD_S",
    "CONTACT_TOLERANCE_M",
    "PARALLEL_TOLERANCE_MPS",
    "CAR_COLUMNS",
    "TMTC_COLUMNS",
    "EpisodeMetrics",
    "tmtc_s",
    "tmtc_series",
    "tmtc_along_tracks_s",
    "CarRows",
    "nearest_tmtc",
    "min_tmtc_s",
    "near_miss",
    "collided",
    "time_to_goal_s",
    "summarize",
]

# Hayward 1972: a TMTC below one second marks a near miss.
NEAR_MISS_THRESHOLD_S = 1.0  # Hayward 1972

# Gaps smaller than this count as contact. A micrometre is physically
# irrelevant for cars, yet far above float64 rounding of coordinates up to
# ~1e6 m and of sin/cos of headings such as 90 deg (cos = 6e-17, not 0), so
# bumpers that touch exactly on paper also touch in the computation. It only
# decides whether the cars touch; the time of first contact is computed from
# the true footprints (see _contact_entry_time).
CONTACT_TOLERANCE_M = 1e-6

# A relative velocity component smaller than this along a separating axis is
# treated as exactly zero. It absorbs the rounding noise (~1e-15 * speed) of
# "parallel" motion, which would otherwise turn "never touch" into a contact
# some 1e15 s in the future; no real relative motion is this slow.
PARALLEL_TOLERANCE_MPS = 1e-9

_CAR_FIELDS = ("x_m", "y_m", "angle_deg", "speed_mps", "length_m", "width_m")
CAR_COLUMNS = {
    prefix: tuple(f"{prefix}_{field}" for field in _CAR_FIELDS)
    for prefix in ("ego", "human")
}
# The twelve columns tmtc_series reads, in tmtc_s argument order (ego = a).
TMTC_COLUMNS = CAR_COLUMNS["ego"] + CAR_COLUMNS["human"]


def _heading_and_right(angle_deg: np.ndarray):
    """Unit heading vector and unit right-hand normal for SUMO angles."""
    rad = np.deg2rad(angle_deg)
    s, c = np.sin(rad), np.cos(rad)
    # Heading (sin, cos) because SUMO measures clockwise from north; the
    # right-hand normal is the heading turned 90 deg clockwise.
    return (s, c), (c, -s)


def tmtc_s(ax, ay, a_angle_deg, a_speed_mps, a_length_m, a_width_m,
           bx, by, b_angle_deg, b_speed_mps, b_length_m, b_width_m) -> np.ndarray:
    """Time-measured-to-collision [s] (Hayward 1972): the time until the two footprints first touch
    if both cars keep their current velocity; 0 where they already overlap (or touch); inf where they never touch for t >= 0.
    Broadcasts over array arguments.

    Exact, not sampled: a continuous separating-axis test. Two convex
    polygons in linear relative motion touch exactly when their projections
    overlap on every candidate axis (here the two edge normals of each
    rectangle); on each axis that happens during one time interval, and the
    contact interval is the intersection of the four, clipped to t >= 0.

    Gaps below CONTACT_TOLERANCE_M count as contact; relative velocity
    components below PARALLEL_TOLERANCE_MPS count as zero. A non-finite
    input gives NaN in that position. Returns a float64 array (0-d for scalar
    arguments).
    """
    args = np.broadcast_arrays(*(np.asarray(v, dtype=np.float64) for v in (
        ax, ay, a_angle_deg, a_speed_mps, a_length_m, a_width_m,
        bx, by, b_angle_deg, b_speed_mps, b_length_m, b_width_m)))
    # Non-finite inputs become NaN below; keep numpy quiet while they pass through.
    with np.errstate(invalid="ignore", over="ignore"):
        result = _contact_entry_time(*args)
    finite = np.logical_and.reduce([np.isfinite(v) for v in args])
    return np.where(finite, result, np.nan).astype(np.float64)


def _contact_entry_time(ax, ay, a_ang, a_v, a_len, a_wid,
                        bx, by, b_ang, b_v, b_len, b_wid) -> np.ndarray:
    """Start of the contact interval (continuous SAT) for broadcast float arrays."""
    (a_ux, a_uy), _ = _heading_and_right(a_ang)
    (b_ux, b_uy), _ = _heading_and_right(b_ang)
    return _swept_entry(ax, ay, a_ux, a_uy, a_v * a_ux, a_v * a_uy, a_len, a_wid,
                        bx, by, b_ux, b_uy, b_v * b_ux, b_v * b_uy, b_len, b_wid)


def _swept_entry(ax, ay, a_ux, a_uy, a_vx, a_vy, a_len, a_wid,
                 bx, by, b_ux, b_uy, b_vx, b_vy, b_len, b_wid) -> np.ndarray:
    """First contact time [s] (inf: never) of two footprints given by front bumper, unit heading
    and velocity vector, each moving rigidly at its constant velocity (continuous SAT)."""
    # Right-hand normals: the heading turned 90 deg clockwise.
    a_nx, a_ny = a_uy, -a_ux
    b_nx, b_ny = b_uy, -b_ux

    # Work with rectangle centres: the footprint reaches length/2 back from the
    # centre to the rear and length/2 forward to the front bumper.
    acx, acy = ax - 0.5 * a_len * a_ux, ay - 0.5 * a_len * a_uy
    bcx, bcy = bx - 0.5 * b_len * b_ux, by - 0.5 * b_len * b_uy
    # b relative to a: reduces the problem to b moving past a fixed a.
    dx, dy = bcx - acx, bcy - acy
    vx, vy = b_vx - a_vx, b_vy - a_vy

    # Candidate separating axes, stacked on a leading axis of length 4.
    kx = np.stack([a_ux, a_nx, b_ux, b_nx])
    ky = np.stack([a_uy, a_ny, b_uy, b_ny])

    def half_extent(ux, uy, nx, ny, length, width):
        # Half-width of a rectangle's shadow on axis k.
        return (0.5 * length * np.abs(ux * kx + uy * ky)
                + 0.5 * width * np.abs(nx * kx + ny * ky))

    reach = (half_extent(a_ux, a_uy, a_nx, a_ny, a_len, a_wid)
             + half_extent(b_ux, b_uy, b_nx, b_ny, b_len, b_wid))
    d_k = dx * kx + dy * ky   # centre separation along each axis
    v_k = vx * kx + vy * ky   # its rate of change

    # The tolerance decides *whether* the cars touch (now, or ever, which
    # settles exact grazes that rounding would otherwise flip), so it is
    # applied by widening the footprints. *When* they touch is then taken
    # from the true footprints, so a scene worked out by hand to TMTC = 1 s
    # computes as 1 s, not 1 s minus tolerance / closing speed.
    moving = np.abs(v_k) > PARALLEL_TOLERANCE_MPS
    overlap_now = np.abs(d_k) <= reach + CONTACT_TOLERANCE_M
    lo_wide, hi_wide = _axis_intervals(d_k, v_k, reach + CONTACT_TOLERANCE_M, moving, overlap_now)
    lo_true, _ = _axis_intervals(d_k, v_k, reach, moving, overlap_now)

    entry_wide = np.maximum(lo_wide.max(axis=0), 0.0)
    exit_wide = hi_wide.min(axis=0)
    touches = entry_wide <= exit_wide
    # Widening only moves entries earlier, so entry_true >= entry_wide; cap
    # it at exit_wide for grazes that only the widened footprints make.
    entry_true = np.minimum(np.maximum(lo_true.max(axis=0), 0.0), exit_wide)
    # Touching now (within tolerance) is a TMTC of exactly 0.
    entry = np.where(entry_wide == 0.0, 0.0, entry_true)
    return np.where(touches, entry, np.inf)


def _axis_intervals(d_k, v_k, reach, moving, overlap_now):
    """Per axis, the times during which |d_k + v_k t| <= reach."""
    safe_v = np.where(moving, v_k, 1.0)
    t1 = (-reach - d_k) / safe_v
    t2 = (reach - d_k) / safe_v
    # No relative motion along the axis: overlapping for all time or never.
    # overlap_now is the tolerant test for both calls, so that the true
    # footprints of cars touching side by side in parallel motion do not
    # lose that axis to rounding.
    lo = np.where(moving, np.minimum(t1, t2), np.where(overlap_now, -np.inf, np.inf))
    hi = np.where(moving, np.maximum(t1, t2), np.where(overlap_now, np.inf, -np.inf))
    return lo, hi


# ---------------------------------------------------------------------------
# TMTC along the cars' paths.

#: Travel [m] of a car in one piece of its motion through a bend: within a piece its footprint is
#: moved rigidly (at the piece's start heading) by the exact swept test above, so the answer is
#: exact on straight paths and, through a junction's bends, within 0.01 s of a dense sampling of
#: the same motion (tests/test_track_tmtc.py; 0.25 m pieces were 0.016 s off).
PIECE_M = 0.1
#: At most this many pieces per car and row (a long winding path gets longer pieces).
MAX_PIECES = 400


@dataclass(frozen=True)
class CarRows:
    """One car on every row of a trace: the columns :func:`tmtc_along_tracks_s` reads."""

    x_m: np.ndarray
    y_m: np.ndarray
    angle_deg: np.ndarray
    speed_mps: np.ndarray
    length_m: np.ndarray
    width_m: np.ndarray
    lane: np.ndarray
    lane_pos_m: np.ndarray


def tmtc_along_tracks_s(a: CarRows, b: CarRows, a_track: Track, b_track: Track, *,
                        screen: bool = True) -> np.ndarray:
    """TMTC [s] with each car's footprint moved along its own path at its constant current speed.

    Each car keeps its current velocity in its path's own frame: its speed along the path, its
    lateral offset from it and its lateral speed, and its heading relative to the chord from rear to
    front (SUMO's heading in a bend). On a straight path that is motion at constant velocity, so
    rows where both cars' paths ahead are straight get :func:`tmtc_s` itself (the same bits). Where a
    path bends, the motion is cut into pieces of :data:`PIECE_M` of travel, and each piece is tested
    exactly for contact of the footprints as moved rigidly over it; past the last bend the rest is
    one unbounded straight piece, so "never" is still exact.

    The pieces are screened in blocks of :data:`SCREEN_PIECES` (:func:`_blocks_in_reach`): a block
    whose ends show that the footprints cannot come within touching distance during it holds no
    contact, and its pieces are not posed. ``screen=False`` poses and tests every piece (the
    reference the screening is checked against: both give the same bits).
    """
    closed = tmtc_s(a.x_m, a.y_m, a.angle_deg, a.speed_mps, a.length_m, a.width_m,
                    b.x_m, b.y_m, b.angle_deg, b.speed_mps, b.length_m, b.width_m)
    if len(a_track.bends_m) == 0 and len(b_track.bends_m) == 0:
        return closed
    ma, mb = _path_motion(a, a_track), _path_motion(b, b_track)
    ta, tb = _piece_times(ma, a_track), _piece_times(mb, b_track)
    bends = np.isfinite(ta).any(axis=1) | np.isfinite(tb).any(axis=1)
    if not bends.any():
        return closed
    rows = np.flatnonzero(bends)
    times = np.sort(np.concatenate([np.zeros((len(rows), 1)), ta[rows], tb[rows]], axis=1), axis=1)
    times = times[:, :max(1, int(np.isfinite(times).sum(axis=1).max()))]
    end = np.max(np.where(np.isfinite(times), times, 0.0), axis=1, keepdims=True)
    times = np.where(np.isfinite(times), times, end)  # padding: empty pieces at the end
    # The pieces to test: those of the blocks of SCREEN_PIECES columns of ``times`` where the cars may
    # meet (every block without screening), and the last, unbounded one of every row.
    n_rows, n_cols = times.shape
    start = np.arange(0, n_cols - 1, SCREEN_PIECES)
    stop = np.minimum(start + SCREEN_PIECES, n_cols - 1)
    keep = _blocks_in_reach(ma, mb, a_track, b_track, rows, times, start, stop) if screen \
        else np.ones((n_rows, len(start)), dtype=bool)
    bi, bk = np.nonzero(keep)
    # a block's poses: the starts of its pieces and the end of its last (a short last block repeats it)
    t = times[bi[:, None], np.minimum(start[bk, None] + np.arange(SCREEN_PIECES + 1), stop[bk, None])]
    inside = start[bk, None] + np.arange(SCREEN_PIECES) < stop[bk, None]
    i = np.concatenate([np.broadcast_to(bi[:, None], inside.shape)[inside], np.arange(n_rows)])
    t0 = np.concatenate([t[:, :-1][inside], times[:, -1]])
    dur = np.concatenate([np.diff(t, axis=1)[inside], np.full(n_rows, np.inf)])
    pa, pb = (_piece_motion(m, tr, rows[bi], t, inside, rows, times[:, -1])
              for m, tr in ((ma, a_track), (mb, b_track)))
    r = rows[i]
    size = [v[r] for v in (a.length_m, a.width_m, b.length_m, b.width_m)]
    # Only pieces where the footprints' bounding circles meet can hold a contact: test those exactly.
    near = _circles_meet(pa, pb, *size, dur)
    entry = np.full(len(t0), np.inf)
    pick = (*pa, size[0], size[1], *pb, size[2], size[3])
    entry[near] = _swept_entry(*(v[near] for v in pick))
    hit = np.full(len(rows), np.inf)
    np.minimum.at(hit, i, np.where(entry <= dur, t0 + entry, np.inf))
    out = closed.copy()
    out[rows] = hit
    return np.where(np.isnan(closed), np.nan, out)


def _circles_meet(pa, pb, a_len, a_wid, b_len, b_wid, dur) -> np.ndarray:
    """Pieces in which the two footprints' circumscribed circles come within touching distance."""
    (afx, afy, ahx, ahy, avx, avy), (bfx, bfy, bhx, bhy, bvx, bvy) = pa, pb
    dx = (bfx - 0.5 * b_len * bhx) - (afx - 0.5 * a_len * ahx)
    dy = (bfy - 0.5 * b_len * bhy) - (afy - 0.5 * a_len * ahy)
    vx, vy = bvx - avx, bvy - avy
    vv = vx * vx + vy * vy
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.clip(np.where(vv > 0, -(dx * vx + dy * vy) / vv, 0.0), 0.0, dur)
    t = np.where(np.isfinite(t), t, 0.0)
    reach = 0.5 * (np.hypot(a_len, a_wid) + np.hypot(b_len, b_wid)) + CONTACT_TOLERANCE_M
    return np.hypot(dx + vx * t, dy + vy * t) <= reach + 1e-9


@dataclass(frozen=True)
class _Motion:
    s0: np.ndarray  # arc position of the front bumper on the track [m]
    n0: np.ndarray  # lateral offset from the track, > 0 left [m]
    v_s: np.ndarray  # speed along the track [m/s]
    v_n: np.ndarray  # lateral speed, > 0 left [m/s]
    cos_d: np.ndarray  # heading relative to the chord: cos and sin (> 0: turned right)
    sin_d: np.ndarray
    length_m: np.ndarray
    width_m: np.ndarray


def _path_motion(c: CarRows, tr: Track) -> _Motion:
    s0 = tr.locate(c.lane, c.lane_pos_m)
    px, py, ux, uy = tr.pose(s0, c.length_m)
    s0 = s0 + (c.x_m - px) * ux + (c.y_m - py) * uy  # onto the foot of SUMO's position (lane units differ)
    px, py, ux, uy = tr.pose(s0, c.length_m)
    (hx, hy), _ = _heading_and_right(c.angle_deg)
    cos_d, sin_d = hx * ux + hy * uy, hx * uy - hy * ux  # heading = cos_d * chord + sin_d * right
    return _Motion(s0, (c.x_m - px) * -uy + (c.y_m - py) * ux, c.speed_mps * cos_d, -c.speed_mps * sin_d,
                   cos_d, sin_d, c.length_m, c.width_m)


def _piece_times(m: _Motion, tr: Track) -> np.ndarray:
    """Per row, the times [s] at which the car's piece boundaries lie (inf: none); none where its
    footprint meets no bend from now on (its motion is then straight)."""
    n = len(m.s0)
    if len(tr.bends_m) == 0:
        return np.full((n, 0), np.inf)
    first = np.searchsorted(tr.bends_m, m.s0 - m.length_m, side="right")  # first bend under or ahead of it
    ahead = first < len(tr.bends_m)
    lo = np.maximum(m.s0, tr.bends_m[np.minimum(first, len(tr.bends_m) - 1)])
    hi = tr.bends_m[-1] + m.length_m  # the rear is past the last bend
    moving = m.v_s > PARALLEL_TOLERANCE_MPS
    use = ahead & moving & (hi > m.s0)
    pieces = np.where(use, np.clip(np.ceil((hi - lo) / PIECE_M), 1, MAX_PIECES), 0).astype(np.int64)
    j = np.arange(int(pieces.max()) + 1 if use.any() else 0)
    step = np.where(use, (hi - lo) / np.maximum(pieces, 1), 0.0)
    s = lo[:, None] + j[None, :] * step[:, None]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (s - m.s0[:, None]) / m.v_s[:, None]
    return np.where(use[:, None] & (j[None, :] <= pieces[:, None]), t, np.inf)


def _pose(m: _Motion, tr: Track, r: np.ndarray, t: np.ndarray):
    """Front bumper, heading and chord (unit vectors) of cars ``r`` (rows of ``m``) at times ``t``."""
    s = m.s0[r] + m.v_s[r] * t
    n = m.n0[r] + m.v_n[r] * t
    px, py, ux, uy = tr.pose(s, m.length_m[r])
    c, d = m.cos_d[r], m.sin_d[r]
    return px - n * uy, py + n * ux, c * ux + d * uy, c * uy - d * ux, ux, uy


def _piece_motion(m: _Motion, tr: Track, r_blocks: np.ndarray, t: np.ndarray, inside: np.ndarray,
                  r_last: np.ndarray, t_last: np.ndarray):
    """Front bumper, heading and velocity of the car over each piece for :func:`_swept_entry`: the
    pieces of blocks (cars ``r_blocks``, a row of times ``t`` per block: the pieces' starts and the
    last one's end; those ``inside`` are taken), moving from its pose at a piece's start to the one at
    its end, then the last, unbounded pieces (cars ``r_last`` from ``t_last``) at the path's velocity."""
    fx, fy, hx, hy, _, _ = _pose(m, tr, np.broadcast_to(r_blocks[:, None], t.shape), t)
    dur = np.diff(t, axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        vx = np.where(dur > 0, np.diff(fx, axis=1) / dur, 0.0)
        vy = np.where(dur > 0, np.diff(fy, axis=1) / dur, 0.0)
    lx, ly, lhx, lhy, ux, uy = _pose(m, tr, r_last, t_last)
    vs, vn = m.v_s[r_last], m.v_n[r_last]
    blocks = (fx[:, :-1], fy[:, :-1], hx[:, :-1], hy[:, :-1], vx, vy)
    last = (lx, ly, lhx, lhy, vs * ux - vn * uy, vs * uy + vn * ux)
    return tuple(np.concatenate([u[inside], v]) for u, v in zip(blocks, last))


#: Pieces per block in the screening of :func:`tmtc_along_tracks_s`.
SCREEN_PIECES = 16
#: Margin [m] the screening leaves for rounding: a block is skipped only when the footprints stay this
#: much further apart than touching (the rounding of the poses is ~1e-12 m).
SCREEN_MARGIN_M = 1e-3


def _blocks_in_reach(ma: _Motion, mb: _Motion, a_track: Track, b_track: Track, rows: np.ndarray,
                     times: np.ndarray, start: np.ndarray, stop: np.ndarray) -> np.ndarray:
    """Per row of ``rows`` and block of pieces (from column ``start`` to ``stop`` of ``times``): may
    the two footprints come within touching distance during it?

    Over a block from time t0 to t1 a car's front bumper stays within |v_s| (t1 - t0) +
    max(|n(t0)|, |n(t1)|) of its path's point at t0 (its travel along the path, whose points are an
    arc length apart at most, plus its lateral offset, linear in time), so its footprint's
    circumscribed circle stays within that plus half its length: if the two path points are further
    apart than both such reaches and both circles' radii, no piece of the block passes
    :func:`_circles_meet`, and none can hold a contact.
    """
    r = np.repeat(rows, len(start))
    t0, t1 = times[:, start].ravel(), times[:, stop].ravel()
    reach = CONTACT_TOLERANCE_M + SCREEN_MARGIN_M
    points = []
    for m, tr in ((ma, a_track), (mb, b_track)):
        points.append(tr.point(m.s0[r] + m.v_s[r] * t0))
        n0, n1 = np.abs(m.n0[r] + m.v_n[r] * t0), np.abs(m.n0[r] + m.v_n[r] * t1)
        length, width = m.length_m[r], m.width_m[r]
        reach = reach + np.abs(m.v_s[r]) * (t1 - t0) + np.maximum(n0, n1) + 0.5 * length \
            + 0.5 * np.hypot(length, width)
    (ax, ay), (bx, by) = points
    return ~(np.hypot(bx - ax, by - ay) > reach).reshape(len(rows), len(start))


def _require_columns(trace: pd.DataFrame, columns: Iterable[str]) -> None:
    missing = [c for c in columns if c not in trace]
    if missing:
        raise TraceError(f"trace is missing required column(s): {missing}")


def _finite_column(trace: pd.DataFrame, column: str) -> np.ndarray:
    try:
        values = np.asarray(trace[column], dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise TraceError(f"trace column {column!r} is not numeric: {exc}") from None
    if not np.isfinite(values).all():
        raise TraceError(f"trace column {column!r} has non-finite values")
    return values


def _bool_column(trace: pd.DataFrame, column: str) -> np.ndarray:
    # A missing flag would silently become True under astype(bool).
    if trace[column].isna().any():
        raise TraceError(f"trace column {column!r} has missing values")
    return trace[column].to_numpy(dtype=bool)


def tmtc_series(trace: pd.DataFrame, tracks: tuple[Track, Track] | None = None) -> pd.Series:
    """TMTC [s] between ego and human car on every row of the trace.

    With ``tracks`` (the ego's and the human's :class:`~sumo_ipl.world.track.Track`, e.g. a scenario's
    ``tracks``) each car moves along its own path (:func:`tmtc_along_tracks_s`); without, along its
    current heading (:func:`tmtc_s`). The two agree wherever both paths ahead are straight.
    """
    return pd.Series(tmtc_of_columns(trace, tracks), index=trace.index, name="tmtc_s", dtype=np.float64)


def tmtc_of_columns(trace: Mapping[str, np.ndarray], tracks: tuple[Track, Track] | None = None,
                    human: str = "human") -> np.ndarray:
    """:func:`tmtc_series` of a trace's columns (a DataFrame, or a mapping of column name to array, as
    the co-simulation has them before it builds its DataFrame), validated the same way; ``human`` is
    the prefix of the other car's columns (``human2`` for a further human)."""
    columns = CAR_COLUMNS["ego"] + tuple(f"{human}_{field}" for field in _CAR_FIELDS)
    _require_columns(trace, columns)
    values = [_finite_column(trace, c) for c in columns]
    for column, v in zip(columns, values):
        # A footprint needs a real extent; zero or negative sizes are a logging bug.
        if column.endswith(("_length_m", "_width_m")) and (v <= 0).any():
            raise TraceError(f"trace column {column!r} has non-positive values")
    if tracks is None:
        result = tmtc_s(*values)
    else:
        _require_columns(trace, [f"{car}_{q}" for car in ("ego", human) for q in ("lane", "lane_pos_m")])
        ego, other = (CarRows(*values[6 * i:6 * i + 6], np.asarray(trace[f"{car}_lane"]),
                              _finite_column(trace, f"{car}_lane_pos_m"))
                      for i, car in enumerate(("ego", human)))
        result = tmtc_along_tracks_s(ego, other, *tracks)
    return np.asarray(result, dtype=np.float64)


def nearest_tmtc(trace: pd.DataFrame, others: Mapping[str, np.ndarray]) -> tuple[pd.Series, pd.Series]:
    """Per trace row, the other car (background traffic: not the human) with the smallest TMTC to the ego,
    and that TMTC [s]: ("", inf) where no other car is in reach or none would ever touch the ego.

    ``others`` holds one entry per car and step: arrays ``step`` (the trace row), ``id`` and the footprint
    fields ``x_m``, ``y_m``, ``angle_deg``, ``speed_mps``, ``length_m``, ``width_m``; all of them go through one
    vectorised :func:`tmtc_s` call. Ties go to the first car in ``others``' order.
    """
    ids, best = nearest_of_columns(trace, others, len(trace))
    return pd.Series(ids, index=trace.index, name="nearest_id"), \
        pd.Series(best, index=trace.index, name="nearest_tmtc_s", dtype=np.float64)


def nearest_of_columns(trace: Mapping[str, np.ndarray], others: Mapping[str, np.ndarray],
                       n: int) -> tuple[np.ndarray, np.ndarray]:
    """:func:`nearest_tmtc` of a trace's ``n`` rows of columns (a DataFrame or a mapping of arrays)."""
    ids = np.full(n, "", dtype=object)
    best = np.full(n, np.inf)
    step = np.asarray(others["step"], dtype=np.int64)
    if step.size:
        ego = [_finite_column(trace, c)[step] for c in CAR_COLUMNS["ego"]]
        t = tmtc_s(*ego, *(np.asarray(others[f], dtype=np.float64) for f in _CAR_FIELDS))
        order = np.lexsort((t, step))  # by step, then TMTC (stable: ties keep others' order)
        rows, first = np.unique(step[order], return_index=True)
        pick = order[first]
        finite = np.isfinite(t[pick])
        best[rows] = t[pick]
        ids[rows[finite]] = np.asarray(others["id"], dtype=object)[pick[finite]]
    return ids, best


def _with_others(trace: pd.DataFrame, m: float) -> float:
    """``m`` (the smallest TMTC to the first human) or the smallest TMTC to any other car the trace has:
    further humans (``tmtc_s_human2``, ...) and background traffic (``nearest_tmtc_s``)."""
    for column in trace.columns:
        if (column == "nearest_tmtc_s" or column.startswith("tmtc_s_human")) and len(trace):
            m = min(m, float(trace[column].min()))
    return m


def min_tmtc_s(trace: pd.DataFrame, tmtc: pd.Series | None = None,
               tracks: tuple[Track, Track] | None = None) -> float:
    """Smallest TMTC [s] over the trace, to the human or any other car in reach (``nearest_tmtc_s``);
    inf for an empty trace or no conflict. ``tmtc`` is the trace's :func:`tmtc_series` if already
    computed (a recorded trace's ``tmtc_s`` column: what the co-simulation's metrics use), else it is
    computed, along ``tracks`` when given."""
    if tmtc is None:
        tmtc = tmtc_series(trace, tracks)
    return _with_others(trace, float(tmtc.min()) if len(tmtc) else float("inf"))


def _check_threshold(threshold_s: float) -> None:
    if not threshold_s >= 0:  # also rejects NaN
        raise TraceError(f"threshold_s must be >= 0, got {threshold_s!r}")


def near_miss(trace: pd.DataFrame, threshold_s: float = NEAR_MISS_THRESHOLD_S, tmtc: pd.Series | None = None,
              tracks: tuple[Track, Track] | None = None) -> bool:
    """True if the minimum TMTC (:func:`min_tmtc_s`, same ``tmtc`` and ``tracks``) is strictly below
    threshold_s (Hayward 1972).

    Overlapping footprints have TMTC 0, so a collision that shows in the
    positions also counts as a near miss.
    """
    _check_threshold(threshold_s)
    return bool(min_tmtc_s(trace, tmtc, tracks) < threshold_s)


def collided(trace: pd.DataFrame) -> bool:
    """True if SUMO reported a collision on any row."""
    _require_columns(trace, ["collision"])
    return bool(_bool_column(trace, "collision").any())


def time_to_goal_s(trace: pd.DataFrame) -> float:
    """Time [s] from the first row to the first at_goal row; nan if never reached."""
    _require_columns(trace, ["time_s", "at_goal"])
    at_goal = _bool_column(trace, "at_goal")
    if not at_goal.any():
        return float("nan")
    time = _finite_column(trace, "time_s")
    # Rows are in step order, so "first" is positional, not the smallest time.
    return float(time[np.argmax(at_goal)] - time[0])


@dataclass(frozen=True)
class EpisodeMetrics:
    """The per-episode figures: time to goal, minimum TMTC, near miss, collision."""

    t_goal_s: float
    min_tmtc_s: float
    near_miss: bool
    collision: bool


def summarize(trace: pd.DataFrame, threshold_s: float = NEAR_MISS_THRESHOLD_S,
              tmtc: pd.Series | None = None, tracks: tuple[Track, Track] | None = None) -> EpisodeMetrics:
    """All episode metrics of one trace; ``tmtc`` is its :func:`tmtc_series` if already computed,
    else it is computed (along ``tracks`` when given)."""
    # Check every column first, so one error names everything that is missing.
    _require_columns(trace, ["time_s", *TMTC_COLUMNS, "collision", "at_goal"])
    _check_threshold(threshold_s)
    m = min_tmtc_s(trace, tmtc, tracks)
    crashed = collided(trace)
    return EpisodeMetrics(
        # A goal reached in the step that also collided is no goal: T(goal) is NaN then.
        t_goal_s=math.nan if crashed else time_to_goal_s(trace),
        min_tmtc_s=m,
        near_miss=bool(m < threshold_s),
        collision=crashed,
    )
