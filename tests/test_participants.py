"""The synthetic participants (gap acceptance): their intention shows in how they answer the robot."""

import math

import numpy as np
import pytest

from sumo_ipl import cosim
from sumo_ipl.humans import make_human
from sumo_ipl.humans.participants import ParticipantHuman, arrival_time_s, draw
from sumo_ipl.planners import make_planner

RUNS = 20


def yielded(ep) -> bool:
    """Did the human brake after its first decision (mean acceleration over 0.5..3.5 s below the
    decelerate bin edge)? At the first decision it has not seen the robot move yet."""
    tr = ep.trace
    return tr.loc[(tr["time_s"] >= 0.5) & (tr["time_s"] < 3.5), "a_H_mps2"].mean() < -0.2


@pytest.mark.parametrize("name", ["intersection", "lane_merge"])
def test_a_participant_yields_to_a_probe_and_not_to_a_waiting_robot_by_intention(scenarios, name):
    sc = scenarios[name]
    share = {}
    for planner in ("go", "yield"):  # go accelerates from the start (a probe); yield brakes (waits)
        for intention in ("aggressive", "conservative"):
            eps = [cosim.run_episode(sc, make_planner(planner), make_human("participant"), setting="safe",
                                     intention=intention, seed=s) for s in range(RUNS)]
            share[planner, intention] = np.mean([yielded(e) for e in eps])
    # a claim at the ego's full accel (its vType's 2.6 m/s^2) wins the lag often: many aggressive
    # participants yield to it too (0.55 / 0.6 measured), but far fewer than conservative ones (0.85 / 1.0)
    assert share["go", "conservative"] >= 0.7, share
    assert share["go", "conservative"] - share["go", "aggressive"] >= 0.2, share
    assert share["yield", "conservative"] <= 0.15 and share["yield", "aggressive"] <= 0.15, share


def test_the_same_participant_drives_the_same_way_for_the_same_seed(scenarios):
    sc = scenarios["intersection"]
    person = draw(1, np.random.default_rng(4), sc.human.max_speed_mps)[0]
    a, b = (cosim.run_episode(sc, make_planner("heuristic-2"), ParticipantHuman(person), seed=9).trace
            .drop(columns="plan_time_s") for _ in range(2))
    assert a.equals(b)


def test_the_live_participant_is_a_new_person_every_episode_from_the_humans_stream(scenarios):
    sc = scenarios["intersection"]
    h = ParticipantHuman()
    people = []
    for seed in (1, 2, 1):
        h.reset(sc, "aggressive", cosim.episode_streams(seed)[1][0])
        people.append(h.driver.p)
    assert people[0] == people[2] != people[1]  # the human's stream decides who; the seed repeats it


def test_arrival_time_is_exact_for_constant_speed_and_acceleration():
    assert arrival_time_s(10.0, 5.0, 0.0, 8.0) == pytest.approx(2.0)
    assert arrival_time_s(12.0, 2.0, 1.0, 8.0) == pytest.approx(2.0 * (math.sqrt(7.0) - 1.0))  # 2t + t^2/2 = 12
    assert arrival_time_s(10.0, 2.0, -1.0, 8.0) == math.inf  # stops after 2 m
    assert arrival_time_s(100.0, 7.0, 1.0, 8.0) == pytest.approx(1.0 + (100.0 - 7.5) / 8.0)  # capped at v_max
    assert arrival_time_s(-1.0, 0.0, 0.0, 8.0) == 0.0
