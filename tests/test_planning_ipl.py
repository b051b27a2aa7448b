"""IPL-G / IPL / myopic on constructed states with synthetic tables (no SUMO here)."""

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from sumo_ipl.world import scenario
from sumo_ipl.errors import InputError, ModelError
from sumo_ipl.intention.tables import SafeTable, model_paths, save_policy
from sumo_ipl.planners import PLANNERS, make_planner
from sumo_ipl.planners.ipl import IntentionPlanner
from sumo_ipl.planners.model import euler_steps, value_of_arrival
from sumo_ipl.intention.synthetic import synthetic_class_accel, synthetic_policy, synthetic_safe
from sumo_ipl.world.population import ReactionTimes
from sumo_ipl.world.state import Observation, RobotAction

NETS = Path(__file__).resolve().parent.parent / "networks"
EXPLORE = {RobotAction.ACCELERATE, RobotAction.SWITCH_LEFT, RobotAction.SWITCH_RIGHT}
POLICY = synthetic_policy()


@pytest.fixture(scope="module")
def scenarios():
    return {n: scenario.load(NETS / f"{n}.net.xml") for n in ("intersection", "lane_merge", "lane_switch")}


def planner(sc, name, **kw):
    p = IntentionPlanner(policy=POLICY, safe=synthetic_safe(lane_switch=sc.lane_switch), beta=kw.pop("beta", 1.0),
                         guided=name == "ipl-g", name=name, **kw)
    if name == "myopic":
        p = IntentionPlanner(policy=POLICY, beta=0.0, name=name, **kw)
    p.reset(sc, np.random.default_rng(0))
    return p


def obs(sc, d_h, d_r, v_h, v_r, history=(), decision=0):
    return Observation(0.5 * decision, d_h, d_r, v_h, v_r, tuple(history), sc.ego.depart_lane,
                       sc.human.depart_lane, sc.human_passed(d_h, d_r), False, decision)


def test_registered_and_constructible_without_arguments():
    for name in ("ipl-g", "ipl", "myopic"):
        assert name in PLANNERS
        assert make_planner(name).name == name
    assert make_planner("myopic").beta == 0.0 and not make_planner("ipl").guided


# Safe states (robot slow or far): IPL accelerates to see how the human reacts; myopic holds back. (Since the
# human holds its last class below the human levels, a yielding human's answer goes on in the model and myopic
# itself claims in most safe intersection states: 3 of 150 on a grid, 18 of 150 with the keep class. A nearer
# human is one where only the bonus makes the claim worth it.)
@pytest.mark.parametrize("net, state", [("intersection", (12.0, 24.0, 5.0, 3.0)),
                                        ("lane_switch", (52.0, 48.0, 5.0, 2.0))])
def test_in_a_safe_state_ipl_explores_where_myopic_waits(scenarios, net, state):
    sc = scenarios[net]
    o = obs(sc, *state)
    assert planner(sc, "ipl").plan(o).action in EXPLORE
    assert planner(sc, "ipl-g").plan(o).action in EXPLORE  # the synthetic expert explores when slow
    assert planner(sc, "myopic").plan(o).action not in EXPLORE


def _probe_only_policy():
    """Synthetic humans whose intentions differ only after a probe (the conservative brakes when the
    robot accelerated over the last decision), never because of where the cars are."""
    from sumo_ipl.intention.bins import Bins
    from sumo_ipl.intention.tables import PolicyTable, class_probs
    from sumo_ipl.world.state import INTENTIONS

    bins = Bins()
    g = np.indices(bins.cell_shape).reshape(len(bins.cell_shape), -1)
    mean = np.zeros((2, bins.n_cells))
    mean[INTENTIONS.index("conservative")] = np.where(g[-2] == 2, -1.5, 0.0)
    std = np.full_like(mean, 0.25)
    pm, ps = np.zeros(bins.n_speed), np.full(bins.n_speed, 0.25)
    return PolicyTable(bins, INTENTIONS, mean, std, class_probs(mean, std, bins), pm, ps, class_probs(pm, ps, bins),
                       class_accel_mps2=synthetic_class_accel(bins))


def test_p_g_is_credited_to_the_probe_that_creates_the_information(scenarios):
    """Eq. 5: the bonus of taking a_R is the information a_R gains, weighted by p_G(x, a_R). Where the
    expert never accelerated (p_G(accelerate) ~ 0.01) but always kept or braked (p_G ~ 0.91), IPL probes
    for the information and IPL-G does not: a safe action earns no bonus for information it does not
    create (crediting the node's own r_B to every action would pay keep and decelerate instead)."""
    sc = scenarios["intersection"]
    policy = _probe_only_policy()
    n = np.full((policy.bins.n_states, 3), 50.0)
    n[:, 0] = 0.0  # accelerate never demonstrated
    safe = SafeTable(policy.bins, ("accelerate", "keep", "decelerate"), n)
    o = obs(sc, 12.0, 24.0, 5.0, 3.0)  # a near human: the claim is worth it only for its information (above)
    plans = {}
    for name, guided in (("ipl", False), ("ipl-g", True)):
        p = IntentionPlanner(policy=policy, safe=safe, beta=1.0, guided=guided, name=name)
        p.reset(sc, np.random.default_rng(0))
        p.observe(o)
        plans[name] = (p, *p.q_values(o))
    ipl, q_ipl, ex_ipl = plans["ipl"]
    ipl_g, q_g, ex_g = plans["ipl-g"]
    # only the probe reveals anything at the root: r_B(b, x, a_R) is zero for keep and decelerate
    assert ex_ipl["r_b"][RobotAction.ACCELERATE] > 0.5
    assert ex_ipl["r_b"][RobotAction.KEEP] < 1e-3 and ex_ipl["r_b"][RobotAction.DECELERATE] < 1e-3
    # IPL-G's exploration value of the probe is IPL's scaled down by p_G of the probe
    assert ex_g["bonus_value"][RobotAction.ACCELERATE] < 0.05 * ex_ipl["bonus_value"][RobotAction.ACCELERATE]
    assert ipl.plan(o).action is RobotAction.ACCELERATE
    assert ipl_g.plan(o).action is not RobotAction.ACCELERATE


