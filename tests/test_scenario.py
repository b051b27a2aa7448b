"""Scenarios: the networks rebuild byte for byte, and the colliding point comes from the geometry."""

from __future__ import annotations

import shutil
import sys
from pathlib import Path

import numpy as np
import pytest

from sumo_ipl.world import scenario
from sumo_ipl.errors import InputError

from conftest import NETWORKS, ROOT, SCENARIOS


@pytest.mark.sumo
def test_networks_rebuild_byte_for_byte(tmp_path):
    for name in SCENARIOS:
        for ext in ("nod", "edg", "con"):
            shutil.copy(NETWORKS / f"{name}.{ext}.xml", tmp_path)
    sys.path.insert(0, str(NETWORKS))
    try:
        import build
    finally:
        sys.path.remove(str(NETWORKS))
    for name in SCENARIOS:
        out = build.build(name, src_dir=tmp_path, out_dir=tmp_path)
        assert out.read_bytes() == (NETWORKS / f"{name}.net.xml").read_bytes(), name


def test_intersection_point_is_where_the_lanes_cross(scenarios):
    sc = scenarios["intersection"]
    # Right-hand traffic, one 3.2 m lane per direction: the ego's lane runs along y = -1.6 and the
    # human's (northbound) along x = +1.6, so the centrelines cross at (1.6, -1.6).
    assert sc.conflict.point == pytest.approx((1.6, -1.6))
    # The ego starts 100 m west of the junction centre: 101.6 m of path to x = 1.6.
    assert sc.conflict.s_ego_m == pytest.approx(101.6)
    assert sc.conflict.s_human_m == pytest.approx(98.4)


def test_merge_point_is_where_the_ramp_joins(scenarios):
    sc = scenarios["lane_merge"]
    # Both via lanes end where main_out begins; that is the first point the two paths share.
    import sumolib

    net = sumolib.net.readNet(str(sc.network_path))
    start_of_main_out = net.getLane("main_out_0").getShape()[0]
    assert sc.conflict.point == pytest.approx(start_of_main_out)


def test_lane_switch_point_is_the_end_of_the_ego_lane(scenarios):
    sc = scenarios["lane_switch"]
    import sumolib

    net = sumolib.net.readNet(str(sc.network_path))
    lane = net.getLane("road_0")
    assert sc.conflict.point == pytest.approx(lane.getShape()[-1])
    assert sc.conflict.s_ego_m == pytest.approx(lane.getLength())
    # The human's lane runs beside it, so the projected point is as far along its path.
    assert sc.conflict.s_human_m == pytest.approx(lane.getLength())


@pytest.mark.sumo
def test_an_edited_network_moves_the_colliding_point(tmp_path):
    """Shift the minor road and the junction 10 m east in the sources: the point follows."""
    name = "intersection"
    for ext in ("edg", "con"):
        shutil.copy(NETWORKS / f"{name}.{ext}.xml", tmp_path)
    nod = (NETWORKS / f"{name}.nod.xml").read_text()
    for node in "CNS":
        nod = nod.replace(f'id="{node}" x="0.0"', f'id="{node}" x="10.0"')
    (tmp_path / f"{name}.nod.xml").write_text(nod)
    net_dir, routes_dir = tmp_path / "networks", tmp_path / "routes"
    net_dir.mkdir(), routes_dir.mkdir()
    sys.path.insert(0, str(NETWORKS))
    try:
        import build
    finally:
        sys.path.remove(str(NETWORKS))
    build.build(name, src_dir=tmp_path, out_dir=net_dir)
    for f in (f"{name}.rou.xml", f"{name}.scenario.toml"):
        shutil.copy(ROOT / "routes" / f, routes_dir)
    sc = scenario.load(net_dir / f"{name}.net.xml")
    assert sc.conflict.point == pytest.approx((11.6, -1.6))


@pytest.mark.parametrize("name", SCENARIOS)
@pytest.mark.parametrize("setting", ["safe", "unsafe"])
def test_sampled_states_fit_the_network(scenarios, name, setting):
    sc = scenarios[name]
    rng = np.random.default_rng(7)
    for _ in range(50):
        st = sc.settings[setting].sample(rng)
        pos_r, pos_h = sc.depart_pos_m(st)
        lo, hi = sc.settings[setting].ranges["d_R_m"]
        assert lo <= st.d_R_m <= hi
        assert pos_r > 0 and pos_h > 0


def test_goal_rules(scenarios):
    inter, switch = scenarios["intersection"], scenarios["lane_switch"]
    # Goal: the ego's rear (front + 5 m) is 1 m past the colliding point.
    assert not inter.at_goal(-5.9, 0)
    assert inter.at_goal(-6.0, 0)
    assert switch.at_goal(10.0, switch.target_lane_index)
    assert not switch.at_goal(-10.0, switch.ego.depart_lane)


@pytest.mark.sumo
def test_a_route_that_does_not_fit_the_network_is_refused(tmp_path):
    routes = (ROOT / "routes" / "intersection.rou.xml").read_text().replace('edges="W2C C2E"', 'edges="W2C nowhere"')
    bad = tmp_path / "bad.rou.xml"
    bad.write_text(routes)
    with pytest.raises(InputError, match="nowhere.* not known"):
        scenario.load(NETWORKS / "intersection.net.xml", routes=bad)


