"""The planner's own model of the world: dynamics, conflict zone, robot reward, and leaf estimate.

Everything here is vectorised numpy over search nodes and knows nothing of the belief.

Dynamics. :func:`euler_steps` is :func:`sumo_ipl.world.state.euler_step` (SUMO's Euler update, the rule
the co-simulation applies every SUMO step) applied element-wise to arrays, with the same operations in
the same order, so that for the same inputs it gives the same numbers (tests check this bit for bit).
An action is held for a decision period of ``scenario.steps_per_decision`` SUMO steps.

Conflict zone (derived from the scenario's car footprints, :meth:`ConflictModel.from_scenario`):

- crossing (paths cross at an angle, intersection): the ego covers the human's path while its front is
  within ``W_H/2 + margin`` before the colliding point and its rear not yet ``W_H/2 + margin`` past it,
  i.e. ``-(L_R + W_H/2 + m) < d_R < W_H/2 + m`` (exact for a right-angle crossing of rectangles), and
  the same for the human with the ego's width. A collision is both inside at the same SUMO step.
- merge (the paths join and share a lane after the point): both fronts are inside the merge zone,
  which starts where the converging lanes come within half the two widths of each other (from the
  network's geometry, ``Scenario.ego_zone_entry_m``: about 11.6 m before the point here), and the
  longitudinal gap is below a car length plus the margin,
  ``-(L_H + m) < d_H - d_R < L_R + m``.
- lane switch (the ego's lane ends; its goal is the human's lane): the ego is never on the human's lane
  before it switches, so only a switch can collide with the human; keeping its lane, the ego collides with
  the lane's end when that stops it harder than its emergencyDecel. A switch takes ``SWITCH_TIME_S`` from
  the lane's centre (at the root what is left of one under way, :func:`switch_remaining_s`); switching
  while ``-(L_H + m) < d_H - d_R < L_R + m`` now or at its end is a collision, and so is one whose bumper
  gap the closing speed would close within ``SWITCH_TMTC_S`` (a near-miss at best); any other switch
  reaches the goal when it ends.

Robot reward r_R (per decision, discounted by ``gamma`` per decision):

- time: ``-TIME_COST_PER_S`` per second not at the goal. The task is to arrive soon; every decision
  spent waiting costs the same.
- goal: ``+GOAL_REWARD`` once, on reaching the goal. With time alone, never arriving would only cost
  ``TIME_COST_PER_S * period / (1 - gamma)`` (10 with the defaults); the goal reward makes arriving
  worth it even when the discount makes far-off time costs small. An arrival is valued at the SUMO step
  it happens, as the evaluator's T(goal) is measured (:func:`value_of_arrival`: the time cost until then,
  then the goal, discounted to that moment), in the search's tree as in the leaf estimate. Valued at the
  end of its decision instead, every action that arrives within one decision would be worth the same, and
  a tree that reaches the goal inside its horizon would value an arrival otherwise than one that reaches it
  beyond (what that did to the agreement with a deeper search: docs/benchmarks.md).
- collision: ``-COLLISION_COST`` once, and the episode ends. It is chosen so that a collision is never
  worth the risk: the most any plan can gain in r_R plus the exploration bonus is below
  ``GOAL_REWARD + TIME_COST_PER_S * period / (1 - gamma) + beta * 2 / (1 - gamma)``, so a collision
  probability of a few percent already outweighs every gain.
- no progress term: time and goal already rank a sooner arrival higher; a reward per metre would
  count the same thing twice and pay the ego for driving into the conflict zone.

Leaf estimate (the value of a state at the search horizon, r_R only, no bonus): the human is assumed to
keep its speed; the ego either goes (accelerates to its goal at its vType's accel, allowed when it does not
overlap the human in the conflict zone) or waits (enters the zone when the human has left it; possible
when it can still stop before the zone braking at its vType's decel). The better one's time to goal T is turned into value with
:func:`value_of_arrival`; when neither is possible the leaf is a collision. Lane switch: switch now if the
gap allows, else the sooner of getting a car length ahead of the human (accelerating, with room left to
switch before the lane ends) or letting it pass (braking, which needs a stop at the lane's end at the latest);
either way the switch itself then takes ``SWITCH_TIME_S``; when none of them is possible, a collision with the
lane's end.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ..world.scenario import Scenario
from ..world.state import follow_accel_cap_mps2

TIME_COST_PER_S = 1.0
GOAL_REWARD = 20.0
COLLISION_COST = 1000.0
#: Clearance [m] added to the footprints: SUMO's minGap of the route files' vTypes for gaps along a
#: lane, half a metre across paths (SUMO flags contact of the footprints, with mingap-factor 0).
GAP_MARGIN_M = 2.0
CROSS_MARGIN_M = 0.5
#: A lane switch must leave the two cars at least this TMTC [s] apart at their closing speed: the
#: near-miss threshold (1 s) plus half a second for the human's reaction.
SWITCH_TMTC_S = 1.5
#: How long a lane switch takes from the lane's centre until the ego's centre is in the next lane [s]:
#: 1.6 m (half a 3.2 m lane) at SUMO's default maxSpeedLat 1 m/s and lateral acceleration 1 m/s^2
#: (measured in SUMO's sublane model: 2.1 s; :func:`switch_sumo_s` from rest).
SWITCH_TIME_S = 2.1
SWITCH_LATERAL_M = 1.6
#: SUMO's sublane model moves a car sideways at most at its vType's maxSpeedLat (default 1 m/s, the route
#: files' vTypes keep it), changing its lateral speed by at most 1 m/s^2 (SUMO's lateral acceleration).
SWITCH_SPEED_LAT_MPS = 1.0
SWITCH_ACCEL_LAT_MPS2 = 1.0

CROSSING, MERGE, LANE_SWITCH = "crossing", "merge", "lane_switch"
#: A merge ahead of a human counts as safe in the leaf estimate only with this time headway [s] for the
#: human behind, on top of a car length and the margin: the near-miss threshold (TMTC < 1 s). oracle-rule asks
#: the same of a merge ahead of a human and, for the ego, of a merge behind one (:func:`merge_room_m`).
MERGE_HEADWAY_S = 1.0


def merge_room_m(band_m, v_follower_mps):
    """The least front-to-front gap [m] between two cars at a merge for the one behind at ``v_follower_mps``: the
    collision band on that side (``gap_ahead_m`` with the ego ahead, ``gap_behind_m`` with it behind) and
    ``MERGE_HEADWAY_S`` of the follower's speed, room for it to answer."""
    return band_m + MERGE_HEADWAY_S * v_follower_mps


