"""The planner's world model: SUMO's update rule, conflict zones from the footprints, table indices, leaf."""

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, strategies as st

from sumo_ipl.world import scenario
from sumo_ipl.intention.bins import Bins
from sumo_ipl.planners.model import (CROSSING, GAP_MARGIN_M, LANE_SWITCH, MERGE, ConflictModel, Reward, euler_steps,
                                     leaf_value, travel_time_s, value_of_arrival)
from sumo_ipl.planners.base import Decision, Planner
from sumo_ipl.planners.search import TableIndex
from sumo_ipl.world.state import euler_step

NETS = Path(__file__).resolve().parent.parent / "networks"


@pytest.fixture(scope="module")
def scenarios():
    return {n: scenario.load(NETS / f"{n}.net.xml") for n in ("intersection", "lane_merge", "lane_switch")}


@given(st.floats(0, 10), st.sampled_from([1.0, 0.0, -2.0]), st.floats(0, 40), st.booleans())
def test_euler_steps_is_world_euler_step_bit_for_bit(v0, a, room0, with_room):
    speeds, dist = euler_steps(np.array([v0]), a, 5, 0.1, 8.33, np.array([room0]) if with_room else None)
    v, x = v0, 0.0
    for k in range(5):
        v, dx = euler_step(v, a, 0.1, 8.33, room0 - x if with_room else float("inf"))
        x = x + dx
        assert speeds[0, k] == v
        assert dist[0, k] == x


def test_conflict_kinds_and_zone_sizes_come_from_the_scenario(scenarios):
    kinds = {n: ConflictModel.from_scenario(sc).kind for n, sc in scenarios.items()}
    assert kinds == {"intersection": CROSSING, "lane_merge": MERGE, "lane_switch": LANE_SWITCH}
    sc = scenarios["intersection"]
    cm = ConflictModel.from_scenario(sc, cross_margin_m=0.0)
    assert cm.ego_front_m == sc.human.width_m / 2
    assert cm.ego_back_m == sc.ego.length_m + sc.human.width_m / 2
    assert cm.gap_ahead_m == sc.ego.length_m + GAP_MARGIN_M
    assert cm.goal_d_r_m == -(sc.ego.length_m + sc.goal_clearance_m)
    assert cm.steps_per_decision == 5 and cm.dt_s == 0.1


def test_crossing_collides_only_when_both_cover_the_point(scenarios):
    cm = ConflictModel.from_scenario(scenarios["intersection"])
    assert cm.collide(0.0, 0.0)
    assert cm.collide(-3.0, 0.5)
    assert not cm.collide(10.0, 0.0)  # the human still far
    assert not cm.collide(-8.0, 0.0)  # the human's rear past the ego's path


def test_merge_and_switch_need_a_longitudinal_overlap(scenarios):
    merge = ConflictModel.from_scenario(scenarios["lane_merge"])
    assert merge.collide(-1.0, -3.0)  # both past the point, 2 m apart
    assert not merge.collide(-12.0, -2.0)  # the human 10 m ahead
    assert not merge.collide(15.0, -1.0)  # the human not there yet
    sw = ConflictModel.from_scenario(scenarios["lane_switch"])
    assert not sw.collide(20.0, 20.0)  # different lanes before a switch
    assert sw.switch_collides(21.0, 20.0, 5.0, 5.0) and sw.switch_collides(16.0, 20.0, 5.0, 5.0)
    assert not sw.switch_collides(30.0, 20.0, 5.0, 5.0) and not sw.switch_collides(10.0, 20.0, 5.0, 5.0)


def test_a_switch_into_a_closing_gap_collides(scenarios):
    """A switch is refused when the closing speed would bring TMTC under SWITCH_TMTC_S, not only by gap."""
    from sumo_ipl.planners.model import SWITCH_TMTC_S

    sc = scenarios["lane_switch"]
    sw = ConflictModel.from_scenario(sc)
    rel = sc.ego.length_m + 3.0  # the human's front 3 m behind the ego's rear
    assert not sw.switch_collides(20.0 + rel, 20.0, 5.0, 5.0)  # no closing speed: a 3 m gap is fine
    assert sw.switch_collides(20.0 + rel, 20.0, 5.0 + 3.0 / SWITCH_TMTC_S + 0.1, 5.0)  # closing: refused
    assert not sw.switch_collides(20.0 + rel, 20.0, 5.0 + 3.0 / SWITCH_TMTC_S - 0.1, 5.0)
    # the human ahead, the ego faster behind it: the same rule
    rel_ahead = -(sc.human.length_m + 3.0)
    assert sw.switch_collides(20.0 + rel_ahead, 20.0, 5.0, 5.0 + 3.0 / SWITCH_TMTC_S + 0.1)


