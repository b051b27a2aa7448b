"""The careful expert who drives the robot car in the demonstrations (D_G of section 4.1).

In lane-switch it switches itself, only into a gap that is there and stays there at the closing
speed (``_lane_switch``).

The paper's expert "was told to drive carefully"; the planner learns from their (x, a_R) where it
is safe to explore (p_G, section 4.3). Ours is a rule driver with a per-episode style drawn from the
planner's random stream, so that the data covers the states a planner will visit: it sometimes
probes (accelerates for its first ``probe`` decisions, unless that is already dangerous), then goes
only when it clears the colliding point ``margin_s`` ahead of the human or the human has yielded or
passed, and otherwise waits (brakes near the point, creeps further away). With a small probability
per decision it keeps its speed instead (a hesitating driver), never when that is dangerous.
"""

from __future__ import annotations

from ..planners.base import Decision, Planner
from ..planners.model import switch_has_room, switch_time_left_s
from ..world.state import Observation, RobotAction

SLOWED_DOWN_MPS2 = -0.2  # the "decelerate" bin edge: below it the human has yielded
MIN_SPEED_MPS = 0.5  # for arrival times of a stopped car


class ExpertPlanner(Planner):
    """A careful driver with a randomised style (probe length, safety margin, hesitation)."""

    name = "expert"

    def reset(self, scenario, rng) -> None:
        super().reset(scenario, rng)
        self.probe = int(rng.choice([0, 0, 1, 2, 3]))  # decisions of probing at the start
        self.margin_s = float(rng.uniform(1.0, 2.5))  # how much earlier than the human it must clear
        self.hesitate = float(rng.uniform(0.0, 0.2))  # chance per decision to just keep its speed
        self.yielded = False

    def plan(self, obs: Observation) -> Decision:
        if obs.history and obs.history[-1][1] < SLOWED_DOWN_MPS2 and obs.v_h_mps < 3.0:
            self.yielded = True
        if self.scenario.lane_switch:
            action = self._lane_switch(obs)
        else:
            action = self._crossing(obs)
        if action is not RobotAction.DECELERATE and not self._danger(obs) and self.rng.uniform() < self.hesitate:
            action = RobotAction.KEEP
        return Decision(action, {"expert_probe": float(self.probe)})

    # -- crossing and merging: who reaches the colliding point first? -----------------------------
    def _times(self, obs: Observation) -> tuple[float, float]:
        """(time for the ego to clear the point, time for the human to reach it) [s]."""
        clear_r = (obs.d_r_m + self.scenario.ego.length_m + 2.0) / max(obs.v_r_mps, MIN_SPEED_MPS)
        reach_h = max(obs.d_h_m, 0.0) / max(obs.v_h_mps, MIN_SPEED_MPS)
        return clear_r, reach_h

    def _danger(self, obs: Observation) -> bool:
        if obs.human_passed or obs.ego_at_goal:
            return False
        if self.scenario.lane_switch:
            return abs(obs.d_h_m - obs.d_r_m) < self.scenario.ego.length_m + 3.0 and obs.d_r_m < 15.0
        clear_r, reach_h = self._times(obs)
        return obs.d_r_m < 25.0 and reach_h < clear_r + 1.0

    def _crossing(self, obs: Observation) -> RobotAction:
        if obs.human_passed or obs.d_r_m < -1.0:
            return RobotAction.ACCELERATE
        clear_r, reach_h = self._times(obs)
        if obs.decision < self.probe:
            return RobotAction.DECELERATE if self._danger(obs) else RobotAction.ACCELERATE
        if clear_r + self.margin_s < reach_h or (self.yielded and obs.v_h_mps < 1.0):
            return RobotAction.ACCELERATE
        return RobotAction.DECELERATE if obs.d_r_m < 20.0 else RobotAction.KEEP

    # -- lane switch: is there a gap in the target lane? -----------------------------------------
    def _lane_switch(self, obs: Observation) -> RobotAction:
        """Switch into a gap that is long enough for the closing speed; else probe ahead (its first
        ``probe`` decisions), or fall back behind the human."""
        behind_m = obs.d_h_m - obs.d_r_m - self.scenario.ego.length_m  # > 0: the human is behind the ego
        closing_mps = obs.v_h_mps - obs.v_r_mps
        need_m = 3.0 + max(obs.v_h_mps, 0.0) * self.margin_s * 0.5 + max(closing_mps, 0.0) * self.margin_s
        t_switch = switch_time_left_s(obs.ego_lateral_m)
        need_m += max(closing_mps, 0.0) * t_switch  # the gap when the switch ends
        room = switch_has_room(obs.d_r_m, obs.v_r_mps, t_switch)  # it can finish before its lane ends
        if room and (obs.human_passed or behind_m > need_m):
            return (RobotAction.SWITCH_LEFT if obs.ego_lane_index < self.scenario.target_lane_index
                    else RobotAction.SWITCH_RIGHT)
        if obs.decision < self.probe and behind_m > -self.scenario.ego.length_m:
            return RobotAction.ACCELERATE  # try to get ahead of the human
        return RobotAction.DECELERATE if behind_m < 0.0 or obs.d_r_m < 25.0 else RobotAction.KEEP
