"""Specification of sumo_ipl.cosim.metrics: TMTC (Hayward 1972), near miss, collision, time to goal.

Conventions (SUMO's): a car's (x, y) is the centre of its front bumper; its
angle is the heading in degrees, 0 = north (+y), 90 = east (+x), clockwise;
its footprint extends `length` backwards from the front bumper and `width`
across. Cars are 5 m long and 2 m wide unless a case says otherwise.
"""

import math

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sumo_ipl.cosim.metrics import (CONTACT_TOLERANCE_M, NEAR_MISS_THRESHOLD_S, EpisodeMetrics, collided, min_tmtc_s,
                                    near_miss, summarize, time_to_goal_s, tmtc_s, tmtc_series)

NORTH, EAST, SOUTH, WEST = 0.0, 90.0, 180.0, 270.0
INF = math.inf


def car(x, y, angle, speed, length=5.0, width=2.0):
    """One car's arguments to tmtc_s, in its order."""
    return (x, y, angle, speed, length, width)


def tmtc(a, b):
    return float(tmtc_s(*a, *b))


def trace(rows, **extra):
    """A trace with one row per (ego, human) pair of cars; time steps of 0.1 s."""
    fields = ("x_m", "y_m", "angle_deg", "speed_mps", "length_m", "width_m")
    data = {"time_s": [0.1 * i for i in range(len(rows))]}
    for prefix, index in (("ego", 0), ("human", 1)):
        for k, field in enumerate(fields):
            data[f"{prefix}_{field}"] = [pair[index][k] for pair in rows]
    data["collision"] = [False] * len(rows)
    data["at_goal"] = [False] * len(rows)
    data.update(extra)
    return pd.DataFrame(data)


# ---------------------------------------------------------------------------
# Brute-force reference: sample time densely, test polygon overlap at each
# sample with a static separating-axis test on the explicit corners. It shares
# nothing with the module but the footprint convention.

def corners(x, y, angle, length, width):
    """Footprint corners, shape (..., 4, 2): front-left, front-right, rear-right, rear-left."""
    h = np.deg2rad(angle)
    u = np.stack([np.sin(h), np.cos(h)], axis=-1)    # heading
    n = np.stack([np.cos(h), -np.sin(h)], axis=-1)   # to the right
    p = np.stack([x, y], axis=-1)
    half = 0.5 * np.asarray(width)[..., None]
    back = np.asarray(length)[..., None] * u
    return np.stack([p - half * n, p + half * n, p - back + half * n, p - back - half * n], axis=-2)


def separation(pa, pb):
    """Static SAT on polygons pa, pb (..., 4, 2): the widest gap between their shadows over the
    edge normals; <= 0 where they overlap or touch."""
    gap = np.full(pa.shape[:-2], -np.inf)
    for poly in (pa, pb):
        for i in (0, 1):
            edge = poly[..., i + 1, :] - poly[..., i, :]
            length = np.hypot(edge[..., 0], edge[..., 1])
            nx, ny = -edge[..., 1] / length, edge[..., 0] / length  # unit edge normal
            # corner by corner: reductions over a length-4 axis are slow in numpy
            proj_a = [pa[..., c, 0] * nx + pa[..., c, 1] * ny for c in range(4)]
            proj_b = [pb[..., c, 0] * nx + pb[..., c, 1] * ny for c in range(4)]
            lo_a, hi_a = np.minimum.reduce(proj_a), np.maximum.reduce(proj_a)
            lo_b, hi_b = np.minimum.reduce(proj_b), np.maximum.reduce(proj_b)
            gap = np.maximum(gap, np.maximum(lo_b - hi_a, lo_a - hi_b))
    return gap


def footprint_at(c, t):
    x, y, angle, speed, length, width = c
    h = math.radians(angle)
    t = np.asarray(t, dtype=float)
    return corners(x + speed * math.sin(h) * t, y + speed * math.cos(h) * t,
                   np.full_like(t, angle), np.full_like(t, length), np.full_like(t, width))


