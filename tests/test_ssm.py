"""Our TMTC against SUMO's own SSM device (an independent implementation), on real encounters.

Where the definitions agree they must agree in value; where they differ the test pins the
difference down and says why (docs/formats.md, "Metrics"):

- Crossing at a right angle, both cars at constant speed: SSM's crossing TTC is the time until the
  later car enters the conflict area, which is exactly when the two footprints first touch.
  Equal to within SUMO's output rounding (0.01 s).
- Merging: SSM's TTC is the later car's distance to the merge point (where the lanes join) over its
  speed. The footprints of two cars on converging lanes touch before that point, so our TMTC is
  smaller, and the real collision happens before SSM's TTC runs out.
- Turning left across oncoming traffic (a network built here with netconvert): our TMTC moves the
  footprints along the lanes, so from the first step it predicts the collision SUMO later detects
  (heading extrapolation sees none until the turn); SSM's crossing TTC is a little shorter (its
  conflict area is the centre-line crossing shifted by half a car width, lanes taken as orthogonal).
  Where the turner just clears the oncoming car, the footprints do overlap by a corner although SSM
  defines no TTC at any step (its first car's estimated exit is before the second's entry).
"""

from __future__ import annotations

import subprocess
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
import sumo as sumo_pkg

from sumo_ipl import cosim

from sumo_ipl.cosim import metrics
from sumo_ipl.world import scenario
from sumo_ipl.humans import make_human
from sumo_ipl.world.scenario import InitialState
from sumo_ipl.world.sumo import Sumo

from conftest import ROOT, KeepPlanner


def _with_ssm(sc, initial, tmp_path):
    out = tmp_path / "ssm.xml"
    ep = cosim.run_episode(sc, KeepPlanner(), make_human("constant"), initial=initial, seed=0, sumo_args=(
        "--device.ssm.explicit", sc.ego.id, "--device.ssm.measures", "TTC", "--device.ssm.trajectories", "true",
        "--device.ssm.range", "100", "--device.ssm.file", str(out)))
    Sumo().close()  # the device writes its encounters when the simulation ends
    conflicts = list(ET.parse(out).getroot().iter("conflict"))
    assert len(conflicts) == 1
    spans = {ch.tag: ch.get("values").split() for ch in conflicts[0] if ch.get("values") is not None}
    t = np.array(spans["timeSpan"], float)
    ttc = np.array([np.nan if v == "NA" else float(v) for v in spans["TTCSpan"]])
    ours = ep.trace.set_index(ep.trace.time_s.round(6)).tmtc_s.reindex(t.round(6)).to_numpy()
    ok = np.isfinite(ttc) & np.isfinite(ours)
    assert ok.sum() >= 10
    return ep, ttc[ok], ours[ok]


@pytest.mark.parametrize("d_r, d_h, v", [(20.0, 21.0, 5.0), (15.0, 17.0, 4.0), (25.0, 24.0, 6.0)])
def test_crossing_tmtc_equals_sumo_ttc(scenarios, tmp_path, d_r, d_h, v):
    ep, ttc, ours = _with_ssm(scenarios["intersection"], InitialState(d_r, v, d_h, v), tmp_path)
    assert ep.outcome == "collision"
    np.testing.assert_allclose(ours, ttc, atol=0.011)


def test_merging_tmtc_is_earlier_than_sumo_ttc(scenarios, tmp_path):
    sc = scenarios["lane_merge"]
    ep, ttc, ours = _with_ssm(sc, InitialState(30.0, 5.0, 28.0, 5.0), tmp_path)
    assert ep.outcome == "collision"
    assert np.all(ours < ttc)
    # SSM: the ego's remaining distance to the merge point over its speed (30 m at 5 m/s = 6 s at t = 0).
    assert ttc[0] == pytest.approx(30.0 / 5.0, abs=0.011)
    # The contact really came before SSM's TTC ran out, and no later than ours predicted at t = 0.
    t_collision = ep.trace.time_s[ep.trace.collision].iloc[0]
    assert t_collision < ttc[0]
    assert ours[0] <= t_collision + sc.step_length_s


NODES = """<nodes>
    <node id="C" x="0" y="0" type="priority"/>
    <node id="W" x="-100" y="0"/> <node id="E" x="100" y="0"/> <node id="N" x="0" y="100"/> <node id="S" x="0" y="-100"/>
</nodes>"""
EDGES = "<edges>" + "".join(
    f'<edge id="{a}2{b}" from="{a}" to="{b}" numLanes="1" speed="8.33" priority="{2 if "W" in a + b or "E" in a + b else 1}"/>'
    for a, b in (("W", "C"), ("C", "W"), ("E", "C"), ("C", "E"), ("N", "C"), ("C", "N"), ("S", "C"), ("C", "S"))) + "</edges>"


