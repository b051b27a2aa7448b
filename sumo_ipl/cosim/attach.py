"""Drive one car of a simulation the user runs: :func:`attach` (``sumo_ipl.attach``).

The user starts SUMO (``libsumo.start``, ``traci.start``), runs their own demand as long as they like, and
at any time hands sumo-ipl an ego and one or more humans among their vehicles::

    ctl = sumo_ipl.attach(libsumo, ego="12", humans=["40"], planner="ipl-g")
    while not ctl.done:
        libsumo.simulationStep()          # the user's own loop; the ego is driven meanwhile
    print(ctl.episode().metrics)

What attaching does, once: read both cars' current routes (from the edge each is on), lanes and vTypes from
SUMO; find the colliding point of their paths as ``sumo-ipl scenario`` does (the first point where the
centrelines of the lanes they will drive meet, :func:`sumo_ipl.world.geometry.path_crossing`; a crossing or a
merge, whose goal clearance is 1 m or 0 m); build an in-memory :class:`~sumo_ipl.world.scenario.Scenario` of
them (no file is written); take the ego over (speed mode 32, lane-change mode 0, as every run does, its own
modes kept to give back); subscribe to both cars; take row 0 (the first decision).

What happens after each of the user's ``simulationStep`` calls (a TraCI step listener, which libsumo has too;
or the user's own :meth:`Attachment.after_step` with ``listen=False``): SUMO's collisions of that step are
noted, the new row is read and recorded (both cars, their distances to the point, the background traffic
near the ego), the episode ends there at the goal, a collision of the ego, the time limit or when a human
left before its conflict; every ``decision_period_s`` the planner decides on the paper's observation (its
belief updated from the human's realised accelerations); and the held acceleration is set on the ego for
the next step (:meth:`~sumo_ipl.cosim.stepper.EpisodeStepper.apply_held`). These are the pieces
:meth:`EpisodeStepper.step <sumo_ipl.cosim.stepper.EpisodeStepper.step>` runs, in the same order, with the
user's ``simulationStep`` in place of ours. When the episode ends the ego is given back to SUMO (its speed and
lane-change modes restored, our subscriptions dropped): it drives on under the user's own model.

The humans stay SUMO's (the user's driver models): they are observed, never controlled. Every other vehicle
is left alone. sumo-ipl never starts, loads, steps or closes the user's simulation.
"""

from __future__ import annotations

import copy
import dataclasses
import functools
import math
from pathlib import Path
from typing import Any, Sequence

import pandas as pd

from ..errors import InputError, SimulationError, VehicleLeft
from ..humans.sumo_driver import SumoHuman
from ..planners.base import Planner
from ..planners.registry import PLANNERS, make_planner
from ..world import geometry, track
from ..world.scenario import SETTINGS, InitialState, Scenario, Setting, _read_net, _zones
from ..world.scenario_from_network import goal_clearance_m, paths_merge
from ..world.state import INTENTIONS
from ..world.sumo import Sumo
from . import metrics
from .stepper import NEAR_RADIUS_M, Episode, EpisodeStepper, episode_streams

#: The learned models the shipped scenarios were trained on (a source checkout's models/ folder).
DEFAULT_MODELS_DIR = Path(__file__).resolve().parents[2] / "models"
#: The intention written into an attached episode's trace: the user's own driver's is not known.
UNKNOWN_INTENTION = "unknown"


def attach(connection: Any, ego: str, humans: str | Sequence[str], planner: str | Planner = "ipl-g", *,
           models: str | None = None, models_dir: str | Path | None = None, network: str | Path | None = None,
           decision_period_s: float = 0.5, time_limit_s: float = 60.0, seed: int = 0,
           listen: bool = True) -> Attachment:
    """Take over the vehicle ``ego`` of a running simulation and drive it with ``planner`` against the
    vehicles ``humans`` (one id or several), from now until the episode ends; see the module's docstring.

    ``connection``: the ``libsumo`` module, the ``traci`` module (its current connection) or a
    ``traci.Connection``, with a simulation running (at any time). ``planner``: a planner name
    (:func:`sumo_ipl.make_planner`) or a Planner; oracle controls are refused (the user's driver has no
    intention to reveal). ``models``: the learned model set the planner's intention model reads
    (``intersection``, ``lane_merge``, ...; default ``intersection`` where the paths cross, ``lane_merge``
    where they merge), from ``models_dir`` (default: the source checkout's ``models/``). ``network``: the
    ``.net.xml`` the simulation runs (default: its ``--net-file``). ``decision_period_s`` must be a whole
    number of the simulation's steps; ``time_limit_s`` ends the episode as a timeout. ``seed`` seeds the
    planner's random stream. ``listen=True`` registers a step listener, so the user only calls
    ``simulationStep``; with ``listen=False`` call :meth:`Attachment.after_step` after each of them.

    Refuses (our exceptions, one line) vehicles not on the road or inside a junction, paths that never meet,
    an ego already past the point, and a lane drop (lane-switch is not attached yet).
    """
    sim = Sumo.attach(connection)
    models_dir = Path(models_dir) if models_dir is not None else DEFAULT_MODELS_DIR
    chosen = _planner(planner, models_dir)  # (refused before anything is read)
    ids = (humans,) if isinstance(humans, str) else tuple(humans)
    sc = scenario_of(sim, ego, ids, models=models, models_dir=models_dir, network=network,
                     decision_period_s=decision_period_s, time_limit_s=time_limit_s)
    return Attachment(sim, sc, chosen, seed=seed, listen=listen)