HORIZON_S = 10.0
STEP_S = 0.002


def sampled_tmtc(a, b, *tols, horizon=HORIZON_S, step=STEP_S):
    """First sampled time in [0, horizon] at which the footprints come within tol; inf if none.
    One result per tol (a tuple if several)."""
    t = np.arange(0.0, horizon + step / 2, step)
    gap = separation(footprint_at(a, t), footprint_at(b, t))
    firsts = tuple(float(t[np.argmax(gap <= tol)]) if (gap <= tol).any() else INF for tol in tols)
    return firsts if len(firsts) > 1 else firsts[0]


def assert_agrees_with_sampler(a, b):
    # The module decides *whether* the cars touch with a tolerance (gaps up to CONTACT_TOLERANCE_M
    # count) but computes *when* from the true footprints. So its answer lies between the first
    # contact of the widened footprints (known to within one step) and that of the true ones.
    exact = tmtc(a, b)
    first_wide, first_true = sampled_tmtc(a, b, CONTACT_TOLERANCE_M, 0.0)
    if math.isfinite(first_wide):
        assert first_wide - STEP_S - 1e-9 <= exact <= first_true + 1e-6, (exact, first_wide, first_true)
    elif exact <= HORIZON_S:
        # No sample touches, yet a contact within the horizon: it must be a graze (e.g. corner meets
        # corner) that begins and ends between two samples. Sample finely around it to confirm.
        t = exact + np.linspace(-STEP_S, STEP_S, 401)
        t = t[t >= 0.0]
        touching = separation(footprint_at(a, t), footprint_at(b, t)) <= CONTACT_TOLERANCE_M
        assert touching.sum() < 200, exact  # touching for less than one step
    else:
        assert exact > HORIZON_S - STEP_S, (exact, first_wide)
    if exact <= HORIZON_S:
        # ... and at the reported time they really touch.
        assert separation(footprint_at(a, exact), footprint_at(b, exact)) <= 2 * CONTACT_TOLERANCE_M


# ---------------------------------------------------------------------------
# TMTC, hand-worked scenes

def test_following_same_lane():
    leader = car(30.0, 0.0, EAST, 5.0)
    follower = car(10.0, 0.0, EAST, 10.0)
    # leader's rear at 30 - 5 = 25; gap 25 - 10 = 15 m, closing 10 - 5 = 5 m/s -> 3 s
    assert tmtc(follower, leader) == pytest.approx(3.0)


def test_following_north_is_exact_to_the_bit():
    # gap (20 - 5) - 10 = 5 m, closing 10 - 5 = 5 m/s -> 1 s; headings 0 deg make the arithmetic exact
    assert tmtc(car(0.0, 10.0, NORTH, 10.0), car(0.0, 20.0, NORTH, 5.0)) == 1.0


def test_faster_leader_pulls_away():
    # same gap of 15 m but the leader is faster: never closes
    assert tmtc(car(10.0, 0.0, EAST, 10.0), car(30.0, 0.0, EAST, 12.0)) == INF


