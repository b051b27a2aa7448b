"""Traffic around the ego (issue 19, item 3): a warm-up (``--begin S``, a study's ``warmup_s``, a state
saved by SUMO) runs the route file's other demand before the ego and the humans are inserted into it;
``run X.sumocfg``; ``--end`` and ``--step-length`` honoured or refused in one line. Real SUMO, no mocks."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pandas as pd
import pyarrow.parquet as pq
import pytest
import sumo as sumo_pkg

from sumo_ipl import cosim
from sumo_ipl.cli import main
from sumo_ipl.cosim.stepper import EpisodeStepper
from sumo_ipl.errors import InputError
from sumo_ipl.humans import make_human
from sumo_ipl.planners import make_planner
from sumo_ipl.study.config import load_config
from sumo_ipl.world import scenario
from sumo_ipl.world.sumo import Sumo

from conftest import ROOT

TRAFFIC = ROOT / "routes" / "intersection_traffic.scenario.toml"
NET = ROOT / "networks" / "intersection.net.xml"
SUMO_BIN = Path(sumo_pkg.SUMO_HOME) / "bin" / "sumo"


def cli(capsys, *argv) -> tuple[int, str, str]:
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture(scope="module")
def traffic():
    return scenario.load(None, scenario_file=TRAFFIC)


def _episode(sc, warmup_s=0.0, seed=1, **kw):
    return cosim.run_episode(sc, make_planner("ipl-g"), make_human("table"), seed=seed, warmup_s=warmup_s, **kw)


def test_a_warmed_up_run_has_background_cars_near_the_ego(tmp_path, capsys):
    code, out, err = cli(capsys, "run", NET, "--scenario", TRAFFIC, "--begin", "20", "--seed", "1",
                         "--trace", tmp_path / "t.parquet")
    assert code == 0, err
    trace = pd.read_parquet(tmp_path / "t.parquet")
    near = trace.nearest_id[trace.nearest_id != ""]
    assert len(near) > 0 and all(n.startswith(("behind.", "oncoming.")) for n in near)
    assert trace.time_s.iloc[0] == 0.0  # the trace's clock starts at the insertion, after the warm-up
    # without the warm-up the network is empty around the ego in this short episode (the symptom)
    code, _, err = cli(capsys, "run", NET, "--scenario", TRAFFIC, "--seed", "1", "--trace", tmp_path / "c.parquet")
    assert code == 0, err
    assert (pd.read_parquet(tmp_path / "c.parquet").nearest_id == "").all()


def test_a_warm_up_of_zero_is_the_episode_without_one(traffic):
    a, b = _episode(traffic), _episode(traffic, warmup_s=0.0)
    pd.testing.assert_frame_equal(a.trace.drop(columns="plan_time_s"), b.trace.drop(columns="plan_time_s"))


def test_the_ego_and_humans_of_the_route_file_stay_out_of_the_warm_up(traffic):
    sim = Sumo()
    with EpisodeStepper(traffic, make_planner("ipl-g"), make_human("table"), sim=sim, warmup_s=30.0) as st:
        st.reset(1)
        assert sim.time_s() == pytest.approx(30.0 + traffic.step_length_s)  # row 0: one step after insertion
        assert st.ego_state.speed_mps == pytest.approx(st.initial.v_R_mps, abs=0.5)
        assert st.distances[0][1] == pytest.approx(st.initial.d_R_m, abs=0.5)  # at the sampled state


def test_a_background_car_in_the_insertion_spot_is_removed(traffic):
    """The flow behind the ego drives over its insertion spot: at some warm-up a car of it is there; it is
    removed (the documented choice), the ego is inserted at its sampled state, and nothing touches it."""
    sim = Sumo()
    with EpisodeStepper(traffic, make_planner("ipl-g"), make_human("table"), sim=sim) as st:
        for warm in range(5, 40):
            st.reset(1, warmup_s=float(warm))
            if st.blockers_removed:
                break
        assert st.blockers_removed, "no warm-up put a background car in the ego's spot"
        assert not set(st.blockers_removed) & set(sim.vehicle_ids())
        assert not st.collided
        while not st.done:
            st.step()
        assert st.outcome != "collision"


def test_a_warm_up_that_is_no_whole_number_of_steps_is_refused(traffic, capsys):
    with pytest.raises(InputError, match="whole number of .* 0.1 s steps"):
        _episode(traffic, warmup_s=0.05)
    code, _, err = cli(capsys, "run", NET, "--begin", "-3")
    assert code == 2 and "warm-up" in err and len(err.strip().splitlines()) <= 3


def test_a_saved_state_is_taken_as_the_start(tmp_path, capsys):
    routes = ROOT / "routes" / "intersection_traffic.rou.xml"
    # the user's own demand only: its vTypes are not the ego's, yet the route file still gives those
    demand = tmp_path / "demand.rou.xml"
    lines = [ln for ln in routes.read_text().splitlines() if '<vehicle id="' not in ln]
    demand.write_text("\n".join(lines))
    state = tmp_path / "state.xml"
    subprocess.run([str(SUMO_BIN), "-n", str(NET), "-r", str(demand), "--save-state.times", "20",
                    "--save-state.files", str(state), "--end", "21", "--no-step-log", "--no-warnings"],
                   check=True, capture_output=True, timeout=60, cwd=tmp_path)
    code, out, err = cli(capsys, "run", NET, "--scenario", TRAFFIC, "--seed", "1", "--load-state", state,
                         "--trace", tmp_path / "t.parquet")
    assert code == 0, err
    assert (pd.read_parquet(tmp_path / "t.parquet").nearest_id != "").any()
    code, _, err = cli(capsys, "run", NET, "--load-state", tmp_path / "missing.xml")
    assert code == 2 and "missing.xml" in err


def test_run_takes_a_sumocfg(tmp_path, capsys):
    code, out, err = cli(capsys, "run", ROOT / "routes" / "intersection.sumocfg")
    assert code == 0, err
    assert out.startswith("intersection:")
    # a .sumocfg without a scenario description beside it: one line naming --scenario
    cfg = tmp_path / "tjunc.sumocfg"
    cfg.write_text((ROOT / "routes" / "intersection.sumocfg").read_text()
                   .replace("../networks/intersection.net.xml", str(NET))
                   .replace('"intersection.rou.xml"', f'"{ROOT / "routes" / "intersection.rou.xml"}"'))
    code, _, err = cli(capsys, "run", cfg)
    assert code == 2 and "--scenario" in err and "tjunc.scenario.toml" in err
    code, out, err = cli(capsys, "run", cfg, "--scenario", ROOT / "routes" / "intersection.scenario.toml")
    assert code == 0, err
    # ... or the scenario file beside it whose routes are the configuration's
    shutil.copy(ROOT / "routes" / "intersection.scenario.toml", tmp_path / "mine.scenario.toml")
    text = (tmp_path / "mine.scenario.toml").read_text()
    (tmp_path / "mine.scenario.toml").write_text(
        text.replace('network = "../networks/intersection.net.xml"', f'network = "{NET}"')
        .replace('routes = "intersection.rou.xml"', f'routes = "{ROOT / "routes" / "intersection.rou.xml"}"'))
    code, out, err = cli(capsys, "run", cfg, "--models", ROOT / "models")
    assert code == 0, err


def test_a_sumocfg_begin_is_the_warm_up(tmp_path, capsys):
    cfg = tmp_path / "traffic.sumocfg"
    cfg.write_text(f"""<configuration>
    <input><net-file value="{NET}"/><route-files value="{TRAFFIC.with_name('intersection_traffic.rou.xml')}"/></input>
    <time><begin value="20"/><end value="60"/><step-length value="0.1"/></time>
