"""Expectimax look-ahead of the intention POMDP-lite's mean MDP (eqs. 4 and 5, sections 3.3/3.4).

At a decision the planner solves, over a finite tree with a leaf estimate,

    Q(x, a_R) = beta * p_G(x, a_R) * r_B(b, x, a_R) + r_R(b, x, a_R)
                + gamma^m * sum_{a_H} P(a_H | b, x, h^k) * V(x', h'^k)            (eq. 5; IPL: p_G = 1, eq. 4)
    V(x, h^k) = max_{a_R} Q(x, a_R),        V = the leaf estimate at the horizon,

with the CURRENT belief b throughout (b is not updated inside the plan: the mean MDP of eq. 4), the mean
transition P(a_H | b, x, h^k) = sum_theta b(theta) pi_H(a_H | x, h^k, theta) from the policy table, and
the bonus r_B(b, x, a_R) = the expected L1 belief change that *taking a_R* brings. The human answers a_R
at the next decision (a_R enters its history h^k there), so r_B(b, x, a_R) is the expectation, over the
human's action now, of :func:`sumo_ipl.planners.belief.reward_bonus` in the child cell (x', h'^k) that
a_R leads to; p_G(x, a_R) weights exactly the information that a_R gains (eq. 5). A child that ends the
episode (goal, collision) gains nothing, and what the last level's actions would reveal lies beyond the
horizon (not counted, as the leaf estimate holds no bonus). Myopic is beta = 0.

The tree is expanded level by level as whole numpy arrays (measured cheaper than node-by-node search): a level holds the
robot's 3 speed actions x the human's 3 acceleration classes for every node of the level before, each
held for ``m`` decisions (``level_decisions``; m = 1 is one decision). Below the first
``SearchConfig.human_levels`` levels (default: five one-decision levels, the first three branching on the human)
the human is not branched: each human state holds the class it took last (its demonstrated motion at the
state's bins; a demonstrated human's class a decision later is the same in about two rows in three, keep in
one in four: eval/class_persistence.py), where the leaf estimate holds it at constant speed, while the
robot's actions still branch, so those levels cost 3, not 9, times their parents' nodes; the human's answers
to the robot's first actions are branched and go on, and the deeper levels plan the robot's own continuation
(docs/benchmarks.md, "Five levels, the human branching in three"). Robot and human motion are
integrated separately (each depends only on its own action) with the SUMO update rule, then combined for
the collision check at every SUMO step. Terminal children (goal, collision) are dropped from the next
level; a child that reaches the goal is worth its arrival at that SUMO step (:func:`~.model.value_of_arrival`,
as the leaf estimate values one), not at the end of its level.

The model's physics is the simulated cars'. The robot's accelerate / keep / decelerate are its vType's
+accel / 0 / -decel (:meth:`sumo_ipl.world.state.RobotAction.accel_mps2`, held through the same Euler update
the co-simulation hands to SUMO). A predicted human class moves the human by what that class meant in the
demonstrations in the human's role (it leads, or follows a car ahead: read once per decision, fixed in the
search, :meth:`PairModels.in_roles`) and at its current distance and speed bins (the policy table's
``class_accel_mps2``), so its predicted braking is as hard as the demonstrated humans' braking, not a fixed
rate; it depends on the human's own state only, which keeps the tree factored (robot states x human states).
A test runs one decision in SUMO with the human doing what the model predicts and compares both cars' positions and
speeds with the prediction (``tests/test_planning_model.py``).

Several (ego, human) pairs of one conflict kind are searched in one call (:class:`PairModels`):
every array carries a leading pair axis, the robot's too (each pair's colliding point lies at its own
d_R along the ego's path), and each pair's belief, conflict constants and tables are its own, so every
pair gets exactly the numbers it would get searched alone; only the numpy calls are shared. With
several humans at a crossing each pair's tree also keeps the ego out of the other humans' crossings while
they are in them, each at its current speed, at every level (:func:`_blocked`), and at a merge out of the
other humans' collision bands (:func:`_squeezed`), so that the search for one human never plans a
continuation that drives into another.
In lane-switch the switch towards the human's lane is a leaf at every node: it ends the episode
at the goal, or in a collision when the gap is too small for the closing speed
(:meth:`~sumo_ipl.planners.model.ConflictModel.switch_collides`) or the lane ends before the switch does.
It is also a probe, the paper's lane-switch one: its bonus is r_B of the cells its first decision leads
to, the switch in the robot's history as a claim when the human is behind the ego, weighted by p_G of
the switch (:func:`_finish_switch_r_b`). Keeping the lane, the ego stops at its lane's end as in the
co-simulation, and a stop there harder than its emergencyDecel is a collision (:func:`_events`; the leaf
likewise). The search is deterministic and its
budget is the fixed tree shape, not wall-clock time.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Sequence

import numpy as np

from ..errors import ModelError
from ..intention.tables import is_past
from ..world.state import SWITCH_CLAIM_MPS2, stopped_too_hard, switch_claims
from .belief import BELIEF_FLOOR, LIKELIHOOD_FLOOR, reward_bonus, reward_bonus_2
from .model import (CROSSING, LANE_SWITCH, MERGE, SWITCH_TIME_S, ConflictModel, Reward, euler_steps, leaf_value,
                    switch_has_room, value_of_arrival)

@dataclass(frozen=True)
class SearchConfig:
    """The fixed search budget and the planner's discount."""

    level_decisions: tuple[int, ...] = (1, 1, 1, 1, 1)
    #: How many levels (from the root) branch on the human's class (None: every level). Below them each human
    #: state holds the class it took last -- it moves by what that class meant in the demonstrations at its
    #: bins -- and only the robot's actions branch: such a level has 3 times its parent's nodes instead of 9
    #: times. The human's answers to the robot show in the first levels (its answer to the root's action comes
    #: at the next decision) and go on below them; deeper, the tree plans the robot's own continuation
    #: (docs/benchmarks.md, "Five levels, the human branching in three").
    human_levels: int | None = 3
    gamma: float = 0.95
    likelihood_floor: float = LIKELIHOOD_FLOOR
    belief_floor: float = BELIEF_FLOOR
    #: How many levels' actions earn eq. 5's bonus (None: every level above the horizon). A deeper search
    #: with the bonus of a shallower one's levels optimises that one's objective more exactly: the bonus is a
    #: reward of every level, so the objective itself changes with the depth (eval/bench_planner.py).
    bonus_levels: int | None = None

    def human_branches(self, level: int) -> bool:
        """Does the human's class branch at ``level`` (0: the root's)?"""
        return self.human_levels is None or level < self.human_levels

    def explores(self, level: int) -> bool:
        """Does the action at ``level`` (0: the root's) earn a bonus (what its children reveal)?"""
        return level + 1 < len(self.level_decisions) and (self.bonus_levels is None or level < self.bonus_levels)

    @property
    def horizon_s_per_period(self) -> int:
        return sum(self.level_decisions)


