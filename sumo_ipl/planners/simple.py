"""Rule-based planners: go, yield, and the paper's heuristic-k baseline (section 5)."""

from __future__ import annotations

import math

import numpy as np

from ..errors import SimulationError
from ..world.state import Observation, RobotAction, euler_step, follow_accel_cap_mps2
from .base import Decision, Planner
from .model import MERGE, ConflictModel, merge_room_m, switch_has_room, switch_remaining_s

#: The policy table's "decelerate" bin edge [m/s^2]: below it the human has slowed down.
SLOWED_DOWN_MPS2 = -0.2


class _RulePlanner(Planner):
    def _go(self, obs: Observation) -> RobotAction:
        """Commit: switch into the target lane (lane-switch), else speed up."""
        if self.scenario.lane_switch and obs.ego_lane_index != self.scenario.target_lane_index:
            return self.scenario.goal_switch
        return RobotAction.ACCELERATE

    def _wait(self, obs: Observation) -> RobotAction:
        """Hold back: brake (the dynamics stop the car at 0 m/s and at a lane end)."""
        return RobotAction.DECELERATE


class GoPlanner(_RulePlanner):
    """Always commit at once, whatever the human does."""

    name = "go"

    def plan(self, obs: Observation) -> Decision:
        return Decision(self._go(obs))


class YieldPlanner(_RulePlanner):
    """Wait until every human has passed, then go."""

    name = "yield"
    keeps_gap = True  # it goes after the humans: behind the last of them, as a driver follows a car ahead

    def plan(self, obs: Observation) -> Decision:
        return Decision(self._go(obs) if all(o.human_passed for o in obs.pairs) else self._wait(obs))