</configuration>""")
    code, out, err = cli(capsys, "run", cfg, "--scenario", TRAFFIC, "--seed", "1", "--trace", tmp_path / "t.parquet")
    assert code == 0, err
    assert (pd.read_parquet(tmp_path / "t.parquet").nearest_id != "").any()


def test_end_is_the_time_limit_or_refused(tmp_path, capsys):
    code, out, err = cli(capsys, "run", NET, "--sumo-args", "--end 3", "--trace", tmp_path / "t.parquet")
    assert code == 0, err
    assert pd.read_parquet(tmp_path / "t.parquet").time_s.iloc[-1] <= 3.0 + 1e-9
    code, _, err = cli(capsys, "run", NET, "--sumo-args", "--end 300")
    assert code == 2 and "time_limit_s" in err and "40" in err
    code, _, err = cli(capsys, "run", NET, "--begin", "10", "--sumo-args", "--end 5")
    assert code == 2 and "not after the warm-up" in err


def test_a_step_length_other_than_the_scenarios_is_refused(capsys):
    code, _, err = cli(capsys, "run", NET, "--sumo-args", "--step-length 0.2")
    assert code == 2
    assert "0.2" in err and "step_length_s = 0.1" in err and "intersection.scenario.toml" in err
    assert "both files" not in err
    code, out, err = cli(capsys, "run", NET, "--sumo-args", "--step-length 0.1 --end 2")
    assert code == 0, err


def test_a_study_takes_a_warm_up(tmp_path):
    study = tmp_path / "s.toml"
    base = f'networks = "{ROOT / "networks"}"\nscenarios = ["intersection"]\nplanners = ["myopic"]\nruns = 1\n'
    study.write_text(base)
    plain = load_config(study)
    assert plain.warmup_s == 0.0 and "warmup_s" not in plain.to_json()
    study.write_text(base + "warmup_s = 20\n")
    warm = load_config(study)
    assert warm.warmup_s == 20.0 and warm.fingerprint() != plain.fingerprint()
    study.write_text(base + "warmup_s = -1\n")
    with pytest.raises(InputError, match="warmup_s"):
        load_config(study)
    from sumo_ipl.study.episode import run_task
    from sumo_ipl.study.tasks import main_tasks

    study.write_text(f'networks = "{ROOT / "networks"}"\nscenarios = ["{TRAFFIC}"]\nplanners = ["myopic"]\n'
                     "runs = 1\nwarmup_s = 20\n")
    cfg = load_config(study)
    task = main_tasks(cfg, None)[0]
    assert task.warmup_s == 20.0
    rec, _ = run_task(task)
    assert rec["outcome"] in ("goal", "timeout", "collision", "human_left"), rec


DEMAND = """<routes>
    <vType id="bg" vClass="passenger" length="5.00" minGap="2.50" maxSpeed="8.33" sigma="0.5"/>
    <route id="west_east" edges="W2C C2E"/>
    <flow id="behind" type="bg" route="west_east" begin="0" end="200" period="4" departSpeed="max"/>