def _random_states(sc, rng, n):
    for _ in range(n):
        hist = [tuple(rng.choice([-2.0, 0.0, 1.0], 2)) for _ in range(rng.integers(0, 3))]
        yield obs(sc, rng.uniform(-8, 40), rng.uniform(0.5, 40), rng.uniform(0, 8), rng.uniform(0, 8),
                  hist, len(hist)), rng.dirichlet([1, 1])


@pytest.mark.parametrize("net", ["intersection", "lane_merge", "lane_switch"])
def test_beta_zero_is_exactly_myopic_and_unit_p_g_is_exactly_ipl(scenarios, net):
    sc = scenarios[net]
    ones = synthetic_safe(lane_switch=sc.lane_switch)
    ones = SafeTable(ones.bins, ones.actions, ones.counts, alpha=1e9, beta=1e-9)  # p_G == 1.0 in float64
    assert np.all(ones.p_safe == 1.0)
    myopic, ipl = planner(sc, "myopic"), planner(sc, "ipl")
    g0 = IntentionPlanner(policy=POLICY, safe=synthetic_safe(lane_switch=sc.lane_switch), beta=0.0, guided=True)
    g1 = IntentionPlanner(policy=POLICY, safe=ones, beta=1.0, guided=True)
    for p in (g0, g1):
        p.reset(sc, np.random.default_rng(0))
    differ = 0
    for o, b in _random_states(sc, np.random.default_rng(1), 80):
        for p in (myopic, ipl, g0, g1):
            p.belief_.probs = b.copy()
        q_m, q_0 = myopic.q_values(o)[0], g0.q_values(o)[0]
        q_i, q_1 = ipl.q_values(o)[0], g1.q_values(o)[0]
        assert q_0 == q_m and q_1 == q_i
        differ += max(q_i, key=q_i.get) != max(q_m, key=q_m.get)
    if not sc.lane_switch:  # (random lane-switch states are mostly "switch now" for every setting)
        assert differ > 0  # the bonus does change choices, so the equalities above are not vacuous


@pytest.mark.parametrize("net", ["intersection", "lane_switch"])
def test_the_bonus_levels_bound_the_objective_not_the_search(scenarios, net):
    """``SearchConfig.bonus_levels``: bonus on every level above the horizon is the default (None), on no level
    is myopic's Q, and on the first L levels of a deeper tree is a different objective from the full bonus
    (the bonus is a reward of every level: the objective grows with the depth)."""
    from sumo_ipl.planners.search import SearchConfig

    sc = scenarios[net]
    deep = (1, 1, 1, 1, 1)

    def make(name, **cfg):
        return planner(sc, name, config=SearchConfig(level_decisions=deep, **cfg))

    full, same, none, myopic = make("ipl-g"), make("ipl-g", bonus_levels=4), make("ipl-g", bonus_levels=0), \
        make("myopic")
    shallow = make("ipl-g", bonus_levels=3)
    changed = 0
    for o, b in _random_states(sc, np.random.default_rng(2), 20):
        for p in (full, same, none, myopic, shallow):
            p.belief_.probs = b.copy()
        q_full, q_shallow = full.q_values(o)[0], shallow.q_values(o)[0]
        assert same.q_values(o)[0] == q_full and none.q_values(o)[0] == myopic.q_values(o)[0]
        changed += q_shallow != q_full
    assert changed > 0
    for bad in (-1, 1.5, True):
        with pytest.raises(InputError, match="bonus_levels"):
            make("ipl-g", bonus_levels=bad)


@pytest.mark.parametrize("net", ["intersection", "lane_merge", "lane_switch"])
def test_below_the_human_levels_the_human_holds_its_last_class(scenarios, net, monkeypatch):
    """``SearchConfig.human_levels``: below its levels the tree is the full tree in which each human state's
    last class (the one it took at the last level that branched) has probability 1 (its motion that class's
    demonstrated acceleration, the bonus still what its action in each cell would reveal), exactly; and no
    level branching on the human is the full tree itself."""
    from sumo_ipl.planners import search
    from sumo_ipl.planners.search import SearchConfig

    sc, levels = scenarios[net], (1, 1, 1, 1)
    cut = planner(sc, "ipl-g", config=SearchConfig(level_decisions=levels, human_levels=2))
    full = planner(sc, "ipl-g", config=SearchConfig(level_decisions=levels, human_levels=None))
    states = list(_random_states(sc, np.random.default_rng(4), 12))
    q_cut = []
    for o, b in states:
        cut.belief_.probs = b.copy()
        q_cut.append(cut.q_values(o)[0])
    cells = search._cells

    def keep_only(model, values, s_r, rp, s_h, hp, dr, dh, vh, bonus=False, *_):
        mix, r_b = cells(model, values, s_r, rp, s_h, hp, dr, dh, vh, bonus)  # (the full tree: the human branches)
        if s_r.shape[1] >= 9 and s_h.shape[1] == s_r.shape[1]:  # levels 2 and 3 of the full tree (not the switch's)
            # a human state's index among its parent's three is the class it took last (children are parent * 3 + c)
            last = np.eye(3)[np.arange(s_h.shape[1]) % 3]  # (n_h, 3)
            mix = np.broadcast_to(last[None, None], mix.shape)
        return mix, r_b

    monkeypatch.setattr(search, "_cells", keep_only)
    changed = 0
    for (o, b), q in zip(states, q_cut):
        full.belief_.probs = b.copy()
        q_keep = full.q_values(o)[0]
        assert q_keep == q
        monkeypatch.setattr(search, "_cells", cells)
        full.belief_.probs = b.copy()
        changed += full.q_values(o)[0] != q
        monkeypatch.setattr(search, "_cells", keep_only)
    assert changed > 0  # the human's branching below level 2 does change Q: the equality above is not vacuous
    with pytest.raises(InputError, match="human_levels"):
        planner(sc, "ipl-g", config=SearchConfig(human_levels=-1))