@dataclass(frozen=True)
class Reward:
    """r_R's weights (see the module docstring for the reasons)."""

    time_cost_per_s: float = TIME_COST_PER_S
    goal: float = GOAL_REWARD
    collision: float = COLLISION_COST


@dataclass(frozen=True)
class ConflictModel:
    """When predicted states collide, when the ego is at its goal, and the cars' limits.

    Each length and speed is a float for one (ego, human) pair, or for P pairs searched together an
    array with the pair axis leading (:meth:`stack`); every method broadcasts it.
    """

    kind: str
    ego_front_m: float  # the ego is in the crossing zone for -ego_back_m < d_R < ego_front_m
    ego_back_m: float
    human_front_m: float
    human_back_m: float
    gap_ahead_m: float  # along a lane: collision for -gap_behind_m < d_H - d_R < gap_ahead_m
    gap_behind_m: float
    gap_margin_m: float  # the margin in gap_ahead_m / gap_behind_m (beyond the car lengths)
    goal_d_r_m: float  # crossing/merge: at the goal once d_R <= goal_d_r_m
    ego_max_speed_mps: float
    human_max_speed_mps: float
    #: The ego's vType: its accelerate and decelerate actions [m/s^2, > 0] and its emergencyDecel (the
    #: floor of a gap-keeping cap, :func:`~sumo_ipl.world.state.follow_accel_cap_mps2`).
    ego_accel_mps2: float
    ego_decel_mps2: float
    ego_emergency_decel_mps2: float
    dt_s: float
    steps_per_decision: int
    #: Several humans: the other humans' crossing zones along the ego's path, in this pair's d_R
    #: (lo < d_R < hi for the ego's front). At a crossing every level of the search counts the ego's
    #: front in one while its human is there as a collision (``search._blocked``), and the leaf estimate
    #: does not count a wait that stops the ego inside one as safe if that human comes before the ego,
    #: waiting for this pair's human, can leave the zone again (:func:`leaf_value`). Empty with one human.
    block_lo_m: tuple = ()
    block_hi_m: tuple = ()

    @classmethod
    def from_scenario(cls, sc: Scenario, cross_margin_m: float = CROSS_MARGIN_M,
                      gap_margin_m: float = GAP_MARGIN_M) -> "ConflictModel":
        kind = LANE_SWITCH if sc.lane_switch else MERGE if sc.merges else CROSSING
        e, h = sc.ego, sc.human
        # Where a front can first touch the other car: at a right-angle crossing half the other's width
        # before the point; at a merge metres before the lanes join, where the converging lanes come
        # within half the two widths (Scenario.*_zone_entry_m, from the network's geometry).
        merge_r, merge_h = (sc.ego_zone_entry_m, sc.human_zone_entry_m) if kind == MERGE else (0.0, 0.0)
        ego_front = max(h.width_m / 2, merge_r) + cross_margin_m
        human_front = max(e.width_m / 2, merge_h) + cross_margin_m
        return cls(
            kind=kind,
            ego_front_m=ego_front, ego_back_m=e.length_m + h.width_m / 2 + cross_margin_m,
            human_front_m=human_front, human_back_m=h.length_m + e.width_m / 2 + cross_margin_m,
            gap_ahead_m=e.length_m + gap_margin_m, gap_behind_m=h.length_m + gap_margin_m, gap_margin_m=gap_margin_m,
            goal_d_r_m=-(e.length_m + sc.goal_clearance_m),
            ego_max_speed_mps=e.max_speed_mps, human_max_speed_mps=h.max_speed_mps,
            ego_accel_mps2=e.accel_mps2, ego_decel_mps2=e.decel_mps2,
            ego_emergency_decel_mps2=e.emergency_decel_mps2, dt_s=sc.step_length_s, steps_per_decision=sc.steps_per_decision,
        )

    @classmethod
    def stack(cls, models: "list[ConflictModel]", ndim: int = 1) -> "ConflictModel":
        """One model for P pairs of one kind and one clock (``kind``, ``dt_s``, ``steps_per_decision``
        shared): every other field an array of shape (P,) + (1,) * (ndim - 1), the pair axis leading,
        so that it broadcasts against arrays of ``ndim`` axes whose first is the pair."""
        first = models[0]
        shape = (len(models),) + (1,) * (ndim - 1)
        blocks = {f: tuple(np.array([getattr(m, f)[k] for m in models], dtype=float).reshape(shape)
                           for k in range(len(first.block_lo_m))) for f in ("block_lo_m", "block_hi_m")}
        return cls(first.kind, *(np.array([getattr(m, f) for m in models], dtype=float).reshape(shape)
                                 for f in _PER_PAIR), dt_s=first.dt_s, steps_per_decision=first.steps_per_decision,
                   **blocks)

    def blocking(self, others: "list[ConflictModel]", offsets_m: "list[float]") -> "ConflictModel":
        """This pair's model with the other humans' zones as waits it must not stop in: ``offsets_m[j]``
        is s_this - s_other, the other's colliding point that much before this one's on the ego's path
        (so d_R here = d_R there + offset); the ego's front blocks the other's crossing while
        -ego_back < d_R there < ego_front."""
        return dataclasses.replace(self, block_lo_m=tuple(o - m.ego_back_m for m, o in zip(others, offsets_m)),
                                   block_hi_m=tuple(o + m.ego_front_m for m, o in zip(others, offsets_m)))

    @property
    def period_s(self) -> float:
        return self.dt_s * self.steps_per_decision

    def collide(self, d_h: np.ndarray, d_r: np.ndarray) -> np.ndarray:
        """Do cars at these (broadcast) distances touch? (crossing and merge; lane switch: never on
        different lanes, see :meth:`switch_collides`)."""
        d_h, d_r = np.asarray(d_h), np.asarray(d_r)
        if self.kind == CROSSING:
            return ((d_r < self.ego_front_m) & (d_r > -self.ego_back_m)
                    & (d_h < self.human_front_m) & (d_h > -self.human_back_m))
        if self.kind == MERGE:
            gap = d_h - d_r
            return ((d_r < self.ego_front_m) & (d_h < self.human_front_m)
                    & (gap < self.gap_ahead_m) & (gap > -self.gap_behind_m))
        return np.zeros(np.broadcast(d_h, d_r).shape, dtype=bool)

    def switch_collides(self, d_h: np.ndarray, d_r: np.ndarray, v_h: np.ndarray, v_r: np.ndarray,
                        duration_s: float = 0.0) -> np.ndarray:
        """Lane switch: would a switch started now put the ego onto the human, or so close in front of
        (behind) it that the closing speed makes TMTC shorter than ``SWITCH_TMTC_S``, now or when the
        switch ends ``duration_s`` later (both cars at their speeds)?"""
        d_h, d_r, v_h, v_r = (np.asarray(x) for x in (d_h, d_r, v_h, v_r))
        close = v_h - v_r  # closing speed [m/s] with the human behind (the same now and at the end)
        reach = SWITCH_TMTC_S * close  # the gap [m] that closes within SWITCH_TMTC_S
        behind_closing, ahead_closing = close > 0, close < 0
        bad = self._switch_gap_bad(d_h - d_r, behind_closing, ahead_closing, reach)
        if duration_s > 0:
            end = (d_h - v_h * duration_s) - (d_r - v_r * duration_s)
            bad |= self._switch_gap_bad(end, behind_closing, ahead_closing, reach)
        return bad

    def _switch_gap_bad(self, rel, behind_closing, ahead_closing, reach):
        """The switch test at one instant, ``rel`` = d_H - d_R (> 0: the human is behind the ego)."""
        overlap = (rel < self.gap_ahead_m) & (rel > -self.gap_behind_m)
        # bumper gaps [m] with the human behind / ahead after the switch, against what closes in time
        fast_b = (rel > 0) & behind_closing & (rel - (self.gap_ahead_m - self.gap_margin_m) < reach)
        fast_a = (rel <= 0) & ahead_closing & (-rel - (self.gap_behind_m - self.gap_margin_m) < -reach)
        return overlap | fast_b | fast_a