</routes>
"""


def test_scenario_routes_keeps_the_route_files_demand(tmp_path, capsys):
    demand = tmp_path / "demand.rou.xml"
    demand.write_text(DEMAND)
    code, _, err = cli(capsys, "scenario", NET, "--routes", demand, "--ego", "west_east", "--human", "S2C C2N",
                       "--name", "x", "--out", tmp_path)
    assert code == 0, err
    written = (tmp_path / "x.rou.xml").read_text()
    assert '<flow id="behind"' in written and '<vType id="bg"' in written and '<route id="west_east"' in written
    toml = tmp_path / "x.scenario.toml"
    toml.write_text(toml.read_text().replace('name = "x"\n', 'name = "x"\nmodels = "intersection"\n', 1))
    code, _, err = cli(capsys, "run", toml, "--begin", "20", "--models", ROOT / "models", "--trace", tmp_path / "t.parquet")
    assert code == 0, err
    assert (pd.read_parquet(tmp_path / "t.parquet").nearest_id.str.startswith("behind.")).any()
    # an id the written file gives its own cars is refused in one line
    demand.write_text(DEMAND.replace('id="bg"', 'id="ego"').replace('type="bg"', 'type="ego"'))
    code, _, err = cli(capsys, "scenario", NET, "--routes", demand, "--ego", "west_east", "--human", "S2C C2N",
                       "--name", "y", "--out", tmp_path)
    assert code == 2 and "vType 'ego'" in err and "rename it" in err


def test_a_warmed_up_trace_says_so_in_its_metadata(tmp_path):
    """The warm-up is part of what a trace was run from; without one the metadata has no such key."""
    from sumo_ipl.cosim import trace_file

    traffic = str(TRAFFIC)
    for begin, expected in ((["--begin", "10"], 10.0), ([], None)):
        path = tmp_path / f"t{len(begin)}.parquet"
        assert main(["run", traffic, "--planner", "go", "--human", "constant", "--trace", str(path), *begin]) == 0
        raw = pq.read_schema(path).metadata[b"sumo_ipl.trace"]
        assert (b'"warmup_s"' in raw) == (expected is not None)
        assert trace_file.read_metadata(path).warmup_s == (expected or 0.0)
