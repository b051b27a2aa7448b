"""The co-simulation loop in real SUMO: every scenario runs, outcomes are recorded, seeds reproduce."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from sumo_ipl import cosim

from sumo_ipl.cosim import trace_file
from sumo_ipl.humans import make_human
from sumo_ipl.planners import make_planner
from sumo_ipl.world.scenario import InitialState

from conftest import SCENARIOS, KeepPlanner


@pytest.mark.parametrize("name", SCENARIOS)
@pytest.mark.parametrize("setting", ["safe", "unsafe"])
@pytest.mark.parametrize("intention", ["aggressive", "conservative"])
def test_every_scenario_setting_and_intention_runs(scenarios, name, setting, intention):
    sc = scenarios[name]
    ep = cosim.run_episode(sc, make_planner("heuristic"), make_human("sumo"), setting=setting,
                           intention=intention, seed=11)
    tr = ep.trace
    assert ep.outcome in cosim.OUTCOMES
    assert (tr.intention == intention).all()
    # Row 0 is the inserted initial state, exactly as sampled.
    assert tr.d_R_m.iloc[0] == pytest.approx(ep.initial.d_R_m, abs=1e-6)
    assert tr.d_H_m.iloc[0] == pytest.approx(ep.initial.d_H_m, abs=1e-6)
    assert tr.ego_speed_mps.iloc[0] == pytest.approx(ep.initial.v_R_mps, abs=1e-6)
    assert np.all(np.diff(tr.time_s) > 0)
    assert (tr.tmtc_s >= 0).all()
    # The outcome is the trace's last row.
    last = tr.iloc[-1]
    assert {"goal": last.at_goal, "collision": last.collision, "timeout": True}[ep.outcome]
    assert last.action_R == ""


def test_accelerations_follow_the_euler_rule(scenarios):
    """What SUMO did is what world.euler_step predicts: the planner's dynamics match the world."""
    sc = scenarios["intersection"]
    ep = cosim.run_episode(sc, make_planner("go"), make_human("constant"),
                           initial=InitialState(30.0, 2.0, 60.0, 3.0), seed=0)
    tr = ep.trace
    dv = np.diff(tr.ego_speed_mps.to_numpy())
    np.testing.assert_allclose(dv, tr.a_R_mps2.to_numpy()[:-1] * sc.step_length_s, atol=1e-9)
    ds = -np.diff(tr.d_R_m.to_numpy())
    np.testing.assert_allclose(ds, tr.ego_speed_mps.to_numpy()[1:] * sc.step_length_s, atol=1e-6)
    assert tr.ego_speed_mps.max() <= sc.ego.max_speed_mps + 1e-9


def test_sumo_detects_a_collision_in_the_junction(scenarios):
    # Both at 5 m/s, 20 and 21 m from the crossing point: the human's front reaches the ego's side.
    ep = cosim.run_episode(scenarios["intersection"], KeepPlanner(), make_human("constant"),
                           initial=InitialState(20.0, 5.0, 21.0, 5.0), seed=0)
    assert ep.outcome == "collision"
    assert ep.trace.collision.sum() == 1  # recorded once: the episode ends there
    assert ep.metrics.collision and ep.metrics.near_miss


def test_sumo_detects_a_lane_change_into_the_human(scenarios):
    ep = cosim.run_episode(scenarios["lane_switch"], make_planner("go"), make_human("constant"),
                           initial=InitialState(30.0, 5.0, 31.0, 5.0), seed=0)
    assert ep.outcome == "collision"


def test_a_near_miss_without_collision(scenarios):
    # The ego (5 m/s) moves over 10 m ahead of the human's front (7 m/s): a 5 m bumper gap closing at
    # 2 m/s, 0.8 m left when its centre crosses into the lane 2.1 s later (SUMO's sublane model at
    # maxSpeedLat 1 m/s): a near-miss (TMTC under 1 s, seen once the footprints share the lane), no contact.
    ep = cosim.run_episode(scenarios["lane_switch"], make_planner("go"), make_human("constant"),
                           initial=InitialState(30.0, 5.0, 40.0, 7.0), seed=0)
    m = ep.metrics
    assert ep.outcome == "goal" and ep.trace["time_s"].iloc[-1] == pytest.approx(2.1)
    assert not m.collision
    assert m.near_miss
    assert 0.4 <= m.min_tmtc_s <= 1.0


def test_a_stuck_episode_times_out(scenarios):
    # A stopped human short of the junction never passes; the yielding ego waits for ever.
    sc = scenarios["intersection"]
    ep = cosim.run_episode(sc, make_planner("yield"), make_human("constant"),
                           initial=InitialState(30.0, 3.0, 20.0, 0.0), seed=0)
    assert ep.outcome == "timeout"
    assert ep.trace.time_s.iloc[-1] == pytest.approx(sc.time_limit_s)
    assert math.isnan(ep.metrics.t_goal_s)


