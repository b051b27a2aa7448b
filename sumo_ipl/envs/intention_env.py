"""A scenario as a Gymnasium environment: :class:`IntentionEnv`, on :class:`~sumo_ipl.cosim.stepper.EpisodeStepper`.

One ``env.step(action)`` is **one decision period** (``scenario.steps_per_decision`` SUMO steps, 5 x 0.1 s
in the shipped scenarios): the learner's action is held over the period exactly as a planner's is in
``run_episode``. Inside, the stepper asks a planner for each decision as in a run; here that planner is
:class:`_Learner`, which answers KEEP and is then overridden by the learner's action through
:meth:`EpisodeStepper.hold` (the decision row is taken, and so decided, before the learner has seen it).

Observation (``Box``, float64, :data:`OBSERVATION` names each element; clipped to the bounds)
------------------------------------------------------------------------------------------------
===  =====================  =====  =====================================================================
 i   name                   unit   what (bounds)
===  =====================  =====  =====================================================================
 0   d_H_m                  m      the human's front bumper to the colliding point along its path, < 0
                                   once past it ([s_H - L_H, s_H], s_H the point's position on the
                                   human's path of length L_H)
 1   d_R_m                  m      the same for the ego ([s_R - L_R, s_R])
 2   v_H_mps                m/s    the human's speed ([0, its vType's maxSpeed])
 3   v_R_mps                m/s    the ego's speed ([0, its maxSpeed])
 4   a_R_prev2_mps2         m/s^2  h_t^k, k = 2: the ego's realised mean acceleration over the period
 5   a_H_prev2_mps2         m/s^2  before last, and the human's ([-v_max / period, v_max / period]);
 6   a_R_prev1_mps2         m/s^2  ... over the last period; a pair not there yet (the first two
 7   a_H_prev1_mps2         m/s^2  decisions) is 0; a lane switch in front of the human enters a_R as
                                   the claim the models read, 2.6 (RobotAction.history_mps2)
 8   history_len            1      how many of the pairs are there (0, 1, 2)
 9   ego_lateral_m          m      lane-switch: how far the ego has moved towards the human's lane (0
                                   elsewhere; [-4, 4])
10   ego_lateral_speed_mps  m/s    lane-switch: how fast it moves that way, < 0 back towards its lane's
                                   centre (SUMO's lateral inertia: what is left of a switch depends on
                                   it, as the planners' switch_sumo_s says; 0 elsewhere; [-1, 1], SUMO's
                                   default maxSpeedLat, which the planners' switch model assumes)
11   leader_gap_m           m      bumper gap to the car ahead of the ego (background traffic, never a
                                   human) within LEADER_LOOKAHEAD_M = 50 m; 50 when there is none
                                   ([0, 50])
12   leader_speed_mps       m/s    its speed; 0 when there is none ([0, 50])
13   has_leader             1      1 if there is one, else 0 (always 0 without background traffic, as
                                   in the three registered scenarios)
14   time_s                 s      time since the episode began ([0, time_limit_s]: truncation is
                                   then part of the state)
===  =====================  =====  =====================================================================

A scenario with further humans appends for each one d_H, d_R (to that human's colliding point), v_H,
the four history elements and history_len, named with its role (``d_H_m_human2``, ...).

Actions (``Discrete``): the paper's {accelerate, keep, decelerate} (section 5; the ego's vType's accel
and decel held over the period), and in lane-switch a fourth, ``switch``: towards the human's lane
(the only switch a planner may choose there). :data:`ACTION_NAMES` are their names, in order.

Reward: the planner's own r_R (:mod:`sumo_ipl.planners.model`, its constants): ``-TIME_COST_PER_S``
(1) per second of the period spent not yet at the goal, ``+GOAL_REWARD`` (20) on reaching it, and
``-COLLISION_COST`` (1000) on a collision (a goal reached in the step that collided is no goal).
Undiscounted: the learner discounts (the planner uses gamma = 0.95 per decision).

End: ``terminated`` at the goal or a collision (the MDP's terminal states); ``truncated`` at the time
limit (``timeout``, time_limit_s = 40 s = 80 decisions; the env counts it itself: register it with no
``max_episode_steps``) and when the human left the network before its conflict (``human_left``: the
encounter is gone, through nothing the ego did). ``info["outcome"]`` says which.

``info``: ``intention`` and ``intentions`` (the humans' true intentions: for evaluation only, a learner
must not see them), ``seed`` (the episode's), ``decision``, ``time_s``, ``outcome`` (None while running),
``planner_observation`` (the :class:`~sumo_ipl.world.state.Observation` a planner would be given:
what :class:`PlannerPolicy` plans on), and at the end ``metrics``: T(goal), min TMTC, near-miss and
collision of the episode's trace (:mod:`sumo_ipl.cosim.metrics`); :meth:`IntentionEnv.episode` is the
whole :class:`~sumo_ipl.cosim.stepper.Episode` (its trace).

Seeding: ``reset(seed=s)`` runs the episode ``run_episode(..., seed=s)`` runs (0 <= s < 2**31: the same
initial state, intentions, drivers' streams and SUMO seed), so the same seed and actions give the same
observations bit for bit; ``reset()`` without a seed draws the episode's seed from the env's
``np_random``. ``options``: ``setting`` (safe, unsafe), ``intention`` (aggressive, conservative,
random), ``human`` (a name :func:`sumo_ipl.humans.make_human` takes, ``table-0`` too); each defaults to the
constructor's.

SUMO: libsumo runs one simulation per process, so one env per process (several: a
``gymnasium.vector.AsyncVectorEnv``, one process each); an env whose SUMO another env of the process
has reloaded since (made or reset) refuses to step on (other code loading SUMO is not seen).
``render_mode="human"`` runs the episode in sumo-gui, a new one per episode (needs a display; the cars
coloured as ``run --gui`` does), otherwise it is refused in one line.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any, Sequence

import gymnasium
import numpy as np
from gymnasium import spaces

from ..cosim.episode import Episode, episode_streams
from ..cosim.stepper import LANE_SWITCH_REQUEST_M, EpisodeStepper
from ..errors import InputError, SimulationError
from ..humans import make_human
from ..planners import make_planner
from ..planners.base import Decision, Planner
from ..planners.model import COLLISION_COST, GOAL_REWARD, SWITCH_SPEED_LAT_MPS, TIME_COST_PER_S
from ..world import scenario as scenario_io
from ..world.scenario import SETTINGS, Scenario
from ..world.state import HISTORY_LEN, INTENTIONS, LEADER_LOOKAHEAD_M, Observation, RobotAction, human_column
from ..world.sumo import Sumo

#: The repository's shipped scenarios (networks/NAME.net.xml), each registered as sumo_ipl/NAME-v0.
SHIPPED = ("intersection", "lane_merge", "lane_switch")
NETWORKS_DIR = Path(__file__).resolve().parents[2] / "networks"
ACTION_NAMES = ("accelerate", "keep", "decelerate", "switch")
#: Bound of a background leader's speed in the observation [m/s] (180 km/h).
LEADER_SPEED_MAX_MPS = 50.0
_EGO_FIELDS = ("d_H_m", "d_R_m", "v_H_mps", "v_R_mps")
_HISTORY_FIELDS = ("a_R_prev2_mps2", "a_H_prev2_mps2", "a_R_prev1_mps2", "a_H_prev1_mps2", "history_len")
_SHARED_FIELDS = ("ego_lateral_m", "ego_lateral_speed_mps", "leader_gap_m", "leader_speed_mps", "has_leader",
                  "time_s")
#: The observation's elements of a one-human scenario, in order (module docstring: units and bounds).
OBSERVATION = _EGO_FIELDS + _HISTORY_FIELDS + _SHARED_FIELDS
_OWNER: list[int] = [0]  # id of the env that last (re)loaded the process's SUMO


class _Learner(Planner):
    """The stepper's planner inside the env: every decision KEEP, replaced by the learner's action
    (:meth:`EpisodeStepper.hold`) before the period is applied."""

    name = "gymnasium"

    def __init__(self, keeps_gap: bool):
        self.keeps_gap = keeps_gap

    def plan(self, obs: Observation) -> Decision:
        return Decision(RobotAction.KEEP)


class IntentionEnv(gymnasium.Env):
    """One scenario as a Gymnasium environment (module docstring: spaces, reward, end, info, seeding).

    ``scenario``: a shipped name (``intersection``, ``lane_merge``, ``lane_switch``), a network or
    scenario file (``NAME.scenario.toml``), or a loaded :class:`~sumo_ipl.world.scenario.Scenario`.
    ``human``, ``setting``, ``intention``: each episode's defaults (``reset``'s ``options`` override them).
    ``keeps_gap``: cap the ego's acceleration behind a background leader every SUMO step, as the
    co-simulation does for IPL-G (default True). ``models_dir``: the learned models' folder (default:
    the scenario's). ``gui_delay_ms``: sumo-gui's pause per step with ``render_mode="human"``.
    ``sumo_args``: extra SUMO options.
    """

    metadata = {"render_modes": ["human"], "render_fps": 10}

    def __init__(self, scenario: str | Path | Scenario = "intersection", *, human: str = "table",
                 setting: str = "safe", intention: str = "random", keeps_gap: bool = True,
                 models_dir: str | Path | None = None, render_mode: str | None = None,
                 gui_delay_ms: int | None = None, sumo_args: Sequence[str] = ()):
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise InputError(f"unknown render_mode {render_mode!r}; use 'human' (sumo-gui) or None")
        _check_episode_options(setting, intention)
        self.render_mode = render_mode
        extra: tuple[str, ...] = tuple(sumo_args)
        self._on_decision = None
        if render_mode == "human":
            from ..views import gui

            problem = gui.display_problem()
            if problem:
                raise InputError(f"render_mode='human' runs sumo-gui, which needs a display, and {problem}; "
                                 "run under xvfb-run or use render_mode=None")
            extra = (*gui.sumo_gui_args(gui.DEFAULT_DELAY_MS if gui_delay_ms is None else gui_delay_ms), *extra)
        elif gui_delay_ms is not None:
            raise InputError("gui_delay_ms only applies with render_mode='human'")
        self._claim()
        self.scenario = _load(scenario, models_dir)
        if render_mode == "human":
            self._on_decision = gui.colour_cars(self.scenario)
        self._sim = Sumo(gui=render_mode == "human")
        self._sumo_args, self._keeps_gap = extra, keeps_gap
        self._defaults = {"setting": setting, "intention": intention, "human": human}
        self._human_name = human
        make_human(human)  # an unknown name is refused here, not at the first reset
        self._stepper: EpisodeStepper | None = None
        sc = self.scenario
        self._dt, self._spd = sc.step_length_s, sc.steps_per_decision
        self._actions = _actions(sc)
        self.action_space = spaces.Discrete(len(self._actions))
        self.observation_names = _names(len(sc.pairs))
        low, high = _bounds(sc)
        self.observation_space = spaces.Box(low, high, dtype=np.float64)
        self._low, self._high = low, high
        self._seed = 0

    # -- Gymnasium's API ---------------------------------------------------------------------------------

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        opts = {**self._defaults, **(options or {})}
        unknown = set(opts) - set(self._defaults)
        if unknown:
            raise InputError(f"unknown reset option(s) {', '.join(sorted(unknown))}; use setting, intention or human")
        _check_episode_options(opts["setting"], opts["intention"])
        self._seed = int(self.np_random.integers(2**31)) if seed is None else int(seed)
        if not 0 <= self._seed < 2**31:
            raise InputError(f"seed {self._seed} is out of range; use 0 <= seed < 2**31")
        if self._stepper is None or opts["human"] != self._human_name:
            self._stepper = EpisodeStepper(self.scenario, _Learner(self._keeps_gap), make_human(opts["human"]),
                                           sim=self._sim, sumo_args=self._sumo_args)
            self._human_name = opts["human"]
        self._claim()
        if self.render_mode == "human":  # a new sumo-gui per episode (Sumo reloads through libsumo's
            self._sim.close()            # simulation.load, which TraCI's client does not have)
        self._stepper.reset(self._seed, setting=opts["setting"], intention=opts["intention"])
        return self._observe(), self._info()

    def step(self, action):
        st = self._running()
        if not self.action_space.contains(action):
            raise InputError(f"action {action!r} is not in {self.action_space}; give an int in "
                             f"0..{self.action_space.n - 1} ({', '.join(ACTION_NAMES[:self.action_space.n])})")
        chosen = self._actions[int(action)]
        st.hold(chosen)
        if self._on_decision is not None:
            self._on_decision(self._sim, st.observation(), Decision(chosen))
        row0, decision = st.row, st.decision
        while True:
            st.step()
            if st.done or st.decision != decision:
                break
        reward = -TIME_COST_PER_S * (st.row - row0) * self._dt
        if st.outcome == "goal":
            reward += GOAL_REWARD
        elif st.outcome == "collision":
            reward -= COLLISION_COST
        terminated = st.outcome in ("goal", "collision")
        truncated = st.outcome in ("timeout", "human_left")
        return self._observe(), float(reward), bool(terminated), bool(truncated), self._info()

    def render(self) -> None:
        """With ``render_mode="human"`` sumo-gui draws every SUMO step itself: nothing to do here."""
        return None

    def close(self) -> None:
        """End the episode; close SUMO if this env was the last to load it (safe to call twice)."""
        if self._stepper is not None:
            self._stepper.close()
            self._stepper = None
        if _OWNER[0] == id(self):
            self._sim.close()
            _OWNER[0] = 0

    # -- beyond Gymnasium's API ---------------------------------------------------------------------------

    def episode(self) -> Episode:
        """The finished episode (its trace, outcome, initial state), as ``run_episode`` returns it."""
        if self._stepper is None:
            raise SimulationError("no episode has been run; call reset() and step() until it ends")
        return self._stepper.episode()

    def action_index(self, action: RobotAction) -> int:
        """The env's action for a planner's :class:`~sumo_ipl.world.state.RobotAction` (either switch: the
        env's ``switch``, towards the human's lane)."""
        if action.lane_delta:
            action = self._actions[-1]
        try:
            return self._actions.index(action)
        except ValueError:
            raise InputError(f"action {action.value!r} does not exist in {self.scenario.name}; "
                             f"use one of {', '.join(a.value for a in self._actions)}") from None

    # -- the parts ----------------------------------------------------------------------------------------

    def _claim(self) -> None:
        _OWNER[0] = id(self)

    def _running(self) -> EpisodeStepper:
        st = self._stepper
        if st is not None and st.outcome is not None:
            raise SimulationError(f"the episode has ended ({st.outcome}); call reset() to start another")
        if st is None or st.done:
            raise SimulationError("no episode is running; call reset() first")
        if _OWNER[0] != id(self):
            raise SimulationError("another sumo_ipl env in this process has reloaded SUMO (made or reset) "
                                  "since this episode began; libsumo runs one simulation per process: use one "
                                  "env per process (gymnasium.vector.AsyncVectorEnv) and reset() this one")
        return st

    def _observe(self) -> np.ndarray:
        st = self._stepper
        obs = st.observation()
        out = []
        for i, o in enumerate(obs.pairs):
            out += ([o.d_h_m, o.d_r_m, o.v_h_mps, o.v_r_mps] if i == 0 else [o.d_h_m, o.d_r_m, o.v_h_mps])
            out += _history(o.history)
            if i == 0:
                lead = math.isfinite(obs.leader_gap_m)
                out += [obs.ego_lateral_m, obs.ego_lateral_speed_mps,
                        obs.leader_gap_m if lead else LEADER_LOOKAHEAD_M, obs.leader_speed_mps if lead else 0.0,
                        float(lead), st.row * self._dt]
        return np.clip(np.asarray(out, dtype=np.float64), self._low, self._high)

    def _info(self) -> dict[str, Any]:
        st = self._stepper
        info = {"intention": st.intentions[0], "intentions": tuple(st.intentions), "seed": self._seed,
                "decision": st.decision, "time_s": st.row * self._dt, "outcome": st.outcome,
                "planner_observation": st.observation()}
        if st.outcome is not None:
            info["metrics"] = dataclasses.asdict(st.episode().metrics)
        return info


class PlannerPolicy:
    """A planner of the registry (``ipl-g``, ``heuristic``, ...) as a policy of an :class:`IntentionEnv`:
    ``policy(obs, info)`` is the env's action the planner chooses on ``info["planner_observation"]``.
    At each episode's first decision it is reset as ``run_episode`` resets it (the episode's planner
    stream, and the true intentions revealed: only the oracle controls look at them)."""

    def __init__(self, env: gymnasium.Env, planner: str | Planner = "ipl-g", **params):
        self.env = env.unwrapped
        self.planner = make_planner(planner, **params) if isinstance(planner, str) else planner

    def __call__(self, obs: np.ndarray, info: dict[str, Any]) -> int:
        if info["decision"] == 0:
            self.planner.reset(self.env.scenario, episode_streams(info["seed"], len(info["intentions"]))[2])
            self.planner.reveal(*info["intentions"])
        return self.env.action_index(self.planner.plan(info["planner_observation"]).action)


def _check_episode_options(setting: str, intention: str) -> None:
    if setting not in SETTINGS:
        raise InputError(f"unknown setting {setting!r}; use one of {', '.join(SETTINGS)}")
    if intention not in (*INTENTIONS, "random"):
        raise InputError(f"unknown intention {intention!r}; use aggressive, conservative or random")


def _load(spec: str | Path | Scenario, models_dir: str | Path | None) -> Scenario:
    if isinstance(spec, Scenario):
        return spec
    if str(spec) in SHIPPED:
        net = NETWORKS_DIR / f"{spec}.net.xml"
        if not net.is_file():
            raise InputError(f"the shipped scenario {spec!r} is not here ({net} is missing: sumo-ipl installed "
                             "without its source tree); pass scenario='path/to/NAME.scenario.toml'")
        return scenario_io.load(net, models_dir=models_dir)
    return scenario_io.resolve(spec, NETWORKS_DIR, models_dir)


def _actions(sc: Scenario) -> tuple[RobotAction, ...]:
    speed = (RobotAction.ACCELERATE, RobotAction.KEEP, RobotAction.DECELERATE)
    if not sc.lane_switch:
        return speed
    return (*speed, sc.goal_switch)


def _history(history: tuple[tuple[float, float], ...]) -> list[float]:
    """h_t^k as (a_R, a_H) before last, last, and how many are there; 0 for a pair not there yet."""
    pairs = [(0.0, 0.0)] * (HISTORY_LEN - len(history)) + list(history[-HISTORY_LEN:])
    return [x for pair in pairs for x in pair] + [float(len(history))]


def _names(n_humans: int) -> tuple[str, ...]:
    names = list(OBSERVATION)
    for i in range(1, n_humans):
        names += [human_column(f, i) for f in ("d_H_m", "d_R_m", "v_H_mps", *_HISTORY_FIELDS)]
    return tuple(names)


def _path_length_m(path) -> float:
    pts = np.asarray(path.shape, dtype=float)
    return float(np.hypot(*np.diff(pts, axis=0).T).sum()) if len(pts) > 1 else 0.0


def _bounds(sc: Scenario) -> tuple[np.ndarray, np.ndarray]:
    """The observation's low and high bounds (module docstring)."""
    period = sc.decision_period_s
    v_r = sc.ego.max_speed_mps
    lo: list[float] = []
    hi: list[float] = []
    for i, view in enumerate(sc.pairs):
        s_r, s_h = view.conflict.s_ego_m, view.conflict.s_human_m
        d = [(s_h - _path_length_m(view.human_path) - 1.0, s_h + 1.0),
             (s_r - _path_length_m(view.ego_path) - 1.0, s_r + 1.0)]
        v_h = view.human.max_speed_mps
        cars = d + [(0.0, v_h), (0.0, v_r)] if i == 0 else d + [(0.0, v_h)]
        a_r, a_h = v_r / period, v_h / period
        hist = [(-a_r, a_r), (-a_h, a_h)] * HISTORY_LEN + [(0.0, float(HISTORY_LEN))]
        shared = [(-LANE_SWITCH_REQUEST_M, LANE_SWITCH_REQUEST_M), (-SWITCH_SPEED_LAT_MPS, SWITCH_SPEED_LAT_MPS),
                  (0.0, LEADER_LOOKAHEAD_M), (0.0, LEADER_SPEED_MAX_MPS), (0.0, 1.0),
                  (0.0, sc.time_limit_s)] if i == 0 else []
        for a, b in cars + hist + shared:
            lo.append(a)
            hi.append(b)
    return np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64)
