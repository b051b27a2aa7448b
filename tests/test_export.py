"""`sumo-ipl export`: the FCD file is what SUMO itself writes and what its tools read; Parquet/CSV keep
every column; bad input is one line, exit status 2, and nothing written."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest
import sumo as sumo_pkg
import sumolib

from sumo_ipl import cosim

from sumo_ipl.cosim import trace_file
from sumo_ipl.views import export
from sumo_ipl.cli import main
from sumo_ipl.errors import InputError
from sumo_ipl.humans import make_human
from sumo_ipl.planners import make_planner
from sumo_ipl.world.sumo import Sumo

from conftest import NETWORKS

FCD_ATTRS = ["id", "x", "y", "angle", "type", "speed", "pos", "lane", "slope"]


def _read_fcd(path: Path) -> dict[str, dict[str, object]]:
    """time -> vehicle id -> attributes, read by SUMO's own parser (sumolib)."""
    out: dict[str, dict[str, object]] = {}
    for step, veh in sumolib.xml.parse_fast_nested(str(path), "timestep", ["time"], "vehicle", FCD_ATTRS):
        out.setdefault(step.time, {})[veh.id] = veh
    return out


@pytest.fixture(scope="module")
def sumo_and_ours(scenarios, tmp_path_factory):
    """One intersection episode, with SUMO's own --fcd-output of it and our export of its trace."""
    tmp = tmp_path_factory.mktemp("fcd")
    sc = scenarios["intersection"]
    sim = Sumo()
    ep = cosim.run_episode(sc, make_planner("heuristic"), make_human("sumo"), seed=2, sim=sim,
                           sumo_args=("--fcd-output", str(tmp / "sumo.fcd.xml")))
    sim.close()  # SUMO closes its output files
    ours = export.to_fcd(ep.trace, tmp / "ours.fcd.xml", scenario=sc)
    return ep, tmp / "sumo.fcd.xml", ours


def test_fcd_matches_what_sumo_writes_itself(sumo_and_ours):
    ep, sumo_file, ours = sumo_and_ours
    theirs, mine = _read_fcd(sumo_file), _read_fcd(ours)
    assert list(mine) == list(theirs) == [f"{t:.2f}" for t in ep.trace["time_s"]]
    for t in theirs:
        assert set(mine[t]) == set(theirs[t]) == {"ego", "human"}
        for vid in theirs[t]:
            a, b = theirs[t][vid], mine[t][vid]
            assert (b.type, b.lane) == (a.type, a.lane)
            for attr in ("x", "y", "angle", "speed", "pos"):
                # SUMO rounds its own values; ours are the same values (pos re-measured on the network)
                assert float(getattr(b, attr)) == pytest.approx(float(getattr(a, attr)), abs=0.0101), (t, vid, attr)


def test_fcd_round_trips_ids_positions_and_times(sumo_and_ours):
    ep, _, ours = sumo_and_ours
    fcd = _read_fcd(ours)
    tr = ep.trace
    assert len(fcd) == len(tr)
    for (_, row), (t, vehicles) in zip(tr.iterrows(), fcd.items()):
        assert float(t) == pytest.approx(row["time_s"], abs=0.005)
        for car in ("ego", "human"):
            v = vehicles[car]
            assert float(v.x) == pytest.approx(row[f"{car}_x_m"], abs=0.005)
            assert float(v.y) == pytest.approx(row[f"{car}_y_m"], abs=0.005)
            assert float(v.angle) == pytest.approx(row[f"{car}_angle_deg"], abs=0.005)
            assert v.lane == row[f"{car}_lane"]


def test_sumo_trace_exporter_reads_the_fcd(sumo_and_ours, tmp_path):
    ep, _, ours = sumo_and_ours
    tool = Path(sumo_pkg.SUMO_HOME) / "tools" / "traceExporter.py"
    out = tmp_path / "gps.dat"
    res = subprocess.run([sys.executable, str(tool), "-i", str(ours), "--gpsdat-output", str(out)],
                         capture_output=True, text=True, timeout=120,
                         env={"SUMO_HOME": str(sumo_pkg.SUMO_HOME), "PATH": ""})
    assert res.returncode == 0, res.stderr
    rows = [line.split("\t") for line in out.read_text().splitlines()]
    assert len(rows) == 2 * len(ep.trace)
    ego = [r for r in rows if r[0] == "ego"]
    assert [float(r[2]) for r in ego] == pytest.approx(ep.trace["ego_x_m"].tolist(), abs=0.005)