def test_decision_info_for_the_trace(scenarios):
    sc = scenarios["intersection"]
    p = planner(sc, "ipl-g")
    d = p.plan(obs(sc, 20.0, 28.0, 5.0, 3.0))
    for key in ("belief_conservative", "bonus", "p_G", "q_value", "exploration_value", "search_nodes"):
        assert isinstance(d.info[key], float)
    assert d.info["belief_conservative"] == 0.5
    assert 0 < d.info["p_G"] <= 1 and d.info["bonus"] >= 0
    assert d.info["exploration_value"] > 0  # it explores for the bonus of the decisions after this one


def test_belief_update_uses_the_cell_the_human_acted_in(scenarios):
    sc = scenarios["intersection"]
    p = planner(sc, "ipl")
    p.plan(obs(sc, 25.0, 30.0, 5.0, 3.0, ((1.0, 0.0),), decision=1))  # the robot pushed
    d = p.plan(obs(sc, 22.5, 28.0, 4.0, 3.5, ((1.0, 0.0), (1.0, -2.0)), decision=2))  # the human braked
    # P(decelerate | pushed): conservative ~1, the synthetic aggressive 0.21 -> 0.5 / (0.5 + 0.105)
    assert d.info["belief_conservative"] == pytest.approx(0.826, abs=0.01)
    p2 = planner(sc, "ipl")
    p2.plan(obs(sc, 25.0, 30.0, 5.0, 3.0, ((1.0, 0.0),), decision=1))
    d2 = p2.plan(obs(sc, 22.5, 28.0, 5.0, 3.5, ((1.0, 0.0), (1.0, 0.0)), decision=2))  # it did not
    assert d2.info["belief_conservative"] < 0.1


def test_same_inputs_same_decisions(scenarios):
    sc = scenarios["lane_switch"]
    runs = []
    for _ in range(2):
        p = planner(sc, "ipl-g")
        runs.append([p.plan(o) for o, _ in _random_states(sc, np.random.default_rng(5), 20)])
    assert runs[0] == runs[1]


def test_lane_switch_switches_towards_the_human_lane_only(scenarios):
    sc = scenarios["lane_switch"]
    p = planner(sc, "myopic")  # (IPL with beta = 1 may first probe a 25 m gap: the bonus outweighs 2 s)
    assert set(p.actions()) >= {RobotAction.SWITCH_LEFT, RobotAction.SWITCH_RIGHT}
    d = p.plan(obs(sc, 45.0, 20.0, 5.0, 5.0))  # the human 25 m behind: switch now
    assert d.action.lane_delta == sc.target_lane_index - sc.ego.depart_lane
    q, _ = p.q_values(obs(sc, 45.0, 20.0, 5.0, 5.0))
    wrong = RobotAction.SWITCH_RIGHT if d.action is RobotAction.SWITCH_LEFT else RobotAction.SWITCH_LEFT
    assert q[wrong] == -np.inf
    assert p.plan(obs(sc, 20.5, 20.0, 5.0, 5.0)).action.lane_delta == 0  # side by side: no switch


def test_no_plan_drives_into_a_certain_collision(scenarios):
    sc = scenarios["intersection"]
    for name in ("ipl-g", "ipl", "myopic"):
        # the human in the zone from 0.3 s to 1.9 s; the ego, 6 m before the point at 4 m/s, would enter it
        # at 1.0 s if it accelerated, and can still stop before it
        assert planner(sc, name).plan(obs(sc, 3.0, 6.0, 5.0, 4.0)).action is RobotAction.DECELERATE


def test_a_doomed_decision_clears_a_crossing_it_cannot_stop_before_unless_the_human_is_in_it(scenarios):
    """Where every action collides in the model and the ego can no longer stop before the zone, the
    discounted collision cost prefers the action that collides later, braking. The planner instead keeps
    both cars in the zone for the shorter time: it clears the crossing ahead of a human about to enter
    (the study's traffic intersection, run 98, where braking was hit and going got through), and it
    brakes for a human already in the zone."""
    sc = scenarios["intersection"]
    p = PLANNERS["ipl"]()  # the shipped tables
    p.reset(sc, np.random.default_rng(0))
    cm = p.humans_[0].model.cm
    # human to enter (run 98's ego with the human 2.2 m nearer: where the shipped model dooms every action
    # since a class's acceleration depends on the human's distance too) / in it
    ahead, inside = obs(sc, 7.5, 3.67, 7.44, 8.33), obs(sc, 0.0, 3.5, 4.0, 5.0)
    for o in (ahead, inside):
        q, _ = p.q_values(o)
        assert max(q.values()) < -0.5 * p.reward.collision  # doomed in the model
        assert max(q, key=q.get) is RobotAction.DECELERATE  # the discounted cost alone brakes
        assert o.v_r_mps ** 2 / (2 * cm.ego_decel_mps2) > o.d_r_m - cm.ego_front_m  # too late to stop
    assert p.plan(ahead).action is RobotAction.ACCELERATE
    assert p.plan(inside).action is RobotAction.DECELERATE
    # at run 98's own state the model itself now clears (braking is -903, going -737): no rule is needed
    assert p.plan(obs(sc, 9.74, 3.67, 7.44, 8.33)).action is RobotAction.ACCELERATE
    # a state with a safe action is the search's alone
    free = obs(sc, 30.0, 20.0, 3.0, 5.0)
    q_free, _ = p.q_values(free)
    assert p.plan(free).action is max(q_free, key=q_free.get)


