"""The planners in real SUMO episodes (cosim.run_episode), through the CLI, and their beliefs."""

import shutil
from pathlib import Path

import numpy as np
import pytest

from sumo_ipl import cosim
from sumo_ipl.world import scenario
from sumo_ipl.humans import HUMANS, make_human
from sumo_ipl.humans.base import HumanDriver
from sumo_ipl.intention.tables import model_paths, save_policy, save_safe
from sumo_ipl.planners import make_planner
from sumo_ipl.planners.model import ConflictModel
from sumo_ipl.intention.synthetic import synthetic_policy, synthetic_safe

ROOT = Path(__file__).resolve().parent.parent
NAMES = ("intersection", "lane_merge", "lane_switch")


@pytest.fixture(scope="module")
def checkout(tmp_path_factory):
    """A copy of networks/ and routes/ with synthetic tables in its models/ (real tables may not exist)."""
    root = tmp_path_factory.mktemp("checkout")
    for d in ("networks", "routes"):
        shutil.copytree(ROOT / d, root / d)
    (root / "models").mkdir()
    for n in NAMES:
        sc = scenario.load(root / "networks" / f"{n}.net.xml")
        policy_path, safe_path = model_paths(root / "models", sc.name)
        save_policy(synthetic_policy(), policy_path)
        save_safe(synthetic_safe(lane_switch=sc.lane_switch), safe_path)
    return root


class SyntheticHuman(HumanDriver):
    """A human that acts as the synthetic policy table says (the planner's model is the truth here)."""

    name = "synthetic"

    def reset(self, sc, intention, rng):
        super().reset(sc, intention, rng)
        self.table = synthetic_policy()
        self.i = self.table.intention_index(intention)

    def act(self, obs):
        bins = self.table.bins
        cell = int(bins.cell(obs.d_h_m, obs.d_r_m, obs.v_h_mps, obs.v_r_mps, bins.padded_history(obs.history)))
        c = int(self.rng.choice(3, p=self.table.probs[self.i, cell]))
        return float(self.table.class_accel(obs.d_h_m, obs.v_h_mps)[c])  # as the search moves it


@pytest.mark.parametrize("net", NAMES)
@pytest.mark.parametrize("setting", ["safe", "unsafe"])
def test_every_planner_runs_every_scenario_and_setting(checkout, net, setting):
    sc = scenario.load(checkout / "networks" / f"{net}.net.xml")
    assert sc.models_dir == checkout / "models"
    for name in ("ipl-g", "ipl", "myopic", "heuristic"):
        ep = cosim.run_episode(sc, make_planner(name), make_human("sumo"), setting=setting, seed=3)
        assert ep.outcome in cosim.OUTCOMES and ep.planner == name
        if name != "heuristic":
            rows = ep.trace.dropna(subset=["plan_time_s"])
            for col in ("belief_conservative", "bonus", "p_G"):
                assert rows[col].between(0, 2).all()
            assert ep.outcome != "collision"


def test_same_seed_same_trace(checkout):
    sc = scenario.load(checkout / "networks" / "lane_switch.net.xml")
    a, b = (cosim.run_episode(sc, make_planner("ipl-g"), make_human("sumo"), setting="unsafe", seed=11).trace
            .drop(columns="plan_time_s") for _ in range(2))
    assert a.equals(b)


@pytest.mark.parametrize("net", ["intersection", "lane_merge"])
def test_belief_moves_towards_the_true_intention_of_a_synthetic_human(checkout, net):
    """In SUMO, against a human that acts as the planner's table says, IPL's belief ends on the truth."""
    sc = scenario.load(checkout / "networks" / f"{net}.net.xml")
    finals = {"aggressive": [], "conservative": []}
    for seed in range(6):
        for intention in finals:
            ep = cosim.run_episode(sc, make_planner("ipl"), SyntheticHuman(), setting="safe", intention=intention,
                                   seed=seed)
            finals[intention].append(ep.trace["belief_conservative"].dropna().iloc[-1])
    assert np.mean(finals["conservative"]) > 0.7
    assert np.mean(finals["aggressive"]) < 0.3


REAL = [n for n in NAMES if all(p.is_file() for p in model_paths(ROOT / "models", n))]