def test_fcd_without_scenario_uses_role_names(sumo_and_ours, tmp_path):
    ep, _, _ = sumo_and_ours
    path = export.to_fcd(ep.trace, tmp_path / "plain.fcd.xml")
    steps = list(sumolib.output.parse(str(path), "timestep"))  # sumolib's full (non-regex) reader
    assert len(steps) == len(ep.trace)
    ego, human = steps[0].vehicle
    assert (ego.id, ego.type, human.id, human.type) == ("ego", "ego", "human", "human")
    assert float(ego.x) == pytest.approx(ep.trace["ego_x_m"].iloc[0], abs=0.005)
    assert float(ego.pos) == pytest.approx(ep.trace["ego_lane_pos_m"].iloc[0], abs=0.005)  # from the trace
    # An older trace without the lane-position columns: pos is not measurable without the network.
    old = ep.trace.drop(columns=["ego_lane_pos_m", "human_lane_pos_m"])
    ego = next(iter(sumolib.output.parse(str(export.to_fcd(old, tmp_path / "old.fcd.xml")), "timestep"))).vehicle[0]
    assert ego.getAttributeSecure("pos", None) is None


@pytest.mark.parametrize("fmt", ["parquet", "csv"])
def test_table_exports_keep_every_column(sumo_and_ours, tmp_path, fmt):
    ep, _, _ = sumo_and_ours
    path = export.export(ep.trace, tmp_path / f"t{export.FORMATS[fmt]}", fmt)
    back = trace_file.load(path)
    assert list(back.columns) == list(ep.trace.columns)  # plan_time_s included
    if fmt == "csv":  # CSV cannot tell an empty string (the last row's action) from a missing value
        back["action_R"] = back["action_R"].fillna("")
    pd.testing.assert_frame_equal(back, ep.trace, check_dtype=False)


def test_cli_export_every_format_next_to_the_trace(tmp_path, capsys):
    src = tmp_path / "ep.csv"
    assert main(["run", str(NETWORKS / "lane_switch.net.xml"), "--seed", "1", "--human", "sumo", "--trace", str(src)]) == 0
    assert main(["export", str(src), "--network", str(NETWORKS / "lane_switch.net.xml")]) == 0
    assert main(["export", str(src), "--format", "parquet"]) == 0
    assert main(["export", str(src), "--format", "csv", "-o", str(tmp_path / "copy.csv")]) == 0
    assert {p.name for p in tmp_path.iterdir()} == {"ep.csv", "ep.csv.json", "ep.fcd.xml", "ep.parquet", "copy.csv",
                                                     "copy.csv.json"}  # (a CSV's metadata beside it)
    assert trace_file.read_metadata(tmp_path / "copy.csv") == trace_file.read_metadata(tmp_path / "ep.parquet")
    fcd = _read_fcd(tmp_path / "ep.fcd.xml")
    assert len(fcd) == len(trace_file.load(src))
    assert next(iter(fcd.values()))["human"].type in ("human_aggressive", "human_conservative")
    assert "ep.fcd.xml" in capsys.readouterr().out


@pytest.mark.parametrize("name, human", [("intersection", "table"), ("lane_switch", "sumo")])
def test_replay_runs_in_plain_sumo_and_moves_the_cars_as_in_the_trace(tmp_path, capsys, name, human):
    net = str(NETWORKS / f"{name}.net.xml")
    src = tmp_path / "ep.parquet"
    assert main(["run", net, "--seed", "1", "--human", human, "--trace", str(src)]) == 0
    assert main(["export", str(src), "--format", "replay", "--network", net]) == 0
    config = tmp_path / "ep.replay.sumocfg"
    assert {p.name for p in tmp_path.iterdir()} == {"ep.parquet", config.name, "ep.replay.fcd.xml",
                                                     "ep.replay.vtypes.add.xml"}
    out = tmp_path / "replayed.fcd.xml"
    sumo = Path(sumo_pkg.SUMO_HOME) / "bin" / "sumo"
    run = subprocess.run([str(sumo), "-c", str(config), "--fcd-output", str(out), "--no-step-log"],
                         capture_output=True, text=True, timeout=120, cwd="/")
    assert run.returncode == 0, run.stderr
    replayed, tr = _read_fcd(out), trace_file.load(src)
    assert list(replayed) == [f"{t:.2f}" for t in tr["time_s"]]  # the episode's steps, no more
    for (_, row), vehicles in zip(tr.iterrows(), replayed.values()):
        assert set(vehicles) == {"ego", "human"}
        for car in ("ego", "human"):
            v = vehicles[car]
            for attr, col in (("x", "x_m"), ("y", "y_m"), ("angle", "angle_deg")):
                assert float(getattr(v, attr)) == pytest.approx(row[f"{car}_{col}"], abs=0.0101), (row.time_s, car, attr)
            assert v.lane == row[f"{car}_lane"]


def test_default_output_names():
    assert export.default_output("runs/a.parquet", "fcd") == Path("runs/a.fcd.xml")
    assert export.default_output("a.csv", "parquet") == Path("a.parquet")
    with pytest.raises(InputError, match="unknown export format 'kml'; use one of fcd, replay, parquet, csv"):
        export.default_output("a.csv", "kml")