def scenario_of(connection: Any, ego: str, humans: Sequence[str], *, models: str | None = None,
                models_dir: str | Path | None = None, network: str | Path | None = None,
                decision_period_s: float = 0.5, time_limit_s: float = 60.0, name: str = "attached") -> Scenario:
    """The in-memory scenario of ``ego`` and ``humans`` as they are now in the user's simulation
    (``connection`` as :func:`attach` takes it, or a :meth:`Sumo.attach` of it): each car's rest of route
    from the edge it is on, the colliding point of the ego's path with each human's (its settings: the
    current distances and speeds), the goal past it. Nothing is controlled or written, so it also tells
    which pair to attach; see :func:`attach` for the arguments."""
    sim = connection if isinstance(connection, Sumo) else Sumo.attach(connection)
    if not humans:
        raise InputError("attach needs at least one human; give humans=[ID, ...]")
    if ego in humans or len(set(humans)) != len(humans):
        raise InputError(f"the ego {ego!r} and the humans {list(humans)} must be different vehicles; give each once")
    dt = sim.step_length_s()
    ratio = decision_period_s / dt
    if decision_period_s <= 0 or abs(ratio - round(ratio)) > 1e-6 or round(ratio) < 1:
        raise InputError(f"decision_period_s = {decision_period_s:g} is not a whole number of the simulation's "
                         f"{dt:g} s steps; give a multiple of {dt:g}")
    if not 0 < time_limit_s <= 3600:
        raise InputError(f"time_limit_s = {time_limit_s:g} must be in (0, 3600]")
    net_file = Path(network if network is not None else sim.network_file())
    if not net_file.is_file():
        raise InputError(f"the simulation's network {str(net_file)!r} is not found from here; pass "
                         "network=PATH.net.xml")
    net = _net(str(net_file.resolve()), net_file.stat().st_mtime_ns)
    e, cars = sim.car(ego), [sim.car(h) for h in humans]
    ego_path = geometry.route_path(net, list(e.edges), e.depart_lane)
    ego_lane = net.getEdge(e.edges[0]).getLanes()[e.depart_lane]
    pairs = []
    for h in cars:
        if e.edges[0] == h.edges[0] and e.depart_lane != h.depart_lane and not ego_lane.getOutgoing():
            raise InputError(f"the ego {ego!r} is in a lane that drops beside the human {h.id!r} (a lane_end "
                             "conflict), which attach does not drive yet; take over a pair whose paths cross or merge")
        path = geometry.route_path(net, list(h.edges), h.depart_lane)
        try:
            conflict = geometry.path_crossing(net, ego_path, path)
        except InputError:
            raise InputError(f"the paths of the ego {ego!r} and the human {h.id!r} never meet on the rest of "
                             "their routes; choose a human whose route crosses or joins the ego's") from None
        pairs.append((h, path, conflict))
    first = pairs[0]
    merge = paths_merge(ego_path, first[1])
    sc = Scenario(
        name=name, network_path=net_file, routes_path=Path(), conflict_kind="path_crossing",
        goal="past_conflict", goal_clearance_m=goal_clearance_m(ego_path, first[1]), step_length_s=dt,
        decision_period_s=decision_period_s, time_limit_s=time_limit_s, ego=e, human=first[0],
        human_vtype=first[0].vtype, human_sumo_vtypes={i: first[0].vtype for i in INTENTIONS},
        settings={}, ego_path=ego_path, human_path=first[1], conflict=first[2],
        models_dir=Path(models_dir) if models_dir is not None else DEFAULT_MODELS_DIR,
        ego_start_lanes=len(net.getEdge(e.edges[0]).getLanes()),
        models_of=models or ("lane_merge" if merge else "intersection"),
        tracks=(track.track(net, ego_path), track.track(net, first[1])))
    views = [sc, *(dataclasses.replace(sc, human=h, human_vtype=h.vtype, human_path=path, conflict=conflict,
                                       human_sumo_vtypes={i: h.vtype for i in INTENTIONS}, others=(),
                                       tracks=(sc.tracks[0], track.track(net, path)))
                   for h, path, conflict in pairs[1:])]
    views = [_with_state(_zones(v), sim) for v in views]
    return dataclasses.replace(views[0], others=tuple(views[1:]))