class HeuristicPlanner(_RulePlanner):
    """Heuristic-k (section 5): explore for the first k decisions (accelerate; in lane-switch, start to
    move over), then decide once from what it saw: go if the human slowed down, otherwise wait until
    the human has passed, then go.

    "Slowed down" is the human's mean acceleration over the exploration (from its second decision on,
    when k >= 2: the human needs a reaction time to answer) below the decelerate bin edge.
    A go never drives into a conflict that is not free: crossing and merging, it brakes (emergency)
    when keeping on accelerating would meet the human within ``LOOKAHEAD_S`` (the human keeping its
    last acceleration; the ego as the co-simulation moves it, behind the car ahead of it: :meth:`_ego_speeds`, as
    in the oracle rule's going first and passing behind), and once it can no longer stop before the conflict it
    clears it instead of braking; in lane-switch it switches only into a gap that the closing speed leaves open
    (:meth:`~sumo_ipl.planners.model.ConflictModel.switch_collides`) and holds its speed until then,
    braking in time to stop before its lane ends (its probe too).
    Once the go has braked for a human, it waits for that human until it has passed, as oracle-rule does:
    going and braking by turns is what a person cannot answer (it reads the braking as the robot giving
    way and goes, and the next go meets it).
    With several humans it goes if every human that has not passed slowed down, waits until all have
    passed otherwise, and its emergency braking and clearing look at every human's conflict.
    """

    name = "heuristic"
    keeps_gap = True  # (as yield: a go behind a human that has passed follows it)
    LOOKAHEAD_S = 3.0
    PROBE_LATERAL_M = 0.2

    def __init__(self, k: int = 2):
        self.k = k

    def reset(self, scenario, rng) -> None:
        super().reset(scenario, rng)
        self.cms = [ConflictModel.from_scenario(v) for v in scenario.pairs]
        self.cm = self.cms[0]
        self.start = None  # (time, every human's speed) at the first decision
        self.go = None  # decided once, after the exploration
        self.waiting: set[int] = set()  # the humans a go has braked for: it waits for them now

    def plan(self, obs: Observation) -> Decision:
        # "slowed down" is measured from the second decision on when k >= 2: over the first period the
        # human has not yet seen the probe (a reaction time)
        if self.start is None or (obs.decision == 1 and self.k >= 2):
            self.start = (obs.time_s, [o.v_h_mps for o in obs.pairs])
        passed = all(o.human_passed for o in obs.pairs)
        if obs.decision < self.k and not passed:
            return Decision(self._explore(obs), {"exploring": 1.0})
        if self.go is None:
            elapsed = obs.time_s - self.start[0]
            slowed = elapsed > 0 and all((o.v_h_mps - v0) / elapsed < SLOWED_DOWN_MPS2
                                         for o, v0 in zip(obs.pairs, self.start[1]) if not o.human_passed)
            self.go = bool(slowed)
        if self.go or passed:
            return Decision(self._waiting_go(obs), {"exploring": 0.0})
        return Decision(self._wait(obs), {"exploring": 0.0})

    def _waiting_go(self, obs: Observation, braked_for: list[int] | None = None,
                    go: RobotAction = RobotAction.ACCELERATE) -> RobotAction:
        """The safe go (``go`` where it is safe), which once it brakes (crossing and merging) waits for the humans
        it braked for until they have passed: ``braked_for``, by default the humans it would meet."""
        if any(not obs.pairs[i].human_passed for i in self.waiting):
            return self._wait(obs)
        action = self._safe_go(obs, go)
        if action is RobotAction.DECELERATE and not self.scenario.lane_switch:
            self.waiting.update(braked_for if braked_for is not None else
                                (i for i, (o, cm) in enumerate(zip(obs.pairs, self.cms)) if self._meets(o, cm, go)))
        return action

    def _explore(self, obs: Observation) -> RobotAction:
        """Crossing and merging: accelerate (brake in an emergency). Lane-switch: start to move over,
        while it is less than ``PROBE_LATERAL_M`` over (with SUMO's lateral inertia it peaks near 0.8 m; the
        footprints touch at about 1.4 m), then back."""
        if self.scenario.lane_switch:
            if self._lane_end_near(obs):
                return RobotAction.DECELERATE
            return self._go(obs) if obs.ego_lateral_m < self.PROBE_LATERAL_M else RobotAction.KEEP
        return RobotAction.DECELERATE if self._conflict_ahead(obs) else RobotAction.ACCELERATE

    def _safe_go(self, obs: Observation, go: RobotAction = RobotAction.ACCELERATE) -> RobotAction:
        """Crossing and merging: ``go`` (accelerate or keep), unless going so would meet a human while the ego
        can still stop (:meth:`_conflict_ahead`): then brake. Lane-switch: the switch into a gap."""
        if self.scenario.lane_switch:
            t_switch = switch_remaining_s(obs.ego_lateral_m, obs.ego_lateral_speed_mps)
            if self.cm.switch_collides(obs.d_h_m, obs.d_r_m, obs.v_h_mps, obs.v_r_mps, t_switch):
                # no gap yet: hold (and move back to the lane's centre), braking in time for the lane's end
                return RobotAction.DECELERATE if self._lane_end_near(obs) else RobotAction.KEEP
            if not switch_has_room(obs.d_r_m, obs.v_r_mps, t_switch):
                return RobotAction.DECELERATE  # no room left to finish before the lane ends: slow down
            return self._go(obs)
        return RobotAction.DECELERATE if self._conflict_ahead(obs, go) else go

    def _lane_end_near(self, obs: Observation) -> bool:
        """Lane-switch: would the ego, holding its speed for one more decision, no longer stop before its lane
        ends at its vType's decel? (A stop at the end of its lane harder than its emergencyDecel is a collision.)"""
        v = obs.v_r_mps
        return obs.d_r_m - v * self.scenario.decision_period_s < v * v / (2 * self.scenario.ego.decel_mps2)

    def _can_stop(self, obs: Observation) -> bool:
        """Can the ego, braking, still stop before the conflict zone of every human it has not passed?"""
        stop_m = obs.v_r_mps * obs.v_r_mps / (2 * self.scenario.ego.decel_mps2)
        return all(stop_m < o.d_r_m - cm.ego_front_m for o, cm, v in zip(obs.pairs, self.cms, self.scenario.pairs)
                   if not v.at_goal(o.d_r_m, o.ego_lane_index))

    def _conflict_ahead(self, obs: Observation, go: RobotAction = RobotAction.ACCELERATE) -> bool:
        """Would the ego, holding ``go``, meet a human (keeping its last acceleration) within LOOKAHEAD_S, while
        it can still stop before the conflict zones? (Once it cannot, braking would stop it in the way.)"""
        if self.scenario.lane_switch or not self._can_stop(obs):
            return False  # lane-switch: the ego is not on the human's lane before it switches
        return any(self._meets(o, cm, go) for o, cm in zip(obs.pairs, self.cms))

    def _meets(self, obs: Observation, cm: ConflictModel, go: RobotAction = RobotAction.ACCELERATE) -> bool:
        d_r, d_h, v_h = obs.d_r_m, obs.d_h_m, obs.v_h_mps
        a_h = obs.history[-1][1] if obs.history else 0.0  # the human keeps its last acceleration
        d_rs, d_hs = [], []
        for v_r in self._ego_speeds(obs, cm, go, round(self.LOOKAHEAD_S / cm.dt_s)):  # step by step, then one test
            v_h, dx_h = euler_step(v_h, a_h, cm.dt_s, cm.human_max_speed_mps)
            d_r, d_h = d_r - v_r * cm.dt_s, d_h - dx_h
            if d_r <= cm.goal_d_r_m:  # at the goal first: no conflict from here on
                break
            d_rs.append(d_r)
            d_hs.append(d_h)
        return bool(d_rs) and bool(cm.collide(np.array(d_hs), np.array(d_rs)).any())

    def _ego_speeds(self, obs: Observation, cm: ConflictModel, action: RobotAction, n_steps: int):
        """The ego's speed after each of the next ``n_steps`` SUMO steps holding ``action`` [m/s] (it moves speed *
        dt each step), as the co-simulation moves it: :func:`~sumo_ipl.world.state.euler_step`, its acceleration
        capped every step to keep a safe gap behind the car ahead of it (its leader, at that car's speed:
        :func:`~sumo_ipl.world.state.follow_accel_cap_mps2`), as a gap-keeping planner's is. A generator on Python
        floats: the look-ahead mostly stops early, and a hundred steps of one car cost less so than as arrays."""
        ego, a_r, dt = self.scenario.ego, action.accel_mps2(self.scenario.ego), cm.dt_s
        led = self.keeps_gap and math.isfinite(obs.leader_gap_m)
        v, x = obs.v_r_mps, 0.0
        for k in range(n_steps):
            a = a_r
            if led:  # this step's cap, from this step's gap (the leader at its speed), as model.euler_steps has it
                gap = obs.leader_gap_m + obs.leader_speed_mps * (k * dt) - x
                a = min(a_r, float(follow_accel_cap_mps2(gap, v, obs.leader_speed_mps, dt, ego.decel_mps2,
                                                         ego.emergency_decel_mps2)))
            v, dx = euler_step(v, a, dt, cm.ego_max_speed_mps)
            x += dx
            yield v

    def _wait(self, obs: Observation) -> RobotAction:
        """Brake -- unless the ego can no longer stop before the conflict zone (crossing, merging):
        then braking would leave it standing in the human's way, and it clears the zone instead."""
        if self.scenario.lane_switch or self._can_stop(obs):
            return RobotAction.DECELERATE
        return RobotAction.ACCELERATE


