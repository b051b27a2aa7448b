"""The Gymnasium environments in real SUMO (libsumo): Gymnasium's own checker, seeding, IPL-G through the env
is run_episode, the reward and the two kinds of end, and the refusals."""

from __future__ import annotations

import dataclasses
import re
import shutil
import subprocess
import sys
import gymnasium
import numpy as np
import pandas as pd
import pytest
from gymnasium.utils.env_checker import check_env

import sumo_ipl.envs as envs
from sumo_ipl import cosim
from sumo_ipl.envs import ENV_IDS, IntentionEnv, PlannerPolicy
from sumo_ipl.errors import InputError, SimulationError
from sumo_ipl.humans import make_human
from sumo_ipl.planners import make_planner
from sumo_ipl.planners.model import COLLISION_COST, GOAL_REWARD, TIME_COST_PER_S
from sumo_ipl.views import gui
from sumo_ipl.world.state import RobotAction

from conftest import ROOT

TRAFFIC = ROOT / "routes" / "intersection_traffic.scenario.toml"  # two humans and background traffic


def _episode(env, policy, seed: int, options=None):
    """Run one episode: (observations, actions, rewards, the last step's terminated, truncated, info)."""
    obs, info = env.reset(seed=seed, options=options)
    seen, actions, rewards = [obs], [], []
    while True:
        a = policy(obs, info)
        obs, r, terminated, truncated, info = env.step(a)
        seen.append(obs)
        actions.append(a)
        rewards.append(r)
        if terminated or truncated:
            return np.stack(seen), actions, rewards, terminated, truncated, info


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_gymnasiums_checker_passes(env_id):
    env = gymnasium.make(env_id)
    # without a display, make(render_mode="human") is refused (test below): the render check then cannot run
    check_env(env.unwrapped, skip_render_check=gui.display_problem() is not None)
    env.close()


def test_the_ids_are_registered_on_import_and_by_module_prefix():
    assert set(ENV_IDS) <= set(gymnasium.registry)
    env = gymnasium.make("sumo_ipl.envs:sumo_ipl/lane_merge-v0")
    assert env.unwrapped.scenario.name == "lane_merge" and env.action_space.n == 3
    env.close()
    env = gymnasium.make("sumo_ipl/lane_switch-v0")
    switches = (RobotAction.SWITCH_LEFT, RobotAction.SWITCH_RIGHT)  # either is the env's one switch
    assert env.action_space.n == 4 and {env.unwrapped.action_index(a) for a in switches} == {3}
    env.close()


def test_a_lane_switch_shows_the_egos_lateral_speed():
    """What is left of a switch depends on how fast the ego moves over (SUMO's lateral inertia), as for the
    planners: the observation has the lateral offset and speed of the planner's observation."""
    env = gymnasium.make("sumo_ipl/lane_switch-v0").unwrapped
    at = [envs.OBSERVATION.index(n) for n in ("ego_lateral_m", "ego_lateral_speed_mps")]
    obs, info = env.reset(seed=0, options={"human": "constant"})
    speeds = []
    for _ in range(3):  # switch for 1.5 s: the ego speeds up sideways at 1 m/s^2 to its maxSpeedLat 1 m/s
        obs, _, terminated, truncated, info = env.step(3)
        o = info["planner_observation"]
        assert list(obs[at]) == [o.ego_lateral_m, o.ego_lateral_speed_mps]
        speeds.append(obs[at[1]])
    env.close()
    assert speeds == pytest.approx([0.5, 1.0, 1.0])


def test_a_numbered_human_drives_and_is_named_in_the_episode():
    env = IntentionEnv(scenario="intersection", human="table-0")
    env.reset(seed=1)
    assert env._stepper.human.correlation == 0.0
    _episode(env, lambda o, i: 0, seed=1)
    assert env.episode().human == "table-0"
    env.close()