@functools.lru_cache(maxsize=4)
def _net(path: str, mtime_ns: int):
    """The network, read once per file version (choosing a pair may look at many)."""
    return _read_net(Path(path))


def _with_state(view: Scenario, sim: Sumo) -> Scenario:
    """A pair view with its distances now checked (the ego before its point) and its settings the current
    state (both settings: attached episodes are not sampled)."""
    e, h = sim.read(view.ego.id), sim.read(view.human.id)
    d_h, d_r = view.distances(e.lane_id, e.lane_pos_m, h.lane_id, h.lane_pos_m)
    if d_r <= 0:
        raise InputError(f"the ego {view.ego.id!r} is {-d_r:.1f} m past the point where its path meets the "
                         f"human {view.human.id!r}'s; take it over before the point")
    now = Setting({"d_R_m": (d_r, d_r), "v_R_mps": (e.speed_mps,) * 2, "d_H_m": (d_h, d_h),
                   "v_H_mps": (h.speed_mps,) * 2})
    return dataclasses.replace(view, settings={s: now for s in SETTINGS})


def _planner(planner: str | Planner, models_dir: Path) -> Planner:
    """A planner by name (with ``models_dir`` where it reads models) or as given; oracles refused."""
    name = planner if isinstance(planner, str) else getattr(planner, "name", "")
    if name in PLANNERS and PLANNERS.has(name, "oracle"):
        raise InputError(f"planner {name!r} is an oracle, told the humans' true intentions, which your own drivers "
                         "do not have; give a planner (e.g. ipl-g)")
    if isinstance(planner, str):
        params = {"models_dir": models_dir} if PLANNERS.has(planner, "needs_models") else {}
        return make_planner(planner, **params)
    return planner