def test_missing_or_corrupt_models_name_the_fix(scenarios, tmp_path):
    sc = scenarios["intersection"]
    with pytest.raises(ModelError, match="sumo-ipl train"):
        IntentionPlanner(models_dir=tmp_path).reset(sc, np.random.default_rng(0))
    policy_path, safe_path = model_paths(tmp_path, sc.name)
    save_policy(POLICY, policy_path)
    IntentionPlanner(models_dir=tmp_path, guided=False).reset(sc, np.random.default_rng(0))  # IPL: no p_G needed
    with pytest.raises(ModelError, match="sumo-ipl train"):
        IntentionPlanner(models_dir=tmp_path).reset(sc, np.random.default_rng(0))  # IPL-G needs the safe table
    policy_path.write_bytes(policy_path.read_bytes()[:-10])
    with pytest.raises(ModelError, match="retrain"):
        IntentionPlanner(models_dir=tmp_path, guided=False).reset(sc, np.random.default_rng(0))


def test_bad_settings_are_refused():
    with pytest.raises(InputError, match="beta"):
        IntentionPlanner(beta=-1.0)


# -- heuristic-k as the paper describes it -----------------------------------------------------------
def _heuristic(sc, k=2):
    p = make_planner(f"heuristic-{k}")
    p.reset(sc, np.random.default_rng(0))
    return p


def test_heuristic_k_explores_k_decisions_then_decides_once(scenarios):
    sc = scenarios["intersection"]
    h = _heuristic(sc)
    # the human keeps its speed while the robot explores: the heuristic decides to wait ...
    assert h.plan(obs(sc, 40.0, 30.0, 5.0, 2.0, decision=0)).action is RobotAction.ACCELERATE
    assert h.plan(obs(sc, 37.5, 28.7, 5.0, 2.5, decision=1)).action is RobotAction.ACCELERATE
    assert h.plan(obs(sc, 35.0, 27.2, 5.0, 3.0, decision=2)).action is RobotAction.DECELERATE
    # ... and keeps waiting when the human slows down later: the decision is not re-made
    for i, v_h in enumerate((3.0, 1.0, 0.5)):
        assert h.plan(obs(sc, 33.0 - i, 26.0, v_h, 2.0, decision=3 + i)).action is RobotAction.DECELERATE
    # once the human has passed, it goes
    assert h.plan(obs(sc, -8.0, 25.0, 5.0, 1.0, decision=7)).action is RobotAction.ACCELERATE


def test_heuristic_k_goes_after_a_yield_but_brakes_for_a_human_who_comes_anyway(scenarios):
    sc = scenarios["intersection"]
    h = _heuristic(sc, k=1)
    h.plan(obs(sc, 30.0, 30.0, 5.0, 2.0, decision=0))
    assert h.plan(obs(sc, 28.0, 28.8, 3.0, 2.5, decision=1)).action is RobotAction.ACCELERATE  # slowed: go
    # the human speeds into the crossing: accelerating would meet it, and the ego can still stop
    assert h.plan(obs(sc, 20.0, 12.0, 8.0, 4.0, decision=2)).action is RobotAction.DECELERATE


def test_heuristic_k_never_switches_into_a_gap_that_is_not_there(scenarios):
    sc = scenarios["lane_switch"]
    h = _heuristic(sc, k=1)
    h.plan(obs(sc, 46.0, 40.0, 5.0, 4.0, decision=0))
    # the human slowed (go decided), but it is 1 m behind the ego's rear and closing: hold
    a = h.plan(obs(sc, 44.0, 38.0, 4.0, 4.5, decision=1)).action
    assert a not in (RobotAction.SWITCH_LEFT, RobotAction.SWITCH_RIGHT)
    # a gap of 10 m at no closing speed: switch
    assert h.plan(obs(sc, 50.0, 35.0, 4.0, 4.5, decision=2)).action is RobotAction.SWITCH_LEFT


# -- the oracle control and the states past the point -------------------------------------------------
def test_oracle_myopic_holds_the_true_intention_and_never_updates(scenarios):
    sc = scenarios["intersection"]
    with pytest.raises(InputError, match="nothing to explore"):
        IntentionPlanner(policy=POLICY, beta=1.0, oracle=True)
    for intention in ("aggressive", "conservative"):
        p = IntentionPlanner(policy=POLICY, beta=0.0, oracle=True, name="oracle-myopic")
        p.reset(sc, np.random.default_rng(0))
        p.reveal(intention)
        # the human brakes after a probe: a conservative's answer, which would move any belief
        for i, o in enumerate([obs(sc, 20.0, 28.0, 5.0, 3.0, decision=0),
                               obs(sc, 17.5, 26.0, 5.0, 3.5, ((1.0, 0.0),), decision=1),
                               obs(sc, 15.5, 24.0, 3.0, 4.0, ((1.0, 0.0), (1.0, -2.0)), decision=2)]):
            d = p.plan(o)
            assert d.info["belief_conservative"] == (1.0 if intention == "conservative" else 0.0)
    assert make_planner("oracle-myopic").oracle and make_planner("myopic").oracle is False