#: The fields of :class:`ConflictModel` that differ between pairs (the cars' footprints and limits).
_PER_PAIR = ("ego_front_m", "ego_back_m", "human_front_m", "human_back_m", "gap_ahead_m", "gap_behind_m",
             "gap_margin_m", "goal_d_r_m", "ego_max_speed_mps", "human_max_speed_mps", "ego_accel_mps2",
             "ego_decel_mps2", "ego_emergency_decel_mps2")


def switch_has_room(d_r, v_r, duration_s: float):
    """Lane switch: can a switch that takes ``duration_s`` at the ego's speed end before its lane does?"""
    return np.asarray(d_r) >= np.asarray(v_r) * duration_s


def switch_time_left_s(lateral_m: float) -> float:
    """What is left of a lane switch [s] when the ego has already moved ``lateral_m`` towards the lane, as if
    it moved sideways at a constant average speed (the demonstrations' expert's rule, demos/expert.py). It
    overstates what is left of a switch under way (by up to 0.3 s) and understates it for one resumed while the
    car still moves back to its lane's centre (by up to 0.8 s): :func:`switch_remaining_s`."""
    return SWITCH_TIME_S * min(max(1.0 - lateral_m / SWITCH_LATERAL_M, 0.0), 1.0)


def switch_remaining_s(lateral_m: float, lateral_speed_mps: float) -> float:
    """What the planners take to be left of a lane switch [s]: the larger of :func:`switch_sumo_s` (SUMO's
    sublane motion, from the ego's lateral offset and speed) and :func:`switch_time_left_s`. The switch's gap
    and room checks are safe when the switch takes no longer than they assume; the constant-speed rule's
    overstatement of a switch under way is kept as a margin for what the search does not model, that an abort
    does not stop the car moving over at once (SUMO's lateral inertia: a car 1.3 m over at 1 m/s drifts on
    into the next lane). Where a switch is resumed from moving back, SUMO's motion is the longer."""
    return max(switch_sumo_s(lateral_m, lateral_speed_mps), switch_time_left_s(lateral_m))