def test_the_same_seed_gives_the_same_observations_bit_for_bit():
    env = gymnasium.make("sumo_ipl/intersection-v0").unwrapped
    env.action_space.seed(5)
    fixed = [int(env.action_space.sample()) for _ in range(80)]

    def replay(obs, info):
        return fixed[info["decision"] % len(fixed)]

    first = _episode(env, replay, seed=11)
    _episode(env, replay, seed=12)  # another episode between
    again = _episode(env, replay, seed=11)
    env.close()
    other = gymnasium.make("sumo_ipl/intersection-v0").unwrapped  # a new env: the same again
    fresh = _episode(other, replay, seed=11)
    other.close()
    for run in (again, fresh):
        assert run[0].tobytes() == first[0].tobytes() and run[1:3] == first[1:3]


def test_reset_without_a_seed_draws_from_the_env_rng():
    env = gymnasium.make("sumo_ipl/intersection-v0").unwrapped
    env.reset(seed=1)
    a = env.reset()[1]["seed"]
    env.reset(seed=1)
    assert env.reset()[1]["seed"] == a != 1
    env.close()


@pytest.mark.parametrize("env_id, seed, setting", [("sumo_ipl/intersection-v0", 3, "safe"),
                                                    ("sumo_ipl/intersection-v0", 4, "unsafe"),
                                                    ("sumo_ipl/lane_merge-v0", 2, "unsafe"),
                                                    ("sumo_ipl/lane_switch-v0", 1, "safe")])
def test_ipl_g_through_the_env_is_run_episode(env_id, seed, setting):
    """The same trace but for the planner's own columns (belief, bonus, ...: the env is given only the
    action) and its wall-clock time; the same outcome and metrics."""
    env = gymnasium.make(env_id).unwrapped
    _, actions, rewards, terminated, truncated, info = _episode(env, PlannerPolicy(env, "ipl-g"), seed,
                                                               {"setting": setting})
    stepped = env.episode()
    ran = cosim.run_episode(env.scenario, make_planner("ipl-g"), make_human("table"), setting=setting, seed=seed)
    env.close()
    shared = [c for c in stepped.trace.columns if c != "plan_time_s"]
    assert set(shared) <= set(ran.trace.columns)
    pd.testing.assert_frame_equal(stepped.trace[shared], ran.trace[shared], check_exact=True)
    assert (stepped.outcome, stepped.intentions, stepped.initial) == (ran.outcome, ran.intentions, ran.initial)
    np.testing.assert_equal(info["metrics"], dataclasses.asdict(ran.metrics))  # (NaN T(goal) equal too)
    assert info["outcome"] == ran.outcome and terminated == (ran.outcome in ("goal", "collision"))
    assert len(actions) == ran.trace["decision"].max() + 1


def test_a_goal_terminates_with_the_goal_reward():
    env = gymnasium.make("sumo_ipl/intersection-v0").unwrapped
    _, actions, rewards, terminated, truncated, info = _episode(env, lambda o, i: 0, seed=0,
                                                               options={"setting": "unsafe"})
    ep = env.episode()
    env.close()
    assert (terminated, truncated, info["outcome"]) == (True, False, "goal")
    assert rewards[:-1] == [-TIME_COST_PER_S * 0.5] * (len(rewards) - 1)
    assert sum(rewards) == pytest.approx(GOAL_REWARD - TIME_COST_PER_S * ep.trace["time_s"].iloc[-1])
    assert info["metrics"]["t_goal_s"] == ep.metrics.t_goal_s and not info["metrics"]["collision"]


def test_a_collision_terminates_with_the_collision_cost():
    env = gymnasium.make("sumo_ipl/lane_merge-v0", human="constant").unwrapped  # (it does not give way)
    _, _, rewards, terminated, truncated, info = _episode(env, lambda o, i: 0, seed=2,
                                                         options={"setting": "unsafe", "intention": "aggressive"})
    assert (terminated, truncated, info["outcome"]) == (True, False, "collision")
    assert rewards[-1] <= -COLLISION_COST and info["metrics"]["collision"]
    with pytest.raises(SimulationError, match="ended \\(collision\\)"):
        env.step(0)
    env.close()


def test_the_time_limit_truncates():
    env = gymnasium.make("sumo_ipl/intersection-v0").unwrapped
    obs, actions, rewards, terminated, truncated, info = _episode(env, lambda o, i: 2, seed=0)  # brake forever
    env.close()
    assert (terminated, truncated, info["outcome"]) == (False, True, "timeout")
    assert len(actions) == 80 and info["time_s"] == pytest.approx(40.0)
    assert obs[-1][envs.OBSERVATION.index("time_s")] == 40.0
    assert sum(rewards) == pytest.approx(-40.0 * TIME_COST_PER_S)


