"""Every name is a name: scenario, model and study names become file names, so they are refused unless
they are plain names; every file written from a name lies in the folder the user named (traversal,
absolute and symlinked names). One line, exit status 2, nothing written anywhere."""

from __future__ import annotations

import json
import os
import re
from pathlib import Path

import pytest

from sumo_ipl.cli import main
from sumo_ipl.errors import InputError
from sumo_ipl.files import check_output_in
from sumo_ipl.study import load_config

from conftest import NETWORKS, ROOT

HOSTILE = ["../../ESCAPED", "/tmp/sumo-ipl-ESCAPED", "..", ".", "a/b", ".hidden", "-rf", "x" * 65, "bad name",
           "tab\tname", ""]


def _files(root: Path) -> set[Path]:
    return {p for p in root.rglob("*")}


def _scenario_file(tmp_path: Path, **keys) -> Path:
    """The shipped intersection's scenario file with top-level ``keys`` set (paths made absolute)."""
    text = (ROOT / "routes" / "intersection.scenario.toml").read_text()
    text = re.sub(r'(?m)^routes = .*$', f'routes = "{ROOT}/routes/intersection.rou.xml"', text)
    text = re.sub(r'(?m)^network = .*$', f'network = "{NETWORKS}/intersection.net.xml"', text)
    for key, value in keys.items():
        text = re.sub(rf'(?m)^{key} = .*\n', "", text)
        text = re.sub(r'(?m)^name = ', f"{key} = {json.dumps(value)}\nname = ", text, count=1) if key != "name" \
            else f"name = {json.dumps(value)}\n" + text
    path = tmp_path / "hostile.scenario.toml"
    path.write_text(text)
    return path


def _refused(capsys, argv, message):
    code = main(argv)
    err = capsys.readouterr().err
    assert code == 2, err
    assert message in err and err.count("\n") == 1 and "Traceback" not in err, err


@pytest.mark.parametrize("name", HOSTILE)
@pytest.mark.parametrize("command", ["collect", "train"])
def test_a_scenario_name_that_is_no_name_is_refused(tmp_path, capsys, command, name):
    work = tmp_path / "a" / "b"
    (work / "data").mkdir(parents=True)
    sc = _scenario_file(tmp_path, name=name)
    before = _files(tmp_path)
    argv = (["collect", "--participants", "1", "--runs", "1", "--out", str(work / "data")] if command == "collect"
            else ["train", "--data", str(work / "data"), "--out", str(work / "m")])
    _refused(capsys, [*argv, "--scenarios", str(sc)], "'name'")
    assert _files(tmp_path) == before
    assert not Path("/tmp/sumo-ipl-ESCAPED.demos.parquet").exists()


@pytest.mark.parametrize("name", ["../../ESCAPED", "/tmp/sumo-ipl-ESCAPED", ".."])
def test_a_models_name_that_is_no_name_is_refused(tmp_path, capsys, name):
    sc = _scenario_file(tmp_path, models=name)
    _refused(capsys, ["run", str(sc), "--planner", "go"], "'models'")


@pytest.mark.parametrize("name", HOSTILE)
def test_a_study_name_that_is_no_name_is_refused(tmp_path, capsys, name):
    study = tmp_path / "s.toml"
    study.write_text(f"name = '{name}'\nnetworks = '{NETWORKS}'\nscenarios = ['intersection']\nplanners = ['go']\n"
                     "runs = 1\n")
    before = _files(tmp_path.parent)
    _refused(capsys, ["eval", str(study), "--workers", "1", "--no-progress"], "'name'")
    assert _files(tmp_path.parent) == before


@pytest.mark.parametrize("stem", ["..", ".", "-x", "bad name"])
def test_a_study_named_after_its_file_stays_beside_it(tmp_path, stem):
    study = tmp_path / f"{stem}.toml"
    study.write_text(f"networks = '{NETWORKS}'\nscenarios = ['intersection']\nplanners = ['go']\nruns = 1\n")
    name = load_config(study).name
    assert (tmp_path / name).resolve().parent == tmp_path.resolve() and name not in (".", "..")


