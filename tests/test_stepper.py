"""The episode stepper in real SUMO (libsumo): stepping by hand is run_episode, resets reproduce, the end is guarded."""

from __future__ import annotations

import pandas as pd
import pytest

from sumo_ipl import cosim
from sumo_ipl.cosim import EpisodeStepper
from sumo_ipl.errors import SimulationError
from sumo_ipl.humans import make_human
from sumo_ipl.planners import make_planner
from sumo_ipl.planners.base import Planner
from sumo_ipl.world import scenario
from sumo_ipl.world.sumo import Sumo

from conftest import NETWORKS, ROOT

TRAFFIC = ROOT / "routes" / "intersection_traffic.scenario.toml"  # two humans and background traffic


@pytest.fixture(scope="module")
def traffic():
    return scenario.load(NETWORKS / "intersection.net.xml", scenario_file=TRAFFIC)


@pytest.fixture(scope="module")
def sim():
    return Sumo()


class Spy(Planner):
    """Another planner, keeping every observation it was given."""

    def __init__(self, inner: Planner):
        self.inner, self.name, self.keeps_gap, self.seen = inner, inner.name, inner.keeps_gap, []

    def reset(self, scenario, rng):
        self.inner.reset(scenario, rng)

    def reveal(self, *intentions):
        self.inner.reveal(*intentions)

    def plan(self, obs):
        self.seen.append(obs)
        return self.inner.plan(obs)


def _same(a: pd.DataFrame, b: pd.DataFrame) -> None:
    """Equal traces but for the planner's wall-clock time."""
    pd.testing.assert_frame_equal(a.drop(columns="plan_time_s"), b.drop(columns="plan_time_s"), check_exact=True)


def _stepped(stepper: EpisodeStepper, **reset) -> cosim.Episode:
    stepper.reset(**reset)
    while not stepper.done:
        stepper.step()
    return stepper.episode()


@pytest.mark.parametrize("name, planner, human", [("intersection", "heuristic", "table"),
                                                  ("lane_switch", "heuristic", "sumo"),
                                                  ("traffic", "ipl-g", "table")])
def test_stepping_by_hand_is_run_episode(scenarios, traffic, sim, name, planner, human):
    sc = traffic if name == "traffic" else scenarios[name]
    ran = cosim.run_episode(sc, make_planner(planner), make_human(human), setting="unsafe", seed=4, sim=sim)
    stepper = EpisodeStepper(sc, make_planner(planner), make_human(human), sim=sim)
    ep = _stepped(stepper, seed=4, setting="unsafe")
    assert (ep.outcome, ep.intentions, ep.initial, ep.seed) == (ran.outcome, ran.intentions, ran.initial, ran.seed)
    _same(ep.trace, ran.trace)
    assert stepper.row == len(ep.trace) - 1 and stepper.outcome == ep.outcome


def test_the_pieces_of_a_step_called_as_an_attach_loop_would(traffic, sim):
    """apply_held, the SUMO step taken outside the stepper, advance: the same episode as step()."""
    ran = cosim.run_episode(traffic, make_planner("heuristic"), make_human("table"), seed=2, sim=sim)
    stepper = EpisodeStepper(traffic, make_planner("heuristic"), make_human("table"), sim=sim)
    stepper.reset(seed=2)
    while not stepper.done:
        stepper.apply_held()
        collisions = sim.step()  # (the user's simulationStep, in an attached run)
        stepper.advance(collisions)
    _same(stepper.episode().trace, ran.trace)


def test_reset_twice_gives_identical_episodes(traffic, sim):
    stepper = EpisodeStepper(traffic, make_planner("ipl-g"), make_human("table"), sim=sim)
    first = _stepped(stepper, seed=7, intention="random")
    other = _stepped(stepper, seed=8, intention="random")
    again = _stepped(stepper, seed=7, intention="random")
    assert (again.outcome, again.intentions, again.initial) == (first.outcome, first.intentions, first.initial)
    _same(again.trace, first.trace)
    assert other.initial != first.initial
    assert stepper.episode() is again  # asked twice: the same episode


def test_the_observation_is_what_the_planner_saw(traffic, sim):
    spy = Spy(make_planner("heuristic"))
    stepper = EpisodeStepper(traffic, spy, make_human("table"), sim=sim)
    stepper.reset(seed=3)
    checked = 0
    while not stepper.done:
        if spy.seen and stepper.decision == spy.seen[-1].decision and len(spy.seen) > checked:
            obs = stepper.observation()  # on the row of that decision, before the next step
            assert obs == spy.seen[-1] and len(obs.others) == 1
            assert (obs.d_h_m, obs.d_r_m) == stepper.distances[0] and obs.v_r_mps == stepper.ego_state.speed_mps
            checked = len(spy.seen)
        stepper.step()
    assert checked == len(spy.seen) and checked == stepper.decision + 1 >= 3
    assert stepper.episode().trace["decision"].max() == stepper.decision


def test_step_after_the_end_raises_our_error_in_one_line(scenarios, sim):
    stepper = EpisodeStepper(scenarios["intersection"], make_planner("go"), make_human("constant"), sim=sim)
    with pytest.raises(SimulationError, match="call reset") as before:
        stepper.step()
    ep = _stepped(stepper, seed=1)
    with pytest.raises(SimulationError, match=f"ended \\({ep.outcome}") as after:
        stepper.step()
    for exc in (before, after):
        assert "\n" not in str(exc.value)
    assert stepper.episode() is ep  # the finished episode is still there


def test_the_episode_is_asked_for_only_once_it_has_ended(scenarios, sim):
    stepper = EpisodeStepper(scenarios["lane_merge"], make_planner("heuristic"), make_human("sumo"), sim=sim)
    stepper.reset(seed=0)
    with pytest.raises(SimulationError, match="not ended"):
        stepper.episode()


def test_close_is_idempotent_and_final(scenarios):
    stepper = EpisodeStepper(scenarios["intersection"], make_planner("heuristic"), make_human("sumo"))
    stepper.reset(seed=0)
    stepper.step()
    stepper.close()
    stepper.close()
    assert stepper.done
    for call in (stepper.step, stepper.reset):
        with pytest.raises(SimulationError, match="closed") as exc:
            call()
        assert "\n" not in str(exc.value)
    # the stepper made its own SUMO and closed it; the next episode starts a new one
    assert cosim.run_episode(scenarios["intersection"], make_planner("heuristic"), make_human("sumo"),
                             seed=0).outcome in cosim.OUTCOMES


def test_closing_leaves_a_given_sumo_running(scenarios, sim):
    with EpisodeStepper(scenarios["intersection"], make_planner("heuristic"), make_human("sumo"), sim=sim) as s:
        s.reset(seed=0)
    assert s.done and sim.time_s() > 0  # (a closed SUMO could not tell its time)
