"""Your own SUMO network: `sumo-ipl scenario` writes a scenario for any network, and the README's commands
take it to demonstrations, models, episodes and a small study, with no file written by hand. Tested on a
network netgenerate builds at test time and on SUMO's own `cross` network (eclipse-sumo's tools/game)."""

from __future__ import annotations

import math
import shutil
import subprocess
import tomllib
from pathlib import Path

import pandas as pd
import pytest
import sumo as sumo_pkg

from sumo_ipl.world import scenario
from sumo_ipl.cli import main
from sumo_ipl.world.scenario_from_network import RULE

from conftest import NETWORKS, ROOT, SCENARIOS

SUMO_HOME = Path(sumo_pkg.SUMO_HOME)
CROSS = SUMO_HOME / "tools" / "game" / "cross" / "cross.net.xml"


def netgenerate(path: Path, length_m: float = 150.0, speed_mps: float = 13.89) -> Path:
    """A 3 x 3 grid of priority junctions; edges are named by their nodes (A1B1: from A1 to B1)."""
    subprocess.run([str(SUMO_HOME / "bin" / "netgenerate"), "--grid", "--grid.number", "3",
                    "--grid.length", str(length_m), "--default.speed", str(speed_mps), "--no-turnarounds",
                    "-o", str(path)], check=True, capture_output=True, timeout=60)
    return path


def cli(capsys, *argv) -> tuple[int, str, str]:
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize("name", SCENARIOS)
def test_the_generator_reproduces_the_shipped_scenarios_structure(tmp_path, capsys, scenarios, name):
    shipped = scenarios[name]
    lanes = ["--ego-lane", shipped.ego.depart_lane, "--human-lane", shipped.human.depart_lane]
    code, _, err = cli(capsys, "scenario", shipped.network_path, "--ego", " ".join(shipped.ego.edges),
                       "--human", ",".join(shipped.human.edges), *lanes, "--name", name, "--out", tmp_path)
    assert code == 0, err
    made = scenario.load(None, scenario_file=tmp_path / f"{name}.scenario.toml")
    # The structural content: conflict kind, goal, ids, routes, vTypes, steps (ranges are retuned elsewhere).
    for field in ("name", "conflict_kind", "goal", "goal_clearance_m", "step_length_s", "decision_period_s",
                  "time_limit_s", "human_vtype", "human_sumo_vtypes"):
        assert getattr(made, field) == getattr(shipped, field), field
    for car in ("ego", "human"):
        a, b = getattr(made, car), getattr(shipped, car)
        assert (a.id, a.vtype, a.edges, a.depart_lane, a.length_m, a.width_m, a.max_speed_mps) == \
            (b.id, b.vtype, b.edges, b.depart_lane, b.length_m, b.width_m, b.max_speed_mps)
    assert made.conflict.point == pytest.approx(shipped.conflict.point)
    assert made.network_path.resolve() == shipped.network_path.resolve()


def _rule(setting: str, key: str, v_lim: float) -> tuple[float, float]:
    lo, hi = (f * v_lim for f in RULE[setting][key])
    if key.startswith("v_"):
        return round(lo, 1), round(hi, 1)
    return math.ceil(lo * 10 - 1e-6) / 10, math.floor(hi * 10 + 1e-6) / 10


def test_the_ranges_follow_the_rule_on_a_generated_network(tmp_path, capsys):
    net = netgenerate(tmp_path / "grid.net.xml", length_m=150.0, speed_mps=13.89)
    code, _, err = cli(capsys, "scenario", net, "--ego", "A1B1 B1C1", "--human", "B0B1 B1B2", "--name", "g",
                       "--out", tmp_path, "--unsafe", "v_H=3:4")
    assert code == 0, err
    doc = tomllib.loads((tmp_path / "g.scenario.toml").read_text())
    assert (doc["conflict"], doc["goal"], doc["goal_clearance_m"]) == ("path_crossing", "past_conflict", 1.0)
    for setting in ("safe", "unsafe"):
        for key in ("d_R_m", "v_R_mps", "d_H_m", "v_H_mps"):
            expected = (3.0, 4.0) if (setting, key) == ("unsafe", "v_H_mps") else _rule(setting, key, 13.89)
            assert tuple(doc["settings"][setting][key]) == pytest.approx(expected, abs=1e-9), (setting, key)
    sc = scenario.load(None, scenario_file=tmp_path / "g.scenario.toml")
    assert sc.ego.max_speed_mps == pytest.approx(13.89) and sc.human.max_speed_mps == pytest.approx(13.89)