@pytest.mark.parametrize("net", ["intersection", "lane_merge", "lane_switch"])
def test_belief_moves_towards_the_true_intention_of_the_learned_human(net):
    """The issue's criterion with the real tables (issue 3) and the learned human (`--human table`)."""
    assert net in REAL, f"models/{net}.policy.npz / .safe.npz are missing: the shipped models must be committed"
    assert "table" in HUMANS
    sc = scenario.load(ROOT / "networks" / f"{net}.net.xml")
    finals = {"aggressive": [], "conservative": []}
    # (in the safe lane-switch the gap often allows a switch at once: 2 s, too short for a belief)
    setting = "unsafe" if net == "lane_switch" else "safe"
    for seed in range(10):
        for intention in finals:
            ep = cosim.run_episode(sc, make_planner("ipl"), make_human("table"), setting=setting,
                                   intention=intention, seed=seed)
            finals[intention].append(ep.trace["belief_conservative"].dropna().iloc[-1])
    assert np.mean(finals["conservative"]) > 0.5 > np.mean(finals["aggressive"])


def test_oracle_rule_waits_for_a_human_it_braked_for_instead_of_going_and_braking_by_turns(scenarios):
    """Issue 17: side by side with a conservative participant too near and fast to yield to a claim (the
    unsafe merge, a run of the study), the rule's safe go braked, went, braked and went: the participant read
    each braking as the robot giving way, went, and the ego met it (0.42 s of stake in that cell, 6
    collisions in 100 runs). Once it has braked for such a human, the rule now waits for it."""
    sc = scenarios["lane_merge"]
    rule = make_planner("oracle-rule")
    ep = cosim.run_episode(sc, rule, make_human("participant"), setting="unsafe", intention="conservative",
                           seed=1867099911)
    assert ep.outcome == "goal", ep.outcome
    assert rule.waiting == {0}  # the run still sets the case up: its safe go braked for a human that could not yield
    acts = ep.trace.groupby("decision")["action_R"].first()
    passed = ep.trace.groupby("decision")["d_H_m"].first() < -sc.human.length_m
    before = acts[~passed].tolist()
    assert before[0] == "decelerate" and set(before) == {"decelerate"}, before  # it waits, and only waits


def test_oracle_rule_goes_first_ahead_of_an_aggressive_participant_only_where_it_is_through_first(scenarios):
    """In the safe intersection (the ego far and slow) against aggressive participants, oracle-rule goes ahead
    of the human in some runs and passes behind it in the others, never colliding, and every run reaches the
    goal seconds before yield's; yield never goes first. Behind the human the rule waits by holding its speed
    and then accelerating, not by braking to a stop as yield does: its front enters the zone only after the
    human's rear has left it."""
    sc = scenarios["intersection"]
    cm = ConflictModel.from_scenario(sc)

    def run(planner, seed):
        ep = cosim.run_episode(sc, make_planner(planner), make_human("participant"), setting="safe",
                               intention="aggressive", seed=seed)
        assert ep.outcome == "goal", (planner, seed, ep.outcome)
        tr = ep.trace
        first = (tr["d_R_m"] <= 0) & (tr["d_H_m"] > 0)  # the ego at the point while the human is not yet
        if first.any():
            return ep.metrics.t_goal_s, True, None
        ego_in = tr["time_s"][tr["d_R_m"] < cm.ego_front_m].min()
        human_out = tr["time_s"][tr["d_H_m"] <= -cm.human_back_m].min()
        return ep.metrics.t_goal_s, False, (bool(human_out <= ego_in), float(tr["ego_speed_mps"].min()))

    rule, yld = [run("oracle-rule", s) for s in range(10)], [run("yield", s) for s in range(10)]
    assert not any(f for _, f, _ in yld)
    ahead = [s for s in range(10) if rule[s][1]]
    assert ahead, "the rule went first in none of the runs"
    behind = [s for s in range(10) if not rule[s][1]]
    assert behind, "the rule went first in every run"
    assert all(rule[s][2][0] for s in behind)  # behind it, only once it has left the zone
    assert all(rule[s][2][1] > 0.1 for s in behind)  # and never standing
    assert all(y[2][1] < 0.1 for y in yld)  # where yield stops
    assert all(rule[s][0] < yld[s][0] - 3.0 for s in range(10))