def test_prior_myopic_keeps_the_prior_while_myopic_learns_from_the_same_answers(scenarios):
    """The control of what updating the belief is worth: the same look-ahead as myopic, the belief
    never moved (so it cannot explore either)."""
    sc = scenarios["intersection"]
    with pytest.raises(InputError, match="nothing to explore for"):
        IntentionPlanner(policy=POLICY, beta=1.0, learns=False)
    seen = [obs(sc, 20.0, 28.0, 5.0, 3.0, decision=0),
            obs(sc, 17.5, 26.0, 5.0, 3.5, ((1.0, 0.0),), decision=1),
            obs(sc, 15.5, 24.0, 3.0, 4.0, ((1.0, 0.0), (1.0, -2.0)), decision=2)]
    beliefs = {}
    for name in ("prior-myopic", "myopic"):
        p = make_planner(name, policy=POLICY)
        p.reset(sc, np.random.default_rng(0))
        beliefs[name] = [p.plan(o).info["belief_conservative"] for o in seen]
    assert beliefs["prior-myopic"] == [0.5, 0.5, 0.5]
    assert beliefs["myopic"][-1] != 0.5  # the same answers move a learning belief


def test_a_period_the_human_drove_past_the_point_does_not_move_the_belief(scenarios):
    """Past the point the intention no longer shows: the past table is shared by both intentions."""
    sc = scenarios["intersection"]
    p = planner(sc, "myopic")
    p.plan(obs(sc, -1.0, 10.0, 5.0, 3.0, decision=0))  # the human's front is past the point
    b = p.belief_.probs.copy()
    p.plan(obs(sc, -3.5, 8.5, 5.0, 3.0, ((0.0, -2.0),), decision=1))  # a hard brake there, yet ...
    assert np.array_equal(p.belief_.probs, b)  # ... no update
    mean, std = POLICY.gaussian(0, -1.0, 10.0, 5.0, 3.0, ())
    assert (mean, std) == (POLICY.past_mean_mps2[2], POLICY.past_std_mps2[2])  # the past table, by speed


def test_the_search_models_the_human_past_the_point_with_the_past_table(scenarios):
    """A human past the point who (in the past table) keeps its speed: no branch of the search gives
    the bonus anything to learn there, so IPL's exploration value is zero."""
    sc = scenarios["lane_merge"]
    p = planner(sc, "ipl")
    o = obs(sc, -2.0, 20.0, 5.0, 3.0, ((1.0, 0.0),), decision=1)
    p.observe(o)
    _, ex = p.q_values(o)
    assert all(v == 0.0 for v in ex["bonus_value"].values())


def test_only_the_oracles_see_the_intention(scenarios):
    """Issue 17: cosim reveals the true intentions to every planner after reset; only oracle-rule and
    oracle-myopic may act on them. Every other registered planner decides the same sequence of states
    identically whatever it is told; oracle-rule claims against a conservative human and waits for an
    aggressive one (here by holding its speed, with which it passes behind it)."""
    sc = scenarios["intersection"]
    states = [obs(sc, 30.0 - 2 * t, 28.0 - 1.5 * t, 5.0, 2.0 + 0.3 * t, history=((1.0, -0.5),) if t else (), decision=t)
              for t in range(6)]

    def decisions(name, intention):
        p = make_planner(name)
        p.reset(sc, np.random.default_rng(0))
        p.reveal(intention)
        return [p.plan(o).action for o in states]

    for name in sorted(set(PLANNERS) - {"oracle-rule", "oracle-myopic"}):
        assert decisions(name, "aggressive") == decisions(name, "conservative"), name
    rule = {i: decisions("oracle-rule", i) for i in ("aggressive", "conservative")}
    assert rule["aggressive"][0] is RobotAction.KEEP and rule["conservative"][0] is RobotAction.ACCELERATE


def test_oracle_rule_goes_first_only_ahead_of_an_aggressive_human_it_clears_in_the_worst_case(scenarios):
    """oracle-rule waited for any aggressive human, however far back, so the world's stake counted going first
    ahead of one as impossible (oracle-myopic, which does it, realised about 200 % of the stake in the safe
    intersection). Now it goes where it is through the crossing before the human's front is in the zone even
    if the human accelerates at its vType's accel from now on. At 22 m the human, at constant speed, would
    still come after the ego has cleared the zone; accelerating, it would not: the rule waits."""
    from sumo_ipl.planners.model import travel_time_s

    sc = scenarios["intersection"]
    p = make_planner("oracle-rule")
    p.reset(sc, np.random.default_rng(0))
    p.reveal("aggressive")
    cm = p.cms[0]
    assert p.plan(obs(sc, 30.0, 14.0, 5.0, 3.0)).action is RobotAction.ACCELERATE  # too far back to be first
    near = obs(sc, 22.0, 14.0, 5.0, 3.0)
    assert not p._goes_first(near, cm, sc)  # first, if it speeds up
    clear_s = travel_time_s(np.array(3.0), np.array(14.0 + cm.ego_back_m), sc.ego.accel_mps2, cm.ego_max_speed_mps)
    assert (22.0 - cm.human_front_m) / 5.0 > clear_s  # at constant speed it would come after the ego
    assert p.plan(near).action is RobotAction.DECELERATE  # (and too near to pass behind it: it waits)


