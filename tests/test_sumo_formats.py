"""SUMO's own formats both ways: a .sumocfg per shipped scenario that plain SUMO runs, and gzipped networks."""

import gzip
import shutil
import subprocess
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
import sumo as sumo_pkg

from sumo_ipl import cosim
from sumo_ipl.world import scenario
from sumo_ipl.humans import make_human
from sumo_ipl.planners import make_planner
from sumo_ipl.world.sumo import SUBLANE_RESOLUTION_M

from conftest import NETWORKS, ROOT, SCENARIOS


@pytest.mark.parametrize("name", SCENARIOS)
def test_every_shipped_scenario_has_a_sumocfg_that_plain_sumo_runs(scenarios, name):
    sc = scenarios[name]
    cfg = ROOT / "routes" / f"{name}.sumocfg"
    values = {el.tag: el.get("value") for el in ET.parse(cfg).getroot().iter() if el.get("value") is not None}
    assert (cfg.parent / values["net-file"]).resolve() == sc.network_path.resolve()
    assert (cfg.parent / values["route-files"]).resolve() == sc.routes_path.resolve()
    assert float(values["step-length"]) == sc.step_length_s
    assert values.get("lateral-resolution") == (repr(SUBLANE_RESOLUTION_M) if sc.lane_switch else None)
    run = subprocess.run([str(Path(sumo_pkg.SUMO_HOME) / "bin" / "sumo"), "-c", str(cfg), "--no-step-log"],
                         capture_output=True, text=True, timeout=60)
    assert run.returncode == 0 and "Warning" not in run.stderr and "Error" not in run.stderr, run.stderr


def test_a_gzipped_network_runs_like_the_plain_one(tmp_path):
    """``NAME.net.xml.gz`` finds ``routes/NAME.scenario.toml`` and gives the same episode."""
    for folder in ("routes", "models"):
        shutil.copytree(ROOT / folder, tmp_path / folder)
    (tmp_path / "networks").mkdir()
    gz = tmp_path / "networks" / "intersection.net.xml.gz"
    gz.write_bytes(gzip.compress((NETWORKS / "intersection.net.xml").read_bytes()))
    runs = [cosim.run_episode(scenario.load(net), make_planner("heuristic-2"), make_human("table"), seed=3)
            for net in (NETWORKS / "intersection.net.xml", gz)]
    drop = ["plan_time_s"]
    assert runs[0].trace.drop(columns=drop).equals(runs[1].trace.drop(columns=drop))


def test_sumo_args_pass_through_and_a_bad_option_is_one_line(tmp_path, capsys):
    from sumo_ipl import cli

    fcd = tmp_path / "fcd.xml"
    net = str(NETWORKS / "intersection.net.xml")
    assert cli.main(["run", net, "--planner", "go", "--human", "constant", "--sumo-args", f"--fcd-output {fcd}"]) == 0
    steps = ET.parse(fcd).getroot().findall("timestep")
    assert len(steps) > 10 and {v.get("id") for v in steps[-1]} == {"ego", "human"}
    capsys.readouterr()
    for bad, says in (("--no-such-option 3", "SUMO refused the extra options"), ("fcd.xml", "must start with"),
                      ('"--x', "cannot be split")):
        assert cli.main(["run", net, "--sumo-args", bad]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and says in err and "Traceback" not in err, err