class TestCrossing:
    # A drives east along y = 0, front at x = -10, 10 m/s: its footprint spans x in [-15 + 10t, -10 + 10t],
    # y in [-1, 1]; it covers B's lane x in [-1, 1] for t in [0.9, 1.6].
    A = car(-10.0, 0.0, EAST, 10.0)

    def test_side_of_a_hit_by_front_of_b(self):
        b = car(0.0, -12.0, NORTH, 10.0)
        # B spans y in [-17 + 10t, -12 + 10t]: in A's lane y in [-1, 1] for t in [1.1, 1.8]
        # overlap of [0.9, 1.6] and [1.1, 1.8] starts at 1.1 s (B's bumper meets A's right side)
        assert tmtc(self.A, b) == pytest.approx(1.1)

    def test_front_of_a_hits_side_of_b(self):
        b = car(0.0, -5.0, NORTH, 10.0)
        # B in A's lane for t in [0.4, 1.1]; overlap with [0.9, 1.6] starts at 0.9 s
        assert tmtc(self.A, b) == pytest.approx(0.9)

    def test_a_clears_before_b_arrives(self):
        b = car(0.0, -20.0, NORTH, 10.0)
        # B in A's lane for t in [1.9, 2.6]; A has left B's lane at 1.6 s -> no contact
        assert tmtc(self.A, b) == INF

    def test_corners_graze_as_a_clears(self):
        b = car(0.0, -17.0, NORTH, 10.0)
        # B in A's lane for t in [1.6, 2.3]: it arrives just as A leaves, at 1.6 s A's rear-right
        # corner (1, -1) meets B's front-right corner (1, -1). A touch for an instant still counts.
        assert tmtc(self.A, b) == pytest.approx(1.6)

    def test_a_graze_between_samples(self):
        # the graze above, 0.01 m further back for both: at 1.601 s, between the samples 1.600 and 1.602
        a, b = car(-10.01, 0.0, EAST, 10.0), car(0.0, -17.01, NORTH, 10.0)
        assert tmtc(a, b) == pytest.approx(1.601)
        assert sampled_tmtc(a, b, CONTACT_TOLERANCE_M) == INF  # the sampler misses it
        assert_agrees_with_sampler(a, b)

    def test_b_waits_at_the_crossing(self):
        b = car(0.0, -3.0, NORTH, 0.0)
        # B stopped with its front 2 m short of A's lane (y = -1): A drives past untouched
        assert tmtc(self.A, b) == INF

    def test_b_stopped_in_the_crossing(self):
        b = car(0.0, 0.0, NORTH, 0.0)
        # B's footprint covers x in [-1, 1] across A's lane; A's front reaches x = -1 after 9 m -> 0.9 s
        assert tmtc(self.A, b) == pytest.approx(0.9)


class TestMerging:
    def test_slides_in_sideways(self):
        # A heads north from (0, 0). B heads 30 deg, front at (-5, -2), 10 m/s; A drives at B's northward
        # speed 10 cos 30 deg, so relative to A, B moves only east at 10 sin 30 deg = 5 m/s.
        # B's front-right corner (front + (cos 30, -sin 30)) = (-5 + 0.866, -2.5) is its easternmost point
        # and lies beside A's left side x = -1 (A spans y in [-5, 0]): contact after (4 - cos 30 deg) / 5 s.
        a = car(0.0, 0.0, NORTH, 10.0 * math.cos(math.radians(30.0)))
        b = car(-5.0, -2.0, 30.0, 10.0)
        assert tmtc(a, b) == pytest.approx((4.0 - math.cos(math.radians(30.0))) / 5.0)  # 0.6268 s

    @pytest.mark.parametrize("b", [
        car(-6.0, -4.0, 30.0, 12.0),   # merging from behind-left, faster
        car(-8.0, 2.0, 30.0, 9.0),     # merging from the left, level
        car(-6.0, -4.0, 30.0, 2.0),    # too slow to reach A's lane before A has gone
        car(-4.0, -10.0, 15.0, 14.0),  # shallow merge from far behind
    ])
    def test_against_brute_force_sampling(self, b):
        assert_agrees_with_sampler(car(0.0, 0.0, NORTH, 8.0), b)


class TestParallel:
    # Adjacent lanes 3.2 m apart, 2 m wide cars: 1.2 m between their sides.
    def test_side_by_side_same_speed(self):
        assert tmtc(car(0.0, 0.0, EAST, 10.0), car(0.0, 3.2, EAST, 10.0)) == INF

    def test_overtaking_in_the_next_lane(self):
        assert tmtc(car(0.0, 0.0, EAST, 10.0), car(-20.0, 3.2, EAST, 20.0)) == INF

    def test_oncoming_in_the_next_lane(self):
        assert tmtc(car(0.0, 0.0, EAST, 10.0), car(30.0, 3.2, WEST, 10.0)) == INF

    def test_touching_sides_moving_together(self):
        # lane centres exactly one width apart: the sides touch -> 0
        assert tmtc(car(0.0, 0.0, EAST, 10.0), car(1.0, 2.0, EAST, 10.0)) == 0.0


