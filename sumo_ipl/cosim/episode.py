"""The co-simulation loop: observe -> human driver -> ego planner -> apply -> step SUMO -> record.

Every ``decision_period_s`` both drivers see the paper's x = (d_H, d_R, v_H, v_R) and the last k
realised (a_R, a_H) pairs; their accelerations are held over the period and applied every SUMO step
through :func:`sumo_ipl.world.state.euler_step`, the same rule the planner predicts with. An episode ends
at the goal, at a collision, at the time limit, or when the human car leaves the network before the
ego reaches its goal (``human_left``); every outcome is returned, none dropped.

In lane-switch SUMO runs its sublane model: a switch is a gradual lateral motion towards the human's
lane at the ego's maxSpeedLat for as long as the planner keeps choosing it (it keeps its speed
meanwhile); any other action moves the ego back to its lane's centre (an abort). Both drivers see the
ego's lateral offset (``Observation.ego_lateral_m``); the goal is reached when the ego's centre
crosses into the human's lane.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import tempfile
import time
from collections import deque
from dataclasses import dataclass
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
from ..world.sumo import SUBLANE_RESOLUTION_M, Sumo, near_columns
from ..world.state import (HISTORY_LEN, INTENTIONS, LEADER_LOOKAHEAD_M, Observation, RobotAction, euler_step,
                           follow_accel_cap_mps2, human_column, human_role)

OUTCOMES = ("goal", "collision", "timeout", "human_left")
#: Lateral distance [m] asked for at every step of a switch: more than a lane, so SUMO moves the car at
#: its maxSpeedLat until its centre is in the next lane (the goal).
LANE_SWITCH_REQUEST_M = 4.0
#: Other cars within this distance [m] of the ego are "in reach": their TMTC to the ego counts for the
#: near-miss. Two cars closing at up to 40 m/s (e.g. 72 km/h each, head-on) cover 50 m less their two
#: car lengths in about a second: any car further away cannot bring TMTC under the 1 s threshold then.
NEAR_RADIUS_M = 50.0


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


def run_episode(scenario: Scenario, planner: Planner, human: HumanDriver, *, setting: str = "safe",
                intention: str | Sequence[str] = "random", seed: int = 0, initial: InitialState | None = None,
                sim: Sumo | None = None, sumo_args: tuple[str, ...] = (), ssm: bool = False,
                on_decision: Callable[[Sumo, Observation, Decision], None] | None = None) -> Episode:
    """Run one episode in SUMO and return it.

    Every human of the scenario (``Scenario.pairs``) is driven by its own copy of ``human``, with its
    own random stream and intention: ``intention`` is one name for all of them, ``random`` (each drawn
    with probability 1/2), or one name per human. ``sim`` reuses a running SUMO (one per process);
    ``sumo_args`` are extra SUMO options; ``ssm`` adds SUMO's own TTC (its SSM device) as the trace
    column ``ssm_ttc_s`` (SUMO is closed after the episode, so that the device writes its output);
    ``on_decision`` is called after every decision (e.g. to colour the cars in sumo-gui).
    """
    views = scenario.pairs
    wanted = (intention,) * len(views) if isinstance(intention, str) else tuple(intention)
    if setting not in SETTINGS:
        raise InputError(f"unknown setting {setting!r}; use one of {', '.join(SETTINGS)}")
    if len(wanted) != len(views) or any(i not in (*INTENTIONS, "random") for i in wanted):
        raise InputError(f"unknown intention {intention!r}; use aggressive, conservative or random"
                         + (f", or one per human ({len(views)})" if len(views) > 1 else ""))
    if not 0 <= seed < 2**31:
        raise InputError(f"seed {seed} is out of range; use 0 <= seed < 2**31")
    init_rng, human_rngs, planner_rng = episode_streams(seed, len(views))

    def draw(i: int) -> str:
        return INTENTIONS[int(init_rng.integers(len(INTENTIONS)))] if wanted[i] == "random" else wanted[i]

    first = draw(0)  # (the first human's intention, then the state, then the others': one human as ever)
    if initial is not None and len(initial.others) != len(views) - 1:
        raise InputError(f"the initial state gives {len(initial.others)} further human(s), scenario {scenario.name} "
                         f"has {len(views) - 1}; give one (d_H, v_H) per further human in InitialState.others")
    initial = initial or scenario.sample(setting, init_rng)
    intentions = (first, *(draw(i) for i in range(1, len(views))))
    states = [scenario.pair_state(initial, i) for i in range(len(views))]
    pos_r = scenario.depart_pos_m(states[0])[0]
    drivers = [human, *(copy.deepcopy(human) for _ in views[1:])]

    sim = sim or Sumo()
    ego = scenario.ego
    cars = [v.human for v in views]
    humans = tuple(c.id for c in cars)  # the cars the planner's intention model is about
    roles = [human_role(i) for i in range(len(views))]
    if scenario.lane_switch:
        sumo_args = ("--lateral-resolution", repr(SUBLANE_RESOLUTION_M), *sumo_args)
    ssm_dir = tempfile.TemporaryDirectory(prefix="sumo-ipl-ssm-") if ssm else None
    ssm_file = str(Path(ssm_dir.name) / "ssm.xml") if ssm_dir else ""
    if ssm_dir:
        sumo_args = (*sumo_args, *Sumo.ssm_options(scenario.ego.id, ssm_file))
    sim.load(str(scenario.network_path), str(scenario.routes_path), scenario.step_length_s, seed, sumo_args)
    sim.insert(ego.id, ego.edges, ego.vtype, ego.depart_lane, pos_r, initial.v_R_mps)
    for v, car, d, it, st in zip(views, cars, drivers, intentions, states):
        sim.insert(car.id, car.edges, d.vtype(v, it), car.depart_lane, v.depart_pos_m(st)[1], st.v_H_mps)
    sim.step()
    sim.check_departed(ego.id, *humans)
    sim.take_control(ego.id)
    if human.external:
        for car in cars:
            sim.take_control(car.id)
    sim.watch(ego.id, *humans)
    # every other vehicle of the route file is background traffic, driven by SUMO: watched near the ego
    background = sim.expected_others(ego.id, *humans) > 0
    if background:
        sim.watch_near(ego.id, NEAR_RADIUS_M)
    planner.reset(scenario, planner_rng)
    planner.reveal(*intentions)
    for v, d, it, rng in zip(views, drivers, intentions, human_rngs):
        d.reset(v, it, rng)

    dt = scenario.step_length_s
    spd = scenario.steps_per_decision
    max_steps = round(scenario.time_limit_s / dt)
    histories: list[deque[tuple[float, float]]] = [deque(maxlen=HISTORY_LEN) for _ in views]
    rec = TraceRecorder(dt, {"ego": ego, **dict(zip(roles, cars))}, intentions)
    near: list = []  # background: SUMO's snapshot of the cars near the ego, one per row
    action, a_h = RobotAction.KEEP, [math.nan] * len(views)
    accel_cmd, lane_delta, action_name = action.accel_mps2(ego), action.lane_delta, action.value  # of the action in force
    v_at_decision = (initial.v_R_mps, *(st.v_H_mps for st in states))
    collided, collided_with, outcome, decision = False, "", "timeout", -1
    contacts: dict[int, list[str]] = {}  # row -> the collisions without the ego in the step before it
    gone = [False] * len(cars)  # a human that left the network after passing its conflict
    left_at = [math.inf] * len(cars)  # ... from this row on
    hs: list = []
    dist: list = []
    keeps_gap = planner.keeps_gap
    # a policy-driven human keeps a safe gap behind the car ahead (another human or background traffic;
    # the ego is the intention model's business), as the ego does: possible only with other cars around
    humans_follow = human.external and (len(cars) > 1 or background)
    # what the loop reads every step, looked up once
    lane_switch, target_lane, ego_lane, v_max_r = (scenario.lane_switch, scenario.target_lane_index,
                                                   ego.depart_lane, ego.max_speed_mps)
    for step in range(max_steps + 1):
        e = sim.read(ego.id)
        hs = _read_humans(sim, cars, hs, gone, views, dist if step else None, rec.rows, left_at)
        if hs is None:  # a human drove off the end of its route before its conflict: no goal
            outcome = "human_left"
            rec.no_action()
            break
        dist = [v.distances(e.lane_id, e.lane_pos_m, h.lane_id, h.lane_pos_m) for v, h in zip(views, hs)]
        at_goal = all([v.at_goal(d_r, e.lane_index) for v, (_, d_r) in zip(views, dist)])
        lat_m = sim.lateral_m(ego.id) if lane_switch else 0.0  # (read only where a switch exists)
        toward = target_lane - e.lane_index  # lane-switch: +1 left, -1 right, 0 there
        lateral = lat_m * toward if toward in (-1, 1) else 0.0
        ended = collided or at_goal or step == max_steps
        deciding = not ended and step % spd == 0
        rec.state(decision + 1 if deciding else max(decision, 0), e, hs, dist, lateral, collided, at_goal)
        leader = None
        if background:
            near.append(sim.near(ego.id))
        if background and (deciding or keeps_gap):  # the leader: for the observation, and for a gap-keeping planner
            found = sim.leader(ego.id, LEADER_LOOKAHEAD_M)
            if found is not None and found[0] not in humans:  # a human is the intention model's, not a leader
                leader = (found[1], sim.speed_mps(found[0]))
        if ended:
            outcome = "collision" if collided else "goal" if at_goal else "timeout"
            rec.act("", math.nan)
            break
        human_leads = [_leader(sim, car.id, ego.id) if humans_follow and not away else None
                       for car, away in zip(cars, gone)]
        if deciding:
            if decision >= 0:  # the realised mean accelerations of the period just ended
                period = spd * dt
                a_r_seen = (e.speed_mps - v_at_decision[0]) / period
                for hist, h, v0 in zip(histories, hs, v_at_decision[1:]):
                    hist.append((a_r_seen, (h.speed_mps - v0) / period))
            decision += 1
            v_at_decision = (e.speed_mps, *(h.speed_mps for h in hs))
            lead = {} if leader is None else {"leader_gap_m": leader[0], "leader_speed_mps": leader[1]}
            pairs = [Observation(step * dt, d_h, d_r, h.speed_mps, e.speed_mps, tuple(hist), e.lane_index,
                                 h.lane_index, v.human_passed(d_h, d_r), at_goal, decision, lateral, **lead,
                                 **({} if hl is None else {"human_leader_gap_m": hl[0], "human_leader_speed_mps": hl[1]}))
                     for v, h, (d_h, d_r), hist, hl in zip(views, hs, dist, histories, human_leads)]
            obs = dataclasses.replace(pairs[0], others=tuple(pairs[1:])) if len(pairs) > 1 else pairs[0]
            t0 = time.perf_counter()
            chosen = planner.plan(obs)
            plan_time = time.perf_counter() - t0
            action = chosen.action
            accel_cmd, lane_delta, action_name = action.accel_mps2(ego), action.lane_delta, action.value
            if human.external:
                a_h = [d.act(o) for d, o in zip(drivers, pairs)]
            if lane_delta:
                _check_switch(scenario, planner, e.lane_index + lane_delta)
            if on_decision is not None:
                on_decision(sim, obs, chosen)
            rec.decided({"plan_time_s": plan_time, **chosen.info})
        if lane_delta:  # towards the human's lane while switching ...
            sim.move_lateral(ego.id, lane_delta * LANE_SWITCH_REQUEST_M)
        elif lat_m != 0.0:  # ... else back to the lane's centre (an abort)
            sim.move_lateral(ego.id, -lat_m)
        room = dist[0][1] if (lane_switch and e.lane_index == ego_lane) else math.inf
        accel = accel_cmd
        if leader is not None and keeps_gap:  # the planner keeps a safe gap behind the car ahead
            accel = min(accel, float(follow_accel_cap_mps2(leader[0], e.speed_mps, leader[1], dt, ego.decel_mps2,
                                                              ego.emergency_decel_mps2)))
        v_r, _ = euler_step(e.speed_mps, accel, dt, v_max_r, room)
        a_r = (v_r - e.speed_mps) / dt
        sim.set_accel(ego.id, a_r, dt)
        a_h_eff = None  # (SUMO drives the humans: NaN)
        if human.external:
            a_h_eff = []
            for car, h, a, away, hl in zip(cars, hs, a_h, gone, human_leads):
                if away:
                    a_h_eff.append(math.nan)
                    continue
                if hl is not None:
                    a = min(a, float(follow_accel_cap_mps2(hl[0], h.speed_mps, hl[1], dt, car.decel_mps2,
                                                           car.emergency_decel_mps2)))
                a_h_eff.append((euler_step(h.speed_mps, a, dt, car.max_speed_mps)[0] - h.speed_mps) / dt)
                sim.set_accel(car.id, a_h_eff[-1], dt)
        rec.act(action_name, a_r, a_h_eff)
        for c in sim.step():  # any contact of the ego ends the episode, with whomever it was
            if ego.id in (c.collider, c.victim):
                if not collided:
                    collided, collided_with = True, c.victim if c.collider == ego.id else c.collider
            else:  # any other contact is recorded (SUMO keeps the cars: collision.action warn)
                contacts.setdefault(rec.rows, []).append(f"{c.collider}>{c.victim}")
    # the derived columns from the recorded arrays, then one DataFrame (cheaper than adding columns to it)
    cols = rec.columns()
    for i, v in enumerate(views):  # TMTC to each human along the paths: tmtc_s, tmtc_s_human2, ...
        tmtc = metrics.tmtc_of_columns(cols, v.tracks, human=roles[i])
        present = np.arange(rec.rows) < left_at[i]
        cols[f"{roles[i]}_left"] = ~present  # it has left the network (after its conflict): no longer there
        cols[human_column("tmtc_s", i)] = np.where(present, tmtc, np.inf)
    cols["nearest_id"], cols["nearest_tmtc_s"] = metrics.nearest_of_columns(
        cols, near_columns(near[:rec.rows], (ego.id, *humans)), rec.rows)
    cols["collision_with"] = np.where(np.asarray(cols["collision"], dtype=bool), collided_with, "")
    cols["collisions_other"] = [";".join(contacts.get(r, ())) for r in range(rec.rows)]
    if ssm_dir:
        with ssm_dir:
            ttc = sim.ssm_ttc(ssm_file, ego.id, cars[0].id)
        cols["ssm_ttc_s"] = [ttc.get(round(t, 6), math.nan) for t in cols["time_s"]]
    trace = pd.DataFrame(cols, copy=False)  # (the arrays are this frame's own)
    return Episode(trace, outcome, intentions[0], initial, seed, setting, planner.name, human.name, intentions)


def _leader(sim: Sumo, vehicle_id: str, ego_id: str) -> tuple[float, float] | None:
    """(bumper gap [m], speed [m/s]) of the car ahead of a human on its route within LEADER_LOOKAHEAD_M,
    unless that is the ego (whose interaction with the human is the intention model's); else None."""
    found = sim.leader(vehicle_id, LEADER_LOOKAHEAD_M)
    if found is None or found[0] == ego_id:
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
