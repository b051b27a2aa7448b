"""Rule-based planners: go, yield, and the paper's heuristic-k baseline (section 5)."""

from __future__ import annotations

from ..world import Observation, RobotAction
from .base import Decision, Planner, register_planner

#: The policy table's "decelerate" bin edge [m/s^2]: below it the human has slowed down.
SLOWED_DOWN_MPS2 = -0.2


class _RulePlanner(Planner):
    def _go(self, obs: Observation) -> RobotAction:
        """Commit: switch into the target lane (lane-switch), else speed up."""
        if self.scenario.lane_switch and obs.ego_lane_index != self.scenario.target_lane_index:
            return (RobotAction.SWITCH_LEFT if obs.ego_lane_index < self.scenario.target_lane_index
                    else RobotAction.SWITCH_RIGHT)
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
    """Wait until the human has passed, then go."""

    name = "yield"

    def plan(self, obs: Observation) -> Decision:
        return Decision(self._go(obs) if obs.human_passed else self._wait(obs))


class HeuristicPlanner(_RulePlanner):
    """Heuristic-k (section 5): explore (accelerate) for the first k decisions, then go if the human
    slowed down, otherwise wait until the human has passed."""

    name = "heuristic"

    def __init__(self, k: int = 2):
        self.k = k

    def reset(self, scenario, rng) -> None:
        super().reset(scenario, rng)
        self.human_slowed = False
        self.v_h_start_mps = None

    def plan(self, obs: Observation) -> Decision:
        # "The human slowed down": its mean acceleration since the start of the episode fell below
        # the decelerate bin edge. A mean over the whole exploration, not one noisy decision period.
        if self.v_h_start_mps is None:
            self.v_h_start_mps, self.t_start_s = obs.v_h_mps, obs.time_s
        elapsed = obs.time_s - self.t_start_s
        if elapsed > 0 and (obs.v_h_mps - self.v_h_start_mps) / elapsed < SLOWED_DOWN_MPS2:
            self.human_slowed = True
        if obs.decision < self.k:
            return Decision(RobotAction.ACCELERATE, {"exploring": 1.0})
        go = self.human_slowed or obs.human_passed
        return Decision(self._go(obs) if go else self._wait(obs), {"exploring": 0.0})


register_planner("go", GoPlanner)
register_planner("yield", YieldPlanner)
register_planner("heuristic", HeuristicPlanner)