@pytest.fixture(scope="module")
def left_turn(tmp_path_factory):
    """A four-arm priority junction built by netconvert; the ego turns left (west -> north) across the
    human coming straight from the east. Vehicle types as the shipped intersection's; the goal is far
    past the junction so that an encounter plays out."""
    tmp = tmp_path_factory.mktemp("left_turn")
    (tmp / "networks").mkdir()
    (tmp / "routes").mkdir()
    (tmp / "lt.nod.xml").write_text(NODES)
    (tmp / "lt.edg.xml").write_text(EDGES)
    netconvert = Path(sumo_pkg.SUMO_HOME) / "bin" / "netconvert"
    subprocess.run([str(netconvert), "-n", str(tmp / "lt.nod.xml"), "-e", str(tmp / "lt.edg.xml"),
                    "-o", str(tmp / "networks" / "left_turn.net.xml"), "--offset.disable-normalization",
                    "--no-turnarounds", "--default.lanewidth", "3.2"], check=True, capture_output=True)
    routes = (ROOT / "routes" / "intersection.rou.xml").read_text()
    routes = routes.replace('edges="W2C C2E"', 'edges="W2C C2N"').replace('edges="S2C C2N"', 'edges="E2C C2W"')
    (tmp / "routes" / "left_turn.rou.xml").write_text(routes)
    desc = (ROOT / "routes" / "intersection.scenario.toml").read_text().replace("intersection", "left_turn")
    (tmp / "routes" / "left_turn.scenario.toml").write_text(desc.replace("goal_clearance_m = 1.0", "goal_clearance_m = 30.0"))
    return scenario.load(tmp / "networks" / "left_turn.net.xml")


def _left_turn_episode(sc, initial):
    ep = cosim.run_episode(sc, KeepPlanner(), make_human("constant"), initial=initial, seed=0, ssm=True)
    return ep, ep.trace["tmtc_s"].to_numpy(), ep.trace["ssm_ttc_s"].to_numpy()


@pytest.mark.parametrize("d_r, v_r, d_h, v_h", [(20.0, 5.0, 24.0, 5.0), (15.0, 4.0, 20.0, 5.0)])
def test_left_turn_tmtc_predicts_the_collision_from_the_start(left_turn, d_r, v_r, d_h, v_h):
    ep, ours, ssm = _left_turn_episode(left_turn, InitialState(d_r, v_r, d_h, v_h))
    assert ep.outcome == "collision"
    t = ep.trace["time_s"].to_numpy()
    t_collision = t[ep.trace["collision"].to_numpy()][0]
    # Along the paths: at constant speeds the prediction at t = 0 comes true: the footprints as SUMO
    # places them first overlap in the step after it, and SUMO reports the collision then or a step later.
    t_overlap = _first_overlap_s(ep.trace)
    assert t_overlap - left_turn.step_length_s <= ours[0] <= t_overlap
    assert t_overlap <= t_collision <= t_overlap + left_turn.step_length_s + 1e-9
    np.testing.assert_allclose(ours[: len(t) // 2] + t[: len(t) // 2], ours[0], atol=0.01)
    # Along the heading the turning car points east and misses the human: no conflict at first.
    assert metrics.tmtc_series(ep.trace).iloc[0] == np.inf
    # SSM's crossing TTC sees the conflict too, a little earlier than the footprints touch.
    both = np.isfinite(ours) & np.isfinite(ssm)
    assert both.sum() >= 10
    assert np.all((ssm[both] <= ours[both]) & (ours[both] - ssm[both] < 0.2))


def test_left_turn_overlap_that_ssm_does_not_see(left_turn):
    ep, ours, ssm = _left_turn_episode(left_turn, InitialState(25.0, 6.0, 22.0, 4.0))
    # The footprints, as SUMO placed them, overlap at some step (a corner clipped as the turner clears;
    # SUMO's own check reports no collision) ...
    t_overlap = _first_overlap_s(ep.trace)
    assert not ep.trace["collision"].any()
    # ... which our TMTC saw coming from the start, while SSM defines no TTC at any step.
    assert t_overlap - left_turn.step_length_s <= ours[0] <= t_overlap
    assert np.isnan(ssm).all()


def _first_overlap_s(tr) -> float:
    """First time [s] at which the two footprints, where SUMO placed them, overlap (inf: never)."""
    standing = metrics.tmtc_s(tr.ego_x_m, tr.ego_y_m, tr.ego_angle_deg, 0.0, tr.ego_length_m, tr.ego_width_m,
                              tr.human_x_m, tr.human_y_m, tr.human_angle_deg, 0.0, tr.human_length_m, tr.human_width_m)
    return float(tr.time_s[standing == 0].iloc[0]) if (standing == 0).any() else np.inf
