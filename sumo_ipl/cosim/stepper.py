"""One co-simulation episode as an object that is stepped: :class:`EpisodeStepper`.

The loop is observe -> human driver -> ego planner -> apply -> step SUMO -> record. Every
``decision_period_s`` both drivers see the paper's x = (d_H, d_R, v_H, v_R) and the history h_t^k of
the last k realised (a_R, a_H) pairs; their accelerations are held over the period and applied every
SUMO step through :func:`sumo_ipl.world.state.euler_step`, the same rule the planner predicts with. An
episode ends at the goal, at a collision, at the time limit, or when the human car leaves the network
before the ego reaches its goal (``human_left``); every outcome is returned, none dropped.

In lane-switch SUMO runs its sublane model: a switch is a gradual lateral motion towards the human's
lane, speeding up by 1 m/s^2 to the ego's maxSpeedLat, for as long as the planner keeps choosing it (it
keeps its speed meanwhile); any other action moves the ego back to its lane's centre (an abort, as fast as
SUMO's lateral inertia allows). Both drivers see the ego's lateral offset (``Observation.ego_lateral_m``;
the planners also its lateral speed, ``ego_lateral_speed_mps``); the goal is reached when the ego's centre
crosses into the human's lane. The ego's lane ends: a stop there harder than its emergencyDecel is a
collision with the lane's end (``LANE_END``).

Rows and steps
--------------
A trace row is the state after a SUMO step (row 0: right after insertion). :meth:`EpisodeStepper.step`
advances **one SUMO step**: it applies the held accelerations (:meth:`~EpisodeStepper.apply_held`),
steps SUMO, and takes the new row (:meth:`~EpisodeStepper.advance`): its collisions, its state read
and recorded (:meth:`~EpisodeStepper.record_row`), the episode's end if it has come, and, on every
``steps_per_decision``-th row, a decision (:meth:`~EpisodeStepper.decide`, on
:meth:`~EpisodeStepper.observation`). :func:`sumo_ipl.cosim.episode.run_episode` is
``reset`` then ``step`` until ``done``, then :meth:`~EpisodeStepper.episode`.

Attach (not built yet)
----------------------
To drive cars of a simulation whose loop the user owns, an ``attach`` would replace :meth:`reset`'s
loading and insertion by taking over the user's two vehicles (speed mode, subscriptions) and take row
0 as :meth:`reset` does; then, after each of the user's ``simulationStep`` calls, it would call
``advance(collisions)`` with the collisions of that step (which decides once per decision period, on
the rows where one is due) and, unless ``done``, ``apply_held()`` for the user's next step: the same
pieces, in the same order, as :meth:`step`, with the user's ``simulationStep`` in place of ours.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import tempfile
import time
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Sequence

import numpy as np
import pandas as pd

from . import metrics
from ..errors import InputError, SimulationError, VehicleLeft
from ..humans.base import HumanDriver
from ..planners.base import Decision, Planner
from ..world.scenario import InitialState, Scenario, SETTINGS
from .recorder import TraceRecorder
from ..world.sumo import SUBLANE_RESOLUTION_M, CarState, Collision, Sumo, near_columns
from ..world.state import (HISTORY_LEN, INTENTIONS, LEADER_LOOKAHEAD_M, Observation, RobotAction, euler_step,
                           follow_accel_cap_mps2, human_column, human_role, stopped_too_hard)

OUTCOMES = ("goal", "collision", "timeout", "human_left")
#: ``collision_with`` of an ego that reached the end of its lane (lane-switch) faster than its vType's
#: emergencyDecel could stop it there: it ran out of road, a collision with the lane's end.
LANE_END = "lane_end"
#: Lateral distance [m] asked for at every step of a switch: more than a lane, so SUMO moves the car at
#: its maxSpeedLat until its centre is in the next lane (the goal).
LANE_SWITCH_REQUEST_M = 4.0
#: Other cars within this distance [m] of the ego are "in reach": their TMTC to the ego counts for the
#: near-miss. Two cars closing at up to 40 m/s (e.g. 72 km/h each, head-on) cover 50 m less their two
#: car lengths in about a second: any car further away cannot bring TMTC under the 1 s threshold then.
NEAR_RADIUS_M = 50.0

OnDecision = Callable[[Sumo, Observation, Decision], None]


@dataclass(frozen=True)
class Episode:
    """One finished episode: its trace, how it ended, and what it started from."""

    trace: pd.DataFrame
    outcome: str
    intention: str
    initial: InitialState
    seed: int
    setting: str
    planner: str
    human: str
    intentions: tuple[str, ...] = ()  # every human's, the first's first (= ``intention``)
    human_params: dict = field(default_factory=dict)  # HumanDriver.params(): what it drove with beyond its name

    @property
    def metrics(self) -> metrics.EpisodeMetrics:
        """T(goal), min TMTC, near-miss and collision of the trace (its TMTC column, not recomputed)."""
        return metrics.summarize(self.trace, tmtc=self.trace["tmtc_s"])


def episode_streams(seed: int, n_humans: int = 1) -> tuple[np.random.Generator, list[np.random.Generator],
                                                            np.random.Generator]:
    """Independent random streams from one seed: initial state and intentions, one per human (the
    further humans' spawned from the first's, so one human draws exactly what it always drew), planner."""
    init, human, planner = np.random.SeedSequence(seed).spawn(3)
    humans = [np.random.default_rng(human), *(np.random.default_rng(s) for s in human.spawn(n_humans - 1))]
    return np.random.default_rng(init), humans, np.random.default_rng(planner)


class EpisodeStepper:
    """One episode of ``planner`` (the ego) against copies of ``human`` (one per human of the scenario),
    stepped one SUMO step at a time: :meth:`reset`, :meth:`step` until :attr:`done`, :meth:`episode`,
    :meth:`close` (also as a context manager).

    ``sim`` is a running :class:`~sumo_ipl.world.sumo.Sumo` to reuse (one per process; it is left running
    on :meth:`close`); without it the stepper makes its own and closes it on :meth:`close`.
    ``sumo_args`` are extra SUMO options; ``ssm`` adds SUMO's own TTC (its SSM device) as the trace column
    ``ssm_ttc_s`` (SUMO is closed by :meth:`episode`, so that the device writes its output);
    ``on_decision`` is called after every decision (e.g. to colour the cars in sumo-gui).

    The current row's state is in plain attributes: :attr:`row` (SUMO steps since insertion),
    :attr:`decision` (the latest decision's number, -1 before the first), :attr:`ego_state` and
    :attr:`human_states` (SUMO's :class:`~sumo_ipl.world.sumo.CarState` of each car), :attr:`distances`
    (each human's (d_H, d_R) [m]), :attr:`at_goal`, :attr:`lateral_m` (the ego's offset towards the human's
    lane), :attr:`leader` and :attr:`human_leaders` ((gap [m], speed [m/s]) of the car ahead, or None),
    :attr:`outcome` (None while the episode runs).
    """

    def __init__(self, scenario: Scenario, planner: Planner, human: HumanDriver, *, sim: Sumo | None = None,
                 sumo_args: tuple[str, ...] = (), ssm: bool = False, on_decision: OnDecision | None = None,
                 warmup_s: float = 0.0):
        self.scenario, self.planner, self.human = scenario, planner, human
        self.warmup_s = check_warmup(warmup_s, scenario)
        #: the background cars removed from the ego's or a human's insertion spot after the warm-up
        self.blockers_removed: tuple[str, ...] = ()
        self._warm_steps, self._t_insert = 0, 0.0
        self.sim, self._owns_sim = sim or Sumo(), sim is None
        self.sumo_args, self.ssm, self.on_decision = tuple(sumo_args), ssm, on_decision
        Sumo.refuse_options(self.sumo_args, ssm, scenario.lane_switch)  # (a script's, as the CLI's)
        self._views = scenario.pairs
        self._ego = scenario.ego
        self._cars = [v.human for v in self._views]
        self._human_ids = tuple(c.id for c in self._cars)  # the cars the planner's intention model is about
        self._human_index = {h: i for i, h in enumerate(self._human_ids)}
        self._roles = [human_role(i) for i in range(len(self._views))]
        self._dt = scenario.step_length_s
        self._spd = scenario.steps_per_decision
        self._period_s = self._spd * self._dt
        self._max_steps = round(scenario.time_limit_s / self._dt)
        # what every step reads, looked up once
        self._lane_switch, self._target_lane = scenario.lane_switch, scenario.target_lane_index
        self._ego_lane, self._v_max_r = self._ego.depart_lane, self._ego.max_speed_mps
        self._live = self._closed = False  # an episode is running / the stepper is closed
        self._ssm_dir: tempfile.TemporaryDirectory | None = None
        self._episode: Episode | None = None
        self.outcome: str | None = None
        self.ego_state: CarState | None = None

    # -- an episode's life -------------------------------------------------------------------------------

    def reset(self, seed: int = 0, *, setting: str = "safe", intention: str | Sequence[str] = "random",
              initial: InitialState | None = None, warmup_s: float | None = None) -> None:
        """Start an episode: draw its intentions and initial state from ``seed`` (unless ``initial`` is
        given), (re)load SUMO, insert the cars, and take row 0 (the first decision). ``intention`` is one
        name for every human, ``random`` (each drawn with probability 1/2), or one name per human.
        ``warmup_s`` (default: the stepper's) runs the route file's other demand that long first, and the
        cars are inserted into that live traffic (docs/episodes.md, "Traffic around the ego: warm-up")."""
        if self._closed:
            raise SimulationError("this episode stepper is closed; make a new EpisodeStepper")
        if warmup_s is not None:
            self.warmup_s = check_warmup(warmup_s, self.scenario)
        self._live, self._episode, self.outcome = False, None, None
        self._release_ssm()
        human_rngs, planner_rng = self._draw_start(seed, setting, intention, initial)
        self._load_sumo(seed)
        self._insert_cars()
        self._reset_drivers(human_rngs, planner_rng)
        self._reset_loop_state()
        self._live = True
        self._take_row()

    @property
    def done(self) -> bool:
        """The episode has ended (:attr:`outcome` says how), or none is running."""
        return not self._live or self.outcome is not None

    def step(self) -> None:
        """Advance the episode by **one SUMO step**: apply the held accelerations, step SUMO, take the new
        row (deciding on it if a decision period begins there). Raises SimulationError once :attr:`done`."""
        self._require_running()
        try:
            self.apply_held()
            self.advance(self.sim.step())
        except BaseException:
            self._live = False  # an episode broken off mid-step cannot be continued
            raise

    def run(self) -> Episode:
        """:meth:`step` until :attr:`done`; the finished :meth:`episode`."""
        while not self.done:
            self.step()
        return self.episode()

    @property
    def drivers(self) -> tuple[HumanDriver, ...]:
        """This episode's human drivers, one per human in order: ``human`` itself, then a copy of it for
        each further human (each with its own random stream and intention)."""
        return tuple(self._drivers)

    def episode(self) -> Episode:
        """The finished episode: its trace (with the columns derived from the whole of it) and outcome."""
        if self._episode is None:
            if self.outcome is None:
                raise SimulationError("the episode has not ended yet; step() until done, then ask for it")
            self._episode = Episode(self._trace(), self.outcome, self.intentions[0], self.initial, self.seed,
                                    self.setting, self.planner.name, self.human.name, self.intentions,
                                    self.human.params())
        return self._episode

    def close(self) -> None:
        """End the stepper: remove the SSM output, close SUMO if the stepper started it (safe to call twice)."""
        if self._closed:
            return
        self._closed, self._live = True, False
        self._release_ssm()
        if self._owns_sim:
            self.sim.close()

    def __enter__(self) -> EpisodeStepper:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # -- the pieces of a step (also what an attach mode would call) ------------------------------------

    def apply_held(self) -> None:
        """Apply the held accelerations for one SUMO step from the current row: the ego's a_R through
        euler_step (capped behind a leader for a gap-keeping planner; its lateral move in lane-switch, and its
        lane's end: stopped there harder than its emergencyDecel, it collides with it), the policy-driven
        humans' a_H likewise (capped behind their own leaders); recorded in the row."""
        sim, e, ego_id, dt = self.sim, self.ego_state, self._ego.id, self._dt
        if self._lane_delta:  # towards the human's lane while switching ...
            sim.move_lateral(ego_id, self._lane_delta * LANE_SWITCH_REQUEST_M)
        elif self._lat_raw_m != 0.0:  # ... else back to the lane's centre (an abort)
            sim.move_lateral(ego_id, -self._lat_raw_m)
        room = self.distances[0][1] if (self._lane_switch and e.lane_index == self._ego_lane) else math.inf
        accel = self._accel_cmd
        if self.leader is not None and self._keeps_gap:  # the planner keeps a safe gap behind the car ahead
            accel = min(accel, float(follow_accel_cap_mps2(self.leader[0], e.speed_mps, self.leader[1], dt,
                                                              self._ego.decel_mps2, self._ego.emergency_decel_mps2)))
        v_r, _ = euler_step(e.speed_mps, accel, dt, self._v_max_r, room)
        a_r = (v_r - e.speed_mps) / dt
        if stopped_too_hard(e.speed_mps, v_r, dt, self._ego.emergency_decel_mps2) and not self.collided:
            self.collided, self.collided_with = True, LANE_END  # (stopped there; the episode ends on this step)
        sim.set_accel(ego_id, a_r, dt)
        if self.human.external:
            self.rec.act(self._action_name, a_r, *self._apply_humans(),
                         [math.inf if hl is None else hl[0] for hl in self.human_leaders])
        else:  # (SUMO drives the humans: a_H NaN)
            self.rec.act(self._action_name, a_r)

    def advance(self, collisions: Sequence[Collision]) -> None:
        """Take the row after a SUMO step: its ``collisions`` (any contact of the ego ends the episode,
        with whomever it was; any other is recorded), then the row itself, as :meth:`step` does."""
        self.note_collisions(collisions)
        self.row += 1
        self._take_row()

    def note_collisions(self, collisions: Sequence[Collision]) -> None:
        """Note the collisions SUMO detected in the step just taken (before its row is taken)."""
        ego_id = self._ego.id
        for c in collisions:
            if ego_id in (c.collider, c.victim):
                if not self.collided:
                    self.collided, self.collided_with = True, c.victim if c.collider == ego_id else c.collider
            else:  # any other contact is recorded (SUMO keeps the cars: collision.action warn)
                self._contacts.setdefault(self.rec.rows, []).append(f"{c.collider}>{c.victim}")

    def observation(self) -> Observation:
        """What both drivers see on this row: x = (d_H, d_R, v_H, v_R) and h_t^k of the first human, with
        the further humans' views in ``others``. On a decision row, exactly what the planner was given."""
        if self.ego_state is None:
            raise SimulationError("no episode has been started; call reset() first")
        return _combined(self._pair_observations())

    def decide(self) -> Decision:
        """A decision on this row: close the period just ended (its realised mean (a_R, a_H) join h_t^k),
        ask the planner for a_R and each policy-driven human for its a_H, and hold them for the next
        period; the planner's numbers (and its time) go into the row."""
        self._close_period()
        pairs = self._pair_observations()
        obs = _combined(pairs)
        t0 = time.perf_counter()
        chosen = self.planner.plan(obs)
        plan_time = time.perf_counter() - t0
        self._hold(chosen.action)
        if self.human.external:
            self._a_h = [d.act(o) for d, o in zip(self._drivers, pairs)]
        if self._lane_delta:
            _check_switch(self.scenario, self.planner, self.ego_state.lane_index + self._lane_delta)
        if self.on_decision is not None:
            self.on_decision(self.sim, obs, chosen)
        self.rec.decided({"plan_time_s": plan_time, **chosen.info})
        return chosen

    def hold(self, action: RobotAction) -> None:
        """Replace the ego's action held for the decision period that starts on this row (call it after
        the decision, before the period's first :meth:`apply_held`): for a caller that chooses the action
        itself once it has seen the decision row, e.g. a Gymnasium environment (:mod:`sumo_ipl.envs`)."""
        self._require_running()
        self._hold(action)
        if self._lane_delta:
            _check_switch(self.scenario, self.planner, self.ego_state.lane_index + self._lane_delta)

    def record_row(self, deciding: bool) -> None:
        """Start the trace row of the current state (numbered with the decision it belongs to), with
        SUMO's snapshot of the background cars near the ego."""
        self.rec.state(self.decision + 1 if deciding else max(self.decision, 0), self.ego_state,
                       self.human_states, self.distances, self.lateral_m, self.collided, self.at_goal)
        if self._background:
            self._near.append(self.sim.near(self._ego.id))

    # -- reset's parts ------------------------------------------------------------------------------

    def _draw_start(self, seed: int, setting: str, intention: str | Sequence[str],
                    initial: InitialState | None) -> tuple[list[np.random.Generator], np.random.Generator]:
        """Check the arguments, draw the intentions and the initial state (the first human's intention,
        then the state, then the others': one human draws as ever); give the drivers' and planner's streams."""
        n = len(self._views)
        wanted = (intention,) * n if isinstance(intention, str) else tuple(intention)
        if setting not in SETTINGS:
            raise InputError(f"unknown setting {setting!r}; use one of {', '.join(SETTINGS)}")
        if len(wanted) != n:  # (one name is one for every human)
            raise InputError(f"{len(wanted)} intentions given for the {n} human(s) of {self.scenario.name}; give one "
                             f"per human, or one for all")
        if any(i not in (*INTENTIONS, "random") for i in wanted):
            raise InputError(f"unknown intention {intention!r}; use aggressive, conservative or random"
                             + (f", or one per human ({n})" if n > 1 else ""))
        if not 0 <= seed < 2**31:
            raise InputError(f"seed {seed} is out of range; use 0 <= seed < 2**31")
        init_rng, human_rngs, planner_rng = episode_streams(seed, n)

        def draw(i: int) -> str:
            return INTENTIONS[int(init_rng.integers(len(INTENTIONS)))] if wanted[i] == "random" else wanted[i]

        first = draw(0)
        if initial is not None and len(initial.others) != n - 1:
            raise InputError(f"the initial state gives {len(initial.others)} further human(s), scenario "
                             f"{self.scenario.name} has {n - 1}; give one (d_H, v_H) per further human in "
                             "InitialState.others")
        self.seed, self.setting = seed, setting
        self.initial = initial or self.scenario.sample(setting, init_rng)
        self.intentions = (first, *(draw(i) for i in range(1, n)))
        self._states = [self.scenario.pair_state(self.initial, i) for i in range(n)]
        self._pos_r = self.scenario.depart_pos_m(self._states[0])[0]
        self._drivers = [self.human, *(copy.deepcopy(self.human) for _ in self._views[1:])]
        return human_rngs, planner_rng

    def _load_sumo(self, seed: int) -> None:
        """(Re)load SUMO on the scenario's files (sublane model in lane-switch, the SSM device if asked)."""
        sc, sumo_args = self.scenario, self.sumo_args
        if sc.lane_switch:
            sumo_args = ("--lateral-resolution", repr(SUBLANE_RESOLUTION_M), *sumo_args)
        self._ssm_dir = tempfile.TemporaryDirectory(prefix="sumo-ipl-ssm-") if self.ssm else None
        self._ssm_file = str(Path(self._ssm_dir.name) / "ssm.xml") if self._ssm_dir else ""
        if self._ssm_dir:
            sumo_args = (*sumo_args, *Sumo.ssm_options(sc.ego.id, self._ssm_file))
        self.sim.load(str(sc.network_path), str(sc.routes_path), sc.step_length_s, seed, sumo_args)
        self._warm_steps = round(self.warmup_s / sc.step_length_s)
        if self._warm_steps:  # the user's demand runs first; ours is kept out of it (inserted below)
            self.sim.warm_up(self._warm_steps, (sc.ego.id, *self._human_ids))
        self._t_insert = self.sim.time_s()  # (0 but after a warm-up or a loaded --load-state)

    def _insert_cars(self) -> None:
        """Insert the ego and the humans at the initial state, step once, check they departed, take control
        of them (the humans only when policy-driven) and watch them (and the background near the ego)."""
        sim, ego = self.sim, self._ego
        self.blockers_removed = ()
        if self._t_insert:  # into live traffic (a warm-up, a loaded state): a background car in an insertion spot is removed
            spots = [(ego, self._pos_r, self.initial.v_R_mps),
                     *((car, v.depart_pos_m(st)[1], st.v_H_mps) for v, car, st in zip(self._views, self._cars,
                                                                                     self._states))]
            self.blockers_removed = tuple(b for car, pos, speed in spots for b in sim.clear_spot(
                car.edges[0], car.depart_lane, pos, car.length_m, speed, keep=(ego.id, *self._human_ids)))
        sim.insert(ego.id, ego.edges, ego.vtype, ego.depart_lane, self._pos_r, self.initial.v_R_mps)
        for v, car, d, it, st in zip(self._views, self._cars, self._drivers, self.intentions, self._states):
            sim.insert(car.id, car.edges, d.vtype(v, it), car.depart_lane, v.depart_pos_m(st)[1], st.v_H_mps)
        sim.step()
        sim.check_departed(ego.id, *self._human_ids)
        sim.take_control(ego.id)
        if self.human.external:
            for car in self._cars:
                sim.take_control(car.id)
        sim.watch(ego.id, *self._human_ids)
        # every other vehicle of the route file is background traffic, driven by SUMO: watched near the ego
        self._background = sim.expected_others(ego.id, *self._human_ids) > 0
        if self._background:
            sim.watch_near(ego.id, NEAR_RADIUS_M)

    def _reset_drivers(self, human_rngs: list[np.random.Generator], planner_rng: np.random.Generator) -> None:
        """Reset the planner (and reveal the intentions to those that may know them) and every human driver."""
        self.planner.reset(self.scenario, planner_rng)
        self.planner.reveal(*self.intentions)
        for v, d, it, rng in zip(self._views, self._drivers, self.intentions, human_rngs):
            d.reset(v, it, rng)

    def _reset_loop_state(self) -> None:
        """The state the loop carries from row to row, as at row 0: empty histories, KEEP held, no contact."""
        n = len(self._views)
        self.row, self.decision = 0, -1
        self._histories: list[deque[tuple[float, float]]] = [deque(maxlen=HISTORY_LEN) for _ in range(n)]
        self.rec = TraceRecorder(self._dt, {"ego": self._ego, **dict(zip(self._roles, self._cars))}, self.intentions)
        self._near: list = []  # background: SUMO's snapshot of the cars near the ego, one per row
        self._hold(RobotAction.KEEP)
        self._a_h = [math.nan] * n
        self._v_at_decision = (self.initial.v_R_mps, *(st.v_H_mps for st in self._states))
        self.collided, self.collided_with = False, ""
        self._contacts: dict[int, list[str]] = {}  # row -> the collisions without the ego in the step before it
        self._gone = [False] * n  # a human that left the network after passing its conflict
        self._left_at = [math.inf] * n  # ... from this row on
        self.ego_state: CarState | None = None
        self.human_states: list[CarState] = []
        self.distances: list[tuple[float, float]] = []
        self.at_goal, self.lateral_m, self._lat_raw_m, self._toward = False, 0.0, 0.0, 0
        self.leader: tuple[float, float] | None = None
        self.human_leaders: list[tuple[float, float] | None] = [None] * n
        self._keeps_gap = self.planner.keeps_gap
        # a policy-driven human keeps a safe gap behind the car ahead (another human or background traffic;
        # the ego only once it has passed that human's point: before, the ego is the intention model's
        # business), as the ego does: possible only with other cars around, or where the paths merge
        self._humans_follow = self.human.external and (n > 1 or self._background or any(v.merges for v in self._views))

    # -- a step's parts -----------------------------------------------------------------------------

    def _take_row(self) -> None:
        """Read the current row from SUMO and record it; end the episode there, or decide if one is due."""
        if not self._read_state():  # a human drove off the end of its route before its conflict: no goal
            self.outcome = "human_left"
            self.rec.no_action()
            return
        ended = self.collided or self.at_goal or self.row == self._max_steps
        deciding = not ended and self.row % self._spd == 0
        self.record_row(deciding)
        self._read_leader(deciding)
        if ended:
            self.outcome = "collision" if self.collided else "goal" if self.at_goal else "timeout"
            self.rec.act("", math.nan)
            return
        self._read_human_leaders()
        if deciding:
            self.decide()

    def _read_state(self) -> bool:
        """Read both cars: the ego's and every human's CarState, each human's (d_H, d_R) along its path,
        the goal, and the ego's lateral offset; False if a human left before its conflict."""
        sim, ego_id = self.sim, self._ego.id
        self.ego_state = e = sim.read(ego_id)
        hs = _read_humans(sim, self._cars, self.human_states, self._gone, self._views,
                          self.distances if self.row else None, self.rec.rows, self._left_at)
        if hs is None:
            return False
        self.human_states = hs
        self.distances = dist = [v.distances(e.lane_id, e.lane_pos_m, h.lane_id, h.lane_pos_m)
                                 for v, h in zip(self._views, hs)]
        self.at_goal = all([v.at_goal(d_r, e.lane_index) for v, (_, d_r) in zip(self._views, dist)])
        lat_m = sim.lateral_m(ego_id) if self._lane_switch else 0.0  # (read only where a switch exists)
        self._lat_raw_m = lat_m
        toward = self._target_lane - e.lane_index  # lane-switch: +1 left, -1 right, 0 there
        self._toward = toward if self._lane_switch and toward in (-1, 1) else 0
        self.lateral_m = lat_m * self._toward
        return True

    def _read_leader(self, deciding: bool) -> None:
        """The car ahead of the ego on its route: background traffic, or a human once its front has passed
        its point (before, the human is the intention model's business, not a leader; after, a car ahead
        like any other, e.g. the one the ego merges behind -- the rule by which the ego leads a human,
        :meth:`_read_human_leaders`, the other way round). In lane-switch, once the human is clear ahead
        (``Scenario.human_passed``). Read for the observation, and on every row for a gap-keeping planner."""
        self.leader = None
        if deciding or self._keeps_gap:
            found = self.sim.leader(self._ego.id, LEADER_LOOKAHEAD_M)
            if found is None:
                return
            i = self._human_index.get(found[0])
            if i is None or self._ahead_of_ego(i):
                self.leader = (found[1], self.sim.speed_mps(found[0]))

    def _ahead_of_ego(self, i: int) -> bool:
        """Is human ``i`` a car ahead of the ego (its front past its point; lane-switch: clear ahead)?"""
        d_h, d_r = self.distances[i]
        return self._views[i].human_passed(d_h, d_r) if self._lane_switch else d_h < 0

    def _read_human_leaders(self) -> None:
        """The car ahead of each policy-driven human still in the network, else None: another human or
        background traffic, or the ego once the ego's front has passed that human's point (it merged ahead:
        a car ahead like any other, as a passed human is for the ego), never the ego before."""
        follow, sim, ego_id = self._humans_follow, self.sim, self._ego.id
        self.human_leaders = [_leader(sim, car.id, ego_id, d_r < 0) if follow and not away else None
                              for car, away, (_, d_r) in zip(self._cars, self._gone, self.distances)]

    def _close_period(self) -> None:
        """The realised mean accelerations (a_R, a_H) of the period just ended join each human's h_t^k (a
        lane switch held over it in front of that human as the claim it is, :meth:`RobotAction.history_mps2`);
        the next decision's number and the speeds and distances it starts from."""
        e, hs, period = self.ego_state, self.human_states, self._period_s
        if self.decision >= 0:
            a_r_seen = (e.speed_mps - self._v_at_decision[0]) / period
            for hist, h, v0, (d_h, d_r) in zip(self._histories, hs, self._v_at_decision[1:], self._d_at_decision):
                hist.append((self.action.history_mps2(a_r_seen, d_h, d_r), (h.speed_mps - v0) / period))
        self.decision += 1
        self._v_at_decision = (e.speed_mps, *(h.speed_mps for h in hs))
        self._d_at_decision = tuple(self.distances)

    def _pair_observations(self) -> list[Observation]:
        """One (ego, human) Observation per human: x = (d_H, d_R, v_H, v_R), h_t^k, lanes, the leaders."""
        e, t = self.ego_state, self.row * self._dt
        lead = {} if self.leader is None else {"leader_gap_m": self.leader[0], "leader_speed_mps": self.leader[1]}
        # the lateral speed only the planners read: taken when an observation is made, not every step
        lat_v = self.sim.lateral_speed_mps(self._ego.id) * self._toward if self._toward else 0.0
        return [Observation(t, d_h, d_r, h.speed_mps, e.speed_mps, tuple(hist), e.lane_index, h.lane_index,
                            v.human_passed(d_h, d_r), self.at_goal, self.decision, self.lateral_m,
                            ego_lateral_speed_mps=lat_v, **lead,
                            **({} if hl is None else {"human_leader_gap_m": hl[0], "human_leader_speed_mps": hl[1]}))
                for v, h, (d_h, d_r), hist, hl in zip(self._views, self.human_states, self.distances,
                                                      self._histories, self.human_leaders)]

    def _hold(self, action: RobotAction) -> None:
        """Hold the ego's action until the next decision: its acceleration, lane move and name."""
        self.action = action
        self._accel_cmd, self._lane_delta = action.accel_mps2(self._ego), action.lane_delta
        self._action_name = action.value

    def _apply_humans(self) -> tuple[list[float], list[bool]]:
        """Apply each policy-driven human's held a_H for one SUMO step (through euler_step, capped behind
        its leader); NaN for a human that has left. Returns the accelerations applied, and for each human
        whether its leader held it back (the cap left it slower than its own a_H would have)."""
        sim, dt = self.sim, self._dt
        applied: list[float] = []
        held: list[bool] = []
        for car, h, a, away, hl in zip(self._cars, self.human_states, self._a_h, self._gone, self.human_leaders):
            if away:
                applied.append(math.nan)
                held.append(False)
                continue
            v = v_own = euler_step(h.speed_mps, a, dt, car.max_speed_mps)[0]
            if hl is not None:
                cap = float(follow_accel_cap_mps2(hl[0], h.speed_mps, hl[1], dt, car.decel_mps2,
                                                  car.emergency_decel_mps2))
                if cap < a:
                    v = euler_step(h.speed_mps, cap, dt, car.max_speed_mps)[0]
            held.append(v < v_own)
            applied.append((v - h.speed_mps) / dt)
            sim.set_accel(car.id, applied[-1], dt)
        return applied, held

    def _require_running(self) -> None:
        if self._closed:
            raise SimulationError("this episode stepper is closed; make a new EpisodeStepper")
        if self.outcome is not None:
            raise SimulationError(f"the episode has ended ({self.outcome} at row {self.row}); "
                                  "call reset() to start another")
        if not self._live:
            raise SimulationError("no episode is running (none was started, or one failed); call reset()")

    def _release_ssm(self) -> None:
        if self._ssm_dir is not None:
            self._ssm_dir.cleanup()
            self._ssm_dir = None

    # -- the trace ----------------------------------------------------------------------------------

    def _trace(self) -> pd.DataFrame:
        """The recorded columns and those derived from the whole episode, as one DataFrame."""
        cols = self.rec.columns()  # (cheaper than adding columns to a DataFrame)
        rows, ego_id = self.rec.rows, self._ego.id
        for i, v in enumerate(self._views):  # TMTC to each human along the paths: tmtc_s, tmtc_s_human2, ...
            tmtc = metrics.tmtc_of_columns(cols, v.tracks, human=self._roles[i])
            present = np.arange(rows) < self._left_at[i]
            cols[f"{self._roles[i]}_left"] = ~present  # it has left the network (after its conflict): no longer there
            cols[human_column("tmtc_s", i)] = np.where(present, tmtc, np.inf)
        cols["nearest_id"], cols["nearest_tmtc_s"] = metrics.nearest_of_columns(
            cols, near_columns(self._near[:rows], (ego_id, *self._human_ids)), rows)
        cols["collision_with"] = np.where(np.asarray(cols["collision"], dtype=bool), self.collided_with, "")
        cols["collisions_other"] = [";".join(self._contacts.get(r, ())) for r in range(rows)]
        if self._ssm_dir:
            with self._ssm_dir:
                ttc = self.sim.ssm_ttc(self._ssm_file, ego_id, self._cars[0].id)
            self._ssm_dir = None
            t0 = self._t_insert  # (SSM's times are SUMO's: after a warm-up or a loaded state, not the trace's)
            cols["ssm_ttc_s"] = [ttc.get(round(t + t0, 6) if t0 else round(t, 6), math.nan) for t in cols["time_s"]]
        return pd.DataFrame(cols, copy=False)  # (the arrays are this frame's own)


#: The longest warm-up [s] taken (a day of the user's demand).
MAX_WARMUP_S = 86_400.0


def check_warmup(warmup_s: float, scenario: Scenario) -> float:
    """A warm-up [s] that is a whole number of the scenario's steps in 0..MAX_WARMUP_S (an InputError if not)."""
    try:
        w = float(warmup_s)
    except (TypeError, ValueError):
        raise InputError(f"warm-up {warmup_s!r} is not a number of seconds; give e.g. --begin 60") from None
    if not (math.isfinite(w) and 0.0 <= w <= MAX_WARMUP_S):
        raise InputError(f"warm-up {warmup_s!r} s is out of range 0..{MAX_WARMUP_S:g} s; give e.g. --begin 60")
    steps = round(w / scenario.step_length_s)
    if abs(steps * scenario.step_length_s - w) > 1e-6:
        raise InputError(f"warm-up {w:g} s is not a whole number of scenario {scenario.name}'s "
                         f"{scenario.step_length_s:g} s steps; give a multiple of {scenario.step_length_s:g} s")
    return w


def _combined(pairs: list[Observation]) -> Observation:
    """The first human's view with the further humans' in ``others``."""
    return dataclasses.replace(pairs[0], others=tuple(pairs[1:])) if len(pairs) > 1 else pairs[0]


def _leader(sim: Sumo, vehicle_id: str, ego_id: str, ego_passed: bool) -> tuple[float, float] | None:
    """(bumper gap [m], speed [m/s]) of the car ahead of a human on its route within LEADER_LOOKAHEAD_M,
    unless that is the ego before it has passed the human's point (until then its interaction with the
    human is the intention model's); else None."""
    found = sim.leader(vehicle_id, LEADER_LOOKAHEAD_M)
    if found is None or (found[0] == ego_id and not ego_passed):
        return None
    return found[1], sim.speed_mps(found[0])


def _read_humans(sim: Sumo, cars, last: list, gone: list[bool], views, dist, row: int, left_at: list[float]):
    """Every human's state now; a human that has left the network after passing its conflict stays where it
    left, at rest (``gone``, and ``left_at`` its first such row), one that left before it: None."""
    out = []
    for i, car in enumerate(cars):
        if not gone[i]:
            try:
                out.append(sim.read(car.id))
                continue
            except VehicleLeft:
                if dist is None or not views[i].human_passed(*dist[i]):
                    return None
                gone[i], left_at[i] = True, row
        out.append(last[i]._replace(speed_mps=0.0, accel_mps2=0.0))
    return out


def _check_switch(scenario: Scenario, planner: Planner, lane_index: int) -> None:
    if not scenario.lane_switch or not 0 <= lane_index < scenario.ego_start_lanes:
        raise SimulationError(f"planner {planner.name!r} asked for lane {lane_index}, which this "
                              f"scenario ({scenario.name}) does not offer; fix the planner's action set")