class TestDiverging:
    def test_back_to_back(self):
        # A east spans x in [-5, 0]; B west spans x in [-12, -7]: 2 m apart and driving apart
        assert tmtc(car(0.0, 0.0, EAST, 10.0), car(-12.0, 0.0, WEST, 10.0)) == INF

    def test_fanning_out_from_one_point(self):
        # both rear bumpers near the origin, heading 45 deg apart at equal speed
        assert tmtc(car(-2.0, 6.0, NORTH, 10.0), car(6.0, 6.0, 45.0, 10.0)) == INF


class TestStopped:
    def test_both_stopped_apart(self):
        assert tmtc(car(10.0, 0.0, EAST, 0.0), car(30.0, 0.0, EAST, 0.0)) == INF

    def test_one_stopped_in_the_path(self):
        # stopped car's rear at 30 - 5 = 25; gap 15 m at 10 m/s -> 1.5 s
        assert tmtc(car(10.0, 0.0, EAST, 10.0), car(30.0, 0.0, EAST, 0.0)) == pytest.approx(1.5)

    def test_stopped_car_behind_a_mover_in_reverse_order(self):
        # the stopped car is behind: the mover drives away
        assert tmtc(car(10.0, 0.0, EAST, 10.0), car(0.0, 0.0, EAST, 0.0)) == INF


class TestAlreadyTouching:
    def test_overlapping(self):
        assert tmtc(car(0.0, 0.0, EAST, 10.0), car(3.0, 0.5, EAST, 2.0)) == 0.0

    def test_bumper_to_bumper(self):
        # B's rear at 5 - 5 = 0 is A's front: touching counts as contact
        assert tmtc(car(0.0, 0.0, EAST, 0.0), car(5.0, 0.0, EAST, 0.0)) == 0.0

    def test_touching_while_driving_apart_is_still_zero(self):
        assert tmtc(car(0.0, 0.0, EAST, 5.0), car(5.0, 0.0, EAST, 10.0)) == 0.0

    def test_crossed_at_right_angles(self):
        assert tmtc(car(0.0, 0.0, EAST, 10.0), car(-2.0, 2.0, NORTH, 10.0)) == 0.0


class TestHeadOn:
    def test_same_lane(self):
        # fronts 20 m apart, closing at 10 + 10 = 20 m/s -> 1 s
        assert tmtc(car(0.0, 0.0, EAST, 10.0), car(20.0, 0.0, WEST, 10.0)) == pytest.approx(1.0)

    def test_north_against_south(self):
        # fronts 30 m apart, closing at 10 + 5 = 15 m/s -> 2 s
        assert tmtc(car(0.0, 0.0, NORTH, 10.0), car(0.0, 30.0, SOUTH, 5.0)) == pytest.approx(2.0)

    def test_offset_but_overlapping_widths(self):
        # 1.5 m lateral offset < 2 m width: the front corners meet, still after 1 s
        assert tmtc(car(0.0, 0.0, EAST, 10.0), car(20.0, 1.5, WEST, 10.0)) == pytest.approx(1.0)

    def test_offset_more_than_a_width(self):
        # 2.5 m offset: they brush past with 0.5 m to spare
        assert tmtc(car(0.0, 0.0, EAST, 10.0), car(20.0, 2.5, WEST, 10.0)) == INF

    def test_against_a_stationary_car_facing_us(self):
        # B faces west, front at 20: its footprint spans x in [20, 25]; A's front needs 20 m at 8 m/s -> 2.5 s
        assert tmtc(car(0.0, 0.0, EAST, 8.0), car(20.0, 0.0, WEST, 0.0)) == pytest.approx(2.5)


