"""`sumo-ipl run` end to end, and every kind of bad input: one line, exit status 2, no file left."""

from __future__ import annotations

import shutil
import subprocess
import sys

import pytest

from sumo_ipl.cli import main

from conftest import NETWORKS, ROOT

NET = str(NETWORKS / "intersection.net.xml")


def test_run_prints_a_summary_via_the_console_script(tmp_path):
    out = tmp_path / "t.parquet"
    res = subprocess.run([shutil.which("sumo-ipl") or sys.executable, "run", NET, "--trace", str(out)]
                         if shutil.which("sumo-ipl") else
                         [sys.executable, "-m", "sumo_ipl", "run", NET, "--trace", str(out)],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    for word in ("outcome", "T(goal)", "min TMTC", "near-miss", "collision"):
        assert word in res.stdout
    assert res.stderr == ""  # importing libsumo prints no warning
    assert out.is_file()


@pytest.mark.parametrize("name", ["intersection", "lane_merge", "lane_switch"])
@pytest.mark.parametrize("setting", ["safe", "unsafe"])
def test_run_every_network_and_setting(capsys, name, setting):
    assert main(["run", str(NETWORKS / f"{name}.net.xml"), "--setting", setting, "--seed", "3"]) == 0
    assert "outcome" in capsys.readouterr().out


def test_run_ssm_adds_sumos_ttc_column_only_when_asked(tmp_path, capsys):
    import pandas as pd

    plain, with_ssm = tmp_path / "plain.parquet", tmp_path / "ssm.parquet"
    args = ["run", NET, "--planner", "go", "--setting", "unsafe", "--trace"]
    assert main([*args, str(plain)]) == 0
    assert "SSM TTC" not in capsys.readouterr().out
    assert main([*args, str(with_ssm), "--ssm"]) == 0
    assert "SSM TTC" in capsys.readouterr().out
    a, b = pd.read_parquet(plain), pd.read_parquet(with_ssm)
    assert "ssm_ttc_s" not in a and b["ssm_ttc_s"].notna().any()
    pd.testing.assert_frame_equal(a, b.drop(columns=["ssm_ttc_s"]))  # the device changes nothing else


def test_same_seed_byte_identical_csv(tmp_path):
    a, b, c = tmp_path / "a.csv", tmp_path / "b.csv", tmp_path / "c.csv"
    for path, seed in ((a, "4"), (b, "4"), (c, "5")):
        assert main(["run", NET, "--seed", seed, "--trace", str(path)]) == 0
    assert a.read_bytes() == b.read_bytes() != c.read_bytes()


def _bad_files(tmp_path):
    garbage = tmp_path / "garbage.net.xml"
    garbage.write_text("<net><edge id=")
    routes = (ROOT / "routes" / "intersection.rou.xml").read_text()
    no_ego = tmp_path / "no_ego.rou.xml"
    no_ego.write_text(routes.replace('<vehicle id="ego"', '<vehicle id="robot"'))
    bad_edge = tmp_path / "bad_edge.rou.xml"
    bad_edge.write_text(routes.replace('edges="S2C C2N"', 'edges="S2C C2X"'))
    bad_type = tmp_path / "bad_type.rou.xml"
    bad_type.write_text(routes.replace('type="ego" route', 'type="truck" route'))
    toml = (ROOT / "routes" / "intersection.scenario.toml").read_text()
    broken = tmp_path / "broken.scenario.toml"
    broken.write_text(toml.replace("name =", "name"))
    far = tmp_path / "far.scenario.toml"
    far.write_text(toml.replace("d_R_m = [28.0, 36.0]", "d_R_m = [28.0, 360.0]")
                   .replace('routes = "intersection.rou.xml"', f'routes = "{ROOT}/routes/intersection.rou.xml"'))
    neg = tmp_path / "neg.scenario.toml"
    neg.write_text(toml.replace("step_length_s = 0.1", "step_length_s = -0.1")
                   .replace('routes = "intersection.rou.xml"', f'routes = "{ROOT}/routes/intersection.rou.xml"'))
    (tmp_path / "dir.csv").mkdir()
    return {"garbage": garbage, "no_ego": no_ego, "bad_edge": bad_edge, "bad_type": bad_type,
            "broken": broken, "far": far, "neg": neg}


BAD = [
    (["run", "networks/missing.net.xml"], "not found"),
    (["run", "{garbage}", "--scenario", f"{ROOT}/routes/intersection.scenario.toml"], "could not be read"),
    (["run", NET, "--routes", "{no_ego}"], "vehicle 'ego'"),
    (["run", NET, "--routes", "{bad_edge}"], "edge 'C2X' within the route 'human_route' is not known"),
    (["run", NET, "--routes", "{bad_type}"], "vehicle type 'truck' for vehicle 'ego' is not known"),
    (["run", NET, "--routes", "/nonexistent/r.rou.xml"], "route file"),
    (["run", NET, "--scenario", "{broken}"], "not valid TOML"),
    (["run", NET, "--scenario", "{far}"], "does not fit on its first edge"),
    (["run", NET, "--scenario", "{neg}"], "'step_length_s' should be greater than 0"),
    (["run", NET, "--planner", "teleport"], "unknown planner 'teleport'"),
    (["run", NET, "--planner", "heuristic-99"], "K must be in"),
    (["run", NET, "--human", "robot"], "unknown human driver 'robot'"),
    (["run", NET, "--seed", "-1"], "out of range"),
    (["run", NET, "--seed", "abc"], "not an integer"),
    (["run", NET, "--setting", "risky"], "invalid choice"),
    (["run", NET, "--intention", "angry"], "invalid choice"),
    (["run", NET, "--trace", "{tmp}/t.txt"], "must end in .parquet or .csv"),
    (["run", NET, "--trace", "{tmp}/no/such/dir/t.csv"], "does not exist"),
    (["run", NET, "--trace", "{tmp}/dir.csv"], "is a folder"),
    (["run", NET, "--trace", "{tmp}/" + "n" * 246 + ".csv"], "too long for this file system"),
    (["run", NET, "--trace", "{tmp}/\ud800.csv"], "cannot be encoded"),
    (["run", NET, "--trace", "{garbage}/t.csv"], "which is a file, not a folder"),
    (["run", NET, "--rerun", "{tmp}/" + "n" * 250 + ".rrd"], "too long for this file system"),
    (["run", NET, "--scenario", "{tmp}"], "is a folder, not a file"),
    (["run", NET, "--routes", "{tmp}/dir.csv"], "is a folder, not a file"),
    (["collect", "--participants", "99999999999999999999"], "out of range"),
    (["launch"], "invalid choice"),
]


@pytest.mark.parametrize("argv, message", BAD, ids=[m for _, m in BAD])
def test_bad_input_one_line_exit_2_no_file(tmp_path, capsys, argv, message):
    files = _bad_files(tmp_path)
    argv = [a.format(tmp=tmp_path, **files) for a in argv]
    before = set(tmp_path.rglob("*"))
    code = main(argv)
    err = capsys.readouterr().err
    assert code == 2
    assert message in err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert set(tmp_path.rglob("*")) == before  # nothing half-written


def test_help_explains(capsys):
    assert main(["run", "--help"]) == 0
    out = capsys.readouterr().out
    assert "--setting" in out and "heuristic-K" in out and "--trace" in out


def test_collect_keeps_existing_demonstrations_unless_told_to_overwrite(tmp_path, capsys):
    argv = ["collect", "--scenarios", "intersection", "--participants", "1", "--runs", "1", "--out", str(tmp_path)]
    assert main(argv) == 0
    path = tmp_path / "intersection.demos.parquet"
    first = path.read_bytes()
    path.write_bytes(b"mine")  # e.g. a user's own recordings under the same name
    capsys.readouterr()
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "exists" in err and "--overwrite" in err and err.count("\n") == 1
    assert path.read_bytes() == b"mine"
    assert main([*argv, "--overwrite"]) == 0 and path.read_bytes() == first  # the same seed, the same bytes
