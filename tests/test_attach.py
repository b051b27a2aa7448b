"""Attach to the user's own simulation (sumo_ipl.attach): a netgenerate grid with 400 random trips, warmed up
to t = 60 s by the test's own loop of simulationStep, the ego and the human two vehicles of that demand whose
routes cross; through libsumo and through TraCI. Every other vehicle goes on untouched, the trace has a run's
columns and its metrics compute. And the project's loaders refuse to reset a simulation they did not start."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import libsumo
import pytest
import sumo as sumo_pkg
import sumolib
import traci

import sumo_ipl
from sumo_ipl.cosim import OUTCOMES, metrics, run_episode
from sumo_ipl.cosim.attach import scenario_of
from sumo_ipl.errors import InputError, SimulationError, SumoIplError
from sumo_ipl.humans import make_human
from sumo_ipl.planners import make_planner
from sumo_ipl.world import scenario
from sumo_ipl.world.sumo import Sumo

from conftest import NETWORKS

SUMO_HOME = Path(sumo_pkg.SUMO_HOME)
SUMO = str(SUMO_HOME / "bin" / "sumo")
WARM_UP_S = 60.0
#: The user's own options: 0.1 s steps, collisions as sumo-ipl detects them, no teleports (so that every
#: vehicle that leaves is an arrival SUMO reports).
USER_OPTIONS = ["--step-length", "0.1", "--no-step-log", "--no-warnings", "--collision.action", "warn",
                "--collision.check-junctions", "--collision.mingap-factor", "0", "--time-to-teleport", "-1"]


@pytest.fixture(scope="module")
def demand(tmp_path_factory) -> tuple[Path, Path]:
    """A 4 x 4 grid of 150 m edges and 400 random trips over 200 s (SUMO's randomTrips, routed)."""
    d = tmp_path_factory.mktemp("attach")
    net, routes = d / "grid.net.xml", d / "grid.rou.xml"
    subprocess.run([str(SUMO_HOME / "bin" / "netgenerate"), "--grid", "--grid.number", "4", "--grid.length", "150",
                    "--default.speed", "13.89", "--no-turnarounds", "-o", str(net)],
                   check=True, capture_output=True, timeout=60)
    subprocess.run([sys.executable, str(SUMO_HOME / "tools" / "randomTrips.py"),
                    "-n", str(net), "-o", str(d / "grid.trips.xml"), "-r", str(routes), "--end", "200",
                    "--period", "0.5", "--seed", "7", "--validate"], check=True, capture_output=True, timeout=120)
    return net, routes


@pytest.fixture(scope="module")
def run_columns() -> list[str]:
    """The columns of a run's trace with the same planner (IPL-G) and one human, on the shipped intersection
    (run before any user session: libsumo holds one simulation per process)."""
    sc = scenario.load(NETWORKS / "intersection.net.xml")
    ep = run_episode(sc, make_planner("ipl-g"), make_human("sumo"), seed=3)
    Sumo().close()
    return list(ep.trace.columns)


def warm_up(step, time_s) -> None:
    """The user's own loop: their demand runs until t = 60 s."""
    while time_s() < WARM_UP_S - 1e-9:
        step()


def choose_pair(api, net_file: Path) -> tuple[str, str]:
    """An ego and a human of the demand, both on an edge before the same junction, coming from different edges
    and leaving on different ones, whose paths cross ahead of both (15..80 m to the point, moving)."""
    net = sumolib.net.readNet(str(net_file))
    v = api.vehicle
    near: dict[str, tuple[str, str, str]] = {}
    for vid in v.getIDList():
        road = v.getRoadID(vid)
        route, i = v.getRoute(vid), v.getRouteIndex(vid)
        if road.startswith(":") or i + 1 >= len(route) or v.getSpeed(vid) < 3.0:
            continue
        if 20.0 < net.getEdge(road).getLength() - v.getLanePosition(vid) < 80.0:
            near[vid] = (net.getEdge(road).getToNode().getID(), road, route[i + 1])
    for a, (ja, ra, na) in sorted(near.items()):
        for b, (jb, rb, nb) in sorted(near.items()):
            if a == b or ja != jb or ra == rb or na == nb:
                continue
            try:
                sc = scenario_of(api, a, [b], network=net_file)
            except InputError:  # their paths do not cross (e.g. both turn right)
                continue
            r = sc.settings["safe"].ranges
            if 15.0 < r["d_R_m"][0] < 80.0 and 10.0 < r["d_H_m"][0] < 80.0:
                return a, b
    raise AssertionError(f"no crossing pair among {sorted(near)} at t = {WARM_UP_S} s")


def drive(api, net_file: Path, step, run_columns: list[str]) -> None:
    """Attach to two vehicles of the running demand, step until done with the user's own loop, and check
    the episode and that every other vehicle went on untouched."""
    ego, human = choose_pair(api, net_file)
    v = api.vehicle
    modes = (v.getSpeedMode(ego), v.getLaneChangeMode(ego))
    others = set(v.getIDList()) - {ego}
    their_modes = {o: (v.getSpeedMode(o), v.getLaneChangeMode(o)) for o in others}
    t0 = api.simulation.getTime()
    ctl = sumo_ipl.attach(api, ego=ego, humans=[human], planner="ipl-g", network=net_file)
    assert (v.getSpeedMode(ego), v.getLaneChangeMode(ego)) == (32, 0)  # driven by the planner
    assert api.simulation.getTime() == t0  # attaching steps nothing
    arrived: set[str] = set()
    while not ctl.done:
        step()
        arrived |= set(api.simulation.getArrivedIDList())
        assert api.simulation.getTime() - t0 < 70.0, "the attached episode never ended"
    # every other vehicle goes on: none gone but SUMO's own arrivals, none of their modes touched
    now = set(v.getIDList())
    assert others - arrived == others & now
    assert all((v.getSpeedMode(o), v.getLaneChangeMode(o)) == their_modes[o] for o in others & now)
    # the ego is SUMO's again, with its own modes
    if ego in now:
        assert (v.getSpeedMode(ego), v.getLaneChangeMode(ego)) == modes
    # the episode: a run's outcome, columns and metrics
    ep = ctl.episode()
    print(f"attached {ego} vs {human} at t = {t0:g} s: {ctl.outcome} after {len(ep.trace)} rows; {ctl.metrics}; "
          f"background near the ego on {int((ep.trace['nearest_id'] != '').sum())} rows")
    assert ctl.outcome in OUTCOMES and ep.outcome == ctl.outcome
    assert list(ep.trace.columns) == run_columns
    assert len(ep.trace) == ctl.stepper.row + 1
    assert math.isclose(ep.trace["time_s"].iloc[-1], api.simulation.getTime() - t0, abs_tol=1e-6)
    assert set(ep.trace["intention"]) == {"unknown"}
    m = ctl.metrics
    assert m == metrics.summarize(ep.trace, tmtc=ep.trace["tmtc_s"])
    if ctl.outcome == "goal":
        assert m.t_goal_s == pytest.approx(ep.trace["time_s"].iloc[-1])
    assert ep.trace["d_R_m"].iloc[0] > 15.0 and ep.trace["decision"].iloc[-1] >= 1
    assert max(map(len, ctl.stepper._near)) > 2  # SUMO saw background traffic within reach of the ego


def test_attach_through_libsumo(demand, run_columns):
    net, routes = demand
    libsumo.start([SUMO, "-n", str(net), "-r", str(routes), *USER_OPTIONS])
    try:
        warm_up(libsumo.simulationStep, libsumo.simulation.getTime)
        assert libsumo.vehicle.getIDCount() > 50  # live traffic around the pair
        drive(libsumo, net, libsumo.simulationStep, run_columns)
        for _ in range(20):  # the user's simulation goes on after the episode
            libsumo.simulationStep()
    finally:
        libsumo.close()


def test_attach_through_traci(demand, run_columns):
    net, routes = demand
    label = "sumo-ipl-attach-test"
    traci.start([SUMO, "-n", str(net), "-r", str(routes), *USER_OPTIONS],
                port=sumolib.miscutils.getFreeSocketPort(), label=label)
    conn = traci.getConnection(label)
    try:
        warm_up(conn.simulationStep, conn.simulation.getTime)
        drive(conn, net, conn.simulationStep, run_columns)
        conn.simulationStep()
    finally:
        conn.close()


def test_attach_refuses_in_one_line(demand):
    net, routes = demand
    libsumo.start([SUMO, "-n", str(net), "-r", str(routes), *USER_OPTIONS])
    try:
        while libsumo.simulation.getTime() < 20.0 - 1e-9:
            libsumo.simulationStep()
        some = libsumo.vehicle.getIDList()[0]
        cases = [
            (dict(ego="nobody", humans=[some]), "is not on the road"),
            (dict(ego=some, humans=[]), "at least one human"),
            (dict(ego=some, humans=[some]), "different vehicles"),
            (dict(ego=some, humans=["x"], planner="oracle-myopic"), "oracle"),
            (dict(ego=some, humans=["x"], decision_period_s=0.25), "whole number"),
        ]
        for kwargs, said in cases:
            with pytest.raises(InputError, match=said) as err:
                sumo_ipl.attach(libsumo, network=net, **kwargs)
            assert "\n" not in str(err.value)
        with pytest.raises(InputError, match="cannot attach to a str"):
            sumo_ipl.attach("libsumo", ego=some, humans=["x"])
        assert libsumo.vehicle.getSpeedMode(some) == 31  # nothing was taken over
    finally:
        libsumo.close()
    with pytest.raises(SimulationError, match="running no simulation"):
        sumo_ipl.attach(libsumo, ego="a", humans=["b"])


def test_loaders_refuse_a_foreign_libsumo_session(demand):
    """With the user's libsumo simulation running, loading a scenario or running an episode is refused in one
    line, and their simulation keeps its time and vehicles."""
    net, routes = demand
    sc = scenario.load(NETWORKS / "intersection.net.xml")  # (before the user's session)
    Sumo().close()
    libsumo.start([SUMO, "-n", str(net), "-r", str(routes), *USER_OPTIONS])
    try:
        warm_up(libsumo.simulationStep, libsumo.simulation.getTime)
        before = (libsumo.simulation.getTime(), sorted(libsumo.vehicle.getIDList()))
        calls = [lambda: scenario.load(NETWORKS / "intersection.net.xml"),
                 lambda: run_episode(sc, make_planner("go"), make_human("sumo"), seed=1),
                 lambda: Sumo().load(str(net), str(routes), 0.1, 0)]
        for call in calls:
            with pytest.raises(SumoIplError, match="did not start") as err:
                call()
            assert "\n" not in str(err.value)
            assert (libsumo.simulation.getTime(), sorted(libsumo.vehicle.getIDList())) == before
        attached = Sumo.attach(libsumo)
        with pytest.raises(SimulationError, match="attached to your own simulation"):
            attached.load(str(net), str(routes), 0.1, 0)
        attached.close()  # leaves the user's simulation running
        libsumo.simulationStep()
        assert libsumo.simulation.getTime() == pytest.approx(before[0] + 0.1)
    finally:
        libsumo.close()