class TestArrays:
    def test_broadcasts_and_returns_float64(self):
        # one leader, three followers: gaps 15, 5, -5 (overlap) m at closing 5 m/s
        out = tmtc_s(np.array([10.0, 20.0, 30.0]), 0.0, EAST, 10.0, 5.0, 2.0,
                     30.0, 0.0, EAST, 5.0, 5.0, 2.0)
        assert out.dtype == np.float64 and out.shape == (3,)
        np.testing.assert_allclose(out, [3.0, 1.0, 0.0])

    def test_scalar_arguments_give_a_0d_array(self):
        out = tmtc_s(*car(10.0, 0.0, EAST, 10.0), *car(30.0, 0.0, EAST, 5.0))
        assert isinstance(out, np.ndarray) and out.shape == () and out.dtype == np.float64

    def test_non_finite_input_gives_nan(self):
        out = tmtc_s(np.array([np.nan, 10.0]), 0.0, EAST, 10.0, 5.0, 2.0, 30.0, 0.0, EAST, 5.0, 5.0, 2.0)
        assert math.isnan(out[0]) and out[1] == pytest.approx(3.0)


# ---------------------------------------------------------------------------
# TMTC, properties

coord = st.floats(-40.0, 40.0)
angle = st.floats(0.0, 360.0)
speed = st.floats(0.0, 20.0)
cars = st.builds(car, coord, coord, angle, speed, st.floats(2.0, 12.0), st.floats(1.0, 3.0))
# Deterministic and without an example database on disk, so runs are reproducible and leave no files.
PROPERTY = settings(max_examples=200, deadline=None, database=None, derandomize=True)


# Relative motion slower than PARALLEL_TOLERANCE_MPS (1e-9 m/s) along an axis counts as none, so a
# scene right at that threshold may give "touch after gap / 1e-9 s" one way and "never" the other.
# Gaps beyond CONTACT_TOLERANCE_M make that at least 1e3 s: beyond it, both mean "no conflict".
FAR_S = 1e3


def same_tmtc(t1, t2):
    return (t1 > FAR_S and t2 > FAR_S) or math.isclose(t1, t2, rel_tol=1e-6, abs_tol=1e-6)


@PROPERTY
@given(cars, cars)
def test_is_non_negative_or_inf(a, b):
    t = tmtc(a, b)
    assert t >= 0.0  # inf included, NaN excluded


@PROPERTY
@given(cars, cars)
def test_is_symmetric(a, b):
    assert tmtc(a, b) == tmtc(b, a)


def translated(c, dx, dy):
    x, y, *rest = c
    return (x + dx, y + dy, *rest)


def rotated(c, theta_deg):
    # Clockwise about the origin, like SUMO angles, so theta adds to the heading.
    x, y, ang, *rest = c
    th = math.radians(theta_deg)
    return (x * math.cos(th) + y * math.sin(th), -x * math.sin(th) + y * math.cos(th), ang + theta_deg, *rest)


@PROPERTY
@given(cars, cars, st.floats(-1000.0, 1000.0), st.floats(-1000.0, 1000.0))
def test_invariant_under_common_translation(a, b, dx, dy):
    assert same_tmtc(tmtc(translated(a, dx, dy), translated(b, dx, dy)), tmtc(a, b))


@PROPERTY
@given(cars, cars, st.floats(-360.0, 360.0))
def test_invariant_under_common_rotation(a, b, theta):
    assert same_tmtc(tmtc(rotated(a, theta), rotated(b, theta)), tmtc(a, b))


def test_rotating_the_scene_by_90_degrees():
    # the following case turned to face south: same 3 s
    follower, leader = car(10.0, 0.0, EAST, 10.0), car(30.0, 0.0, EAST, 5.0)
    assert tmtc(rotated(follower, 90.0), rotated(leader, 90.0)) == pytest.approx(3.0)


@PROPERTY
@given(cars, cars)
def test_agrees_with_brute_force_sampling(a, b):
    assert_agrees_with_sampler(a, b)


# ---------------------------------------------------------------------------
# Trace-level metrics