def test_the_rules_look_ahead_moves_the_ego_behind_its_leader_as_the_co_simulation_does(scenarios):
    """The rules' look-ahead (going first, passing behind, heuristic-k's emergency check) moved the ego as if the
    road ahead were free, where the co-simulation caps a gap-keeping planner's acceleration behind the car ahead
    of it. Now the look-ahead caps it too: behind a slow leader the ego is not through the crossing first.
    Without a leader its speeds are SUMO's Euler update step by step, to the last bit."""
    from sumo_ipl.world.state import euler_step, follow_accel_cap_mps2

    sc = scenarios["intersection"]
    p = make_planner("oracle-rule")
    p.reset(sc, np.random.default_rng(0))
    p.reveal("aggressive")
    cm, ego = p.cms[0], sc.ego
    free = obs(sc, 30.0, 14.0, 5.0, 3.0)
    v, stepped = 3.0, []
    for _ in range(50):
        v, _ = euler_step(v, ego.accel_mps2, cm.dt_s, cm.ego_max_speed_mps)
        stepped.append(v)
    assert list(p._ego_speeds(free, cm, RobotAction.ACCELERATE, 50)) == stepped
    assert p._goes_first(free, cm, sc)  # far enough ahead of the human to be through first ...
    led = dataclasses.replace(free, leader_gap_m=4.0, leader_speed_mps=1.0)
    assert not p._goes_first(led, cm, sc)  # ... but not behind a car crawling 4 m ahead
    v, gap = 3.0, 4.0  # the speeds the stepper gives a gap-keeping planner behind that leader
    for v_la in p._ego_speeds(led, cm, RobotAction.ACCELERATE, 20):
        cap = float(follow_accel_cap_mps2(gap, v, 1.0, cm.dt_s, ego.decel_mps2, ego.emergency_decel_mps2))
        v_next, dx = euler_step(v, min(ego.accel_mps2, cap), cm.dt_s, cm.ego_max_speed_mps)
        assert v_la == pytest.approx(v_next)
        v, gap = v_next, gap + (1.0 - v_next) * cm.dt_s


def test_oracle_rule_waits_for_an_aggressive_human_by_passing_behind_it(scenarios):
    """oracle-rule braked for an aggressive human it could not go ahead of, however early that human would be
    gone: the wait cost it time the intention does not ask for (oracle-myopic, which does not brake for it,
    was 5 s faster with an aggressive head in the safe platoon). Now it holds the fastest of accelerate and
    keep with which the ego is not in the zone until a decision period after the human, at its speed, has
    left it, and brakes only where neither does."""
    from sumo_ipl.planners.model import travel_time_s

    sc = scenarios["intersection"]
    p = make_planner("oracle-rule")
    p.reset(sc, np.random.default_rng(0))
    p.reveal("aggressive")
    cm = p.cms[0]
    d_h, v_h = 12.0, 6.0
    free_s = (d_h + cm.human_back_m) / v_h + sc.decision_period_s  # the human gone, and a period more

    def enters_s(d_r, v_r, a):  # when the ego's front is in the zone, holding acceleration a
        return travel_time_s(np.array(v_r), np.array(d_r - cm.ego_front_m), a, cm.ego_max_speed_mps) if a else \
            (d_r - cm.ego_front_m) / v_r
    accel = sc.ego.accel_mps2
    assert enters_s(30.0, 2.0, accel) > free_s  # far back: accelerating, it comes after the human has gone
    assert p.plan(obs(sc, d_h, 30.0, v_h, 2.0)).action is RobotAction.ACCELERATE
    assert enters_s(22.0, 2.0, accel) < free_s < enters_s(22.0, 2.0, 0.0)  # nearer: only holding its speed does
    assert p.plan(obs(sc, d_h, 22.0, v_h, 2.0)).action is RobotAction.KEEP
    assert enters_s(12.0, 5.0, 0.0) < free_s  # near and fast: neither does
    assert p.plan(obs(sc, d_h, 12.0, v_h, 5.0)).action is RobotAction.DECELERATE
    # near and slow: keeping passes behind, where the emergency check of an accelerating ego would meet the human
    # (the go's check looks at the action the ego holds: it had braked here, and then waited for the human)
    near = obs(sc, d_h, 12.0, v_h, 2.0)
    assert enters_s(12.0, 2.0, 0.0) > free_s and meets_only_accelerating(sc, near)
    assert p.plan(near).action is RobotAction.KEEP and not p.waiting
    assert p.plan(obs(sc, d_h, 30.0, 0.0, 2.0)).action is RobotAction.DECELERATE  # standing: it may start
    p.reveal("conservative")  # (too near to stop for a claim: the safe go, which goes)
    assert p.plan(obs(sc, d_h, 22.0, v_h, 2.0)).action is RobotAction.ACCELERATE  # no waiting behind it


def test_oracle_rule_waits_for_an_aggressive_human_at_a_merge_by_merging_behind_it(scenarios):
    """At a merge the wait passes behind the human too: the fastest of accelerate and keep with which the ego's
    front reaches the merge zone with the human, at its speed, ahead of it by the collision band and 1 s of the
    ego's speed; behind it the ego follows it through SUMO. It had braked for it however far ahead it was."""
    from sumo_ipl.planners.model import merge_room_m, travel_time_s

    sc = scenarios["lane_merge"]
    d_h, v_h = 15.0, 6.0

    def plan(d_r, v_r):
        p = make_planner("oracle-rule")  # a new one each time: a braking rule goes on waiting for the human
        p.reset(sc, np.random.default_rng(0))
        p.reveal("aggressive")
        return p.plan(obs(sc, d_h, d_r, v_h, v_r)).action, p.cms[0], p

    def room_at_zone(d_r, v_r, a, cm):  # (d_R - d_H) - the room asked, when the ego's front reaches the zone
        dist = d_r - cm.ego_front_m
        t = float(travel_time_s(np.array(v_r), np.array(dist), a, cm.ego_max_speed_mps)) if a else dist / v_r
        v_at = min(v_r + a * t, cm.ego_max_speed_mps)
        return (cm.ego_front_m - (d_h - v_h * t)) - merge_room_m(cm.gap_behind_m, v_at)

    accel = sc.ego.accel_mps2
    action, cm, _ = plan(40.0, 2.0)
    assert room_at_zone(40.0, 2.0, accel, cm) > 0 and action is RobotAction.ACCELERATE
    action, cm, _ = plan(25.0, 2.0)
    assert room_at_zone(25.0, 2.0, accel, cm) < 0 < room_at_zone(25.0, 2.0, 0.0, cm)
    assert action is RobotAction.KEEP
    action, cm, _ = plan(20.0, 5.0)
    assert room_at_zone(20.0, 5.0, 0.0, cm) < 0 and action is RobotAction.DECELERATE
    # slower, keeping merges behind where an accelerating ego would meet the human: the go's check looks at keep
    slow = obs(sc, d_h, 20.0, v_h, 2.0)
    assert room_at_zone(20.0, 2.0, accel, cm) < 0 < room_at_zone(20.0, 2.0, 0.0, cm)
    assert meets_only_accelerating(sc, slow)
    action, _, p = plan(20.0, 2.0)
    assert action is RobotAction.KEEP and not p.waiting