def test_a_scenario_file_with_two_humans_and_traffic():
    env = IntentionEnv(scenario=TRAFFIC)
    assert env.observation_space.shape == (len(env.observation_names),) == (len(envs.OBSERVATION) + 8,)
    n = len(envs.OBSERVATION)
    assert env.observation_names[n:n + 3] == ("d_H_m_human2", "d_R_m_human2", "v_H_mps_human2")
    seen, *_ = _episode(env, PlannerPolicy(env, "heuristic"), seed=2)
    env.close()
    assert all(o in env.observation_space for o in seen)


def test_the_info_holds_the_intention_and_the_planner_observation():
    env = gymnasium.make("sumo_ipl/intersection-v0").unwrapped
    obs, info = env.reset(seed=0, options={"intention": "conservative", "human": "sumo"})
    env.close()
    o = info["planner_observation"]
    assert info["intention"] == "conservative" and info["decision"] == 0 and info["outcome"] is None
    named = dict(zip(envs.OBSERVATION, obs))
    assert list(obs[:4]) == [o.d_h_m, o.d_r_m, o.v_h_mps, o.v_r_mps]
    assert named["history_len"] == 0 and named["has_leader"] == 0


def test_refusals_are_one_line(monkeypatch):
    env = gymnasium.make("sumo_ipl/intersection-v0").unwrapped
    errors = []
    for call, kind in ((lambda: env.step(0), SimulationError),
                       (lambda: env.reset(options={"settting": "safe"}), InputError),
                       (lambda: env.reset(options={"setting": "risky"}), InputError),
                       (lambda: env.reset(seed=2**31), InputError)):
        with pytest.raises(kind) as exc:
            call()
        errors.append(str(exc.value))
    env.reset(seed=0)
    with pytest.raises(InputError) as exc:
        env.step(3)
    errors.append(str(exc.value))
    monkeypatch.setenv("DISPLAY", "")
    with pytest.raises(InputError, match="render_mode") as exc:
        gymnasium.make("sumo_ipl/intersection-v0", render_mode="human")
    errors.append(str(exc.value))
    with pytest.raises(InputError):
        gymnasium.make("sumo_ipl/intersection-v0", human="nobody")
    env.close()
    assert all("\n" not in e and ";" in e for e in errors)


def test_another_env_reloading_sumo_is_refused():
    a = gymnasium.make("sumo_ipl/intersection-v0").unwrapped
    a.reset(seed=0)
    b = gymnasium.make("sumo_ipl/lane_merge-v0").unwrapped
    b.reset(seed=0)
    with pytest.raises(SimulationError, match="one simulation per process"):
        a.step(0)
    b.step(0)
    a.close()
    b.close()


def test_the_example_of_docs_episodes_runs_and_prints_what_it_says():
    text = (ROOT / "docs" / "episodes.md").read_text().split("\n## Gymnasium\n", 1)[1]
    code, printed = re.findall(r"```(?:python)?\n(.*?)```", text, re.S)[:2]
    assert len(code.strip().splitlines()) <= 20
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert run.returncode == 0, run.stderr
    assert run.stdout == printed


GUI_EPISODES = """
import gymnasium, sumo_ipl.envs
env = gymnasium.make("sumo_ipl/intersection-v0", render_mode="human", gui_delay_ms=0)
for seed in (1, 2):  # two episodes: a new sumo-gui each
    obs, info = env.reset(seed=seed)
    while not any(env.step(0)[2:4]):
        pass
env.close()
print("ok")
"""


@pytest.mark.skipif(shutil.which("xvfb-run") is None, reason="needs xvfb-run for a display")
def test_render_mode_human_runs_episodes_in_sumo_gui():
    run = subprocess.run(["xvfb-run", "-a", sys.executable, "-c", GUI_EPISODES], capture_output=True, text=True,
                         cwd=ROOT, timeout=300)
    assert run.returncode == 0 and run.stdout.strip().endswith("ok"), run.stderr[-2000:]