FOLLOWING = [
    (car(10.0, 0.0, EAST, 10.0), car(30.0, 0.0, EAST, 5.0)),  # gap 15 m, closing 5 m/s -> 3 s
    (car(11.0, 0.0, EAST, 10.0), car(30.5, 0.0, EAST, 5.0)),  # gap 14.5 m -> 2.9 s
    (car(26.0, 0.0, EAST, 10.0), car(31.0, 0.0, EAST, 5.0)),  # leader's rear 31 - 5 = 26 = follower's front: touching -> 0
]
PARALLEL = [(car(0.0, 0.0, EAST, 10.0), car(0.0, 3.2, EAST, 10.0))]  # adjacent lanes -> inf


def test_tmtc_series_is_one_value_per_row():
    tr = trace(FOLLOWING)
    tr.index = [7, 8, 9]
    s = tmtc_series(tr)
    assert s.name == "tmtc_s" and list(s.index) == [7, 8, 9] and s.dtype == np.float64
    np.testing.assert_allclose(s.to_numpy(), [3.0, 2.9, 0.0])


def test_tmtc_series_ignores_extra_columns():
    tr = trace(FOLLOWING[:1], lane="E0_0", step=[0])
    np.testing.assert_allclose(tmtc_series(tr).to_numpy(), [3.0])


def test_min_tmtc():
    assert min_tmtc_s(trace(FOLLOWING[:2])) == pytest.approx(2.9)  # min(3.0, 2.9)
    assert min_tmtc_s(trace(PARALLEL)) == INF  # no conflict
    assert min_tmtc_s(trace([])) == INF  # empty trace


def test_near_miss_threshold_is_hayward_one_second():
    assert NEAR_MISS_THRESHOLD_S == 1.0


def test_near_miss_is_strictly_below_threshold():
    # north-bound following with TMTC exactly 1 s (exact arithmetic): not a near miss at 1 s
    exactly_one = trace([(car(0.0, 10.0, NORTH, 10.0), car(0.0, 20.0, NORTH, 5.0))])
    assert min_tmtc_s(exactly_one) == 1.0
    assert near_miss(exactly_one) is False  # 1.0 < 1.0 is false
    assert near_miss(exactly_one, threshold_s=1.0 + 1e-9) is True
    # gap 4.5 m at 5 m/s -> 0.9 s: a near miss; gap 5.5 m -> 1.1 s: not one
    assert near_miss(trace([(car(0.0, 10.5, NORTH, 10.0), car(0.0, 20.0, NORTH, 5.0))])) is True
    assert near_miss(trace([(car(0.0, 9.5, NORTH, 10.0), car(0.0, 20.0, NORTH, 5.0))])) is False
    # min TMTC 2.9 s: a near miss only for a threshold above 2.9
    assert near_miss(trace(FOLLOWING[:2]), threshold_s=3.0) is True
    assert near_miss(trace(PARALLEL)) is False
    assert near_miss(trace([])) is False


def test_near_miss_rejects_a_bad_threshold():
    with pytest.raises(ValueError, match="threshold_s"):
        near_miss(trace(PARALLEL), threshold_s=float("nan"))


def test_collided():
    assert collided(trace(FOLLOWING, collision=[False, False, True])) is True
    assert collided(trace(FOLLOWING)) is False
    assert collided(trace([])) is False


def test_time_to_goal():
    # first row at 0.0 s, first at_goal row is the second (0.1 s) -> 0.1 s
    assert time_to_goal_s(trace(FOLLOWING, at_goal=[False, True, True])) == pytest.approx(0.1)
    # measured from the first row's time, not from 0
    tr = trace(FOLLOWING, at_goal=[False, False, True])
    tr["time_s"] = [12.0, 12.5, 13.5]
    assert time_to_goal_s(tr) == pytest.approx(1.5)  # 13.5 - 12.0
    assert time_to_goal_s(trace(FOLLOWING, at_goal=[True, True, True])) == 0.0
    assert math.isnan(time_to_goal_s(trace(FOLLOWING)))  # never reached
    assert math.isnan(time_to_goal_s(trace([])))