def meets_only_accelerating(sc, view) -> bool:
    """Does heuristic-k's emergency check meet the human for an accelerating ego, and not for one keeping its speed?"""
    p = make_planner("oracle-rule")
    p.reset(sc, np.random.default_rng(0))
    return p._meets(view, p.cms[0]) and not p._meets(view, p.cms[0], RobotAction.KEEP)


def test_oracle_rules_clearing_while_it_waits_keeps_the_pass_behind_cap(scenarios, monkeypatch):
    """Waiting for a human it braked for, once the ego can no longer stop before the zone the wait clears it
    (accelerates). Passing behind an aggressive human only by keeping its speed, the clearing keeps it too:
    accelerating would not pass behind that human."""
    sc = scenarios["intersection"]
    p = make_planner("oracle-rule")
    p.reset(sc, np.random.default_rng(0))
    p.reveal("aggressive")
    near = obs(sc, 6.0, 5.0, 6.0, 7.0)  # the ego 5 m from the point at 7 m/s
    assert not p._can_stop(near) and not p._goes_first(near, p.cms[0], sc)
    p.waiting = {0}  # it has braked for the human
    # the premise, set: keeping passes behind the human, accelerating does not
    monkeypatch.setattr(p, "_passes_behind", lambda o, cm, action: action is RobotAction.KEEP)
    assert p.plan(near).action is RobotAction.KEEP
    monkeypatch.setattr(p, "_passes_behind", lambda o, cm, action: True)
    assert p.plan(near).action is RobotAction.ACCELERATE  # (where accelerating passes behind too, it clears so)


@pytest.mark.sumo  # scenario.load reads the cars' vTypes through SUMO
def test_oracle_rule_in_a_stream_looks_at_the_humans_that_are_free():
    """Issue 17: in a platoon a yielding conservative human holds back every human behind it (they follow
    it through SUMO), so the rule claims against a conservative first human whatever those behind mean to
    do, and waits for an aggressive first one that could be first. A conservative human too near and fast to
    stop for the claim goes: then the rule does heuristic-k's safe go, which brakes for a conflict that is not
    free."""
    sc = scenario.load(None, scenario_file=NETS.parent / "routes" / "intersection_platoon.scenario.toml")
    n = len(sc.pairs)

    def first(intentions, d_h, v_h):
        p = make_planner("oracle-rule")
        p.reset(sc, np.random.default_rng(0))
        p.reveal(*intentions)
        views = [obs(v, d_h + 12.0 * i, 10.0, v_h, 5.0) for i, v in enumerate(sc.pairs)]
        return p.plan(dataclasses.replace(views[0], others=tuple(views[1:]))).action

    held = ("conservative",) + ("aggressive",) * (n - 1)
    assert first(held, 20.0, 5.0) is RobotAction.ACCELERATE  # every aggressive one is behind it
    # an aggressive head that could be first: at 14 m (at 20 m the ego, 10 m from the point at 5 m/s, is through
    # the crossing before the head, and the rule goes)
    assert first(("aggressive",) + ("conservative",) * (n - 1), 14.0, 5.0) is RobotAction.DECELERATE
    assert first(held, 8.0, 8.0) is RobotAction.DECELERATE  # it cannot stop: the ego must not go first


@pytest.mark.sumo  # scenario.load reads the cars' vTypes through SUMO
def test_oracle_rule_counts_a_standing_human_as_able_to_start():
    """A human standing before its zone may start until it has seen a claim (a participant facing a robot
    that stands sees a lag it accepts; a table human draws its class), so the rule claims against it only
    where it could still stop after starting in the worst case. It had taken any standing human before the
    zone for a waiting one: in the study's safe platoon (run 64, against the table) it claimed from standing
    6.3 m before the point against a head standing 0.2 m before its zone, which started, and they collided."""
    sc = scenario.load(None, scenario_file=NETS.parent / "routes" / "intersection_platoon.scenario.toml")
    pair = sc.pairs[0]
    p = make_planner("oracle-rule")
    p.reset(sc, np.random.default_rng(0))
    assert not p._can_yield(obs(pair, pair.human_zone_entry_m + 0.2, 6.3, 0.0, 0.0), pair)
    assert not p._can_yield(obs(pair, pair.human_zone_entry_m + 3.0, 6.3, 0.0, 0.0), pair)  # room, not enough
    assert p._can_yield(obs(pair, pair.human_zone_entry_m + 12.0, 6.3, 0.0, 0.0), pair)


