"""The lane switch is a gradual lateral manoeuvre in SUMO's sublane model: seen, and abortable."""

import pytest

from sumo_ipl import cosim
from sumo_ipl.cosim.stepper import LANE_END
from sumo_ipl.humans import make_human
from sumo_ipl.planners.base import Decision, Planner
from sumo_ipl.planners.model import switch_sumo_s, switch_time_left_s
from sumo_ipl.world.scenario import InitialState
from sumo_ipl.world.state import RobotAction


class Scripted(Planner):
    """Plays a fixed list of actions, then keeps."""

    name = "scripted"

    def __init__(self, actions):
        self.script = list(actions)

    def plan(self, obs):
        return Decision(self.script[obs.decision] if obs.decision < len(self.script) else RobotAction.KEEP)


FREE = InitialState(d_H_m=80.0, d_R_m=40.0, v_H_mps=4.0, v_R_mps=4.0)  # the human far behind: no conflict


def test_a_switch_takes_several_decisions_and_is_seen(scenarios):
    sc = scenarios["lane_switch"]
    ep = cosim.run_episode(sc, Scripted([RobotAction.SWITCH_LEFT] * 20), make_human("constant"), initial=FREE)
    assert ep.outcome == "goal"
    tr = ep.trace
    assert tr["decision"].iloc[-1] >= 3  # at least 1.5 s from the first move to the other lane
    lat = tr["ego_lateral_m"].to_numpy()
    assert lat[0] == 0.0 and (lat[1:-1] > 0).all() and (lat[1:-1][1:] >= lat[1:-1][:-1]).all()  # gradual


def test_a_switch_can_be_aborted(scenarios):
    sc = scenarios["lane_switch"]
    ep = cosim.run_episode(sc, Scripted([RobotAction.SWITCH_LEFT] * 2), make_human("constant"), initial=FREE,
                           )
    tr = ep.trace.set_index("time_s")
    assert tr["ego_lateral_m"].max() > 0.3  # it started to move over ...
    later = tr.loc[tr.index > 4.0]
    assert (later["ego_lane"] == tr["ego_lane"].iloc[0]).all()  # ... and stayed in its lane
    assert abs(later["ego_lateral_m"].iloc[-1]) < 0.05  # back at the centre
    assert not tr["at_goal"].any()


@pytest.mark.parametrize("before", [(), (RobotAction.SWITCH_LEFT, RobotAction.KEEP, RobotAction.KEEP),
                                    (RobotAction.SWITCH_LEFT,) * 2 + (RobotAction.KEEP,) * 3])
def test_the_remaining_switch_time_is_sumos(scenarios, before):
    """switch_sumo_s, from the ego's lateral offset and speed, against SUMO's sublane motion: at every
    decision of a switch held to the goal, from the centre and resumed after an aborted one (the car still
    moving back, SUMO's lateral inertia), within one SUMO step. The constant-speed rule (switch_time_left_s) is too hopeful by up to 0.8 s where the
    switch is resumed."""
    sc = scenarios["lane_switch"]
    p = Recording(list(before) + [RobotAction.SWITCH_LEFT] * 20)
    ep = cosim.run_episode(sc, p, make_human("constant"), initial=FREE)
    assert ep.outcome == "goal"
    t_goal = ep.trace["time_s"].iloc[-1]
    resumed = p.seen[len(before):]
    err = [switch_sumo_s(o.ego_lateral_m, o.ego_lateral_speed_mps) - (t_goal - o.time_s) for o in resumed]
    assert max(abs(e) for e in err) <= sc.step_length_s + 1e-9, err
    # the planners' lateral speed is in the trace: its offset's change over one step (formats.md)
    rows = ep.trace.set_index("time_s")["ego_lateral_m"]
    for o in p.seen[1:]:
        if o.time_s < t_goal:
            assert o.ego_lateral_speed_mps == pytest.approx(
                (rows[o.time_s] - rows[round(o.time_s - sc.step_length_s, 9)]) / sc.step_length_s, abs=1e-9)
    if before:  # the car moved back when the switch resumed: the constant-speed rule is far too hopeful
        o = resumed[0]
        assert o.ego_lateral_speed_mps < 0 and switch_time_left_s(o.ego_lateral_m) < t_goal - o.time_s - 0.5


