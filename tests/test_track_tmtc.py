"""TMTC along the cars' paths (sumo_ipl.cosim.metrics.tmtc_along_tracks_s, sumo_ipl.world.track).

Specification: each footprint is moved along its own path at its constant current speed, oriented
like SUMO's (the chord from rear to front); on straight paths that is tmtc_s to the bit; through a
bend it agrees with a brute-force reference that samples the same motion densely; and a turning car
is seen to meet a car that constant-heading extrapolation misses.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from sumo_ipl.errors import TraceError
from sumo_ipl.cosim.metrics import CarRows, tmtc_along_tracks_s, tmtc_s
from sumo_ipl.world.track import from_shapes

from test_metrics import corners, separation  # the brute-force footprint overlap test

L, W = 5.0, 1.8


def straight(lane, start, end):
    shape = [start, end]
    return from_shapes([(lane, shape, {lane: (shape, math.dist(start, end))})])


def left_turn(radius=10.0, n=12):
    """West -> north: east along y = 0 to x = 0, a quarter circle of ``radius`` left, then north."""
    arc = [(radius * math.sin(a), radius - radius * math.cos(a)) for a in np.linspace(0, math.pi / 2, n)]
    approach, bend, exit_ = [(-100.0, 0.0), (0.0, 0.0)], arc, [(radius, radius), (radius, radius + 100.0)]
    return from_shapes([(lane, shape, {lane: (shape, _len(shape))})
                        for lane, shape in (("in", approach), (":bend", bend), ("out", exit_))])


def _len(shape):
    return sum(math.dist(a, b) for a, b in zip(shape, shape[1:]))


def rows(track, lane, pos, speed, n=1):
    """A car on ``track`` at lane position ``pos``, pose as SUMO gives it (front on the track, chord heading)."""
    s = track.locate([lane], [pos])
    x, y = track.point(s)
    ux, uy = track.pose(s, np.array([L]))[2:]
    angle = math.degrees(math.atan2(ux[0], uy[0])) % 360
    f = lambda v: np.full(n, v, dtype=np.float64)  # noqa: E731
    return CarRows(f(x[0]), f(y[0]), f(angle), f(speed), f(L), f(W), np.array([lane] * n, dtype=object), f(pos))


def footprints(track, s):
    """Corners of footprints with their front at arc positions ``s``, oriented along the chord."""
    fx, fy = track.point(s)
    ux, uy = track.pose(s, np.full_like(s, L))[2:]
    return corners(fx, fy, np.degrees(np.arctan2(ux, uy)), np.full_like(s, L), np.full_like(s, W))


def brute_force(ta, sa, va, tb, sb, vb, horizon=20.0, dt=1e-3):
    """First sampled time at which the two footprints, moved along their tracks, touch."""
    t = np.arange(0.0, horizon, dt)
    touch = separation(footprints(ta, sa + va * t), footprints(tb, sb + vb * t)) <= 0
    return float(t[np.argmax(touch)]) if touch.any() else math.inf


def test_straight_paths_give_tmtc_s_to_the_bit():
    rng = np.random.default_rng(0)
    ta, tb = straight("a", (-100.0, 0.0), (100.0, 0.0)), straight("b", (0.0, -100.0), (0.0, 100.0))
    n = 500
    pa, pb = rng.uniform(60, 140, n), rng.uniform(60, 140, n)
    a = CarRows(pa - 100.0, np.zeros(n), np.full(n, 90.0), rng.uniform(0, 9, n), np.full(n, L), np.full(n, W),
                np.array(["a"] * n, dtype=object), pa)
    b = CarRows(np.zeros(n), pb - 100.0, np.zeros(n), rng.uniform(0, 9, n), np.full(n, L), np.full(n, W),
                np.array(["b"] * n, dtype=object), pb)
    ours = tmtc_along_tracks_s(a, b, ta, tb)
    closed = tmtc_s(a.x_m, a.y_m, a.angle_deg, a.speed_mps, a.length_m, a.width_m,
                    b.x_m, b.y_m, b.angle_deg, b.speed_mps, b.length_m, b.width_m)
    assert np.isfinite(closed).sum() >= 20
    assert np.array_equal(ours, closed)


def test_a_turning_car_meets_a_car_stopped_after_the_turn():
    """Constant heading misses it (the turner points east, the stopped car is north); along the path
    the front reaches the stopped car's rear when it has driven the distance between them."""
    turn = left_turn()
    ahead = straight("out", (10.0, 10.0), (10.0, 110.0))  # the stopped car's path: the exit road
    a = rows(turn, "in", 90.0, 5.0)  # front 10 m before the bend
    b = rows(ahead, "out", 30.0, 0.0)  # front 30 m up the exit road, rear at 25 m
    heading = tmtc_s(a.x_m, a.y_m, a.angle_deg, a.speed_mps, L, W, b.x_m, b.y_m, b.angle_deg, 0.0, L, W)
    assert heading[0] == math.inf
    gap_m = (turn.locate(["out"], [25.0]) - turn.locate(["in"], [90.0]))[0]  # to the stopped car's rear
    assert tmtc_along_tracks_s(a, b, turn, ahead)[0] == pytest.approx(gap_m / 5.0, abs=1e-9)