def test_contact_zone_entry_from_the_geometry(scenarios):
    # Right-angle crossing: the footprints (1.8 m wide) can touch once the ego's centreline is within
    # (1.8 + 1.8) / 2 = 1.8 m of the human's, i.e. 1.8 m before the point (to the 0.1 m sampling step).
    inter = scenarios["intersection"]
    assert inter.ego_zone_entry_m == pytest.approx(1.8, abs=0.11)
    assert inter.human_zone_entry_m == pytest.approx(1.8, abs=0.11)
    # Merge: the ramp converges over the junction, so the cars can touch metres before the lanes join
    # (SUMO's own collision in tests/test_ssm.py comes about 11.5 m before the point).
    merge = scenarios["lane_merge"]
    assert 8.0 < merge.ego_zone_entry_m < 15.0
    assert merge.human_zone_entry_m == pytest.approx(merge.ego_zone_entry_m, abs=1.0)


TRAFFIC = ROOT / "routes" / "intersection_traffic.scenario.toml"


@pytest.mark.sumo
def test_several_humans_each_meet_the_ego_at_their_own_point():
    sc = scenario.load(NETWORKS / "intersection.net.xml", scenario_file=TRAFFIC)
    first, second = sc.pairs
    assert (first.human.id, second.human.id) == ("human", "human2") and sc.model_name == "intersection"
    # the northern human crosses the ego's lane (y = -1.6) on the southbound lane, x = -1.6: 3.2 m earlier
    assert second.conflict.point == pytest.approx((-1.6, -1.6))
    assert second.conflict.s_ego_m == pytest.approx(first.conflict.s_ego_m - 3.2)
    state = sc.sample("safe", np.random.default_rng(0))
    view = sc.pair_state(state, 1)
    assert view.d_R_m == pytest.approx(state.d_R_m - 3.2) and (view.d_H_m, view.v_H_mps) == state.others[0]
    assert second.depart_pos_m(view)[0] == pytest.approx(first.depart_pos_m(sc.pair_state(state, 0))[0])
    assert not second.others and sc.pair_state(state, 0).others == ()


@pytest.mark.parametrize("old, new, message", [
    ('id = "human2"', 'id = "human"', 'ids .* repeat'),
    ('conflict = "path_crossing"', 'conflict = "lane_end"', 'further humans need conflict'),
])
def test_bad_further_humans_are_refused_in_one_line(tmp_path, old, new, message):
    text = TRAFFIC.read_text().replace(old, new)
    shutil.copy(ROOT / "routes" / "intersection_traffic.rou.xml", tmp_path)
    path = tmp_path / "t.scenario.toml"
    path.write_text(text.replace('"../networks/', f'"{NETWORKS}/'))
    with pytest.raises(InputError, match=message) as err:
        scenario.load(NETWORKS / "intersection.net.xml", scenario_file=path)
    assert "\n" not in str(err.value)


LANE_MERGE = ROOT / "routes" / "lane_merge.scenario.toml"
CALIBRATED = "\n[participants]\nreaction_median_s = 0.9\nreaction_p75_s = 1.2\nreaction_max_s = 2.0\n"


def _merge_with(tmp_path, extra: str) -> Path:
    shutil.copy(ROOT / "routes" / "lane_merge.rou.xml", tmp_path)
    path = tmp_path / "m.scenario.toml"
    path.write_text(LANE_MERGE.read_text().replace('"../networks/', f'"{NETWORKS}/') + extra)
    return path


@pytest.mark.sumo
def test_a_participants_section_draws_reaction_times_from_published_figures(tmp_path):
    """``[participants]``: each person's reaction time from a lognormal by its median and 75th percentile
    (Johansson & Rumar 1971: 0.9 / 1.2 s), answered at the nearest 0.5 s decision, 0.5 to 2.0 s."""
    from sumo_ipl.humans import participants as P

    shipped = scenario.load(None, scenario_file=LANE_MERGE)
    sc = scenario.load(None, scenario_file=_merge_with(tmp_path, CALIBRATED))
    assert not shipped.reaction.calibrated and sc.reaction.calibrated
    answered = 0.5 * (1 + np.array([p.reaction_decisions for p in P.draw_for(20000, np.random.default_rng(0), sc)]))
    share = {t: float(np.mean(answered == t)) for t in (0.5, 1.0, 1.5, 2.0)}
    # P(RT < 0.75 s), P(0.75 <= RT < 1.25), ... of the lognormal (median 0.9, sigma ln(1.2/0.9)/z_0.75 = 0.427)
    for t, expected in zip(share, (0.335, 0.446, 0.160, 0.059)):
        assert share[t] == pytest.approx(expected, abs=0.01)
    assert sum(share.values()) == 1.0
    # the shipped population: 0.5 or 1.0 s, half each, from the same draws as before the option existed
    default = [p.reaction_decisions for p in P.draw_for(2000, np.random.default_rng(0), shipped)]
    assert default == [p.reaction_decisions for p in P.draw(2000, np.random.default_rng(0), 8.33)]
    assert set(default) == {0, 1}