def test_the_ego_stops_at_the_end_of_a_dropped_lane(scenarios):
    sc = scenarios["lane_switch"]
    ep = cosim.run_episode(sc, make_planner("yield"), make_human("constant"),
                           initial=InitialState(8.0, 6.0, 40.0, 0.0), seed=0)
    assert ep.trace.d_R_m.min() >= -1e-9  # never beyond the lane end


def test_same_seed_same_trace_different_seed_differs(scenarios, tmp_path):
    sc = scenarios["lane_merge"]
    paths = []
    for i, seed in enumerate((5, 5, 6)):
        ep = cosim.run_episode(sc, make_planner("heuristic"), make_human("sumo"), seed=seed)
        paths.append(trace_file.save(ep.trace, tmp_path / f"t{i}.parquet"))
    a, b, c = (p.read_bytes() for p in paths)
    assert a == b
    assert a != c


def test_trace_round_trips_through_csv_and_parquet(scenarios, tmp_path):
    ep = cosim.run_episode(scenarios["intersection"], make_planner("heuristic"), make_human("sumo"), seed=2)
    for ext in ("csv", "parquet"):
        back = trace_file.load(trace_file.save(ep.trace, tmp_path / f"t.{ext}"))
        assert list(back.columns) == [c for c in ep.trace.columns if c != "plan_time_s"]
        pd.testing.assert_series_equal(back.d_R_m, ep.trace.d_R_m)


def test_heuristic_explores_then_waits_for_an_aggressive_human(scenarios):
    sc = scenarios["intersection"]
    ep = cosim.run_episode(sc, make_planner("heuristic-2"), make_human("constant"),
                           initial=InitialState(34.0, 2.0, 22.0, 5.0), seed=0)
    decisions = ep.trace[ep.trace.step % sc.steps_per_decision == 0]
    acts = decisions.action_R.tolist()
    assert acts[:2] == ["accelerate", "accelerate"]  # k = 2 exploring decisions
    assert acts[2] == "decelerate"  # the constant-speed human did not slow down: wait


def test_a_planner_asking_for_a_lane_that_does_not_exist_is_refused(scenarios):
    from sumo_ipl.errors import SimulationError
    from sumo_ipl.planners.base import Decision, Planner
    from sumo_ipl.world.state import RobotAction

    class Right(Planner):
        name = "right"

        def plan(self, obs):
            return Decision(RobotAction.SWITCH_RIGHT)

    for name in ("lane_switch", "intersection"):
        with pytest.raises(SimulationError, match="asked for lane -1"):
            cosim.run_episode(scenarios[name], Right(), make_human("constant"), seed=0)


def test_episode_metrics_use_the_traces_tmtc_column_and_equal_a_fresh_computation(scenarios):
    from sumo_ipl.cosim import metrics

    sc = scenarios["lane_merge"]
    ep = cosim.run_episode(sc, make_planner("heuristic"), make_human("sumo"), seed=3)
    assert ep.metrics == metrics.summarize(ep.trace.drop(columns=["tmtc_s"]), tracks=sc.tracks)


def test_an_episode_goes_on_after_the_human_has_passed_the_conflict_and_left(scenarios):
    """Issue 17: a planner that waits until the human has driven off the network (it passes the crossing
    at 8 m/s and leaves 100 m later), then goes: the episode does not end as human_left but at the goal;
    from the row it left, the human stands where it left, flagged, with no TMTC to the ego."""
    from sumo_ipl.planners.base import Decision, Planner
    from sumo_ipl.world.state import RobotAction

    class WaitLong(Planner):
        name = "wait-long"

        def plan(self, obs):
            return Decision(RobotAction.DECELERATE if obs.time_s < 16.0 else RobotAction.ACCELERATE)

    ep = cosim.run_episode(scenarios["intersection"], WaitLong(), make_human("constant"),
                           initial=InitialState(30.0, 3.0, 20.0, 8.0), seed=1)
    assert ep.outcome == "goal" and not ep.metrics.collision
    tr = ep.trace
    left = tr["human_left"].to_numpy()
    assert left.any() and not left[0] and (np.diff(left.astype(int)) >= 0).all()  # once left, gone for good
    first = int(np.argmax(left))
    assert tr["d_H_m"].iloc[first - 1] < -scenarios["intersection"].human.length_m  # it had passed
    assert (tr.loc[left, "human_speed_mps"] == 0).all() and np.isinf(tr.loc[left, "tmtc_s"]).all()
    assert tr.loc[left, "human_lane"].nunique() == 1 and (tr.loc[left, "human_x_m"].nunique() == 1)