def test_a_range_that_sticks_out_of_the_first_edge_is_moved_into_it(tmp_path, capsys):
    net = netgenerate(tmp_path / "short.net.xml", length_m=60.0, speed_mps=13.89)
    assert cli(capsys, "scenario", net, "--ego", "A1B1 B1C1", "--human", "B0B1 B1B2", "--name", "s",
               "--out", tmp_path)[0] == 0
    sc = scenario.load(None, scenario_file=tmp_path / "s.scenario.toml")
    lo, hi = sc.settings["safe"].ranges["d_H_m"]
    room_hi = sc.conflict.s_human_m - sc.human.length_m  # the human starts on its first edge
    want_lo, want_hi = (f * 13.89 for f in RULE["safe"]["d_H_m"])  # 66.7..83.3 m: longer than the edge
    assert want_hi > room_hi
    assert hi == pytest.approx(math.floor(room_hi * 10) / 10) and hi - lo == pytest.approx(want_hi - want_lo, abs=0.2)


def test_a_lane_drop_gives_a_lane_switch_scenario(tmp_path, capsys):
    net = NETWORKS / "lane_switch.net.xml"
    assert cli(capsys, "scenario", net, "--ego", "road exit", "--ego-lane", 0, "--human", "road exit",
               "--human-lane", 1, "--name", "ls", "--out", tmp_path)[0] == 0
    cfg = (tmp_path / "ls.sumocfg").read_text()
    assert '<lateral-resolution value="0.8"/>' in cfg
    sc = scenario.load(None, scenario_file=tmp_path / "ls.scenario.toml")
    assert (sc.conflict_kind, sc.goal, sc.target_lane_index) == ("lane_end", "in_human_lane", 1)


BAD = [
    (["--ego", "A1B1 B1C1", "--human", "A0B0 B0C0"], "paths never meet"),
    (["--ego", "A1B1 C1C2", "--human", "B0B1 B1B2"], "edge A1B1 does not lead to edge C1C2 in the network; the shortest "
                                                     "path per sumolib is A1B1 B1C1 C1C2"),
    (["--ego", "A1B1 nowhere", "--human", "B0B1 B1B2"], "edge(s) ['nowhere'] are not in the network"),
    (["--ego", "A1B1 B1C1", "--human", "B0B1 B1B2", "--safe", "d_R=40"], "is not KEY=LOW:HIGH"),
    (["--ego", "A1B1 B1C1", "--human", "B0B1 B1B2", "--safe", "d_R=30:20"], "0 <= LOW <= HIGH"),
    (["--ego", "A1B1 B1C1", "--human", "B0B1 B1B2", "--safe", "d_R_m=300:400"], "the room its first edge leaves"),
    (["--ego", "A1B1 B1C1", "--human", "B0B1 B1B2", "--ego-lane", "3"], "has lanes 0..0"),
    (["--ego", "A1B1 B1C1", "--human", "B0B1 B1B2", "--name", "a/b"], "--name"),
    (["--ego", "A1B1 B1C1", "--human", "B0B1 B1B2", "--out", "{tmp}/missing"], "does not exist"),
]


@pytest.mark.parametrize("args, message", BAD, ids=[m for _, m in BAD])
def test_bad_scenario_input_is_one_line_and_writes_nothing(tmp_path, capsys, args, message):
    net = netgenerate(tmp_path / "grid.net.xml")
    before = set(tmp_path.rglob("*"))
    code, _, err = cli(capsys, "scenario", net, *[a.format(tmp=tmp_path) for a in args], "--out", tmp_path) \
        if "--out" not in args else cli(capsys, "scenario", net, *[a.format(tmp=tmp_path) for a in args])
    assert code == 2 and err.count("\n") == 1 and message in err and "Traceback" not in err, err
    assert set(tmp_path.rglob("*")) == before


def test_existing_scenario_files_are_kept_without_overwrite(tmp_path, capsys):
    net = netgenerate(tmp_path / "grid.net.xml")
    args = ["scenario", net, "--ego", "A1B1 B1C1", "--human", "B0B1 B1B2", "--out", tmp_path]
    assert cli(capsys, *args)[0] == 0
    text = (tmp_path / "grid.scenario.toml").read_text()
    code, _, err = cli(capsys, *args, "--safe", "d_R_m=30:31")
    assert code == 2 and "grid.rou.xml exists; pass --overwrite" in err
    assert (tmp_path / "grid.scenario.toml").read_text() == text
    assert cli(capsys, *args, "--safe", "d_R_m=30:31", "--overwrite")[0] == 0
    assert "d_R_m = [30.0, 31.0]" in (tmp_path / "grid.scenario.toml").read_text()