@dataclass
class TableIndex:
    """Flat policy-table cells (layout of :meth:`sumo_ipl.intention.bins.Bins.cell`) split into a robot part and a
    human part, cell = robot_part + human_part, so that the cells of all (robot, human) pairs of a level
    are one outer sum.

    Layout: cell = state * n_hist + history, state = ((bin d_H * n_d + bin d_R) * n_v + bin v_H) * n_v +
    bin v_R, history = the base-9 number whose digits are 3 * class(a_R) + class(a_H), oldest first.
    """

    distance_edges: np.ndarray
    speed_edges: np.ndarray
    accel_lo: float
    accel_hi: float
    n_d: int
    n_v: int
    n_hist: int  # 9 ** k
    keep_mod: int  # 9 ** (k - 1): what of a history code survives one more pair

    @classmethod
    def from_bins(cls, bins) -> "TableIndex":
        if bins.n_accel != 3:
            raise ModelError(f"the planner needs 3 acceleration classes, the model's bins have {bins.n_accel}; "
                             "retrain with the default bins")
        k = bins.history_len
        return cls(np.asarray(bins.distance_m), np.asarray(bins.speed_mps), bins.accel_mps2[0],
                   bins.accel_mps2[-1], bins.n_distance, bins.n_speed, 9 ** k, 9 ** (k - 1) if k else 1)

    def bins_of(self, d, v):
        """(distance bin, speed bin) of each (distance, speed)."""
        return self.distance_edges.searchsorted(d, "right"), self.speed_edges.searchsorted(v, "right")

    def robot_state(self, d_r, v_r):
        b_d, b_v = self.bins_of(d_r, v_r)
        return b_d * (self.n_v * self.n_v) + b_v

    def human_state(self, d_h, v_h, bins=None):
        """The human's part of the state code; ``bins``: its :meth:`bins_of`, where known already."""
        b_d, b_v = self.bins_of(d_h, v_h) if bins is None else bins
        return b_d * (self.n_d * self.n_v * self.n_v) + b_v * self.n_v

    def state_code(self, d_h, d_r, v_h, v_r):
        """Flat state cell (equal to :meth:`sumo_ipl.intention.bins.Bins.state_cell`)."""
        return self.human_state(d_h, v_h) + self.robot_state(d_r, v_r)

    def cell(self, d_h: float, d_r: float, v_h: float, v_r: float, history_flat) -> int:
        """Flat policy-table cell of one state and padded history (equal to :meth:`sumo_ipl.intention.bins.Bins.cell`)."""
        return int(self.state_code(d_h, d_r, v_h, v_r)) * self.n_hist + sum(self.history_parts(history_flat))

    def accel_class(self, a):
        return (np.asarray(a) >= self.accel_lo).astype(np.int64) + (np.asarray(a) > self.accel_hi)

    def shift(self, code, digit):
        """A (part of a) history code after one more pair whose digit (part) is ``digit``."""
        if self.n_hist == 1:
            return code * 0
        return (code % self.keep_mod) * 9 + digit

    def history_parts(self, history_flat) -> tuple[int, int]:
        """(robot part, human part) of the history code of a padded history (a_R, a_H, ... oldest first);
        :meth:`accel_class` and :meth:`shift` on Python numbers (a decision's few, without array calls)."""
        rp = hp = 0
        flat = [float(a) for a in np.asarray(history_flat, dtype=float).reshape(-1)]
        for a_r, a_h in zip(flat[::2], flat[1::2]):
            rp = self.shift(rp, 3 * ((a_r >= self.accel_lo) + (a_r > self.accel_hi)))
            hp = self.shift(hp, (a_h >= self.accel_lo) + (a_h > self.accel_hi))
        return int(rp), int(hp)

    def same_bins(self, other: "TableIndex") -> bool:
        return (np.array_equal(self.distance_edges, other.distance_edges)
                and np.array_equal(self.speed_edges, other.speed_edges)
                and (self.accel_lo, self.accel_hi, self.n_hist) == (other.accel_lo, other.accel_hi, other.n_hist))


@dataclass
class SearchModel:
    """What the search of one (ego, human) pair needs: tables, conflict model, reward, config."""

    cm: ConflictModel
    index: TableIndex
    probs: np.ndarray  # (n_cells, n_intentions, 3)
    guide_speed: np.ndarray  # (n_states, 3): p_G of the speed actions (ones for IPL)
    past_probs: np.ndarray  # (n_speed, 3): a car past the point, by the human's speed bin (both intentions)
    class_accel: np.ndarray  # (n_roles, n_distance, n_speed, 3): a predicted class's acceleration [m/s^2], by the
    # human's role and bins
    reward: Reward
    config: SearchConfig
    beta: float
    guide_switch: np.ndarray | None = None  # (n_states,): p_G of the switch to the goal lane (lane-switch)


def robot_accel_mps2(cm: ConflictModel) -> np.ndarray:
    """The robot's speed actions inside the tree (order of ``sumo_ipl.world.state.SPEED_ACTIONS``) [m/s^2]:
    its vType's +accel, 0, -decel; shape (P, 3) for a stacked model, (3,) for one pair."""
    a = np.asarray(cm.ego_accel_mps2, dtype=float)
    return np.stack([a, np.zeros_like(a), -np.asarray(cm.ego_decel_mps2, dtype=float)], axis=-1)


def _guide_switch(m: SearchModel) -> np.ndarray:
    return np.ones(m.guide_speed.shape[0]) if m.guide_switch is None else np.asarray(m.guide_switch, float)


def batchable(a: SearchModel, b: SearchModel) -> bool:
    """Can the two pairs be searched in one call (:class:`PairModels`)? One conflict kind, one clock,
    one set of table bins, one planner setting."""
    return ((a.cm.kind, a.cm.dt_s, a.cm.steps_per_decision, len(a.cm.block_lo_m), a.reward, a.config, a.beta)
            == (b.cm.kind, b.cm.dt_s, b.cm.steps_per_decision, len(b.cm.block_lo_m), b.reward, b.config, b.beta)
            and a.index.same_bins(b.index))