def test_summarize():
    tr = trace(FOLLOWING[:2], collision=[False, False], at_goal=[False, True])
    m = summarize(tr)
    # goal at 0.1 s; min TMTC 2.9 s is not below 1 s; no collision
    assert m == EpisodeMetrics(t_goal_s=pytest.approx(0.1), min_tmtc_s=pytest.approx(2.9),
                               near_miss=False, collision=False)
    assert summarize(tr, threshold_s=3.0).near_miss is True  # 2.9 < 3.0
    with pytest.raises(AttributeError):
        m.collision = True  # frozen


def test_summarize_a_crash():
    tr = trace(FOLLOWING, collision=[False, False, True])
    m = summarize(tr)
    # touching on the last row -> min TMTC 0 -> near miss; goal never reached
    assert (m.min_tmtc_s, m.near_miss, m.collision) == (0.0, True, True)
    assert math.isnan(m.t_goal_s)


class TestBadTraces:
    def test_missing_columns_are_named(self):
        tr = trace(FOLLOWING).drop(columns=["human_speed_mps", "ego_width_m"])
        for metric in (tmtc_series, min_tmtc_s, near_miss, summarize):
            with pytest.raises(ValueError, match=r"missing.*ego_width_m.*human_speed_mps"):
                metric(tr)

    def test_missing_flag_columns(self):
        with pytest.raises(ValueError, match="collision"):
            collided(trace(FOLLOWING).drop(columns=["collision"]))
        with pytest.raises(ValueError, match="at_goal"):
            time_to_goal_s(trace(FOLLOWING).drop(columns=["at_goal"]))
        with pytest.raises(ValueError, match="time_s"):
            summarize(trace(FOLLOWING).drop(columns=["time_s"]))

    def test_missing_columns_raise_even_when_empty(self):
        with pytest.raises(ValueError, match="human_x_m"):
            min_tmtc_s(trace([]).drop(columns=["human_x_m"]))

    @pytest.mark.parametrize("column", ["ego_x_m", "human_y_m", "human_speed_mps", "ego_angle_deg"])
    @pytest.mark.parametrize("bad", [float("nan"), float("inf")])
    def test_non_finite_values_are_named(self, column, bad):
        tr = trace(FOLLOWING)
        tr.loc[1, column] = bad
        with pytest.raises(ValueError, match=column):
            tmtc_series(tr)

    def test_non_positive_size(self):
        tr = trace(FOLLOWING)
        tr.loc[0, "human_length_m"] = 0.0
        with pytest.raises(ValueError, match="human_length_m"):
            min_tmtc_s(tr)

    def test_missing_flag_values(self):
        with pytest.raises(ValueError, match="collision"):
            collided(trace(FOLLOWING, collision=[False, None, True]))

    def test_non_numeric_values_are_named(self):
        tr = trace(FOLLOWING)
        tr["ego_y_m"] = ["a", "b", "c"]
        with pytest.raises(ValueError, match="ego_y_m"):
            tmtc_series(tr)


def test_a_goal_reached_in_a_colliding_step_is_no_goal():
    # The ego's rear clears the point in the same step SUMO reports the contact: a collision, no T(goal).
    rows = [dict(time_s=t, ego_x_m=x, ego_y_m=0.0, ego_angle_deg=90.0, ego_speed_mps=5.0, ego_length_m=5.0,
                 ego_width_m=2.0, human_x_m=x - 4.0, human_y_m=0.0, human_angle_deg=90.0, human_speed_mps=5.0,
                 human_length_m=5.0, human_width_m=2.0, collision=c, at_goal=g)
            for t, x, c, g in ((0.0, 0.0, False, False), (0.1, 0.5, True, True))]
    m = summarize(pd.DataFrame(rows))
    assert m.collision and math.isnan(m.t_goal_s)
