"""One search call for several (ego, human) pairs: every pair gets what it gets searched alone.

Real shipped scenarios and tables (no SUMO here). Every pair has its own human car (footprint, top
speed), its own colliding point along the ego's path (its own d_R), belief and history; the ego has a
leader ahead half the time; every other crossing or merge pair is modelled by the other kind's tables
(the shipped tables share their bins; the lane switch's alone have switch actions, so its pairs share
one table).
"""

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from sumo_ipl.world import scenario
from sumo_ipl.errors import ModelError
from sumo_ipl.planners.ipl import IntentionPlanner
from sumo_ipl.planners.search import PairModels
from sumo_ipl.world.state import Observation

NETS = Path(__file__).resolve().parent.parent / "networks"
NAMES = ("intersection", "lane_merge", "lane_switch")
OTHER_TABLES = {"intersection": "lane_merge", "lane_merge": "intersection", "lane_switch": None}
ACCELS = (-2.0, -0.5, 0.0, 0.1, 0.5, 2.0)  # [m/s^2]: every class, and the "keep" band's inside


@pytest.fixture(scope="module")
def scenarios():
    return {n: scenario.load(NETS / f"{n}.net.xml") for n in NAMES}


def several(sc, n, rng, table_of=None):
    """``sc`` with ``n`` humans, each its own car; every other one modelled by ``table_of``'s tables."""
    views = []
    for i in range(n):
        h = sc.human
        human = dataclasses.replace(h, length_m=h.length_m + rng.uniform(-1.0, 2.0),
                                    width_m=h.width_m + rng.uniform(-0.3, 0.5),
                                    max_speed_mps=h.max_speed_mps + rng.uniform(-2.0, 3.0))
        views.append(dataclasses.replace(sc, human=human, models_of=table_of if table_of and i % 2 else "",
                                         others=()))
    return dataclasses.replace(views[0], others=tuple(views[1:]))


def random_views(sc, n, rng):
    """One observation per human: one ego (speed, actions, lateral offset, a leader ahead half the
    time), each human's own point (d_R offset), distance, speed and actions."""
    v_r, d_r0, lateral = rng.uniform(0, 8), rng.uniform(0, 45), rng.uniform(0, 1.6)
    leader = (rng.uniform(2, 40), rng.uniform(0, 8)) if rng.random() < 0.5 else (np.inf, 0.0)
    ego_actions = rng.choice(ACCELS, size=2)
    k = int(rng.integers(0, 3))
    views = []
    for _ in range(n):
        history = tuple((float(a_r), float(rng.choice(ACCELS))) for a_r in ego_actions[:k])
        views.append(Observation(0.0, rng.uniform(-5, 60), d_r0 + rng.uniform(-15, 15), rng.uniform(0, 8), v_r,
                                 history, sc.ego.depart_lane, sc.human.depart_lane, False, False, 0,
                                 ego_lateral_m=lateral, leader_gap_m=leader[0], leader_speed_mps=leader[1]))
    return dataclasses.replace(views[0], others=tuple(views[1:]))


def search_of(planner, obs, idx):
    """The search of the pairs ``idx`` alone (or together), as the planner calls it."""
    return planner._search(obs, tuple(idx))


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("planner_name, beta, guided", [("ipl-g", 1.0, True), ("myopic", 0.0, True)])
def test_pairs_searched_together_get_what_each_gets_alone(scenarios, name, planner_name, beta, guided):
    rng = np.random.default_rng(11)
    n = 4
    sc = several(scenarios[name], n, rng, table_of=OTHER_TABLES[name])
    planner = IntentionPlanner(beta=beta, guided=guided, name=planner_name)
    planner.reset(sc, np.random.default_rng(0))
    assert PairModels.of([h.model for h in planner.humans_]).n_tables == (1 if OTHER_TABLES[name] is None else 2)
    gains = []
    for _ in range(25):
        obs = random_views(sc, n, rng)
        for h in planner.humans_:
            b = rng.uniform(0.01, 0.99)
            h.belief.probs = np.array([b, 1 - b])
        together = search_of(planner, obs, range(n))
        for i in range(n):
            alone = search_of(planner, obs, [i])
            for f in ("q_speed", "q_switch", "bonus_value_speed", "r_b_speed", "bonus_value_switch", "r_b_switch"):
                np.testing.assert_allclose(getattr(together, f)[i], getattr(alone, f)[0], rtol=1e-12, atol=1e-12,
                                           err_msg=f"{name} pair {i}: {f}")
            assert together.nodes[i] == alone.nodes[0]
        gains.append(np.any(together.r_b_speed > 0))
    assert np.mean(gains) > 0.25 if beta else not any(gains)  # the bonus is exercised, not only zeros


def test_the_planner_groups_pairs_by_conflict_kind_and_factors_their_values(scenarios):
    """Crossing and merge humans together: one search per kind, Q = min_i R_i + sum_i B_i over them."""
    rng = np.random.default_rng(2)
    cross, merge = several(scenarios["intersection"], 2, rng), several(scenarios["lane_merge"], 2, rng)
    mixed = dataclasses.replace(cross, others=(cross.others[0], merge, merge.others[0]))
    planner = IntentionPlanner(name="ipl-g")
    planner.reset(mixed, np.random.default_rng(0))
    assert [h.batch for h in planner.humans_] == [0, 0, 2, 2]
    for _ in range(10):
        obs = random_views(mixed, 4, rng)
        obs = dataclasses.replace(obs, others=tuple(dataclasses.replace(o, d_r_m=abs(o.d_r_m)) for o in obs.others))
        q, _ = planner.q_values(obs)
        live = planner._constraining(obs)
        alone = [search_of(planner, obs, [i]) for i in live]
        expect = (np.min([r.q_speed[0] - r.bonus_value_speed[0] for r in alone], axis=0)
                  + np.sum([r.bonus_value_speed[0] for r in alone], axis=0))
        np.testing.assert_allclose(list(q.values()), expect, rtol=1e-12, atol=1e-12)


def test_pairs_of_different_kinds_are_not_searched_together(scenarios):
    planner = IntentionPlanner(name="ipl-g")
    planner.reset(dataclasses.replace(scenarios["intersection"], others=(scenarios["lane_merge"],)),
                  np.random.default_rng(0))
    with pytest.raises(ModelError, match="one conflict kind"):
        PairModels.of([h.model for h in planner.humans_])