class OracleRulePlanner(HeuristicPlanner):
    """The world's stake, by rule: heuristic-k's rules with the answer told instead of probed for.

    Told every human's true intention (:meth:`reveal`, as ``oracle-myopic`` is), it looks at the humans
    it has not yet let pass that are *free*: not held behind a conservative one ahead of them on the same
    path (a human follows its leader through SUMO, so a yielding conservative human holds back the stream
    behind it, whatever those humans mean to do).

    - An aggressive free human: wait until it has passed -- unless the ego, accelerating from now on, is
      through the conflict ahead of it even if it accelerates at its vType's accel from now on
      (:meth:`_goes_first`, crossing and merging): an aggressive human too far back to be first is no one to
      wait for. Crossing and merging, the wait passes behind it: the fastest of accelerate and keep with which
      the ego comes to the conflict only behind that human at its speed (:meth:`_passes_behind`: at a crossing
      a decision period after it has left the zone, at a merge behind it by the band and 1 s of headway);
      where neither does, it brakes (heuristic-k's clearing once the ego cannot stop). Braking for a human that
      will be gone by the time the ego gets there is time lost that the intention does not ask for
      (docs/human_model.md, "The adequacy gate"). The go is heuristic-k's safe go at that action, whose
      emergency check looks at the ego holding it; where it brakes, it waits for that human as for any human
      it braked for. In lane-switch it waits (brakes) as before.
    - Every free human conservative and still able to yield (:meth:`_can_yield`): **claim** -- accelerate
      towards the conflict, which a conservative human answers by giving way. In lane-switch, heuristic-k's
      go, and while the gap is not there yet its probe (moving over a little) so that the human sees the claim.
    - Otherwise (crossing and merging; a conservative human too near and fast to stop): heuristic-k's safe
      go, which never drives into a conflict that is not free -- until that go brakes: from then on it waits
      for the humans that could not yield as for an aggressive one (claiming again only if all of them can).
      Going and braking by turns is what a participant cannot answer: it reads the braking as the robot
      giving way and goes, and the next go meets it. Waiting so after *any* braking (for an aggressive human
      too) collides less but is slower in every stream cell: the rule is the better oracle by the gate's own
      cost as it is (docs/human_model.md, "The adequacy gate", has the figures of both).

    cost(yield) - cost(oracle-rule) is what knowing the intention is worth to a rule (docs/human_model.md,
    "The adequacy gate").
    """

    name = "oracle-rule"
    #: What the rule assumes of a conservative human it claims against, the participants' worst case
    #: (sumo_ipl/humans/participants.py; tests/test_planning_ipl.py checks that the two agree): it answers
    #: a claim as late as the scenario's population can (:meth:`claim_reaction_decisions`), accelerating
    #: freely at up to ``HUMAN_ACCEL_MPS2`` until then, brakes at most ``YIELD_DECEL_MPS2`` and stops
    #: ``STOP_BEFORE_M`` before the conflict zone.
    HUMAN_ACCEL_MPS2 = 2.0
    YIELD_DECEL_MPS2 = 2.5
    STOP_BEFORE_M = 1.0
    #: How far ahead :meth:`_goes_first` looks [s] (an ego not through the conflict by then waits), and
    #: :meth:`_passes_behind` at a merge (an ego not at the zone by then is behind the human).
    GO_FIRST_WITHIN_S = 10.0
    #: Below this speed [m/s] a human is standing: :meth:`_passes_behind` does not count on it leaving.
    MOVING_MPS = 0.5

    def __init__(self):
        super().__init__(k=0)

    @staticmethod
    def claim_reaction_decisions(pair) -> int:
        """Decisions after a claim began until the slowest participant of ``pair``'s population answers it
        (2, 1.0 s, in the role-play population of the single-human tasks; 4, 2.0 s, in the streams')."""
        return pair.reaction.max_decisions(pair.decision_period_s) + 1

    def reset(self, scenario, rng) -> None:
        super().reset(scenario, rng)
        self.intentions = None

    def reveal(self, *intentions: str) -> None:
        self.intentions = intentions

    def plan(self, obs: Observation) -> Decision:
        if self.intentions is None or len(self.intentions) != len(obs.pairs):
            raise SimulationError("oracle-rule was not told every human's intention; run it through "
                                  "cosim.run_episode, which reveals them after reset")
        free = self._free_humans(obs)
        aggressive = [i for i in free if self.intentions[i] == "aggressive"]
        if self.scenario.lane_switch:
            if aggressive:
                return Decision(self._wait(obs))
            action = self._safe_go(obs)
            if action is RobotAction.KEEP and free:
                action = self._explore(obs)  # no gap yet: claim it
            return Decision(action)
        ahead = [i for i in aggressive if not self._goes_first(obs.pairs[i], self.cms[i], self.scenario.pairs[i])]
        cap = next((a for a in (RobotAction.ACCELERATE, RobotAction.KEEP)
                    if all(self._passes_behind(obs.pairs[i], self.cms[i], a) for i in ahead)), None)
        if cap is None:
            return Decision(self._wait(obs))
        cannot = [i for i in free if i not in aggressive and not self._can_yield(obs.pairs[i], self.scenario.pairs[i])]
        if free and not cannot and not ahead:
            return Decision(RobotAction.ACCELERATE)  # claim: every free human gives way
        # the safe go at the capped action (its emergency check looks at that action); once it brakes, it waits
        # for those that cannot yield and those it passes behind. Where the ego can no longer stop, the clearing
        # (the safe go's, or the wait's) is the capped action too: accelerating would not pass behind the humans
        # the cap was found for.
        action = self._waiting_go(obs, cannot + ahead, cap)
        return Decision(cap if action is RobotAction.ACCELERATE else action)

    def _free_humans(self, obs: Observation) -> list[int]:
        """The humans not yet passed that no conservative human, not yet passed, drives ahead of on the
        same path (nearer its conflict)."""
        pending = [i for i, o in enumerate(obs.pairs) if not o.human_passed]
        paths = [v.human_path.lane_ids for v in self.scenario.pairs]

        def held(j: int) -> bool:
            return any(self.intentions[i] == "conservative" and paths[i] == paths[j]
                       and obs.pairs[i].d_h_m < obs.pairs[j].d_h_m for i in pending if i != j)
        return [j for j in pending if not held(j)]

    def _goes_first(self, o: Observation, cm: ConflictModel, pair) -> bool:
        """Is the ego, accelerating from now on, through the conflict ahead of the human even if the human
        accelerates at its vType's accel from now on (no reaction time: the worst case for going first)?
        Crossing: the ego's rear out of the zone (or the ego at its goal) before the human's front is in it.
        Merging: until the ego's goal, whenever the human's front is in the zone the ego is ahead of it by the
        room the leaf's go leaves a human behind (:func:`~.model.merge_room_m`).
        Within ``GO_FIRST_WITHIN_S``.
        (A check that only asked for no touch let the ego go where a human accelerating fully would pass first
        ahead of it: a human that did not, met it -- 1-9 collisions in 100 runs against the table.)"""
        d_r, d_h, v_h = o.d_r_m, o.d_h_m, o.v_h_mps
        a_h = pair.human.accel_mps2
        for v_r in self._ego_speeds(o, cm, RobotAction.ACCELERATE, round(self.GO_FIRST_WITHIN_S / cm.dt_s)):
            if cm.kind == MERGE:
                if d_h < cm.human_front_m and d_h - d_r < merge_room_m(cm.gap_ahead_m, v_h):
                    return False
            elif d_h < cm.human_front_m:
                return False
            if d_r <= cm.goal_d_r_m or (cm.kind != MERGE and d_r <= -cm.ego_back_m):
                return True
            v_h, dx_h = euler_step(v_h, a_h, cm.dt_s, cm.human_max_speed_mps)
            d_r, d_h = d_r - v_r * cm.dt_s, d_h - dx_h
        return False

    def _passes_behind(self, o: Observation, cm: ConflictModel, action: RobotAction) -> bool:
        """Does the ego, holding ``action`` from now on, come to the conflict only behind the human at its speed?
        Crossing: its front out of the zone until a decision period after the human's rear has left it (the period
        is the margin for a human whose speed changes before the rule decides again). Merging: when its front
        reaches the zone, the human ahead of it by the band and 1 s of the ego's speed
        (:func:`~.model.merge_room_m`), tested at that instant only (once the human is past its point the ego
        follows it through SUMO; until then a faster ego closes in, which the safe go's check sees); True if
        the front is not at the zone within ``GO_FIRST_WITHIN_S``. False for a human standing still, which may
        start when the ego comes."""
        if o.v_h_mps < self.MOVING_MPS:
            return False
        d_r, v_r, d_h = o.d_r_m, o.v_r_mps, o.d_h_m
        if cm.kind == MERGE:
            for v_next in self._ego_speeds(o, cm, action, round(self.GO_FIRST_WITHIN_S / cm.dt_s)):
                if d_r < cm.ego_front_m:
                    return d_r - d_h >= merge_room_m(cm.gap_behind_m, v_r)
                v_r = v_next
                d_r, d_h = d_r - v_r * cm.dt_s, d_h - o.v_h_mps * cm.dt_s
            return True
        t_free = (d_h + cm.human_back_m) / o.v_h_mps + cm.period_s
        for v_next in self._ego_speeds(o, cm, action, math.ceil(t_free / cm.dt_s)):
            if d_r < cm.ego_front_m:
                return False
            d_r -= v_next * cm.dt_s
        return d_r >= cm.ego_front_m

    def _can_yield(self, o: Observation, pair) -> bool:
        """Can a human still stop before its conflict zone for a claim made now, in the worst case (it
        notices late, accelerating meanwhile, and brakes gently)? One that cannot, goes. A human standing
        before the zone is no exception: until it has seen the claim it may start (a participant facing a
        robot that stands or brakes sees a lag it accepts), so one standing near the zone cannot yield."""
        room_m = o.d_h_m - pair.human_zone_entry_m - self.STOP_BEFORE_M
        if room_m <= 0:
            return False  # at (or in) the zone already
        t = self.claim_reaction_decisions(pair) * pair.decision_period_s
        v_top = pair.human.max_speed_mps
        t_up = min(t, max(v_top - o.v_h_mps, 0.0) / self.HUMAN_ACCEL_MPS2)  # accelerating until its top speed
        v = min(o.v_h_mps + self.HUMAN_ACCEL_MPS2 * t_up, v_top)
        room_m -= o.v_h_mps * t_up + 0.5 * self.HUMAN_ACCEL_MPS2 * t_up * t_up + v * (t - t_up)
        return room_m > 0 and v * v / (2 * room_m) <= self.YIELD_DECEL_MPS2
