"""Several humans, one belief each (issue 12): the factored planner on constructed states (no SUMO here).

The scenario's pair views (``Scenario.others``) are copies of the intersection's own pair, so every
human of these tests meets the ego at a colliding point of the same shape.
"""

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from sumo_ipl.world import scenario
from sumo_ipl.errors import InputError, SimulationError
from sumo_ipl.planners.ipl import IntentionPlanner
from sumo_ipl.intention.synthetic import synthetic_policy, synthetic_safe
from sumo_ipl.world.state import Observation, RobotAction

NETS = Path(__file__).resolve().parent.parent / "networks"
POLICY = synthetic_policy()


@pytest.fixture(scope="module")
def one():
    return scenario.load(NETS / "intersection.net.xml")


def with_humans(sc, n):
    return dataclasses.replace(sc, others=tuple(sc for _ in range(n - 1)))


def view(sc, d_h, d_r, v_h, v_r, history=(), decision=0, others=()):
    return Observation(0.5 * decision, d_h, d_r, v_h, v_r, tuple(history), sc.ego.depart_lane,
                       sc.human.depart_lane, sc.human_passed(d_h, d_r), False, decision, others=tuple(others))


def make(sc, name="ipl-g", beta=1.0):
    p = (IntentionPlanner(policy=POLICY, beta=0.0, name=name) if name == "myopic" else
         IntentionPlanner(policy=POLICY, safe=synthetic_safe(), beta=beta, guided=name == "ipl-g", name=name))
    p.reset(sc, np.random.default_rng(0))
    return p


@pytest.mark.parametrize("name", ["myopic", "ipl", "ipl-g"])
def test_one_human_is_the_n_equals_one_case(one, name):
    """The same human twice: min R is R, so myopic's Q is unchanged and the bonus counts twice. (Each
    human's search also keeps the ego out of the other's crossing while that one is in it, at its speed;
    so the twin stands, before its zone or past it, where it never comes.)"""
    rng = np.random.default_rng(3)
    single, double = make(one, name), make(with_humans(one, 2), name)
    cm = single.humans_[0].model.cm
    for _ in range(30):
        d_h = rng.choice([rng.uniform(cm.human_front_m, 40), rng.uniform(-20, -cm.human_back_m)])
        state = (d_h, rng.uniform(1, 40), 0.0 if d_h > 0 else rng.uniform(0, 8), rng.uniform(0, 8))
        o1 = view(one, *state)
        o2 = view(one, *state, others=[view(one, *state)])
        q1, x1 = single.q_values(o1)
        q2, x2 = double.q_values(o2)
        for a in q1:
            b1 = x1["bonus_value"][a]
            assert q2[a] == pytest.approx(q1[a] + b1, abs=1e-9)  # R + 2B = (R + B) + B
            assert x2["bonus_value"][a] == pytest.approx(2 * b1, abs=1e-12)


def test_a_second_human_in_the_way_stops_a_go_the_first_allows(one):
    """Alone with a far human the ego goes; a second human about to reach the point, too near to stop before
    it, holds it back: at 7 m/s 8 m before the point the ego can stop now, not after a decision of keeping or
    accelerating, so it brakes."""
    sc2 = with_humans(one, 2)
    free = view(one, 60.0, 8.0, 4.0, 7.0)  # the first human far away: going is safe
    assert make(one, "myopic").plan(free).action is RobotAction.ACCELERATE
    blocked = view(one, 60.0, 8.0, 4.0, 7.0, others=[view(one, 4.0, 8.0, 6.0, 7.0)])  # it arrives first
    assert make(sc2, "myopic").plan(blocked).action is RobotAction.DECELERATE


def test_each_belief_moves_towards_its_own_human(one):
    """After a probe one human brakes (a conservative's answer), the other speeds up (an aggressive's):
    the first belief rises, the second falls, each from its own human's actions."""
    p = make(with_humans(one, 2), "myopic")
    states = [((20.0, 28.0, 5.0, 3.0, ()), (22.0, 28.0, 5.0, 3.0, ())),
              ((17.5, 26.0, 4.5, 3.5, ((1.0, -1.0),)), (19.0, 26.0, 5.5, 3.5, ((1.0, 1.0),))),
              ((15.5, 24.0, 3.5, 4.0, ((1.0, -1.0), (1.0, -2.0))), (16.0, 24.0, 6.0, 4.0, ((1.0, 1.0), (1.0, 1.0))))]
    for k, (a, b) in enumerate(states):
        d = p.plan(view(one, *a[:4], a[4], k, others=[view(one, *b[:4], b[4], k)]))
    assert d.info["belief_conservative"] > 0.5 > d.info["belief_conservative_human2"]
    assert 0 <= d.info["p_G_human2"] <= 1


