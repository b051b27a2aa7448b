"""The lane switch is a gradual lateral manoeuvre in SUMO's sublane model: seen, and abortable."""

from sumo_ipl import cosim
from sumo_ipl.humans import make_human
from sumo_ipl.planners.base import Decision, Planner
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