@given(st.lists(st.floats(-10, 60), min_size=4, max_size=4), st.lists(st.floats(-3, 3), min_size=4, max_size=4))
def test_table_index_matches_bins_cell(x, hist):
    bins = Bins()
    ix = TableIndex.from_bins(bins)
    d_h, d_r, v_h, v_r = x[0], x[1], abs(x[2]) / 6, abs(x[3]) / 6
    rp, hp = ix.history_parts(np.array(hist))
    state = int(ix.state_code(d_h, d_r, v_h, v_r))
    assert state == int(bins.state_cell(d_h, d_r, v_h, v_r))
    assert state * ix.n_hist + rp + hp == int(bins.cell(d_h, d_r, v_h, v_r, np.array(hist)))
    assert ix.cell(d_h, d_r, v_h, v_r, np.array(hist)) == int(bins.cell(d_h, d_r, v_h, v_r, np.array(hist)))
    assert ix.shift(np.int64(rp + hp), 3 * int(ix.accel_class(hist[0])) + int(ix.accel_class(hist[1]))) \
        == sum(ix.history_parts(np.array(hist[2:] + hist[:2])))


@given(st.floats(0, 8.33), st.floats(0, 100))
def test_travel_time_matches_a_fine_simulation(v0, s):
    t = float(travel_time_s(np.array(v0), np.array(s), 1.0, 8.33))
    dt, v, x, n = 1e-3, v0, 0.0, 0
    while x < s:
        v = min(v + dt, 8.33)
        x += v * dt
        n += 1
    assert t == pytest.approx(n * dt, abs=0.02)


def test_value_of_arrival_prefers_sooner_and_any_arrival_to_never():
    rw = Reward()
    v = value_of_arrival(np.array([0.0, 5.0, 10.0, np.inf]), rw, 0.95, 0.5)
    assert v[0] == rw.goal
    assert np.all(np.diff(v) < 0)
    assert v[-1] == pytest.approx(-rw.time_cost_per_s * 0.5 / 0.05)


def test_leaf_goes_on_a_free_road_waits_when_blocked_and_flags_a_certain_collision(scenarios):
    cm, rw = ConflictModel.from_scenario(scenarios["intersection"]), Reward()
    free = leaf_value(cm, -20.0, 20.0, 5.0, 5.0, rw, 0.95)  # the human has passed
    t_goal = float(travel_time_s(np.array(5.0), np.array(20.0 - cm.goal_d_r_m), cm.ego_accel_mps2, cm.ego_max_speed_mps))
    assert free == pytest.approx(value_of_arrival(t_goal, rw, 0.95, 0.5))
    blocked = leaf_value(cm, 10.0, 20.0, 5.0, 5.0, rw, 0.95)  # both arrive together; the ego can stop
    assert -rw.collision < blocked < free
    doomed = leaf_value(cm, 2.0, 2.0, 5.0, 7.0, rw, 0.95)  # both at the point, too fast to stop
    assert doomed == -rw.collision