def test_the_oracle_is_told_every_intention_and_mismatches_are_refused(one):
    p = IntentionPlanner(policy=POLICY, beta=0.0, oracle=True, name="oracle-myopic")
    p.reset(with_humans(one, 2), np.random.default_rng(0))
    p.reveal("conservative", "aggressive")
    d = p.plan(view(one, 20.0, 28.0, 5.0, 3.0, others=[view(one, 30.0, 28.0, 5.0, 3.0)]))
    assert (d.info["belief_conservative"], d.info["belief_conservative_human2"]) == (1.0, 0.0)
    with pytest.raises(InputError, match="2 humans"):
        p.reveal("conservative")
    with pytest.raises(SimulationError, match="holds 1 humans"):
        p.plan(view(one, 20.0, 28.0, 5.0, 3.0))


def test_a_passed_conflict_no_longer_constrains(one):
    """Once the ego is past a human's colliding point, that human is left out of the decision."""
    sc2 = with_humans(one, 2)
    alone = view(one, 30.0, 20.0, 5.0, 5.0)
    behind = view(one, 30.0, 20.0, 5.0, 5.0, others=[view(one, 2.0, -12.0, 6.0, 5.0)])
    assert make(sc2, "ipl").q_values(behind)[0] == make(one, "ipl").q_values(alone)[0]


def test_a_shared_belief_is_moved_by_every_human(one):
    """The ablation: one belief for all humans, so one human's answer moves what the planner thinks of
    the other; with one belief each it does not."""
    sc2 = with_humans(one, 2)
    own = make(sc2, "ipl-g")
    shared = IntentionPlanner(policy=POLICY, safe=synthetic_safe(), beta=1.0, guided=True, shared_belief=True)
    shared.reset(sc2, np.random.default_rng(0))
    states = [((20.0, 28.0, 5.0, 3.0, ()), (22.0, 28.0, 5.0, 3.0, ())),
              ((17.5, 26.0, 4.5, 3.5, ((1.0, -1.0),)), (19.0, 26.0, 5.5, 3.5, ((1.0, 1.0),))),
              ((15.5, 24.0, 3.5, 4.0, ((1.0, -1.0), (1.0, -2.0))), (16.0, 24.0, 6.0, 4.0, ((1.0, 1.0), (1.0, 1.0))))]
    for p in (own, shared):
        for k, (a, b) in enumerate(states):
            d = p.plan(view(one, *a[:4], a[4], k, others=[view(one, *b[:4], b[4], k)]))
        p.last = d.info
    assert own.last["belief_conservative"] != own.last["belief_conservative_human2"]
    assert shared.last["belief_conservative"] == shared.last["belief_conservative_human2"]
    with pytest.raises(InputError, match="no belief to share"):
        IntentionPlanner(policy=POLICY, beta=0.0, oracle=True, shared_belief=True)


def test_a_wait_that_stands_in_the_way_of_another_human_is_no_safe_wait(one):
    """Waiting for the first human 3.2 m past the second's lane would leave the ego standing in the
    second's crossing: no safe wait when that human comes before the ego can leave."""
    from sumo_ipl.planners.model import ConflictModel, Reward, leaf_value
    cm = ConflictModel.from_scenario(one)
    blocked = cm.blocking([cm], [3.2])
    assert blocked.block_lo_m[0] < 4.0 < blocked.block_hi_m[0]
    # the ego 12 m from the first point at 8.3 m/s, braking at its decel (4.5 m/s^2), stops 4.3 m before it
    # (in the second's zone); the first human (aggressive, fast) passes first, so the ego must wait
    args = (np.array(8.0), np.array(12.0), np.array(6.0), np.array(8.3), Reward(), 0.95)
    alone = float(leaf_value(cm, *args))
    assert alone > -100  # a safe wait
    assert float(leaf_value(blocked, *args, (np.array(1.0),))) == -Reward().collision  # the second comes first
    assert float(leaf_value(blocked, *args, (np.array(np.inf),))) == alone  # it never comes: a safe wait


def test_another_humans_zone_window_has_no_it_would_stop_exemption(one):
    """When another human is in its crossing, at its speed: a policy-driven human does not stop for the
    ego, so one 30 m away at 5 m/s comes in about 6 s (it could stop; it will not)."""
    p = make(with_humans(one, 2), "myopic")
    cm = p.humans_[0].model.cm
    enter, leave = p._zone_window_s(view(one, 30.0, 20.0, 5.0, 5.0), cm)
    assert enter == pytest.approx((30.0 - cm.human_front_m) / 5.0) and leave == pytest.approx((30.0 + cm.human_back_m) / 5.0)
    assert p._zone_window_s(view(one, 4.0, 20.0, 0.0, 5.0), cm) == (np.inf, np.inf)  # standing before its zone
    assert p._zone_window_s(view(one, 0.5, 20.0, 0.0, 5.0), cm) == (0.0, np.inf)  # standing in it
    assert p._zone_window_s(view(one, -cm.human_back_m - 0.1, 20.0, 6.0, 5.0), cm) == (np.inf, np.inf)  # out