def test_running_out_of_road_is_a_collision_with_the_lane_end(scenarios):
    """The co-simulation stops the ego at the end of its lane; reaching it faster than its vType's
    emergencyDecel could stop it there is a collision with the lane's end (it ran out of road), which ends the
    episode. Braking in time is no collision."""
    sc = scenarios["lane_switch"]
    ep = cosim.run_episode(sc, Scripted([RobotAction.ACCELERATE] * 40), make_human("constant"), initial=FREE)
    assert ep.outcome == "collision" and ep.metrics.collision
    assert ep.trace["collision_with"].iloc[-1] == LANE_END
    assert ep.trace["d_R_m"].iloc[-1] < 1.0  # at its lane's end, not anywhere else
    ep = cosim.run_episode(sc, Scripted([RobotAction.DECELERATE] * 100), make_human("constant"), initial=FREE)
    assert ep.outcome == "timeout" and not ep.metrics.collision


class Recording(Scripted):
    """Scripted, keeping every observation it was given."""

    def __init__(self, actions):
        super().__init__(actions)
        self.seen = []

    def plan(self, obs):
        self.seen.append(obs)
        return super().plan(obs)


def test_a_switch_enters_the_humans_history_as_a_claim_only_in_front_of_it(scenarios):
    """The paper's h^k holds the robot's actions: a switch with the human behind the ego claims the gap in
    front of it and enters its history in the "accelerate" class (RobotAction.history_mps2), as the
    demonstrations' histories have it (schema.with_history); a switch in behind the human stays 0."""
    from sumo_ipl.world.state import SWITCH_CLAIM_MPS2

    sc = scenarios["lane_switch"]
    behind = InitialState(d_H_m=45.0, d_R_m=40.0, v_H_mps=4.0, v_R_mps=4.0)
    ahead = InitialState(d_H_m=25.0, d_R_m=40.0, v_H_mps=4.0, v_R_mps=4.0)
    for start, claimed in ((behind, True), (ahead, False)):
        p = Recording([RobotAction.SWITCH_LEFT] * 20)
        cosim.run_episode(sc, p, make_human("constant"), initial=start)
        a_r = p.seen[1].history[-1][0]
        assert a_r == (SWITCH_CLAIM_MPS2 if claimed else 0.0), (start, p.seen[1].history)
    p = Recording([RobotAction.KEEP] * 20)  # keeping is what it realised, a switch or not aside
    cosim.run_episode(sc, p, make_human("constant"), initial=behind)
    assert abs(p.seen[1].history[-1][0]) < 0.2


def test_a_participant_sees_the_robot_move_not_its_history_entry(scenarios):
    """The models' history records a switch as a claim (2.6 m/s^2); a person perceives what the robot does:
    a switch that has barely begun (0.1 m over, below the participants' 0.3 m) at a kept speed is no claim
    yet, and a courteous person in reach drives on freely instead of making room."""
    import numpy as np

    from sumo_ipl.humans.participants import Participant, ParticipantDriver
    from sumo_ipl.world.state import SWITCH_CLAIM_MPS2, Observation

    sc = scenarios["lane_switch"]
    person = Participant("p", temperament=0.0, reaction_decisions=0, perception_noise=0.0, accel_noise_mps2=0.0,
                         desired_speed_mps=8.0, max_accel_mps2=1.5, max_decel_mps2=3.0)
    driver = ParticipantDriver(person, "conservative", sc, np.random.default_rng(0))
    lane = dict(ego_lane_index=sc.ego.depart_lane, human_lane_index=sc.human.depart_lane, human_passed=False,
                ego_at_goal=False)
    driver.act(Observation(0.0, 46.0, 40.0, 4.0, 4.0, (), decision=0, **lane))
    a = driver.act(Observation(0.5, 44.0, 38.0, 4.0, 4.0, ((SWITCH_CLAIM_MPS2, 0.0),), decision=1,
                               ego_lateral_m=0.1, **lane))
    assert a == driver._free(4.0) > 0  # unclaimed: IDM free driving (a claim would brake at 60 % of 3.0)
