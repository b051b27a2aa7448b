"""Our TMTC against SUMO's own SSM device (an independent implementation), on real encounters.

Where the definitions agree they must agree in value; where they differ the test pins the
difference down and says why (README, "Metrics"):

- Crossing at a right angle, both cars at constant speed: SSM's crossing TTC is the time until the
  later car enters the conflict area, which is exactly when the two footprints first touch.
  Equal to within SUMO's output rounding (0.01 s).
- Merging: SSM's TTC is the later car's distance to the merge point (where the lanes join) over its
  speed. The footprints of two cars on converging lanes touch before that point, so our TMTC is
  smaller, and the real collision happens before SSM's TTC runs out.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pytest

from sumo_ipl import cosim
from sumo_ipl.human import make_human
from sumo_ipl.scenario import InitialState
from sumo_ipl.sumo import Sumo

from conftest import KeepPlanner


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
