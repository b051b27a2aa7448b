"""Background traffic in real SUMO: the route file's other vehicles are driven by SUMO, the ego's
collisions with them end the episode and are recorded with their id, their TMTC counts for the
near-miss, and a gap-keeping planner stays behind a slower car ahead."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
import sumolib

from sumo_ipl import cosim

from sumo_ipl.cosim import metrics
from sumo_ipl.world import scenario
from sumo_ipl.humans import make_human
from sumo_ipl.planners import make_planner
from sumo_ipl.world.sumo import Sumo
from sumo_ipl.world.state import FOLLOW_MIN_GAP_M, LEADER_DECEL_MPS2, euler_step, follow_accel_cap_mps2

from conftest import NETWORKS, ROOT

SLOW_VTYPE = ('<vType id="slow" vClass="passenger" length="5.00" width="1.80" minGap="2.00" maxSpeed="2.0" '
              'sigma="0" speedDev="0"/>')
#: The issue's case: a flow of slow cars on the ego's route, inserted ahead of it.
SLOW_FLOW = '<flow id="slow" type="slow" route="ego_route" begin="0" end="30" period="4" departPos="78" departSpeed="2"/>'
#: One slow car ahead of the ego (which starts 60-68 m along the same edge in the safe setting).
SLOW_LEADER = '<vehicle id="lead" type="slow" route="ego_route" depart="0" departPos="80" departSpeed="2"/>'


def _intersection_with(tmp_path, *elements: str) -> scenario.Scenario:
    src = (ROOT / "routes" / "intersection.rou.xml").read_text()
    routes = tmp_path / "traffic.rou.xml"
    routes.write_text(src.replace("</routes>", "\n".join((SLOW_VTYPE, *elements, "</routes>"))))
    return scenario.load(NETWORKS / "intersection.net.xml", routes=routes)


def test_a_collision_with_background_traffic_is_recorded_as_sumo_logs_it(tmp_path):
    sc = _intersection_with(tmp_path, SLOW_FLOW)
    log = tmp_path / "collisions.xml"
    sim = Sumo()
    ep = cosim.run_episode(sc, make_planner("go"), make_human("table"), seed=0, sim=sim,
                           sumo_args=("--collision-output", str(log)))
    sim.close()  # SUMO completes its output file
    logged = [c for c in sumolib.xml.parse(str(log), "collision") if "ego" in (c.collider, c.victim)]
    assert logged, "SUMO logged no collision of the ego: the case does not happen"
    first = logged[0]
    other = first.victim if first.collider == "ego" else first.collider
    assert other.startswith("slow")
    assert ep.outcome == "collision" and ep.metrics.collision
    last = ep.trace.iloc[-1]
    assert last.collision and last.collision_with == other
    assert (ep.trace.collision_with.iloc[:-1] == "").all()
    # the contact is also the smallest TMTC, to that car: a near miss counted against every car
    assert last.nearest_id == other and last.nearest_tmtc_s == 0.0
    assert ep.metrics.near_miss and ep.metrics.min_tmtc_s == 0.0


def test_ipl_g_keeps_behind_a_slower_leader_that_go_runs_into(tmp_path):
    sc = _intersection_with(tmp_path, SLOW_LEADER)
    sim = Sumo()
    crash = cosim.run_episode(sc, make_planner("go"), make_human("table"), seed=3, sim=sim)
    assert crash.outcome == "collision" and crash.trace.collision_with.iloc[-1] == "lead"
    for seed in range(4):
        ep = cosim.run_episode(sc, make_planner("ipl-g"), make_human("table"), seed=seed, sim=sim)
        assert ep.outcome != "collision", (seed, ep.outcome)
        assert (ep.trace.collision_with == "").all()
        lead = sim.read("lead")  # the final state: the ego is behind the slow car, on the same road
        ego = ep.trace.iloc[-1]
        assert lead.x_m - 5.0 - ego.ego_x_m >= FOLLOW_MIN_GAP_M - 1e-6, seed
        assert (ep.trace.nearest_id.isin(["", "lead"])).all()
        assert ep.trace.nearest_tmtc_s.min() > metrics.NEAR_MISS_THRESHOLD_S


def test_without_background_traffic_the_new_columns_are_empty(scenarios):
    ep = cosim.run_episode(scenarios["intersection"], make_planner("go"), make_human("table"), seed=1)
    assert (ep.trace.nearest_id == "").all() and np.isinf(ep.trace.nearest_tmtc_s).all()
    if ep.outcome == "collision":  # with the human, then
        assert ep.trace.collision_with.iloc[-1] == "human"


@pytest.mark.parametrize("seed", range(20))
def test_the_gap_cap_never_lets_the_ego_close_in_on_a_leader_at_constant_speed(seed):
    rng = np.random.default_rng(seed)
    dt, v_l = 0.1, float(rng.uniform(0, 8))
    v = float(rng.uniform(0, 8.33))
    gap = float(rng.uniform(FOLLOW_MIN_GAP_M, 40))
    accel, decel, emergency = 2.6, 4.5, 9.0  # the ego's vType
    # start only where braking at the ego's decel can still stop it in time
    gap = max(gap, FOLLOW_MIN_GAP_M + v * dt + v * v / (2 * decel))
    for _ in range(1500):  # 150 s: long enough to settle from any start here
        a = min(accel, float(follow_accel_cap_mps2(gap, v, v_l, dt, decel, emergency)))
        v, dx = euler_step(v, a, dt, 8.33)
        gap += v_l * dt - dx
        assert gap >= FOLLOW_MIN_GAP_M - 1e-9
    # and it follows at the gap the docstring gives
    if v_l > 0.5:
        expect = FOLLOW_MIN_GAP_M + v_l * dt + v_l ** 2 / (2 * decel) - v_l ** 2 / (2 * LEADER_DECEL_MPS2)
        assert gap == pytest.approx(expect, abs=0.05)


def test_nearest_tmtc_by_hand():
    # the ego at the origin heading east at 10 m/s; row 0: a car standing 20 m ahead (front bumper; its
    # rear 15 m ahead: TMTC 1.5 s) and one 40 m ahead (3.5 s); row 1: nobody; row 2: a car driving away
    trace = pd.DataFrame({"ego_x_m": [0.0] * 3, "ego_y_m": [0.0] * 3, "ego_angle_deg": [90.0] * 3,
                          "ego_speed_mps": [10.0] * 3, "ego_length_m": [5.0] * 3, "ego_width_m": [1.8] * 3})
    others = {"step": np.array([0, 0, 2]), "id": np.array(["far", "near", "away"], dtype=object),
              "x_m": np.array([40.0, 20.0, 20.0]), "y_m": np.zeros(3), "angle_deg": np.full(3, 90.0),
              "speed_mps": np.array([0.0, 0.0, 20.0]), "length_m": np.full(3, 5.0), "width_m": np.full(3, 1.8)}
    ids, tmtc = metrics.nearest_tmtc(trace, others)
    assert list(ids) == ["near", "", ""]
    assert tmtc[0] == pytest.approx(1.5) and math.isinf(tmtc[1]) and math.isinf(tmtc[2])