@dataclass
class PairModels:
    """P pair models searched in one call (:meth:`of`): one conflict kind, one clock, one set of bins.

    The per-pair conflict constants are arrays on a leading pair axis (``cm``: shape (P,); ``cm_joint``:
    (P, 1, 1), against (pair, robot node, human node) arrays and (step, pair, robot, human) ones). Pairs may have different tables with the same bins: each distinct table is stored once,
    stacked, and a pair reads its own through ``state_offset`` (its table's first state, added to the
    human's part of every state code; a cell code is state * n_hist + history, so the same offset
    times n_hist addresses its cells) and ``speed_offset`` (its past table's first row); ``accel_offset`` is
    the first row of its table's class accelerations in the pair's role (:meth:`in_roles`; 0, leads, as built).
    """

    cm: ConflictModel
    cm_joint: ConflictModel
    index: TableIndex
    probs: np.ndarray  # (n_intentions, n_tables * n_cells, 3): intention first, each plane contiguous
    guide_speed: np.ndarray  # (n_tables * n_states, 3)
    past_probs: np.ndarray  # (n_tables * n_speed, 3)
    class_accel: np.ndarray  # (n_tables * n_roles * n_distance * n_speed, 3)
    state_offset: np.ndarray  # (P, 1) int
    speed_offset: np.ndarray  # (P, 1) int
    accel_offset: np.ndarray  # (P, 1) int
    reward: Reward
    config: SearchConfig
    beta: float
    guide_switch: np.ndarray  # (n_tables * n_states,): p_G of the switch to the goal lane (ones without one)
    _rows: dict = field(default_factory=dict, repr=False)  # per tree size: the motion's constant rows

    @property
    def n_pairs(self) -> int:
        return self.state_offset.shape[0]

    @property
    def n_tables(self) -> int:
        return self.past_probs.shape[0] // self.index.n_v  # one past row per speed bin per table

    @classmethod
    def of(cls, models: Sequence[SearchModel]) -> "PairModels":
        first = models[0]
        for m in models[1:]:
            if not batchable(first, m):
                raise ModelError("pairs searched together need one conflict kind, one SUMO step and decision "
                                 "period, one set of table bins and one planner setting; search them apart")
        tables, which = [], []
        for m in models:
            t = next((j for j, o in enumerate(tables) if (o.probs is m.probs or (
                np.array_equal(o.probs, m.probs) and np.array_equal(o.guide_speed, m.guide_speed)
                and np.array_equal(o.past_probs, m.past_probs) and np.array_equal(o.class_accel, m.class_accel)))
                and np.array_equal(_guide_switch(o), _guide_switch(m))), None)  # (its column is the pair's goal's)
            if t is None:
                t = len(tables)
                tables.append(m)
            which.append(t)
        which = np.array(which, dtype=np.int64)[:, None]
        n_states, n_speed = first.guide_speed.shape[0], first.past_probs.shape[0]
        n_dv = n_speed * first.index.n_d
        n_roles = first.class_accel.shape[0]
        cms = [m.cm for m in models]
        out = cls(ConflictModel.stack(cms, 1), ConflictModel.stack(cms, 3),
                  first.index, np.ascontiguousarray(np.concatenate([m.probs for m in tables]).transpose(1, 0, 2)),
                  np.concatenate([m.guide_speed for m in tables]), np.concatenate([m.past_probs for m in tables]),
                  np.concatenate([np.reshape(m.class_accel, (n_roles * n_dv, 3)) for m in tables]), which * n_states,
                  which * n_speed, which * (n_roles * n_dv), first.reward, first.config, first.beta,
                  np.concatenate([_guide_switch(m) for m in tables]))
        for k in range(len(first.config.level_decisions)):  # 3^k robot states per pair; 3^k human ones while it
            # branches, then as many as at the last level that did
            out.motion_rows(3 ** k, 3 ** sum(map(first.config.human_branches, range(k))))
        return out

    def motion_rows(self, n_r: int, n_h: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The constant rows of the motion of a level with ``n_r`` robot and ``n_h`` human states per pair:
        the robot's accelerations (P * n_r, 3), its decel and emergencyDecel (P * n_r, 2) and the top speeds
        (rows, 1), rows being the pairs' robot states, then their human states."""
        key = (n_r, n_h)
        if key not in self._rows:
            a = np.repeat(robot_accel_mps2(self.cm), n_r, axis=0)
            brakes = np.repeat(np.stack([self.cm.ego_decel_mps2, self.cm.ego_emergency_decel_mps2], axis=-1),
                               n_r, axis=0)
            v_max = np.concatenate([np.repeat(self.cm.ego_max_speed_mps, n_r),
                                    np.repeat(self.cm.human_max_speed_mps, n_h)])[:, None]
            self._rows[key] = (a, brakes, v_max)
        return self._rows[key]

    def in_roles(self, roles) -> "PairModels":
        """These pairs with each human in its role (P,) (:data:`~sumo_ipl.intention.tables.ROLES` index: 0
        leads, 1 follows a car ahead), which moves its predicted classes by that role's accelerations; the
        same object when nothing changes."""
        n_dv = self.index.n_d * self.index.n_v
        n_roles = self.class_accel.shape[0] // (self.n_tables * n_dv)
        offset = (self.speed_offset // self.index.n_v * n_roles + np.asarray(roles, np.int64).reshape(-1, 1)) * n_dv
        return self if np.array_equal(offset, self.accel_offset) else replace(self, accel_offset=offset)

    def human_accel(self, dh: np.ndarray, vh: np.ndarray, bins=None) -> np.ndarray:
        """The predicted human's acceleration per class (P * n_h, 3) [m/s^2] at distances ``dh`` and speeds
        ``vh`` (P, n_h): what each class means at the distance and speed bins of each human state, in each
        pair's own table and role (its rows start at ``accel_offset``: n_d rows of n_v)."""
        ix = self.index
        b_d, b_v = ix.bins_of(dh, vh) if bins is None else bins
        row = b_d * ix.n_v + b_v
        return self.class_accel[(row + self.accel_offset).reshape(-1)]


@dataclass(frozen=True)
class SearchResult:
    """Per pair (leading axis P): Q of the root's speed actions (and the switch), their exploration
    part, and the tree size."""

    q_speed: np.ndarray  # (P, 3)
    q_switch: np.ndarray  # (P,): -inf when there is no switch
    bonus_value_speed: np.ndarray  # (P, 3): the discounted beta * p_G * r_B part of q_speed
    r_b_speed: np.ndarray  # (P, 3): r_B(b, x, a_R) at the root, the information each speed action gains
    nodes: np.ndarray  # (P,)
    bonus_value_switch: np.ndarray  # (P,): the discounted beta * p_G * r_B part of q_switch (0 without a switch)
    r_b_switch: np.ndarray  # (P,): r_B of the switch at the root, what the human's answer to it reveals


def _count(mask: np.ndarray) -> np.ndarray:
    """Number of True along the first axis, the steps (for a monotone trajectory: the first step where it
    turns False)."""
    return np.add.reduce(mask, axis=0)


def _per_row(joint: np.ndarray) -> np.ndarray:
    """A joint (P, 1, 1) constant of ``PairModels.cm_joint`` against time-major (steps, P, rows) arrays: (P, 1)."""
    return joint[..., 0]


def _motion(vr, dr, vh, dh, steps, model: PairModels, leader=None, human_branches: bool = True, human_bins=None):
    """Speeds and distances to the point of both cars over a level, time-major: robot (steps, P, n_r, 3) and
    human (steps, P, n_h, b), after each SUMO step: the robot's 3 speed actions and the human's 3 classes (b =
    3), or the class it took last alone where it does not branch (b = 1, :attr:`SearchConfig.human_levels`), integrated
    in one call (rows: the pairs' robot states, then their human states). ``leader`` = (the leader's distance
    to each pair's point (P, 1) [m] at the level's start, its speed): the robot keeps a gap behind it
    (integrated apart: the human has no leader here). ``human_bins``: the human states' bins, where known."""
    (p, n_r), n_h = dr.shape, dh.shape[1]
    a_r, brakes, v_max = model.motion_rows(n_r, n_h)
    a_h = model.human_accel(dh, vh, human_bins)
    b = 3 if human_branches else 1
    if not human_branches:  # each state's last class (its index among its parent's three; keep before any
        # branched), its column thrice, so that one call integrates both cars
        last = np.arange(n_h) % 3 if n_h % 3 == 0 else np.ones(n_h, dtype=np.int64)
        a_h = np.take_along_axis(a_h, np.tile(last, p)[:, None], axis=1).repeat(3, axis=1)
    dt = model.cm.dt_s
    if leader is not None:
        n, room = p * n_r, dr.reshape(-1, 1) if model.cm.kind == LANE_SWITCH else None
        v_r, x_r = euler_steps(vr.reshape(-1, 1), a_r, steps, dt, v_max[:n], room,
                               ((dr - leader[0]).reshape(-1, 1), leader[1], brakes[:, :1], brakes[:, 1:]), True)
        v_h, x_h = euler_steps(vh.reshape(-1, 1), a_h, steps, dt, v_max[n:], time_major=True)
        d_h_t = (dh.reshape(-1)[:, None] - x_h)[..., :b]
        return (v_r.reshape(steps, p, n_r, 3), (dr.reshape(-1)[:, None] - x_r).reshape(steps, p, n_r, 3),
                v_h[..., :b].reshape(steps, p, n_h, b), d_h_t.reshape(steps, p, n_h, b))
    a = np.concatenate([a_r, a_h])
    v = np.concatenate([vr.reshape(-1), vh.reshape(-1)])[:, None]
    d = np.concatenate([dr.reshape(-1), dh.reshape(-1)])
    room = None
    if model.cm.kind == LANE_SWITCH:  # the ego's lane ends at the point: it stops there (the human's does not;
        # a stop harder than its emergencyDecel is a collision: _events)
        room = np.concatenate([dr.reshape(-1), np.full(p * n_h, np.inf)])[:, None]
    v_t, x_t = euler_steps(v, a, steps, dt, v_max, room, time_major=True)
    d_t = d[:, None] - x_t
    n = p * n_r
    return (v_t[:, :n].reshape(steps, p, n_r, 3), d_t[:, :n].reshape(steps, p, n_r, 3),
            v_t[:, n:, :b].reshape(steps, p, n_h, b), d_t[:, n:, :b].reshape(steps, p, n_h, b))


def predict_motion(model: PairModels, d_h, d_r, v_h, v_r, n_steps: int):
    """The motion the search predicts from one state per pair over ``n_steps`` SUMO steps (no leader): the
    robot's speeds and distances to the point (P, 3 actions, n_steps) and the human's (P, 3 classes,
    n_steps), after each step -- the first level of :func:`search`."""
    col = [np.asarray(x, dtype=float).reshape(-1, 1) for x in (d_h, d_r, v_h, v_r)]
    return tuple(np.moveaxis(x[:, :, 0], 0, -1) for x in _motion(col[3], col[1], col[2], col[0], n_steps, model))


#: Below this many nodes a level's cells are computed node by node, not looked up (:class:`_CellValues`).
DIRECT_CELLS = 256


class _CellValues:
    """The mean model's class probabilities P(a_H | b, x, h^k) and r_B of every (pair, cell), for one search.
    The belief is fixed throughout (eq. 4's mean MDP), so both are functions of the cell alone, and a level's
    thousands of nodes fall in a few hundred distinct cells: each is computed the first time a level holds it
    (r_B only where the search explores: ``bonus``) and looked up after (element by element the same operations
    as node by node: the same numbers)."""

    def __init__(self, model: PairModels, belief: np.ndarray, floors: dict, bonus: bool):
        n_p = model.n_pairs
        self.model, self.belief, self.floors, self.bonus = model, np.asarray(belief, dtype=float), floors, bonus
        self.n_cells = model.probs.shape[1] // model.n_tables
        self.first = model.state_offset[:, 0] * model.index.n_hist  # (P,): the first cell of each pair's table
        self.base = (np.arange(n_p) * self.n_cells - self.first)[:, None, None]  # a (pair, cell)'s row: cell + base
        self.done = np.zeros(n_p * self.n_cells, dtype=bool)
        self.slot = np.empty(n_p * self.n_cells, dtype=np.int64)
        self.mix = np.empty((n_p * self.n_cells, 3))
        self.r_b = np.empty(n_p * self.n_cells) if bonus else None

    def at(self, cell: np.ndarray, want_mix: bool = True, want_r_b: bool = True):
        """(P(c | b) (P, n_r, n_h, 3), r_B (P, n_r, n_h)) at the cells ``cell`` (P, n_r, n_h) of the stacked tables
        (each pair's table offset included); None for what is not asked (``want_mix``, ``want_r_b``) or not
        computed (r_B without ``bonus``)."""
        if cell.size < DIRECT_CELLS:  # a small level: computing its cells costs less than finding the new ones
            m, b = self._values(self.model.probs[:, cell], self.belief)
            return m if want_mix else None, b if want_r_b else None
        row = cell + self.base
        new = row.reshape(-1)
        new = new[~self.done[new]]
        if new.size:  # one of each distinct row: of the nodes that write their index into a row's slot, one's stays
            order = np.arange(new.size)
            self.slot[new] = order
            new = new[self.slot[new] == order]
            pair = new // self.n_cells
            mix, r_b = self._values(self.model.probs[:, new - pair * self.n_cells + self.first[pair]],
                                    self.belief[pair])
            self.mix[new], self.done[new] = mix, True
            if r_b is not None:
                self.r_b[new] = r_b
        return self.mix[row] if want_mix else None, self.r_b[row] if want_r_b and self.r_b is not None else None

    def _values(self, planes: np.ndarray, belief: np.ndarray):
        """P(c | b) and r_B (None without ``bonus``) of cells' class probabilities ``planes`` (n_intentions, N...,
        3) under ``belief`` (N0, n_intentions), one belief per row of the cells' first axis."""
        b = belief.T.reshape(belief.shape[1:] + belief.shape[:1] + (1,) * (planes.ndim - 2))  # (n_int, N0, 1...)
        mix = b[0] * planes[0]
        for i in range(1, len(planes)):
            mix = mix + b[i] * planes[i]
        if not self.bonus:
            return mix, None
        if len(planes) == 2:
            return mix, reward_bonus_2(b[0], b[1], planes[0], planes[1], **self.floors, mix=mix)
        return mix, reward_bonus(belief, np.moveaxis(planes, 0, -2), **self.floors)


def _cells(model: PairModels, values: _CellValues, s_r, rp, s_h, hp, dr, dh, vh, bonus: bool = False,
           human_branches: bool = True, human_speed_bins=None):
    """P(c | b) (P, n_r, n_h, 3) of every (robot, human) node pair's cell (state parts ``s_r``, ``s_h``)
    under each pair's fixed belief (``values``) -- the approach table, or the past table (the same for both
    intentions) once either car is past the point -- and, given ``bonus``, r_B (P, n_r, n_h) there (0 past
    the point). The mean MDP never updates b: these are the mean model's class probabilities.
    Where the human does not branch (``human_branches`` False) its one class has probability 1 (P, n_r, n_h, 1);
    r_B is still what its action in the cell would reveal. ``human_speed_bins``: the human states' speed bins,
    where known."""
    ix = model.index
    if not human_branches and not bonus:  # nothing to look up
        return np.ones(s_r.shape + s_h.shape[1:] + (1,)), None
    mix, r_b = values.at((s_r * ix.n_hist + rp)[:, :, None] + (s_h * ix.n_hist + hp)[:, None, :], human_branches, bonus)
    if not human_branches:
        mix = np.ones(s_r.shape + s_h.shape[1:] + (1,))
    past = is_past(dh[:, None, :], dr[:, :, None])
    if past.any():
        if human_branches:
            b_v = ix.speed_edges.searchsorted(vh, "right") if human_speed_bins is None else human_speed_bins
            pm = model.past_probs[b_v + model.speed_offset]  # (P, n_h, 3)
            mix = np.where(past[..., None], pm[:, None], mix)
        r_b = None if r_b is None else np.where(past, 0.0, r_b)
    return mix, r_b


def _events(model: PairModels, dr_t, dh_t, vr, vr_t):
    """Collision and goal of every (robot, human) child over a level, as (P, n_r*3, n_h*b) matrices, from
    the level's distances to the point at each SUMO step (robot (steps, P, n_r, 3), human (steps, P, n_h,
    b)), and the index of the step in which each robot child reaches its goal (P, n_r*3; ``steps`` if
    it does not; None in lane-switch). A collision in the step in which the goal is reached counts, as in
    the co-simulation (collision first). In lane-switch no goal is reached while keeping the lane (the switch
    is its own leaf), and the one collision is the ego's with its lane's end: a step in which its lane's end
    stopped it harder than its emergencyDecel (from the robot's speeds ``vr`` (P, n_r) at the level's start
    and ``vr_t`` after each step), as the co-simulation ends such an episode."""
    cmj = model.cm_joint
    steps, n_p, n_r, _ = dr_t.shape
    R, H = n_r * 3, dh_t.shape[2] * dh_t.shape[3]
    if model.cm.kind == LANE_SWITCH:
        none = np.zeros((n_p, R, H), dtype=bool)
        if dr_t.min() > 1e-6:  # no robot child got to its lane's end: none was stopped there
            return none, none, None
        start = np.broadcast_to(vr[None, :, :, None], (1,) + vr_t.shape[1:])
        before = np.concatenate([start, vr_t[:-1]], axis=0)  # each step's speed before it
        crash = stopped_too_hard(before, vr_t, model.cm.dt_s,
                                 np.reshape(model.cm.ego_emergency_decel_mps2, (-1, 1, 1))).any(axis=0)
        return np.broadcast_to(crash.reshape(n_p, R, 1), (n_p, R, H)), none, None
    drf, dhf = dr_t.reshape(steps, n_p, R), dh_t.reshape(steps, n_p, H)
    first_goal = _count(drf > _per_row(cmj.goal_d_r_m))  # distances only fall: a count is the first index
    if model.cm.kind == CROSSING:  # each car is in the zone over one run of steps [enter, leave)
        enter_r, leave_r = _count(drf >= _per_row(cmj.ego_front_m)), _count(drf > -_per_row(cmj.ego_back_m))
        enter_h, leave_h = _count(dhf >= _per_row(cmj.human_front_m)), _count(dhf > -_per_row(cmj.human_back_m))
        first_col = np.maximum(enter_r[:, :, None], enter_h[:, None, :])
        col = (first_col < np.minimum(leave_r[:, :, None], leave_h[:, None, :])) \
            & (first_col <= first_goal[:, :, None])
    else:  # a touch (ConflictModel.collide) at a step up to the goal's (its own step too): the robot out of reach
        # after it, and a car not yet in the merge zone out of reach (its distance inf: no gap falls in the band;
        # both inf, no gap at all); the steps lead ((steps, P, R, H)): the joint tests run over whole rows
        reach = (np.arange(steps)[:, None, None] <= first_goal) & (drf < _per_row(cmj.ego_front_m))
        r_in = np.where(reach, drf, np.inf)
        h_in = np.where(dhf < _per_row(cmj.human_front_m), dhf, np.inf)
        with np.errstate(invalid="ignore"):
            gap = h_in[:, :, None, :] - r_in[:, :, :, None]
        col = ((gap < cmj.gap_ahead_m) & (gap > -cmj.gap_behind_m)).any(axis=0)
    return col, (first_goal < steps)[:, :, None] & ~col, first_goal


def _blocked(model: PairModels, dr_t, t0_s: float, windows_s, first_goal) -> np.ndarray:
    """Several humans at a crossing: does the ego's front, over a level starting ``t0_s`` after the root,
    stand in another human's crossing (``ConflictModel.block_lo_m`` < d_R < ``block_hi_m``) while that
    human is in it (``windows_s`` (P, K, 2): enter and leave, constant speed from the root)? Per robot
    child (P, n_r*3), up to the step the goal is reached (``first_goal``, from :func:`_events`). Every level
    checks it, not only the leaf, so that the search for one human never plans a continuation (a brake, a
    gap) that drives into another. The ego's distance only falls and the time only grows, so the ego is in a
    zone over one run of steps and its human too: the two runs, and the steps up to the goal, overlap or not."""
    cm = model.cm_joint
    steps, n_p, n_r, _ = dr_t.shape
    drf = dr_t.reshape(steps, n_p, n_r * 3)
    t = (t0_s + cm.dt_s * np.arange(1, steps + 1))[:, None]  # after each step, as the co-simulation checks
    w = np.asarray(windows_s, dtype=float).transpose(1, 2, 0)[:, :, None]  # (K, enter|leave, 1, P)
    lo, hi = (np.stack([_per_row(z) for z in zones])[:, None] for zones in (cm.block_lo_m, cm.block_hi_m))
    # every zone k at once ((K, 1, P, 1) bounds), the steps on axis 1: the ego's front in zone k over
    # [enters, leaves) (K, P, R), its human over [comes, goes) (K, P)
    enters, leaves = np.add.reduce(drf >= hi, axis=1), np.add.reduce(drf > lo, axis=1)
    comes, goes = np.add.reduce(t < w[:, 0], axis=1), np.add.reduce(t < w[:, 1], axis=1)
    ends = np.minimum(np.minimum(leaves, goes[..., None]), first_goal + 1)
    return (np.maximum(enters, comes[..., None]) < ends).any(axis=0)


def _squeezed(model: PairModels, dr_t, t0_s: float, merge_others, first_goal) -> np.ndarray:
    """Several humans at a merge: does the ego, over a level starting ``t0_s`` after the root, come within
    another human's collision band, both in the merge zone, up to the step its goal is reached
    (``first_goal``, from :func:`_events`)? Each other human moves at its speed at the root (``merge_others``
    (P, K, 6): :func:`search`). Per robot child (P, n_r*3). As :func:`_blocked` at a crossing, every level
    checks it, so that the search for one human never plans a continuation (a brake to fall in behind it, a
    dash to get ahead) that drives into another: the ego squeezed between two humans of a stream."""
    steps, n_p, n_r, _ = dr_t.shape
    drf = dr_t.reshape(steps, n_p, n_r * 3)
    # each (K, 1, P, 1): the other human's distance and speed, the ego's and its zone entry, its band
    o = np.asarray(merge_others, dtype=float).transpose(2, 1, 0)[:, :, None, :, None]
    d, v, ego_zone, human_zone, ahead, behind = o
    d_t = d - v * (t0_s + model.cm.dt_s * np.arange(1, steps + 1))[:, None, None]  # (K, steps, P, 1)
    gap = d_t - drf
    live = (np.arange(steps)[:, None, None] <= first_goal) & (drf < ego_zone)  # (K, steps, P, R)
    return (live & (d_t < human_zone) & (gap < ahead) & (gap > -behind)).any(axis=(0, 1))


def _child_histories(ix: TableIndex, rp, hp, vr, vh, vr_t, vh_t, m: int, spd: int, period: float):
    """History-code parts of the children, robot (P, n_r*3) and human (P, n_h*b, b its classes at the level):
    one (a_R, a_H) digit per decision of the level, each the class of the speed change over that decision."""
    n_p, R, H = vr.shape[0], vr.shape[1] * 3, vh.shape[1] * vh_t.shape[3]
    c_rp, c_hp = rp.repeat(3, axis=1), hp.repeat(vh_t.shape[3], axis=1)
    for j in range(m):
        last = (j + 1) * spd - 1
        v0r = vr[:, :, None] if j == 0 else vr_t[j * spd - 1]
        v0h = vh[:, :, None] if j == 0 else vh_t[j * spd - 1]
        c_rp = ix.shift(c_rp, 3 * ix.accel_class(((vr_t[last] - v0r) / period).reshape(n_p, R)))
        c_hp = ix.shift(c_hp, ix.accel_class(((vh_t[last] - v0h) / period).reshape(n_p, H)))
    return c_rp, c_hp


def _switch_values(model: PairModels, dr, vr, dh, vh, t_sw: float):
    """Q of the lane switch at every node (P, n_r, n_h) without its bonus (:func:`_finish_switch_r_b`): a leaf,
    since it ends the episode -- at the goal, or in a collision when the gap is too small for the closing
    speed or the ego's lane ends before the switch (``t_sw`` seconds) does -- and where it collides."""
    rw, gamma = model.reward, model.config.gamma
    bad = model.cm_joint.switch_collides(dh[:, None, :], dr[:, :, None], vh[:, None, :], vr[:, :, None], t_sw)
    bad |= ~switch_has_room(dr, vr, t_sw)[:, :, None]  # its lane would end before the switch does
    return np.where(bad, -rw.collision, value_of_arrival(t_sw, rw, gamma, model.cm.period_s)), bad


def _switch_claimed_r_b(model: PairModels, values: _CellValues, rp, dr, dh, vr_t, dr_t, vh_t, dh_t, c_hp, m: int):
    """The lane switch's child cells where it claims (:func:`_finish_switch_r_b`): r_B there (P, n_r, n_h, 3;
    None where it claims at no node) and where it claims, the human behind the ego (P, n_r, n_h, 1)."""
    claims = switch_claims(dh[:, None, :], dr[:, :, None])[..., None]
    if not claims.any():  # (the human ahead of the ego at every node: nothing claimed, nothing to look up)
        return None, claims
    ix = model.index
    n_p, n_r = rp.shape
    dr_k, vr_k = dr_t[-1][:, :, 1], vr_t[-1][:, :, 1]  # a switch keeps the speed: the keep child's motion
    dh_c, vh_c = dh_t[-1].reshape(n_p, -1), vh_t[-1].reshape(n_p, -1)
    claim = rp
    for _ in range(m):
        claim = ix.shift(claim, 3 * int(ix.accel_class(SWITCH_CLAIM_MPS2)))
    _, r_b = _cells(model, values, ix.robot_state(dr_k, vr_k), claim, ix.human_state(dh_c, vh_c) + model.state_offset,
                    c_hp, dr_k, dh_c, vh_c, True)
    return r_b.reshape(n_p, n_r, -1, dh_t.shape[3]), claims


def _finish_switch_r_b(level: dict, r_b_children) -> None:
    """r_B of the lane switch at every node of ``level`` (P, n_r, n_h), given r_B of its children: a switch
    is a probe (the paper's lane-switch: "started to switch to the other lane ... to test if the human was
    willing to yield"), and the human answers it at the next decision as it answers any claim. So its r_B
    is that of the cells it leads to, under the human's classes ``mix``: the ego's speed kept, the switch in
    the robot's history as the co-simulation records it (:meth:`~sumo_ipl.world.state.RobotAction.history_mps2`):
    a claim with the human behind the ego (:func:`_switch_claimed_r_b`), else what keeping realised -- the
    keep child's own cells. Its value stays a leaf (:func:`_switch_values`): only what its first decision
    reveals is counted, and nothing where the switch collides or is over before that decision (``sw_informs``:
    the human's answer is never seen, as for any child that ends the episode)."""
    mix = level["mix"]
    n_p, n_r, n_h = mix.shape[:3]
    claimed, claims = level.pop("sw_claimed")
    keep = r_b_children.reshape(n_p, n_r, 3, n_h, mix.shape[3])[:, :, 1]
    r_b = np.einsum("prhc,prhc->prh", mix, keep if claimed is None else np.where(claims, claimed, keep))
    level["r_b_sw"] = np.where(level.pop("sw_informs"), r_b, 0.0)


def _expand(model: PairModels, belief, root, switch_left_s: float, lead_d, leader_speed_mps: float,
            block_windows_s=None, merge_others=None):
    """Expand the tree level by level from each pair's ``root`` (d_R, v_R, robot history part, d_H, v_H,
    human history part, each (P, 1)); return the levels (root first), the horizon's states (d_R, v_R, d_H,
    v_H) and the nodes per pair. A level holds what backing up needs: the mean model's class
    probabilities P(a_H | b, x, h^k) under the fixed belief, r_R, which children live on, p_G, the
    switch's Q, the discount, and (set by the level below) r_B of the children.

    A level-k node is a pair (robot action sequence r, human class sequence h), held as matrices
    [r, h] per pair: the robot's state depends on r only and the human's on h only, so motion is
    integrated for 3^k robot and 3^k human states and only the cell index, the collision test and the
    values are joint. ``lead_d``: the leader's rear bumper as a distance to each pair's point (P, 1) at the
    root (None: no leader), moving at ``leader_speed_mps``. ``block_windows_s`` (P, K, 2): when each other
    human is in its zone (:func:`_blocked`); ``merge_others`` (P, K, 6): the other humans at a merge
    (:func:`_squeezed`).
    """
    cm, ix, cfg = model.cm, model.index, model.config
    gamma, beta, rw = cfg.gamma, model.beta, model.reward
    spd, period = cm.steps_per_decision, cm.period_s
    values = _CellValues(model, belief, {"likelihood_floor": cfg.likelihood_floor, "belief_floor": cfg.belief_floor},
                         bool(beta))
    dr, vr, rp, dh, vh, hp = root
    n_p = dr.shape[0]
    alive = np.ones((n_p, 1, 1), dtype=bool)
    levels = []
    nodes = np.ones(n_p, dtype=np.int64)
    t_level = 0.0
    parent_explores = False  # the root's own r_B is no action's
    for k, m in enumerate(cfg.level_decisions):
        horizon = k + 1 == len(cfg.level_decisions)  # no cells below it: no children's histories, no r_B
        earns_bonus = bool(beta) and cfg.explores(k)
        branches = cfg.human_branches(k)
        steps = m * spd
        h_bins = ix.bins_of(dh, vh)
        s_r, s_h = ix.robot_state(dr, vr), ix.human_state(dh, vh, h_bins) + model.state_offset
        # P(a_H | b) of this level's cells, and r_B there (what the human's action here reveals,
        # credited to the parent's a_R)
        mix, r_b = _cells(model, values, s_r, rp, s_h, hp, dr, dh, vh, parent_explores, branches, h_bins[1])
        if parent_explores:
            levels[-1]["r_b_children"] = r_b
            if "sw_claimed" in levels[-1]:
                _finish_switch_r_b(levels[-1], r_b)
        leader = None if lead_d is None else (lead_d - leader_speed_mps * t_level, leader_speed_mps)
        vr_t, dr_t, vh_t, dh_t = _motion(vr, dr, vh, dh, steps, model, leader, branches, h_bins)
        t_level += steps * cm.dt_s
        col, goal, first_goal = _events(model, dr_t, dh_t, vr, vr_t)
        if block_windows_s is not None and cm.kind == CROSSING:
            hit = _blocked(model, dr_t, t_level - steps * cm.dt_s, block_windows_s, first_goal)[:, :, None]
            col, goal = col | hit, goal & ~hit
        elif merge_others is not None and cm.kind == MERGE:
            hit = _squeezed(model, dr_t, t_level - steps * cm.dt_s, merge_others, first_goal)[:, :, None]
            col, goal = col | hit, goal & ~hit
        time_cost = -rw.time_cost_per_s * period * sum(gamma ** j for j in range(m))
        r = time_cost - rw.collision * col  # (P, R, H)
        if first_goal is not None and goal.any():  # the goal at the SUMO step it is reached, as the leaf values it
            arrive = value_of_arrival((first_goal + 1) * cm.dt_s, rw, gamma, period)[:, :, None]
            r = np.where(goal, arrive, r)
        child_alive = np.repeat(alive, 3, axis=1)
        if branches:
            child_alive = np.repeat(child_alive, 3, axis=2)
        child_alive &= ~(goal | col)
        c_rp, c_hp = (None, None) if horizon else _child_histories(ix, rp, hp, vr, vh, vr_t, vh_t, m, spd, period)
        t_sw = switch_left_s if not levels else SWITCH_TIME_S
        q_sw, sw_bad = _switch_values(model, dr, vr, dh, vh, t_sw) if cm.kind == LANE_SWITCH else (None, None)
        state = s_r[:, :, None] + s_h[:, None, :] if earns_bonus else None
        explores_sw = q_sw is not None and earns_bonus
        levels.append({"mix": mix, "r": r, "alive": alive,
                       "guide": model.guide_speed[state] if earns_bonus else None,
                       "child_alive": child_alive, "q_sw": q_sw, "disc": gamma ** m, "m": m, "r_b_sw": None,
                       "guide_sw": model.guide_switch[state] if explores_sw else None})
        if explores_sw:  # the switch's r_B, finished with its children's (the next level's cells); like any
            # child that ends the episode, a switch that collides or is over before the next decision reveals nothing
            levels[-1]["sw_claimed"] = _switch_claimed_r_b(model, values, rp, dr, dh, vr_t, dr_t, vh_t, dh_t, c_hp, m)
            levels[-1]["sw_informs"] = ~sw_bad & (t_sw > m * period)
        R, H = col.shape[1:]
        dr, vr, rp = dr_t[-1].reshape(n_p, R), vr_t[-1].reshape(n_p, R), c_rp
        dh, vh, hp = dh_t[-1].reshape(n_p, H), vh_t[-1].reshape(n_p, H), c_hp
        alive = child_alive
        nodes += alive.sum(axis=(1, 2))
        parent_explores = earns_bonus
        if not alive.any():  # a pair whose tree ended earlier only adds masked (dead) levels
            if "sw_claimed" in levels[-1]:  # (the switch, a leaf, still reveals what its first decision does)
                _finish_switch_r_b(levels[-1], _cells(model, values, ix.robot_state(dr, vr), rp,
                                                      ix.human_state(dh, vh) + model.state_offset, hp, dr, dh, vh,
                                                      True)[1])
            break
    return levels, (dr, vr, dh, vh), nodes


def _leaf_estimate(model: PairModels, levels, leaves, block_windows_s, merge_others=None):
    """V at the horizon's nodes (P, n_r, n_h): the r_R-only leaf estimate (no bonus; it leaves the leader
    out), the other humans' zones (their entry in ``block_windows_s``) counted from the horizon on, and at a
    merge the other humans (``merge_others``) where they are at the horizon, at their speeds."""
    dr, vr, dh, vh = leaves
    horizon_s = model.cm.period_s * sum(lv["m"] for lv in levels)
    blocks, others = (), ()
    if block_windows_s is not None:  # from the horizon on (the levels expanded): one (P, 1, 1) per zone
        blocks = tuple(np.asarray(block_windows_s, float)[:, k, 0, None, None] - horizon_s
                       for k in range(np.shape(block_windows_s)[1]))
    if merge_others is not None and model.cm.kind == MERGE:  # six (K, P, 1, 1): the others on a leading axis
        o = np.asarray(merge_others, dtype=float).transpose(2, 1, 0)[..., None, None]
        others = (o[0] - o[1] * horizon_s, *o[1:])
    return leaf_value(model.cm_joint, dh[:, None, :], dr[:, :, None], vh[:, None, :], vr[:, :, None], model.reward,
                      model.config.gamma, blocks, others)


def _max_action(q: np.ndarray, bq: np.ndarray | None, last=None):
    """V = max over the last axis of ``q`` (the actions), and ``bq`` of the maximal action (the first of equal
    ones, as argmax; None without ``bq``): action by action, as numpy's reductions over a short last axis are
    several times slower than a few element-wise passes. ``last`` = (Q, bonus part) of one more action after
    them (the lane switch), given apart."""
    v, bv = q[..., 0], None if bq is None else bq[..., 0]
    more = [(q[..., a], None if bq is None else bq[..., a]) for a in range(1, q.shape[-1])]
    for q_a, bq_a in more + ([] if last is None else [last]):
        better = q_a > v
        v = np.where(better, q_a, v)
        if bq is not None:
            bv = np.where(better, bq_a, bv)
    return v, bv


def _expect(mix: np.ndarray, x: np.ndarray) -> np.ndarray:
    """E_{a_H}[x] per robot action under the human's class probabilities ``mix`` (P, n_r, n_h, b), of values
    ``x`` of the children (P, n_r, 3, n_h, b): (P, n_r, n_h, 3). Where the human does not branch (b = 1, its one
    class certain) that is the children's values themselves, without the multiply-and-sum."""
    if mix.shape[3] == 1:
        return x[..., 0].transpose(0, 1, 3, 2)
    return np.einsum("prhc,prahc->prha", mix, x)


def _back_up(levels, v_next, beta: float):
    """Back up from the horizon to the root (eq. 5; IPL: p_G = 1, eq. 4): at every level
    Q(x, a_R) = beta * p_G(x, a_R) * r_B(b, x, a_R) + E_{a_H}[r_R + gamma^m * V(child)], the expectation
    under the mean model's P(a_H | b, x, h^k), dead children adding nothing, and V = max_{a_R} Q (the
    switch among the actions in lane-switch). ``v_next``: V at the horizon. Returns the root level's Q
    (P, n_r, n_h, actions), the bonus part of Q (None when beta = 0: myopic and its controls have no
    bonus, and no part of Q to track for it) and r_B(b, x, a_R) of every action (the switch's last)."""
    bv_next = None  # the bonus part of V below the level: none below the horizon
    r_b_a = bonus = 0.0
    bq = None
    for lv in reversed(levels):
        mix, child_alive, disc = lv["mix"], lv["child_alive"], lv["disc"]
        shape = lv["alive"].shape[:2] + (3,) + lv["alive"].shape[2:] + mix.shape[3:]  # (P, n_r, 3, n_h, b)
        if beta:
            if "r_b_children" in lv:  # eq. 5: beta * p_G(x, a_R) * E_{a_H}[r_B of the child a_R leads to]
                r_b_c = np.where(child_alive, lv["r_b_children"], 0.0).reshape(shape)
                r_b_a = _expect(mix, r_b_c)
                bonus = beta * lv["guide"] * r_b_a
            else:
                r_b_a = bonus = np.zeros(mix.shape[:3] + (3,))
        v_c = np.where(child_alive, disc * v_next, 0.0).reshape(shape)
        q = bonus + _expect(mix, lv["r"].reshape(shape) + v_c)
        if beta:
            bq = bonus if bv_next is None else bonus + _expect(mix, np.where(child_alive, disc * bv_next, 0.0)
                                                                .reshape(shape))
        switch = None
        if lv["q_sw"] is not None:  # eq. 5 for the switch too: beta * p_G(x, switch) * r_B(b, x, switch)
            if lv["r_b_sw"] is None:  # myopic, or the horizon or beyond the bonus levels (SearchConfig)
                r_b_sw = bonus_sw = np.zeros(mix.shape[:3])
            else:
                r_b_sw = lv["r_b_sw"]
                bonus_sw = beta * lv["guide_sw"] * r_b_sw
            switch = (lv["q_sw"] + bonus_sw, bonus_sw if beta else None)
        if lv is levels[0]:  # the root: every action's Q, the switch's last
            if switch is not None:
                q = np.concatenate([q, switch[0][..., None]], axis=3)
                if beta:
                    bq = np.concatenate([bq, bonus_sw[..., None]], axis=3)
                    r_b_a = np.concatenate([r_b_a, r_b_sw[..., None]], axis=3)
            return q, bq, r_b_a
        v_next, bv_next = _max_action(q, bq, switch)


def search(model: PairModels, belief: np.ndarray, d_h, d_r, v_h, v_r, history_parts,
           switch_left_s: float = SWITCH_TIME_S, leader_gap_m: float = np.inf,
           leader_speed_mps: float = 0.0, block_windows_s=None, merge_others=None) -> SearchResult:
    """Solve the mean MDP of each pair's belief from each pair's state by level-by-level expectimax:
    :func:`_expand` the tree, take the :func:`_leaf_estimate` at its horizon, :func:`_back_up` to the root.

    Every input has a leading pair axis: ``belief`` (P, n_intentions), the state (P,) each, and
    ``history_parts`` (P, 2) as from :meth:`TableIndex.history_parts`; ``switch_left_s`` and the leader
    are the ego's. Each pair is solved on its own, exactly as if searched alone (the pairs only share
    the calls).

    A leader (background car ahead on the ego's route, ``leader_gap_m`` finite) is predicted at constant
    speed, and the robot's motion keeps a safe gap behind it (:func:`~sumo_ipl.world.state.follow_accel_cap_mps2`,
    as the co-simulation applies it): every action is "at most this acceleration". The leaf estimate
    leaves the leader out (it is optimistic about the time to the goal behind a slow car).

    ``block_windows_s`` (P, K, 2), with several humans: per pair, when (from now, constant speed) each of
    the other humans enters and leaves its zone (``ConflictModel.block_lo_m``): at a crossing every level
    counts the ego's front in that zone meanwhile as a collision (:func:`_blocked`), and the leaf
    estimate's wait must not stand in a zone whose human comes first (:func:`~.model.leaf_value`).

    ``merge_others`` (P, K, 6), with several humans at a merge: per pair, each other human as this pair sees
    it -- its distance to this pair's point and its speed (the constant speed it is predicted at), where the
    ego's front and its own enter its merge zone (in the same distances), and its band ``gap_ahead_m``,
    ``gap_behind_m``: every level counts the ego within that band of it, both in the zone, as a collision
    (:func:`_squeezed`), and the leaf estimate's go must keep the gap to it too.
    """
    belief = np.asarray(belief, dtype=float)
    # the other humans as arrays once, not at every level that tests them
    block_windows_s, merge_others = (None if x is None else np.asarray(x, dtype=float) for x in (block_windows_s,
                                                                                                 merge_others))
    hist = np.asarray(history_parts, dtype=np.int64)
    root = (np.asarray(d_r, float)[:, None], np.asarray(v_r, float)[:, None], hist[:, :1],
            np.asarray(d_h, float)[:, None], np.asarray(v_h, float)[:, None], hist[:, 1:])
    n_p = root[0].shape[0]
    # the leader's rear bumper as a distance to each pair's point, moving at its speed
    lead_d = np.asarray(d_r, float)[:, None] - leader_gap_m if np.isfinite(leader_gap_m) else None
    levels, leaves, nodes = _expand(model, belief, root, switch_left_s, lead_d, leader_speed_mps, block_windows_s,
                                    merge_others)
    beta = model.beta
    q, bq, r_b_a = _back_up(levels, _leaf_estimate(model, levels, leaves, block_windows_s, merge_others), beta)
    q0 = q[:, 0, 0]
    bq0 = bq[:, 0, 0] if beta else np.zeros_like(q0)
    r_b0 = r_b_a[:, 0, 0] if beta else np.zeros(q0.shape)
    switch = q0.shape[1] > 3
    return SearchResult(
        q_speed=q0[:, :3].copy(), q_switch=q0[:, 3].copy() if switch else np.full(n_p, -np.inf),
        bonus_value_speed=bq0[:, :3].copy(), r_b_speed=r_b0[:, :3].copy(), nodes=nodes,
        bonus_value_switch=bq0[:, 3].copy() if switch else np.zeros(n_p),
        r_b_switch=r_b0[:, 3].copy() if switch else np.zeros(n_p),
    )