def switch_sumo_s(lateral_m: float, lateral_speed_mps: float) -> float:
    """What is left of a lane switch [s] as SUMO's sublane model moves the car, from its lateral offset and
    lateral speed (both towards the human's lane): a car still moving back (an aborted switch) first stops
    that at ``SWITCH_ACCEL_LAT_MPS2``, then speeds up sideways to ``SWITCH_SPEED_LAT_MPS`` until its centre is
    ``SWITCH_LATERAL_M`` over. From the centre at rest it is ``SWITCH_TIME_S``; within a SUMO step of SUMO's
    motion (tests/test_lane_switch.py)."""
    a, v_max = SWITCH_ACCEL_LAT_MPS2, SWITCH_SPEED_LAT_MPS
    u, dist, t = min(lateral_speed_mps, v_max), max(SWITCH_LATERAL_M - lateral_m, 0.0), 0.0
    if u < 0.0:  # moving back: stop first, and go back the ground lost
        t, dist, u = -u / a, dist + u * u / (2 * a), 0.0
    d_up = (v_max * v_max - u * u) / (2 * a)  # covered while speeding up to v_max
    if dist <= d_up:
        return t + (float(np.sqrt(u * u + 2 * a * dist)) - u) / a
    return t + (v_max - u) / a + (dist - d_up) / v_max