@pytest.mark.parametrize("network, ego, human", [
    ("netgenerate", "A1B1 B1C1", "B0B1 B1B2"),
    (CROSS, "1si 2o", "3si 4o"),  # SUMO's own crossing: 3 lanes, traffic lights, 50 km/h
], ids=["netgenerate", "sumo-cross"])
def test_from_a_network_to_a_small_study_with_no_file_written_by_hand(tmp_path, capsys, network, ego, human):
    """The README's worked example ("Your own network"), command by command."""
    net = netgenerate(tmp_path / "mine.net.xml") if network == "netgenerate" else network
    (tmp_path / "routes").mkdir()
    (tmp_path / "data").mkdir()
    name = "mine"
    steps = [
        ["scenario", net, "--ego", ego, "--human", human, "--name", name, "--out", tmp_path / "routes"],
        ["collect", "--scenarios", tmp_path / "routes" / f"{name}.scenario.toml", "--participants", 2, "--runs", 2,
         "--out", tmp_path / "data"],
        ["train", "--data", tmp_path / "data", "--scenarios", tmp_path / "routes" / f"{name}.scenario.toml",
         "--n-fit", 60, "--ks", 2, "--out", tmp_path / "models"],
        ["run", tmp_path / "routes" / f"{name}.scenario.toml", "--seed", 1],
        ["eval", tmp_path / "routes" / f"{name}.study.toml", "--runs", 1, "--workers", 1, "--no-progress",
         "--out", tmp_path / "study"],
    ]
    for argv in steps:
        code, out, err = cli(capsys, *argv)
        assert code == 0, (argv[0], err)
    assert (tmp_path / "data" / f"{name}.demos.parquet").is_file()
    assert {p.name for p in (tmp_path / "models").iterdir()} >= {f"{name}.{k}.{e}" for k in ("policy", "safe", "gp")
                                                                for e in ("npz", "json")}
    summary = pd.read_csv(tmp_path / "study" / "summary.csv")
    assert set(summary["scenario"]) == {name} and summary["errors"].sum() == 0 and len(summary) > 0
    assert (tmp_path / "study" / "report.md").is_file()


def test_missing_models_say_how_to_make_them(tmp_path, capsys):
    net = netgenerate(tmp_path / "grid.net.xml")
    (tmp_path / "routes").mkdir()
    assert cli(capsys, "scenario", net, "--ego", "A1B1 B1C1", "--human", "B0B1 B1B2", "--out", tmp_path / "routes")[0] == 0
    code, _, err = cli(capsys, "run", tmp_path / "routes" / "grid.scenario.toml")
    assert code == 4 and err.count("\n") == 1  # a model failure: the scenario's models are missing
    assert "no models for scenario 'grid'" in err and "sumo-ipl collect --scenarios grid" in err
    assert f"sumo-ipl train --scenarios grid --out {tmp_path / 'models'}" in err
    code, _, err = cli(capsys, "run", tmp_path / "routes" / "grid.scenario.toml", "--models", ROOT / "models")
    assert code == 4 and "no models for scenario 'grid' in" in err  # another folder, still named


def test_train_never_replaces_existing_models_unless_told(tmp_path, capsys):
    models = tmp_path / "models"
    shutil.copytree(ROOT / "models", models)
    shutil.copy(ROOT / "eval" / "fig3_mse.csv", tmp_path / "fig3_mse.csv")
    before = {p: p.read_bytes() for p in [*models.iterdir(), tmp_path / "fig3_mse.csv"]}
    code, _, err = cli(capsys, "train", "--data", ROOT / "data", "--scenarios", "intersection", "--n-fit", 30,
                       "--ks", 2, "--models", models, "--eval", tmp_path)
    assert code == 2 and err.count("\n") == 1
    assert "intersection.policy.npz exists" in err and "pass --overwrite" in err and "--out DIR" in err
    assert {p: p.read_bytes() for p in before} == before
    code, _, err = cli(capsys, "train", "--data", ROOT / "data", "--scenarios", "intersection", "--n-fit", 30,
                       "--ks", 2, "--models", models, "--eval", tmp_path, "--overwrite")
    assert code == 0, err
    assert (models / "intersection.policy.npz").read_bytes() != before[models / "intersection.policy.npz"]