def test_oracle_rules_worst_case_is_the_participants(scenarios):
    """oracle-rule's assumptions of a conservative human (planners may not import humans: the floors) are the
    population's bounds: the slowest answer to a claim, the top free acceleration, the gentlest hardest
    braking and the stop margin."""
    from sumo_ipl.humans import participants as P
    from sumo_ipl.planners.simple import OracleRulePlanner as R

    sc = scenarios["intersection"]
    people = P.draw_for(2000, np.random.default_rng(0), sc)
    assert max(p.reaction_decisions for p in people) + 1 == R.claim_reaction_decisions(sc) == 2
    calibrated = dataclasses.replace(sc, reaction=ReactionTimes(0.9, 1.2, 2.0))  # a [participants] section
    people = P.draw_for(2000, np.random.default_rng(0), calibrated)
    assert max(p.reaction_decisions for p in people) + 1 == R.claim_reaction_decisions(calibrated) == 4
    assert max(p.max_accel_mps2 for p in people) <= R.HUMAN_ACCEL_MPS2 < max(p.max_accel_mps2 for p in people) + 0.01
    assert min(p.max_decel_mps2 for p in people) >= R.YIELD_DECEL_MPS2 > min(p.max_decel_mps2 for p in people) - 0.01
    assert P.STOP_BEFORE_M == R.STOP_BEFORE_M


@pytest.mark.parametrize("d_h, claims", [(55.0, True), (25.0, False)])
def test_the_lane_switch_is_a_probe_weighted_by_its_own_p_g(scenarios, d_h, claims):
    """The paper's lane-switch probe is the switch itself: its r_B (eq. 5) is what the human's answer at the
    next decision reveals, in the cells it leads to -- the ego's speed kept, the switch in the history as a
    claim while the human is behind the ego (else as what keeping realised, here "keep") -- computed here
    cell by cell; IPL-G weights it by p_G of the switch; a switch over before the next decision reveals nothing."""
    from sumo_ipl.planners.belief import reward_bonus
    from sumo_ipl.planners.search import predict_motion
    from sumo_ipl.world.state import SWITCH_CLAIM_MPS2

    sc = scenarios["lane_switch"]
    p = planner(sc, "ipl", beta=1.0)
    o = obs(sc, d_h, 40.0, 5.0, 4.0)
    h = p.humans_[0]
    steps = h.model.cm.steps_per_decision
    vr, dr, vh, dh = (x[0, :, -1] for x in predict_motion(p._batch((0,)), d_h, 40.0, 5.0, 4.0, steps))
    ix, probs, b = h.index, h.model.probs, h.belief.probs
    root = probs[ix.cell(d_h, 40.0, 5.0, 4.0, [0.0] * 4)]  # (intention, class)
    a_r = SWITCH_CLAIM_MPS2 if claims else 0.0
    want = sum(float(b @ root[:, c]) * float(reward_bonus(b, probs[ix.cell(dh[c], dr[1], vh[c], vr[1],
                                                                          [0.0, 0.0, a_r, a_h])]))
               for c, a_h in enumerate(h.policy.class_accel(d_h, 5.0)))
    q, extra = p.q_values(o)
    goal = sc.goal_switch
    assert (want > 0.05) == claims  # the synthetic humans answer a claim only (and a near robot)
    assert extra["r_b"][goal] == pytest.approx(want, rel=1e-9, abs=1e-12)
    guided = planner(sc, "ipl-g", beta=1.0)
    p_g = guided.humans_[0].guide[int(ix.state_code(d_h, 40.0, 5.0, 4.0)), guided.actions().index(goal)]
    _, extra_g = guided.q_values(o)
    q_myopic, _ = planner(sc, "myopic").q_values(o)
    assert q[goal] - q_myopic[goal] == pytest.approx(extra["bonus_value"][goal])  # Q = r_R-part + bonus
    assert extra_g["bonus_value"][goal] == pytest.approx(p_g * extra["bonus_value"][goal])
    # a switch that is over before the next decision (the ego 1.45 m over at 1 m/s: about 0.2 s left) reveals nothing
    _, extra_end = p.q_values(dataclasses.replace(o, ego_lateral_m=1.45, ego_lateral_speed_mps=1.0))
    assert extra_end["r_b"][goal] == 0.0 and extra_end["bonus_value"][goal] == 0.0


@pytest.mark.parametrize("net", ["intersection", "lane_merge"])
def test_the_goal_is_worth_its_arrival_at_the_sumo_step_it_is_reached(scenarios, net):
    """Near the goal every speed action reaches it within the first decision, braking a SUMO step later than
    accelerating: each is worth the discounted time cost until its step and the goal then (``value_of_arrival``,
    as the leaf values an arrival), so the sooner is the better. A goal valued at the end of its decision would
    tie them."""
    sc = scenarios[net]
    p = planner(sc, "myopic")
    cm = p.humans_[0].model.cm
    d_r, v_r = cm.goal_d_r_m + 2.25, 8.0  # accelerate and keep reach it in the third step, brake in the fourth
    q, _ = p.q_values(obs(sc, 60.0, d_r, 0.0, v_r))
    for a in (RobotAction.ACCELERATE, RobotAction.KEEP, RobotAction.DECELERATE):
        _, dist = euler_steps(np.array([v_r]), a.accel_mps2(sc.ego), cm.steps_per_decision, cm.dt_s,
                              cm.ego_max_speed_mps)
        step = int(np.argmax(d_r - dist[0] <= cm.goal_d_r_m))
        assert d_r - dist[0, step] <= cm.goal_d_r_m  # reached within the decision
        expected = value_of_arrival((step + 1) * cm.dt_s, p.reward, p.config.gamma, sc.decision_period_s)
        assert q[a] == pytest.approx(float(expected), rel=1e-12)
    assert q[RobotAction.ACCELERATE] == q[RobotAction.KEEP] > q[RobotAction.DECELERATE]