def test_oracle_rule_does_not_claim_against_a_human_standing_at_its_zone():
    """The study's one oracle-rule collision (the safe platoon against the table, run 64): ego and stream
    stood, the head 0.2 m before its zone; the rule claimed, taking the standing head for a waiting one,
    the head drew "accelerate" and they collided at 10 s. Now a human that could start and not stop again
    is one the rule's safe go brakes for, and waits for once it has."""
    sc = scenario.load(None, scenario_file=ROOT / "routes" / "intersection_platoon.scenario.toml")
    ep = cosim.run_episode(sc, make_planner("oracle-rule"), make_human("table"), setting="safe",
                           intention="conservative", seed=1436826853)
    assert ep.outcome == "goal", ep.outcome


def test_heuristic_go_waits_for_a_human_it_braked_for(scenarios):
    """Heuristic-k's go shares the rule above (a run of the study, the unsafe intersection): heuristic-1 saw
    the conservative participant slow down and went, braked for it at 1.5 s, went again at 2.0 s while the
    participant, reading the braking as the robot giving way, went too, and they collided. Now the go,
    once it has braked, waits for the human to pass."""
    sc = scenarios["intersection"]
    h = make_planner("heuristic", k=1)
    ep = cosim.run_episode(sc, h, make_human("participant"), setting="unsafe", intention="conservative",
                           seed=1152768324)
    assert ep.outcome == "goal", ep.outcome
    assert h.go and h.waiting == {0}
    acts = ep.trace.groupby("decision")["action_R"].first()
    passed = ep.trace.groupby("decision")["d_H_m"].first() < -sc.human.length_m
    go = acts[~passed].tolist()[1:]  # after the one decision of exploration
    braked = go.index("decelerate")
    assert "accelerate" in go[:braked] and set(go[braked:]) == {"decelerate"}, go  # went, then only waits


@pytest.mark.parametrize("planner, params, intention, seed", [("oracle-rule", {}, "conservative", 1293234369),
                                                              ("heuristic", {"k": 2}, "random", 1000)])
def test_rule_planners_brake_in_time_for_the_lane_end(scenarios, planner, params, intention, seed):
    """The co-simulation stops a car at the end of its lane at any speed (world/state.py, euler_step). Holding
    its speed while there was no gap, oracle-rule reached the lane end at 6.5 m/s in this unsafe lane-switch
    run of the study and stopped there at up to 33 m/s^2 (15 of 40 unsafe runs braked harder than the
    vType's emergencyDecel of 9 m/s^2 so; heuristic-2 1 of 40, this one, at 40 m/s^2, its human drawn
    aggressive). The rules' lane-switch go and probe now brake in time, within the decel."""
    sc = scenarios["lane_switch"]
    ep = cosim.run_episode(sc, make_planner(planner, **params), make_human("participant"), setting="unsafe",
                           intention=intention, seed=seed)
    assert ep.outcome == "goal", ep.outcome
    decel = -np.diff(ep.trace.ego_speed_mps.to_numpy()) / sc.step_length_s
    assert decel.max() <= sc.ego.decel_mps2 + 1e-6, decel.max()


def test_the_search_brakes_in_time_for_the_lane_end(scenarios):
    """The search's model stopped the ego at the end of its lane at any speed, as the co-simulation did: in
    this unsafe lane-switch run against the table (a conservative human, yielding behind the ego), IPL-G
    accelerated towards the lane end from 5 m in front of it and was stopped there at 35 m/s^2. Now the lane
    end is a collision when it would stop the ego harder than its emergencyDecel, in the tree and in its leaf
    as in the co-simulation: the planner brakes in time, then switches."""
    sc = scenarios["lane_switch"]
    ep = cosim.run_episode(sc, make_planner("ipl-g"), make_human("table"), setting="unsafe", intention="random",
                           seed=2041)
    assert ep.outcome == "goal", ep.outcome
    decel = -np.diff(ep.trace.ego_speed_mps.to_numpy()) / sc.step_length_s
    assert decel.max() <= sc.ego.decel_mps2 + 1e-6, decel.max()