@pytest.mark.parametrize("name", ["../../ESCAPED", "/tmp/x", "..", "a/b", "bad name"])
def test_scenario_name_option_is_a_name(tmp_path, capsys, name):
    _refused(capsys, ["scenario", str(NETWORKS / "intersection.net.xml"), "--ego", "W2C C2E", "--human", "S2C C2N",
                      "--name", name, "--out", str(tmp_path)], "--name")
    assert not any(tmp_path.iterdir())


def test_a_network_whose_file_name_is_no_name_needs_name(tmp_path, capsys):
    net = tmp_path / "my net.net.xml"
    net.write_bytes((NETWORKS / "intersection.net.xml").read_bytes())
    _refused(capsys, ["scenario", str(net), "--ego", "W2C C2E", "--human", "S2C C2N", "--out", str(tmp_path)],
             "pass --name NAME")


@pytest.mark.parametrize("name", ["../x.parquet", "/tmp/x.parquet", "a/x.parquet", "..", ".", ""])
def test_check_output_in_keeps_a_name_in_its_folder(tmp_path, name):
    with pytest.raises(InputError, match="not a plain file name"):
        check_output_in(tmp_path, name, (".parquet",), "trace file")
    assert check_output_in(tmp_path, "x.parquet", (".parquet",), "trace file") == tmp_path / "x.parquet"


def test_a_symlinked_output_name_is_refused_and_its_target_untouched(tmp_path, capsys):
    outside = tmp_path / "outside.parquet"
    outside.write_bytes(b"precious")
    data = tmp_path / "data"
    data.mkdir()
    os.symlink(outside, data / "intersection.demos.parquet")
    _refused(capsys, ["collect", "--scenarios", "intersection", "--participants", "1", "--runs", "1",
                      "--out", str(data), "--overwrite"], "is a symbolic link")
    assert outside.read_bytes() == b"precious" and (data / "intersection.demos.parquet").is_symlink()
    with pytest.raises(InputError, match="symbolic link"):
        check_output_in(data, "intersection.demos.parquet", (".parquet",), "demonstration file")


def test_a_trace_name_pyarrow_cannot_encode_is_refused_before_the_episode(tmp_path, capsys):
    _refused(capsys, ["run", str(NETWORKS / "intersection.net.xml"), "--planner", "go", "--human", "constant",
                      "--trace", str(tmp_path / "\udcff.parquet")], "cannot be encoded")
    assert not any(tmp_path.iterdir())


def test_kept_traces_lie_in_the_study_folder(tmp_path):
    from sumo_ipl.study import run_study

    study = tmp_path / "s.toml"
    study.write_text(f"networks = '{NETWORKS}'\nscenarios = ['intersection']\nplanners = ['go', 'heuristic']\n"
                     "runs = 1\nsettings = ['safe']\nhumans = ['constant']\nkeep_traces = true\n[heuristic]\nk = [2]\n")
    out = tmp_path / "out"
    recs = run_study(load_config(study), out, workers=1, bar=False)
    traces = sorted((out / "traces").iterdir())
    assert len(traces) == len(recs) == 2
    assert all(t.resolve().parent == (out / "traces").resolve() and not t.is_symlink() for t in traces)


def test_a_kept_trace_names_its_human_as_the_study_does(tmp_path):
    """A numbered human (table-0: the table human with correlation 0) is named so in the study's records and
    in the metadata of the traces it keeps, not as its kind (table)."""
    from sumo_ipl.cosim import trace_file
    from sumo_ipl.study import run_study

    study = tmp_path / "s.toml"
    study.write_text(f"networks = '{NETWORKS}'\nscenarios = ['intersection']\nplanners = ['go']\n"
                     "runs = 1\nsettings = ['safe']\nhumans = ['table-0']\nkeep_traces = true\n")
    recs = run_study(load_config(study), tmp_path / "out", workers=1, bar=False)
    (trace,) = (tmp_path / "out" / "traces").iterdir()
    assert [r["human"] for r in recs] == ["table-0"] and trace_file.read_metadata(trace).human == "table-0"