GAPS = "\n[participants]\ncritical_gap_mean_s = 1.0\ncritical_gap_sd_s = 0.24\n"


@pytest.mark.sumo
def test_a_participants_section_draws_critical_gaps_from_published_figures(tmp_path):
    """``[participants]``: each role's critical gap is the quantile 1 - b of a lognormal by its published mean
    and standard deviation, so over both roles the population's gaps are (nearly) that distribution, the
    aggressive ones the shorter; the shipped population keeps 2 - 5 b and its draws."""
    from sumo_ipl.humans import participants as P

    shipped = scenario.load(None, scenario_file=LANE_MERGE)
    sc = scenario.load(None, scenario_file=_merge_with(tmp_path, GAPS))
    assert sc.critical_gaps.calibrated and not sc.reaction.calibrated and not shipped.critical_gaps.calibrated
    people = P.draw_for(20000, np.random.default_rng(0), sc)
    gaps = {i: np.array([p.critical_gap_s(i) for p in people]) for i in ("aggressive", "conservative")}
    pooled = np.concatenate(list(gaps.values()))  # each person in both roles, as the demonstrations have them
    assert pooled.mean() == pytest.approx(1.0, abs=0.02) and pooled.std() == pytest.approx(0.24, abs=0.02)
    assert np.median(gaps["aggressive"]) < 0.9 < 1.05 < np.median(gaps["conservative"])
    assert (gaps["aggressive"] <= gaps["conservative"]).all() and pooled.min() > 0
    # a person's gap follows from its temperament: the same draws as the shipped population's
    plain = P.draw_for(20000, np.random.default_rng(0), shipped)
    assert [p.temperament for p in plain] == [p.temperament for p in people]
    assert [p.params()["critical_gap_s_aggressive"] for p in plain[:50]] == [
        round(2 - 5 * p.boldness("aggressive"), 4) for p in plain[:50]]
    live = P.ParticipantHuman()  # --human participant: a new person of the scenario's population
    live.reset(sc, "conservative", np.random.default_rng(1))
    assert live.driver.p.gaps == sc.critical_gaps and 0.4 < live.driver.gap_s < 2.0
    # collect draws its people so and says so: the metadata holds each person's gaps and the distribution
    from sumo_ipl.demos.collect import collect_scenario

    _, meta = collect_scenario(sc, n_participants=2, runs=1, seed=0)
    assert "lognormal (mean 1 s, standard deviation 0.24 s)" in meta["how_made"]
    lo, hi = P.BOLDNESS_RANGE["aggressive"]
    for m in meta["participant_params"].values():
        assert m["critical_gap_s_aggressive"] == round(sc.critical_gaps.gap_s(lo + (hi - lo) * m["temperament"]), 4)


@pytest.mark.parametrize("extra, message", [
    (GAPS.replace("critical_gap_sd_s = 0.24\n", ""), "gives critical_gap_mean_s without critical_gap_sd_s"),
    (GAPS.replace("0.24", "-1"), "critical_gap_sd_s"),
    (GAPS.replace("1.0", "inf"), "critical_gap_mean_s"),
    ("\n[participants]\nreaction_max_s = 2.0\n", "draws nothing"),
    (GAPS + "reaction_max_s = 2.0\n", "reaction_max_s needs reaction_median_s"),
    (GAPS.replace("0.24", "1.5"), "critical_gap_sd_s = 1.5 must be at most critical_gap_mean_s = 1.0"),
    (GAPS.replace("1.0", "0.05"), "critical_gap_mean_s"),
    (CALIBRATED.replace("1.2", "0.8"), "reaction_p75_s = 0.8 must be above reaction_median_s"),
    (CALIBRATED.replace("2.0", "0.25"), "reaction_max_s = 0.25 is below one decision period"),
    (CALIBRATED.replace("0.9", "nan"), "reaction_median_s"),
    (CALIBRATED + "reaction_mean_s = 1.0\n", "reaction_mean_s"),
])
def test_a_bad_participants_section_is_refused_in_one_line(tmp_path, extra, message):
    with pytest.raises(InputError, match=message) as err:
        scenario.load(None, scenario_file=_merge_with(tmp_path, extra))
    assert "\n" not in str(err.value)


def test_the_model_sidecars_of_a_scenario_file_are_found_without_loading_it():
    """What a study's fingerprint hashes: a scenario file's own models, or those its ``models`` key names,
    in its models folder beside routes/ or the one given (no SUMO started: a fast test)."""
    from sumo_ipl.world.scenario import model_sidecars

    kinds = ("policy", "safe", "gp")
    assert model_sidecars(ROOT / "routes" / "intersection_traffic.scenario.toml") == \
        [ROOT.resolve() / "models" / f"intersection.{k}.json" for k in kinds]  # (models = "intersection")
    assert model_sidecars(ROOT / "routes" / "lane_merge_dense.scenario.toml", "elsewhere") == \
        [Path("elsewhere") / f"lane_merge_dense.{k}.json" for k in kinds]