def test_another_human_who_never_comes_changes_nothing_in_the_search(one):
    """Searched with the other human's window never open, a pair's search is the search alone."""
    from sumo_ipl.planners.search import search
    p, alone = make(with_humans(one, 2), "ipl-g"), make(one, "ipl-g")
    rng = np.random.default_rng(5)
    for _ in range(20):
        args = ([rng.uniform(-5, 40)], [rng.uniform(1, 40)], [rng.uniform(0, 8)], [rng.uniform(0, 8)], [(0, 0)])
        belief = np.array([p.humans_[0].belief.probs])
        a = search(alone._batch((0,)), belief, *args)
        b = search(p._batch((0,)), belief, *args, block_windows_s=[[(np.inf, np.inf)]])
        np.testing.assert_array_equal(a.q_speed, b.q_speed)
        np.testing.assert_array_equal(a.bonus_value_speed, b.bonus_value_speed)


def test_every_level_of_the_search_keeps_out_of_another_humans_crossing(one):
    """Two humans whose crossings lie 10 m apart on the ego's path. The first human's own search, with
    the second never coming, values accelerating; when the second will be in its crossing just as the
    ego gets there (inside the tree's horizon, before the leaf), accelerating is a collision in the first
    human's search too, while braking (stopping before that crossing) is not."""
    from sumo_ipl.planners.search import PairModels, search
    p = make(with_humans(one, 2), "myopic")
    h = p.humans_[0]
    cm = h.model.cm.blocking([h.model.cm], [10.0])  # the second's point 10 m before the first's
    model = PairModels.of([dataclasses.replace(h.model, cm=cm)])
    lo, hi = float(cm.block_lo_m[0]), float(cm.block_hi_m[0])
    # braking now from 18 m at 6 m/s stops before it; after half a second of accelerating it no longer can
    assert 0 < lo < hi < 18.0 - 6.0 * 6.0 / (2 * 4.5) and 18.0 - 3.3 - 7.3 * 7.3 / (2 * 4.5) < hi
    args = ([40.0], [18.0], [6.0], [6.0], [(0, 0)])
    belief = np.array([h.belief.probs])
    free = search(model, belief, *args, block_windows_s=[[(np.inf, np.inf)]])
    assert free.q_speed[0, 0] > -100  # accelerate: the first human is 34 m off its zone
    # going, the ego's front is in the second's crossing within about 1 s, while the second is there
    busy = search(model, belief, *args, block_windows_s=[[(0.5, 3.0)]])
    assert busy.q_speed[0, 0] < -100 < busy.q_speed[0, 2]


@pytest.fixture(scope="module")
def merge():
    return scenario.load(NETS / "lane_merge.net.xml")


def test_every_level_of_the_search_keeps_out_of_another_humans_band_at_a_merge(merge):
    """Two humans of a merge, the ego in the merge zone: this pair's human stands far off (it never comes),
    the other is 8 m behind the ego at 7 m/s. Alone, this pair's search finds every action safe; with the
    other human (at its speed) braking lets it close into its collision band, while accelerating, or keeping
    and then accelerating, pulls away to the goal. (The squeeze of a dense merge: the search for the human ahead used to
    plan a brake to fall in behind it, which drove the ego into the human behind.)"""
    from sumo_ipl.planners.search import search
    p = make(with_humans(merge, 2), "myopic")
    cm = p.humans_[0].model.cm
    d_r, v_r = 11.0, 6.0
    assert d_r < cm.ego_front_m and cm.gap_ahead_m < 8.0 < 2 * cm.gap_ahead_m
    args = ([60.0], [d_r], [0.0], [v_r], [(0, 0)])
    belief = np.array([p.humans_[0].belief.probs])
    band = (cm.ego_front_m, cm.human_front_m, cm.gap_ahead_m, cm.gap_behind_m)
    free = search(p._batch((0,)), belief, *args)
    far = search(p._batch((0,)), belief, *args, merge_others=[[(1e4, 0.0, *band)]])  # one who never comes
    np.testing.assert_array_equal(free.q_speed, far.q_speed)
    assert (free.q_speed[0] > -100).all()
    busy = search(p._batch((0,)), belief, *args, merge_others=[[(d_r + 8.0, 7.0, *band)]])
    assert min(busy.q_speed[0, 0], busy.q_speed[0, 1]) > -100 > busy.q_speed[0, 2]  # accelerate, keep, decelerate
    # the planner gives each pair the others as it sees them: the other human's distance in this pair's terms
    obs = view(merge, 60.0, d_r, 0.0, v_r, others=[view(merge, d_r + 8.0, d_r, 7.0, v_r)])
    assert p.merge_others(obs, (0,)) == [[(d_r + 8.0, 7.0, *band)]]
    assert p.merge_others(obs, (1,)) == [[(60.0, 0.0, *band)]]