class Attachment:
    """An ego driven in the user's simulation (:func:`attach`): :attr:`done`, :attr:`outcome`,
    :attr:`trace` (the columns of a run's trace; ``time_s`` counts from the attach, at SUMO time
    :attr:`start_time_s`), :meth:`episode` and :attr:`metrics` once done, :meth:`detach` to give the car
    back early (also as a context manager). :attr:`stepper` is the
    :class:`~sumo_ipl.cosim.stepper.EpisodeStepper` underneath (its row, observation, belief ...)."""

    def __init__(self, sim: Sumo, scenario: Scenario, planner: Planner, *, seed: int = 0, listen: bool = True):
        self.sim, self.scenario = sim, scenario
        self.start_time_s = sim.time_s()
        self._ego, self._humans = scenario.ego.id, tuple(v.human.id for v in scenario.pairs)
        self._modes = sim.control_modes(self._ego)
        self._attached = True
        self.stepper = _AttachedStepper(scenario, planner, SumoHuman(), sim=sim)
        try:
            self.stepper.take_over(seed)
            if not self.stepper.done:
                self.stepper.apply_held()  # for the user's next simulationStep
        except BaseException:
            self.detach()
            raise
        self._listener = None
        if self.done:
            self.detach()
        elif listen:
            self._listener = sim.listen(self._on_step)

    @property
    def done(self) -> bool:
        """The episode has ended (:attr:`outcome` says how) or the ego was detached."""
        return self.stepper.done

    @property
    def outcome(self) -> str | None:
        """goal, collision, timeout or human_left once ended; None while running or after an early detach."""
        return self.stepper.outcome

    def after_step(self) -> None:
        """Take the row after the user's ``simulationStep`` and set the ego's acceleration for the next one
        (only with ``listen=False``; a listening attachment does this itself). Nothing once done."""
        if self._listener is not None:
            raise SimulationError("this attachment listens to simulationStep itself; do not call after_step "
                                  "(or attach with listen=False)")
        self._advance()

    def _on_step(self) -> bool:
        # called from inside simulationStep's loop over the listeners: a listener that is done says so (False)
        # and the loop removes it; removing itself there would change the loop's dict under it
        listener, self._listener = self._listener, None
        try:
            self._advance()
        finally:
            if not self.done:
                self._listener = listener
        return not self.done

    def _advance(self) -> None:
        if self.done:
            return
        st = self.stepper
        try:
            st.advance(self.sim.collisions())
            if not st.done:
                st.apply_held()
        except BaseException:
            st._live = False
            self.detach()
            raise
        if st.done:
            self.detach()

    def detach(self) -> None:
        """Give the ego back to SUMO (its own speed and lane-change modes) and drop our subscriptions and
        listener; an episode still running ends without an outcome (its trace so far stays). Safe twice."""
        if not self._attached:
            return
        self._attached = False
        if getattr(self, "_listener", None) is not None:
            self.sim.stop_listening(self._listener)
            self._listener = None
        self.stepper._live = False
        near = NEAR_RADIUS_M if getattr(self.stepper, "_background", False) else None
        self.sim.release(self._ego, self._modes, near)
        for h in self._humans:
            self.sim.unwatch(h)

    def __enter__(self) -> Attachment:
        return self

    def __exit__(self, *exc) -> None:
        self.detach()

    @property
    def trace(self) -> pd.DataFrame:
        """The trace so far (the whole episode's once done): the columns of a run's trace."""
        if self.outcome is not None:
            return self.episode().trace
        return self.stepper._trace()

    def episode(self) -> Episode:
        """The finished episode (intention ``unknown``, setting ``attached``); a SimulationError before the end."""
        return self.stepper.episode()

    @property
    def metrics(self) -> metrics.EpisodeMetrics:
        """T(goal), min TMTC, near-miss and collision of the finished episode."""
        return self.episode().metrics


class _AttachedStepper(EpisodeStepper):
    """An EpisodeStepper whose episode starts from the cars as they are (:meth:`take_over`) instead of
    :meth:`reset`'s loading and insertion; then ``advance`` / ``apply_held`` as :meth:`step` runs them."""

    def take_over(self, seed: int) -> None:
        """Take the ego over where it is, watch the cars, and take row 0 (the first decision)."""
        if not 0 <= seed < 2**31:
            raise InputError(f"seed {seed} is out of range; use 0 <= seed < 2**31")
        self._live, self._episode, self.outcome = False, None, None
        n = len(self._views)
        _, human_rngs, planner_rng = episode_streams(seed, n)
        sim, ego_id = self.sim, self._ego.id
        (d_r, v_r), humans = _state(self._views[0], "R"), [_state(v, "H") for v in self._views]
        self.seed, self.setting = seed, "attached"
        self.initial = InitialState(d_r, v_r, *humans[0], others=tuple(humans[1:]))
        self.intentions = (UNKNOWN_INTENTION,) * n
        self._states = [self.scenario.pair_state(self.initial, i) for i in range(n)]
        self._drivers = [self.human, *(copy.deepcopy(self.human) for _ in self._views[1:])]
        sim.take_control(ego_id)
        sim.watch(ego_id, *self._human_ids)
        self._background = sim.expected_others(ego_id, *self._human_ids) > 0
        if self._background:
            sim.watch_near(ego_id, NEAR_RADIUS_M)
        self._reset_drivers(human_rngs, planner_rng)
        self._reset_loop_state()
        self._live = True
        self._take_row()

    def advance(self, collisions) -> None:
        """As EpisodeStepper's; an ego SUMO removed at its collision (``collision.action`` teleport or
        remove, SUMO's default) ends the episode as a collision on a row that repeats its last state."""
        try:
            super().advance(collisions)
        except VehicleLeft:
            if not self.collided:
                raise SimulationError(f"the ego {self._ego.id!r} left the simulation before its goal (its route "
                                      "ended, or it was removed); take over an ego whose route goes past the point")
            self.record_row(False)
            self.outcome = "collision"
            self.rec.act("", math.nan)


def _state(view: Scenario, who: str) -> tuple[float, float]:
    """(distance to the point [m], speed [m/s]) of the ego (``R``) or the human (``H``) of a pair view now."""
    s = view.settings[SETTINGS[0]].ranges
    return s[f"d_{who}_m"][0], s[f"v_{who}_mps"][0]