def test_a_failing_write_leaves_nothing(sumo_and_ours, tmp_path):
    ep, _, _ = sumo_and_ours
    broken = ep.trace.astype({"ego_x_m": object})
    broken.loc[len(broken) // 2, "ego_x_m"] = "not a number"  # fails half-way through the file
    with pytest.raises(ValueError):
        export.to_fcd(broken, tmp_path / "half.fcd.xml")
    assert list(tmp_path.iterdir()) == []


def _bad_traces(tmp_path: Path) -> dict[str, Path]:
    garbage = tmp_path / "garbage.parquet"
    garbage.write_bytes(b"PAR1 this is not parquet")
    no_cols = tmp_path / "no_cols.csv"
    no_cols.write_text("step,time_s\n0,0.0\n")
    return {"missing": tmp_path / "nope.parquet", "garbage": garbage, "no_cols": no_cols}


@pytest.mark.parametrize("case, extra, message", [
    ("missing", [], "trace file '.*nope.parquet' not found"),
    ("garbage", [], "could not be read"),
    ("no_cols", [], "the trace lacks column"),
    ("good", ["--format", "parquet", "-o", "{tmp}/x.csv"], "must end in .parquet for --format parquet"),
    ("good", ["-o", "{tmp}/x.txt"], "must end in .xml"),
    ("good", ["-o", "{tmp}/no/such/dir/x.fcd.xml"], "does not exist; create it first"),
    ("good", ["--network", "{tmp}/none.net.xml"], "network file .* not found"),
    ("cut_mid", [], "is incomplete"),
    ("cut_row", [], "is incomplete"),
    ("good", ["-o", "{tmp}/dir.fcd.xml"], "is a folder"),
    ("good", ["-o", "{tmp}/good.parquet/x.fcd.xml"], "which is a file, not a folder"),
    ("good", ["-o", "{tmp}/" + "n" * 246 + ".fcd.xml"], "too long for this file system"),
    ("good", ["--format", "replay"], "a replay needs the trace's scenario .*; pass --scenario FILE"),
    ("good", ["--format", "replay", "--network", str(NETWORKS / "intersection.net.xml"), "-o", "{tmp}/x.xml"],
     "must end in .sumocfg"),
])
def test_bad_input_is_one_line_exit_2_nothing_written(tmp_path, capsys, case, extra, message, sumo_and_ours):
    ep, _, _ = sumo_and_ours
    paths = _bad_traces(tmp_path)
    paths["good"] = trace_file.save(ep.trace, tmp_path / "good.parquet")
    whole = trace_file.save(ep.trace, tmp_path / "whole.csv").read_bytes()
    for name, cut in (("cut_mid", len(whole) // 2), ("cut_row", whole.rfind(b"\n", 0, len(whole) // 2) + 1)):
        paths[name] = tmp_path / f"{name}.csv"
        paths[name].write_bytes(whole[:cut])
    (tmp_path / "dir.fcd.xml").mkdir()
    before = sorted(tmp_path.iterdir())
    args = ["export", str(paths[case]), *(a.format(tmp=tmp_path) for a in extra)]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert re.search(message, err), err
    assert sorted(tmp_path.iterdir()) == before


def test_unknown_format_is_a_usage_error(tmp_path, capsys):
    assert main(["export", str(tmp_path / "t.csv"), "--format", "kml"]) == 2
    err = capsys.readouterr().err
    assert "invalid choice: 'kml'" in err and err.count("\n") == 1


def test_a_human_that_left_the_network_is_no_longer_in_the_fcd(scenarios, tmp_path):
    """After passing its conflict the human drives off the network; the episode goes on (issue 17), and the
    FCD export lists the human only while it is there, as SUMO's own FCD output does for an arrived car."""
    from sumo_ipl.planners.base import Decision, Planner
    from sumo_ipl.world.scenario import InitialState
    from sumo_ipl.world.state import RobotAction

    class WaitLong(Planner):
        name = "wait-long"

        def plan(self, obs):
            return Decision(RobotAction.DECELERATE if obs.time_s < 16.0 else RobotAction.ACCELERATE)

    sc = scenarios["intersection"]
    ep = cosim.run_episode(sc, WaitLong(), make_human("constant"), initial=InitialState(30.0, 3.0, 20.0, 8.0), seed=1)
    assert ep.outcome == "goal" and ep.trace["human_left"].any()
    out = export.to_fcd(ep.trace, tmp_path / "ep.fcd.xml", scenario=sc)
    steps = _read_fcd(out)
    present = ["human" in vehicles for vehicles in steps.values()]
    assert present == list(~ep.trace["human_left"].to_numpy()) and all("ego" in v for v in steps.values())