def euler_steps(v_mps: np.ndarray, a_mps2, n_steps: int, dt_s: float, v_max_mps,
                room_m: np.ndarray | None = None,
                leader: tuple[np.ndarray, float, float, float] | None = None,
                time_major: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """``n_steps`` SUMO steps of :func:`sumo_ipl.world.state.euler_step`, element-wise (broadcasting).

    Returns (speeds, cumulative distances) after each step, shape ``broadcast shape + (n_steps,)``, or
    ``(n_steps,) + broadcast shape`` with ``time_major`` (each step's values contiguous: the search's layout).
    ``room_m`` is the distance left to a lane end at the start (the car stops there, a collision if harder
    than its emergencyDecel: the search's ``_events``; ``inf``: no end),
    as the co-simulation passes it every step. ``leader`` = (bumper gap [m] at the start, the leader's
    speed [m/s], which it keeps, the car's decel and emergencyDecel): every step's acceleration is capped by
    :func:`sumo_ipl.world.state.follow_accel_cap_mps2`, as the co-simulation caps a gap-keeping planner's.
    """
    v, a = np.asarray(v_mps, dtype=float), np.asarray(a_mps2, dtype=float)
    shape = np.broadcast(v, a).shape
    adt = a * dt_s
    speeds = np.empty((n_steps,) + shape)
    dist = np.empty((n_steps,) + shape)
    if room_m is not None and np.min(room_m) > np.max(v_max_mps) * dt_s * n_steps + 1.0:
        room_m = None  # no car gets within a metre of its lane end: the rule cannot bind, the same numbers
    if room_m is None and leader is None and not np.logical_or.reduce(
            np.greater(v, v_max_mps) | np.less(v, 0.0), axis=None):
        # a constant acceleration from a speed in [0, v_max]: the speeds run monotonically into a bound and stay
        # there, so the running sums v + a dt + a dt + ..., clipped once, are the loop's speeds, and the running
        # sums of v dt its distances (both summed in the loop's order: the same numbers, in fewer calls)
        np.add(v, adt, out=speeds[0])
        for k in range(1, n_steps):
            np.add(speeds[k - 1], adt, out=speeds[k])
        np.minimum(np.maximum(speeds, 0.0, out=speeds), v_max_mps, out=speeds)
        np.multiply(speeds, dt_s, out=dist)
        for k in range(1, n_steps):
            np.add(dist[k - 1], dist[k], out=dist[k])
    else:
        x = np.zeros(shape)
        for k in range(n_steps):  # written in place: the same operations, fewer calls
            v_k, x_k = speeds[k], dist[k]
            if leader is not None:  # this step's cap, from this step's gap and speed
                gap = leader[0] + leader[1] * (k * dt_s) - x
                np.add(v, np.minimum(a, follow_accel_cap_mps2(gap, v, leader[1], dt_s, leader[2], leader[3])) * dt_s,
                       out=v_k)
            else:
                np.add(v, adt, out=v_k)
            np.minimum(np.maximum(v_k, 0.0, out=v_k), v_max_mps, out=v_k)
            if room_m is not None:
                np.minimum(v_k, np.maximum(room_m - x, 0.0) / dt_s, out=v_k)
            np.add(x, np.multiply(v_k, dt_s, out=x_k), out=x_k)
            v, x = v_k, x_k
    if time_major:
        return speeds, dist
    return np.moveaxis(speeds, 0, -1), np.moveaxis(dist, 0, -1)


def travel_time_s(v0_mps: np.ndarray, dist_m: np.ndarray, accel_mps2: float, v_max_mps: float) -> np.ndarray:
    """Time to cover ``dist_m`` (>= 0) from ``v0`` accelerating at ``accel_mps2`` > 0 up to ``v_max``."""
    v0 = np.minimum(v0_mps, v_max_mps)
    s = np.maximum(dist_m, 0.0)
    t_acc = (v_max_mps - v0) / accel_mps2
    s_acc = (v0 + v_max_mps) / 2 * t_acc
    t1 = (np.sqrt(v0 * v0 + 2 * accel_mps2 * np.minimum(s, s_acc)) - v0) / accel_mps2
    return np.where(s <= s_acc, t1, t_acc + (s - s_acc) / v_max_mps)


def stops_before_zone(cm: ConflictModel, d_r, v_r):
    """Can the ego, braking at its vType's decel, still stop before the conflict zone?"""
    return v_r * v_r / (2 * cm.ego_decel_mps2) < d_r - cm.ego_front_m


def _braking_time_s(v0_mps, dist_m, decel_mps2):
    """Time to cover ``dist_m`` from ``v0`` braking at ``decel_mps2`` > 0 (inf where the car stops first)."""
    v0, s = np.asarray(v0_mps, dtype=float), np.maximum(dist_m, 0.0)
    disc = v0 * v0 - 2 * decel_mps2 * s
    with np.errstate(invalid="ignore"):
        return np.where(disc >= 0, (v0 - np.sqrt(np.maximum(disc, 0.0))) / decel_mps2, np.inf)


def crossing_overlap_s(cm: ConflictModel, d_h, d_r, v_h, v_r, accelerate: bool):
    """A crossing, the human at constant speed and the ego accelerating (to its top speed) or braking (to a
    stop) from now on: for how long are both in the zone [s]? (0: they miss each other; inf: the ego stops
    inside while the human is there for good.) The yardstick of a doomed decision
    (:meth:`~sumo_ipl.planners.ipl.IntentionPlanner.plan`)."""
    d_h, d_r, v_r = (np.asarray(x, dtype=float) for x in (d_h, d_r, v_r))
    t_h_in, t_h_out = _const_speed_time(d_h - cm.human_front_m, v_h), _const_speed_time(d_h + cm.human_back_m, v_h)

    def reach(s):  # when the ego's front has covered s [m]
        return (travel_time_s(v_r, s, cm.ego_accel_mps2, cm.ego_max_speed_mps) if accelerate
                else _braking_time_s(v_r, s, cm.ego_decel_mps2))

    t_in, t_out = reach(d_r - cm.ego_front_m), reach(d_r + cm.ego_back_m)
    with np.errstate(invalid="ignore"):  # (inf - inf: never both in: no overlap)
        overlap = np.minimum(t_out, t_h_out) - np.maximum(t_in, t_h_in)
    return np.where(np.isnan(overlap), 0.0, np.maximum(overlap, 0.0))


def value_of_arrival(t_s: np.ndarray, reward: Reward, gamma: float, period_s: float) -> np.ndarray:
    """The discounted r_R of paying the time cost until ``t_s`` (inf: never) and then reaching the goal."""
    n = np.asarray(t_s, dtype=float) / period_s
    g = np.power(gamma, n)
    return -reward.time_cost_per_s * period_s * (1 - g) / (1 - gamma) + g * reward.goal


def _const_speed_time(dist_m: np.ndarray, v_mps: np.ndarray) -> np.ndarray:
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(dist_m <= 0, 0.0, dist_m / v_mps)
    return np.where(np.isnan(t), np.inf, t)


def leaf_value(cm: ConflictModel, d_h, d_r, v_h, v_r, reward: Reward, gamma: float,
               block_arrival_s=(), merge_others=()) -> np.ndarray:
    """The estimated r_R value of non-terminal states at the search horizon (module docstring).

    ``block_arrival_s``: with several humans, per zone of ``cm.block_lo_m`` the time from the horizon
    until that zone's human enters it (constant speed). A wait whose stop stands in that zone is no
    safe wait when the human comes before the ego, starting after this pair's human has passed, is out.
    ``merge_others``: at a merge with several humans, the other humans at the horizon as this pair sees them
    (six arrays, each (K, ...) against the states: their distances and speeds, where the ego and each enter the
    merge zone, their gap bands: ``search.search``'s ``merge_others``): going holds only if the gap to each of
    them, at its speed, holds too.

    Broadcasts its inputs; what depends on one car only is computed at that car's shape, so
    ``d_h[None, :]`` against ``d_r[:, None]`` costs one pass over the robot's and the human's states
    plus a few joint comparisons.
    """
    if cm.kind == LANE_SWITCH:
        return _leaf_lane_switch(cm, d_h, d_r, v_h, v_r, reward, gamma)
    vmax, acc, dec = cm.ego_max_speed_mps, cm.ego_accel_mps2, cm.ego_decel_mps2
    d_h, d_r, v_h, v_r = (np.asarray(x, dtype=float) for x in (d_h, d_r, v_h, v_r))
    t_h_in = _const_speed_time(d_h - cm.human_front_m, v_h)
    t_h_out = _const_speed_time(d_h + cm.human_back_m, v_h)
    t_in = travel_time_s(v_r, d_r - cm.ego_front_m, acc, vmax)
    t_goal = travel_time_s(v_r, d_r - cm.goal_d_r_m, acc, vmax)
    if cm.kind == MERGE:  # ahead of the human on the shared lane is no collision: the gap must hold
        go_ok = _merge_gap_holds(cm, d_h, d_r, v_h, v_r, np.maximum(t_in, t_h_in), t_goal)
        if merge_others:  # all the others at once, on a leading axis
            d_o, v_o, ego_zone, human_zone, ahead, behind = merge_others
            t_both_in = np.maximum(travel_time_s(v_r, d_r - ego_zone, acc, vmax),
                                   _const_speed_time(d_o - human_zone, v_o))
            go_ok = go_ok & _merge_gap_holds(cm, d_o, d_r, v_o, v_r, t_both_in, t_goal, ahead, behind).all(axis=0)
    else:  # a crossing: the ego out of the zone before the human comes, or in it after the human left
        t_out = np.minimum(travel_time_s(v_r, d_r + cm.ego_back_m, acc, vmax), t_goal)
        go_ok = ~((t_in < t_h_out) & (t_h_in < t_out))
    wait_ok = stops_before_zone(cm, d_r, v_r)
    if cm.block_lo_m:  # several humans: a wait that stands in another human's crossing (block_arrival_s): stopped
        # inside a zone, the ego leaves it (from rest, once this pair's human has left) in ``clear`` seconds, too late
        # if that zone's human comes first: come < t_h_out + clear, i.e. t_h_out > come - clear, the latest t_h_out
        # the wait affords (robot-only: the zones' least, then one joint comparison)
        stop = d_r - v_r * v_r / (2 * dec)
        latest = np.full(np.shape(stop), np.inf)
        for lo, hi, come in zip(cm.block_lo_m, cm.block_hi_m, block_arrival_s):
            clear = travel_time_s(np.zeros(()), np.maximum(stop - lo, 0.0), acc, vmax)
            latest = np.minimum(latest, np.where((stop > lo) & (stop < hi), come - clear, np.inf))
        wait_ok = wait_ok & (t_h_out <= latest)
    v_go = value_of_arrival(t_goal, reward, gamma, cm.period_s)
    # waiting arrives at max(t_goal, t_h_out + time from the zone entry at rest); value falls with time
    t_from_entry = travel_time_s(np.zeros(()), cm.ego_front_m - cm.goal_d_r_m, acc, vmax)
    v_wait = np.minimum(v_go, value_of_arrival(t_h_out + t_from_entry, reward, gamma, cm.period_s))
    # go where it is safe, else wait where that is safe, else collide (np.where's select, written in place)
    value = np.full(np.broadcast_shapes(np.shape(go_ok), np.shape(wait_ok), np.shape(v_wait)), -reward.collision,
                    dtype=float)
    np.copyto(value, v_wait, where=wait_ok)
    np.copyto(value, v_go, where=go_ok)
    return value


def _merge_gap_holds(cm: ConflictModel, d_h, d_r, v_h, v_r, t_both_in, t_goal, gap_ahead_m=None,
                     gap_behind_m=None) -> np.ndarray:
    """Merge, going (the ego accelerating to its goal, the human at constant speed): does the front-to-front
    gap ``d_H - d_R`` stay out of the collision band ``(-gap_behind_m, gap_ahead_m)`` while both fronts are
    in the merge zone, from ``t_both_in`` until the ego's goal -- the ego a car length (and the margin)
    ahead all along, or behind the human all along? The gap changes at v_R(t) - v_H, which never falls (the
    ego only speeds up), so it is convex in t: its least value is where v_R(t) = v_H clipped to the
    interval, its greatest at an end. Where it matters (both fronts in the zone before the ego's goal,
    ``t_both_in < t_goal``) the interval ends at ``t_goal``, which depends on the robot only: so the gap there
    costs one pass over the joint shape instead of a dozen. The band is ``cm``'s unless given (another
    human's). ``t_goal`` is finite (the ego accelerates to it), ``t_both_in`` >= 0."""
    acc, vmax = cm.ego_accel_mps2, cm.ego_max_speed_mps
    ahead = cm.gap_ahead_m if gap_ahead_m is None else gap_ahead_m
    behind = cm.gap_behind_m if gap_behind_m is None else gap_behind_m
    v0 = np.minimum(v_r, vmax)
    t_top = (vmax - v0) / acc

    def gap(t):  # at a finite time t: the ego at its acceleration until t_top, at its top speed after
        t_acc = np.minimum(t, t_top)
        x_r = v0 * t_acc + acc * t_acc * t_acc / 2 + vmax * (t - t_acc)
        return (d_h - v_h * t) - (d_r - x_r)

    # where it matters (t_both_in < t_goal) t_start is t_both_in, and finite (t_both_in is inf for a human that stands)
    t_start = np.minimum(t_both_in, t_goal)
    least = gap(np.minimum(np.maximum((v_h - v0) / acc, t_start), t_goal))  # (t_start >= 0: no clip at 0 needed)
    most = np.maximum(gap(t_start), gap(t_goal))
    ahead_m = merge_room_m(ahead, v_h)  # the human behind must have room to answer
    return (t_both_in >= t_goal) | (least >= ahead_m) | (most <= -behind)


def _leaf_lane_switch(cm: ConflictModel, d_h, d_r, v_h, v_r, reward: Reward, gamma: float) -> np.ndarray:
    # switch now: into a gap that stays open, with room to finish before the lane ends (as the search)
    now = ~cm.switch_collides(d_h, d_r, v_h, v_r, SWITCH_TIME_S) & switch_has_room(d_r, v_r, SWITCH_TIME_S)
    out = np.empty(now.shape)
    out[now] = value_of_arrival(np.full(1, SWITCH_TIME_S), reward, gamma, cm.period_s)[0]
    # most leaves can switch at once; the rest, gathered, cost a fraction of the joint shape's passes
    # (element-wise the same operations: the same numbers)
    later = ~now
    if later.any():
        out[later] = _later_switch_value(cm, lambda x: np.broadcast_to(x, now.shape)[later], d_h, d_r, v_h, v_r,
                                         reward, gamma)
    return out


def _later_switch_value(cm: ConflictModel, rest, d_h, d_r, v_h, v_r, reward: Reward, gamma: float) -> np.ndarray:
    """:func:`_leaf_lane_switch` where the ego cannot switch at once, at the leaves ``rest`` gathers (its
    inputs' rows): the value of getting ahead of the human or falling behind it, then switching."""
    d_h, d_r, v_h, v_r = rest(d_h), rest(d_r), rest(v_h), rest(v_r)
    vmax, a, b = rest(cm.ego_max_speed_mps), rest(cm.ego_accel_mps2), rest(cm.ego_decel_mps2)
    rel = d_h - d_r  # > 0: the human is behind the ego
    # get ahead: gain need_m on the human (human at constant speed) before the lane ends
    need = np.maximum(rest(cm.gap_ahead_m) - rel, 0.0)
    dv = v_r - v_h
    t_acc = (vmax - v_r) / a
    t1 = (np.sqrt(np.maximum(dv * dv + 2 * a * need, 0.0)) - dv) / a
    gain_acc = dv * t_acc + a * t_acc * t_acc / 2
    with np.errstate(divide="ignore", invalid="ignore"):
        t2 = np.where(vmax > v_h, t_acc + (need - gain_acc) / (vmax - v_h), np.inf)
    t_ahead = np.where(t1 <= t_acc, t1, t2)
    with np.errstate(invalid="ignore"):  # 0 * inf where the ego never gets ahead: compared False below
        x_ahead = np.where(t_ahead <= t_acc, v_r * t_ahead + a * t_ahead * t_ahead / 2,
                           v_r * t_acc + a * t_acc * t_acc / 2 + vmax * (t_ahead - t_acc))
        v_ahead = np.minimum(v_r + a * t_ahead, vmax)
        # ahead before the lane ends, with room left to switch there
        room = (x_ahead <= d_r) & switch_has_room(d_r - x_ahead, v_ahead, SWITCH_TIME_S)
    t_ahead = np.where(room, t_ahead, np.inf)
    # fall behind: brake to a stop (at the lane end at the latest) and let the human pass
    need2 = np.maximum(rel + rest(cm.gap_behind_m), 0.0)
    t_stop = v_r / b
    dvh = v_h - v_r
    t3 = (np.sqrt(np.maximum(dvh * dvh + 2 * b * need2, 0.0)) - dvh) / b
    x_stop = np.minimum(v_r * v_r / (2 * b), np.maximum(d_r, 0.0))
    t4 = _const_speed_time(need2 + x_stop, v_h)
    # ... which needs it to stop at its lane's end at the latest: braking at its decel (its actions), it gets
    # there no faster than its emergencyDecel takes off in one step (else the co-simulation's lane-end collision;
    # continuous braking, a little short of the Euler steps' reach: it errs towards a collision)
    can_stop = v_r * v_r - 2 * b * np.maximum(d_r, 0.0) <= (rest(cm.ego_emergency_decel_mps2) * cm.dt_s) ** 2
    t_behind = np.where(can_stop, np.where(t3 <= t_stop, t3, t4), np.inf)
    # either way the switch itself then takes SWITCH_TIME_S; neither ahead nor behind: it runs out of road (the
    # co-simulation's collision with the lane's end)
    v = value_of_arrival(np.minimum(t_ahead, t_behind) + SWITCH_TIME_S, reward, gamma, cm.period_s)
    return np.where(np.isfinite(t_ahead) | can_stop, v, -reward.collision)