def test_merge_leaf_lets_the_ego_merge_ahead_with_room_and_follow_behind(scenarios):
    """Issue 17: the merge leaf used the crossing's rule (no overlap in time in the zone), so a merge ahead
    of a slower human was scored a collision whenever the ego could no longer stop before the zone: even
    told the truth, the planner never claimed a merge (the dense merge's gate). A merge zone is a shared
    lane: ahead with a car length, the margin and a 1 s headway, or behind all along, is no collision."""
    from sumo_ipl.planners.model import MERGE_HEADWAY_S

    cm, rw = ConflictModel.from_scenario(scenarios["lane_merge"]), Reward()
    fast = 7.9  # cannot stop before the zone: 7.9^2 / (2 * 4.5) = 6.9 m > 17.8 - 12.1 m
    assert fast * fast / (2 * cm.ego_decel_mps2) > 17.8 - cm.ego_front_m
    ahead = leaf_value(cm, 22.0, 17.8, 4.1, fast, rw, 0.95)  # the ego a little ahead and much faster
    assert ahead > 0  # it goes (before: -collision)
    side = leaf_value(cm, 17.8, 17.8, fast, fast, rw, 0.95)  # side by side at the same speed: no room
    assert side == -rw.collision
    passed = leaf_value(cm, -60.0, 12.3, 8.0, 0.0, rw, 0.95)  # the human far ahead, the ego at the zone
    assert passed > 0
    # the headway: a gap of a car length and the margin is not enough for a human behind at speed
    just = cm.gap_ahead_m + 0.5 * MERGE_HEADWAY_S * 6.0
    assert leaf_value(cm, -2.0 + just, -2.0, 6.0, 6.0, rw, 0.95) == -rw.collision


def test_lane_switch_leaf(scenarios):
    from sumo_ipl.planners.model import SWITCH_TIME_S, value_of_arrival

    cm, rw = ConflictModel.from_scenario(scenarios["lane_switch"]), Reward()
    now = value_of_arrival(SWITCH_TIME_S, rw, 0.95, cm.period_s)  # the switch itself takes SWITCH_TIME_S
    assert leaf_value(cm, 40.0, 20.0, 5.0, 5.0, rw, 0.95) == now  # gap 20 m: switch now
    side_by_side = leaf_value(cm, 20.0, 20.0, 5.0, 5.0, rw, 0.95)
    assert -rw.collision < side_by_side < now
    # broadcasting over robot x human states gives the element-wise answers
    grid = leaf_value(cm, np.array([[40.0, 20.0]]), np.array([[20.0], [30.0]]), 5.0, 5.0, rw, 0.95)
    assert grid.shape == (2, 2) and grid[0, 0] == now
    # 3 m before its lane's end at 8.33 m/s, the human 37 m behind: no room to switch (17.5 m) nor to stop
    # (7.7 m at its decel): it runs out of road, as the co-simulation counts it; 8 m before, it can still stop
    assert leaf_value(cm, 40.0, 3.0, 4.0, 8.33, rw, 0.95) == -rw.collision
    assert leaf_value(cm, 20.0, 8.0, 8.0, 8.33, rw, 0.95) > -rw.collision


def test_lane_switch_leaf_over_a_batch_of_pairs_is_each_node_alone(scenarios):
    """The leaf gathers the leaves that cannot switch at once, pair by pair, and puts their values back: over
    (pair, robot, human) arrays of two pairs with different cars, every value is the one of that node alone."""
    import dataclasses

    from sumo_ipl.planners.model import SWITCH_TIME_S

    one, rw = ConflictModel.from_scenario(scenarios["lane_switch"]), Reward()
    other = dataclasses.replace(one, ego_accel_mps2=1.5, ego_decel_mps2=3.0, gap_ahead_m=one.gap_ahead_m + 2.0)
    cms = [one, other]
    rng = np.random.default_rng(3)
    d_r, v_r = rng.uniform(0.0, 45.0, (2, 9, 1)), rng.uniform(0.0, 8.3, (2, 9, 1))
    d_h, v_h = rng.uniform(-15.0, 60.0, (2, 1, 8)), rng.uniform(0.0, 8.3, (2, 1, 8))
    batch = leaf_value(ConflictModel.stack(cms, 3), d_h, d_r, v_h, v_r, rw, 0.95)
    alone = np.array([[[leaf_value(cms[p], d_h[p, 0, j], d_r[p, i, 0], v_h[p, 0, j], v_r[p, i, 0], rw, 0.95)
                        for j in range(8)] for i in range(9)] for p in range(2)])
    assert np.array_equal(batch, alone)
    now = value_of_arrival(SWITCH_TIME_S, rw, 0.95, one.period_s)
    assert (batch == now).any() and (batch != now).any() and (batch[0] != batch[1]).any()  # both kinds of leaf


class _Hold(Planner):
    """A planner that holds one speed action (the prediction test's robot)."""

    name = "hold"

    def __init__(self, action):
        self.action = action

    def plan(self, obs):
        return Decision(self.action, {})