@pytest.mark.parametrize("pos_a, v_a, pos_b, v_b", [
    (85.0, 5.0, 92.0, 4.0),  # the turner is hit side-on by the crossing car
    (95.0, 6.0, 85.0, 5.0),
    (80.0, 3.0, 95.0, 6.0),  # the crossing car passes first, close
    (99.0, 4.0, 96.0, 2.0),  # already in the bend
])
def test_through_a_bend_it_agrees_with_dense_sampling(pos_a, v_a, pos_b, v_b):
    turn = left_turn()
    cross = straight("c", (5.0, -100.0), (5.0, 100.0))  # northbound through the bend
    a, b = rows(turn, "in", pos_a, v_a), rows(cross, "c", pos_b, v_b)
    ours = tmtc_along_tracks_s(a, b, turn, cross)[0]
    ref = brute_force(turn, turn.locate(["in"], [pos_a])[0], v_a, cross, cross.locate(["c"], [pos_b])[0], v_b)
    if math.isinf(ref):
        assert ours == math.inf or ours > 19.9
    else:
        assert ours == pytest.approx(ref, abs=0.01)


def test_a_lane_not_on_the_path_is_named():
    turn = left_turn()
    a = rows(turn, "in", 50.0, 5.0)
    bad = CarRows(*(getattr(a, f) for f in ("x_m", "y_m", "angle_deg", "speed_mps", "length_m", "width_m")),
                  np.array(["elsewhere_0"], dtype=object), a.lane_pos_m)
    with pytest.raises(TraceError, match="lane 'elsewhere_0'"):
        tmtc_along_tracks_s(bad, a, turn, turn)


def test_screening_gives_the_bits_of_testing_every_piece_through_a_bend():
    """Many random encounters around the bend, cars off their path's centre and drifting sideways too:
    the screened computation (blocks of pieces skipped where the cars cannot meet) equals the one that
    tests every piece, to the bit, and both find contacts."""
    rng = np.random.default_rng(3)
    turn, cross = left_turn(), straight("c", (5.0, -100.0), (5.0, 100.0))
    n = 400
    a, b = rows(turn, "in", 0.0, 0.0, n), rows(cross, "c", 0.0, 0.0, n)
    pos_a, pos_b = rng.uniform(60.0, 115.0, n), rng.uniform(60.0, 115.0, n)
    sa, sb = turn.locate(["in"] * n, pos_a), cross.locate(["c"] * n, pos_b)
    ax, ay = turn.point(sa)
    ux, uy = turn.pose(sa, np.full(n, L))[2:]
    off = rng.uniform(-0.5, 0.5, n)  # lateral offset [m], > 0 left
    yaw = rng.uniform(-5.0, 5.0, n)  # heading off the chord [deg]
    a = dataclasses.replace(a, x_m=ax - off * uy, y_m=ay + off * ux, lane_pos_m=pos_a,
                            angle_deg=(np.degrees(np.arctan2(ux, uy)) + yaw) % 360, speed_mps=rng.uniform(0, 9, n))
    bx, by = cross.point(sb)
    b = dataclasses.replace(b, x_m=bx, y_m=by, lane_pos_m=pos_b, speed_mps=rng.uniform(0, 9, n))
    screened = tmtc_along_tracks_s(a, b, turn, cross)
    every = tmtc_along_tracks_s(a, b, turn, cross, screen=False)
    assert np.array_equal(screened, every)
    assert 20 <= np.isfinite(every).sum() < n


@pytest.mark.sumo
def test_the_recorded_tmtc_is_every_piece_tested_row_by_row_on_sumo_traces(scenarios):
    """Real lane-merge episodes (the ego's ramp bends): the TMTC column the co-simulation computed over
    the whole trace at once, screened, equals the TMTC of each row alone with every piece tested, to the bit."""
    from sumo_ipl import cosim
    from sumo_ipl.humans import make_human
    from sumo_ipl.planners import make_planner

    sc = scenarios["lane_merge"]
    finite = 0
    for seed, (planner, setting) in enumerate([("heuristic-2", "unsafe"), ("myopic", "unsafe"),
                                               ("heuristic-2", "safe"), ("ipl-g", "unsafe")]):
        tr = cosim.run_episode(sc, make_planner(planner), make_human("table"), setting=setting, seed=seed).trace
        cars = [CarRows(*(tr[f"{car}_{f}"].to_numpy(dtype=float) for f in
                          ("x_m", "y_m", "angle_deg", "speed_mps", "length_m", "width_m")),
                        tr[f"{car}_lane"].to_numpy(dtype=object), tr[f"{car}_lane_pos_m"].to_numpy(dtype=float))
                for car in ("ego", "human")]
        per_row = [tmtc_along_tracks_s(*(dataclasses.replace(c, **{f.name: getattr(c, f.name)[k:k + 1]
                                                                  for f in dataclasses.fields(c)}) for c in cars),
                                       *sc.tracks, screen=False)[0] for k in range(len(tr))]
        assert np.array_equal(tr["tmtc_s"].to_numpy(), np.array(per_row))
        finite += int(np.isfinite(per_row).sum())
    assert finite >= 20
