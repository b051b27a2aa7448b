"""The ego and the human are read from the route file as SUMO itself reads it: vClass defaults, vType
distributions, named or embedded routes; the cars are chosen by id (a flow's vehicle is refused with the fix)."""

from __future__ import annotations

import shutil

import pytest

from sumo_ipl import cosim
from sumo_ipl.world import scenario
from sumo_ipl.errors import InputError
from sumo_ipl.humans import make_human

from conftest import NETWORKS, ROOT, KeepPlanner

HUMAN_TYPES = """
    <vType id="human" vClass="passenger" length="5" width="1.8" maxSpeed="8.33" sigma="0" speedDev="0"/>
    <vType id="human_aggressive" vClass="passenger" maxSpeed="8.33" sigma="0" speedDev="0"/>
    <vType id="human_conservative" vClass="passenger" maxSpeed="8.33" sigma="0" speedDev="0"/>
"""


def _scenario(tmp_path, vehicles: str, ego="ego", human="human"):
    """The intersection with a route file of our own: ``vehicles`` plus the human's vTypes."""
    (tmp_path / "r.rou.xml").write_text(f"<routes>{HUMAN_TYPES}{vehicles}</routes>")
    text = (ROOT / "routes" / "intersection.scenario.toml").read_text()
    text = text.replace('routes = "intersection.rou.xml"', 'routes = "r.rou.xml"')
    text = text.replace('[ego]\nid = "ego"', f'[ego]\nid = "{ego}"').replace('[human]\nid = "human"', f'[human]\nid = "{human}"')
    (tmp_path / "x.scenario.toml").write_text(text)
    return scenario.load(NETWORKS / "intersection.net.xml", scenario_file=tmp_path / "x.scenario.toml")


HUMAN = '<vehicle id="human" type="human" depart="0"><route edges="S2C C2N"/></vehicle>'


def test_a_bus_vclass_has_sumos_footprint_and_speed(tmp_path):
    sc = _scenario(tmp_path, '<vType id="ego" vClass="bus" sigma="0"/><route id="east" edges="W2C C2E"/>'
                             '<vehicle id="ego" type="ego" route="east" depart="0"/>' + HUMAN)
    # SUMO's defaults for vClass bus (not 5.0 x 1.8 m, 8.33 m/s): 12 x 2.5 m, 100 km/h.
    assert (sc.ego.length_m, sc.ego.width_m) == (12.0, 2.5)
    assert sc.ego.max_speed_mps == pytest.approx(100 / 3.6)
    assert sc.ego.vclass == "bus"
    ep = cosim.run_episode(sc, KeepPlanner(), make_human("constant"), seed=1)
    assert set(ep.trace["ego_length_m"]) == {12.0} and set(ep.trace["ego_width_m"]) == {2.5}


def test_an_embedded_route_works(tmp_path):
    sc = _scenario(tmp_path, '<vType id="ego" sigma="0" maxSpeed="8.33"/>'
                             '<vehicle id="ego" type="ego" depart="0"><route edges="W2C C2E"/></vehicle>' + HUMAN)
    assert sc.ego.edges == ("W2C", "C2E") and sc.human.edges == ("S2C", "C2N")
    ep = cosim.run_episode(sc, KeepPlanner(), make_human("constant"), seed=2)
    assert ep.outcome in cosim.OUTCOMES and len(ep.trace) > 1


def test_a_vtype_distribution_is_drawn_by_sumo(tmp_path):
    vehicles = ('<vTypeDistribution id="mix"><vType id="small" length="4" probability="1" maxSpeed="8.33"/>'
                '<vType id="big" length="7" probability="1" maxSpeed="8.33"/></vTypeDistribution>'
                '<route id="east" edges="W2C C2E"/><vehicle id="ego" type="mix" route="east" depart="0"/>' + HUMAN)
    sc = _scenario(tmp_path, vehicles)
    assert sc.ego.vtype in ("small", "big") and sc.ego.length_m == {"small": 4.0, "big": 7.0}[sc.ego.vtype]
    ep = cosim.run_episode(sc, KeepPlanner(), make_human("constant"), seed=3)
    assert set(ep.trace["ego_length_m"]) == {sc.ego.length_m}


def test_a_flows_vehicle_is_found_by_id_and_refused_with_the_fix(tmp_path):
    vehicles = ('<route id="east" edges="W2C C2E"/><flow id="egos" route="east" begin="0" end="60" period="10"/>'
                + HUMAN)
    with pytest.raises(InputError, match=r"vehicle 'egos.1' \(ego\) is made by flow 'egos'.*a <vehicle> of its own"):
        _scenario(tmp_path, vehicles, ego="egos.1")


def test_a_vehicle_that_is_not_there_is_one_clear_error(tmp_path):
    vehicles = '<route id="east" edges="W2C C2E"/><flow id="egos" route="east" begin="0" end="20" period="10"/>' + HUMAN
    with pytest.raises(InputError, match=r"vehicle 'egos' \(ego\) never departs .*egos\.\*.*FLOW\.0"):
        _scenario(tmp_path, vehicles, ego="egos")
    with pytest.raises(InputError, match="nowhere"):
        _scenario(tmp_path, '<vehicle id="ego" depart="0"><route edges="W2C nowhere"/></vehicle>' + HUMAN)


def test_the_shipped_route_files_read_as_before(scenarios):
    for sc in scenarios.values():
        assert (sc.ego.length_m, sc.ego.width_m, sc.ego.max_speed_mps) == (5.0, 1.8, 8.33)
        assert sc.human.depart_lane == (1 if sc.name == "lane_switch" else 0)