@pytest.mark.sumo
@pytest.mark.parametrize("net", ["intersection", "lane_merge"])
def test_one_decision_predicted_by_the_search_is_what_sumo_does(scenarios, net):
    """Issue 17: the search's model is the simulated car. One decision period in SUMO, the robot holding
    each speed action and the human doing what the model predicts for each class (the table's class
    acceleration at its distance and speed bins): both cars' distances to the point and speeds after every
    SUMO step match the search's prediction (:func:`predict_motion`) to 1e-6 m and m/s."""
    from sumo_ipl import cosim
    from sumo_ipl.humans.base import HumanDriver
    from sumo_ipl.planners.search import PairModels, SearchConfig, SearchModel, predict_motion
    from sumo_ipl.intention.synthetic import synthetic_policy
    from sumo_ipl.world.scenario import InitialState
    from sumo_ipl.world.state import SPEED_ACTIONS

    sc = scenarios[net]
    bins = Bins()
    # a table whose classes mean different things at different distances and speeds (what a learned one holds)
    by_speed = np.array([[-0.6, 0.0, 0.7], [-1.3, 0.05, 1.4], [-0.9, -0.1, 0.8]])
    class_accel = by_speed[None] * np.array([1.5, 1.0, 0.5])[:, None, None]  # (distance, speed, class)
    class_accel = np.stack([class_accel, 0.5 * class_accel])  # (role, ...): leads, follows a car ahead
    policy = synthetic_policy(bins)
    model = PairModels.of([SearchModel(ConflictModel.from_scenario(sc), TableIndex.from_bins(bins),
                                       np.ascontiguousarray(policy.probs.transpose(1, 0, 2)), np.ones((bins.n_states, 3)),
                                       policy.past_probs, class_accel, Reward(), SearchConfig(), 0.0)])
    start = InitialState(d_R_m=30.0, v_R_mps=4.0, d_H_m=35.0, v_H_mps=3.0)
    spd = sc.steps_per_decision
    pred_vr, pred_dr, pred_vh, pred_dh = predict_motion(model, start.d_H_m, start.d_R_m, start.v_H_mps,
                                                        start.v_R_mps, spd)
    # the bins are the human's at the decision, as in the search: far [20, inf) and middle [1, 5) here
    assert (int(bins.distance_bin(start.d_H_m)), int(bins.speed_bin(start.v_H_mps))) == (2, 1)

    class Predicted(HumanDriver):
        name = "predicted"

        def __init__(self, c):
            self.c = c

        def act(self, obs):
            return float(class_accel[0, int(bins.distance_bin(obs.d_h_m)), int(bins.speed_bin(obs.v_h_mps)), self.c])

    for i, action in enumerate(SPEED_ACTIONS):
        for c in range(3):
            ep = cosim.run_episode(sc, _Hold(action), Predicted(c), initial=start, seed=1,
                                   intention="aggressive")
            rows = ep.trace.iloc[1:spd + 1]  # after each SUMO step of the first decision
            assert len(rows) == spd and not rows["collision"].any()
            np.testing.assert_allclose(rows["ego_speed_mps"], pred_vr[0, i], atol=1e-6)
            np.testing.assert_allclose(rows["d_R_m"], pred_dr[0, i], atol=1e-6)
            np.testing.assert_allclose(rows["human_speed_mps"], pred_vh[0, c], atol=1e-6)
            np.testing.assert_allclose(rows["d_H_m"], pred_dh[0, c], atol=1e-6)
    # the robot's actions are its vType's: +accel, 0, -decel over the period
    assert pred_vr[0, :, 0] - start.v_R_mps == pytest.approx(
        np.array([sc.ego.accel_mps2, 0.0, -sc.ego.decel_mps2]) * sc.step_length_s)
    # a human that follows a car ahead moves by its role's accelerations (read at the decision, kept in the search)
    follows = predict_motion(model.in_roles([1]), start.d_H_m, start.d_R_m, start.v_H_mps, start.v_R_mps, spd)[2]
    assert follows[0, :, 0] - start.v_H_mps == pytest.approx(class_accel[1, 2, 1] * sc.step_length_s)
    assert model.in_roles([0]) is model
