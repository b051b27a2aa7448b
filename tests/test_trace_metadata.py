"""Self-describing traces (issue 19, item 5): a trace's Parquet metadata (a CSV's ``X.csv.json``) names
its scenario, files, seed, setting, planner, human, intentions and versions; ``export`` and ``plot`` read
it, ``--scenario`` stands in for it on older traces; the README's own-network example (``cross``) exports
a replay that plain SUMO plays; every ``.sumocfg`` sumo-ipl writes is valid by SUMO's schema."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import xml.etree.ElementTree as ET
from importlib import metadata
from pathlib import Path

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
import sumo as sumo_pkg

from sumo_ipl.cli import main
from sumo_ipl.cosim import trace_file
from sumo_ipl.errors import InputError

from conftest import NETWORKS, ROOT

SUMO_HOME = Path(sumo_pkg.SUMO_HOME)
CROSS = SUMO_HOME / "tools" / "game" / "cross" / "cross.net.xml"
SUMO = SUMO_HOME / "bin" / "sumo"
XSD = SUMO_HOME / "data" / "xsd"


def cli(capsys, *argv) -> tuple[int, str, str]:
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def one_line(err: str, pattern: str) -> None:
    assert err.count("\n") == 1 and "Traceback" not in err, err
    assert re.search(pattern, err), err


@pytest.fixture(scope="module")
def cross(tmp_path_factory):
    """The README's "Your own network" sequence on SUMO's `cross`: the scenario into mine/routes, then
    `run ... --trace` (with a planner that needs no trained tables, so that no collect/train is needed)."""
    root = tmp_path_factory.mktemp("readme")
    (root / "mine" / "routes").mkdir(parents=True)
    assert main(["scenario", str(CROSS), "--ego", "1si 2o", "--human", "3si 4o", "--name", "cross",
                 "--out", str(root / "mine" / "routes")]) == 0
    trace = root / "mine" / "ep.parquet"
    assert main(["run", str(root / "mine/routes/cross.scenario.toml"), "--human", "participant",
                 "--planner", "yield", "--seed", "1", "--trace", str(trace)]) == 0
    return root, trace


def test_a_trace_names_what_it_was_run_from(cross):
    root, trace = cross
    meta = trace_file.read_metadata(trace)
    assert (meta.format, meta.scenario, meta.seed, meta.setting, meta.human) == \
        (trace_file.META_FORMAT, "cross", 1, "safe", "participant")
    assert meta.planner in ("ipl-g", "yield") and meta.ego == "ego" and meta.humans == ["human"]
    assert meta.intentions == [str(trace_file.load(trace)["intention"].iloc[0])]
    assert meta.sumo_version == metadata.version("eclipse-sumo") and meta.sumo_ipl_version == metadata.version("sumo-ipl")
    assert meta.find("scenario_file", trace) == (root / "mine/routes/cross.scenario.toml").resolve()
    assert meta.find("routes", trace) == (root / "mine/routes/cross.rou.xml").resolve()
    assert meta.find("network", trace) == CROSS.resolve()
    assert meta.scenario_file.relative == "routes/cross.scenario.toml"
    raw = pq.read_schema(trace).metadata[trace_file.META_KEY]
    assert json.loads(raw)["planner_params"] == {}


def test_a_trace_names_the_human_and_planner_as_they_were_given(tmp_path, capsys):
    """A numbered name (``table-0``: the table human with correlation 0; ``heuristic-3``) is what the trace
    and the summary say, not only its kind (``table``), so that the run can be repeated from them."""
    trace = tmp_path / "t.parquet"
    assert main(["run", str(NETWORKS / "intersection.net.xml"), "--human", "table-0", "--planner", "heuristic-3",
                 "--trace", str(trace)]) == 0
    assert "(table-0), planner heuristic-3" in capsys.readouterr().out
    meta = trace_file.read_metadata(trace)
    assert (meta.human, meta.planner) == ("table-0", "heuristic-3")


def test_a_trace_says_which_correlation_the_learned_human_drove_with(tmp_path):
    """``human_params``: the table human's correlation in use, the models' fitted one (0.7 in the platoon's
    sidecar) or the one its name sets, so that the run can be repeated after the models are retrained:
    ``make_human("table", **human_params)`` gives the same trace (table-30's: not the models' own 0.7)."""
    from sumo_ipl import cosim
    from sumo_ipl.humans import make_human
    from sumo_ipl.planners import make_planner
    from sumo_ipl.world import scenario

    platoon = ROOT / "routes" / "intersection_platoon.scenario.toml"
    fitted = json.loads((ROOT / "models" / "intersection_platoon.policy.json").read_text())["correlation"]["rho"]
    for name, rho in (("table", fitted), ("table-30", 0.3)):
        trace = tmp_path / f"{name}.parquet"
        assert main(["run", str(platoon), "--human", name, "--planner", "yield", "--seed", "4",
                     "--trace", str(trace)]) == 0
        assert trace_file.read_metadata(trace).human_params == {"noise": "predictive", "correlation": rho}
    sc = scenario.resolve(str(platoon))
    again = cosim.run_episode(sc, make_planner("yield"), make_human("table", correlation=0.3), seed=4)
    kept = trace_file.load(tmp_path / "table-30.parquet")
    pd.testing.assert_frame_equal(again.trace[kept.columns], kept, check_dtype=False)
    assert make_human("participant").params() == {}


def test_the_metadata_leaves_the_frame_as_it_was(cross, tmp_path):
    _, trace = cross
    df = trace_file.load(trace)
    plain = trace_file.save(df, tmp_path / "plain.parquet")
    pd.testing.assert_frame_equal(trace_file.load(plain), df)
    assert trace_file.read_metadata(plain) is None  # (no metadata given: none written)


def test_planner_parameters_and_a_csv_trace(tmp_path, capsys):
    src = tmp_path / "ep.csv"
    code, _, err = cli(capsys, "run", NETWORKS / "intersection.net.xml", "--planner", "ipl-g", "--beta", "0.5",
                       "--seed", "2", "--setting", "unsafe", "--trace", src)
    assert code == 0, err
    side = tmp_path / "ep.csv.json"
    assert side.exists()
    meta = trace_file.read_metadata(src)
    assert (meta.planner, meta.planner_params, meta.setting, meta.seed, meta.human) == \
        ("ipl-g", {"beta": 0.5}, "unsafe", 2, "table")
    assert meta.find("network", src) == (NETWORKS / "intersection.net.xml").resolve()
    # a CSV written again without metadata takes its old description away
    trace_file.save(trace_file.load(src), src)
    assert not side.exists() and trace_file.read_metadata(src) is None


def test_export_needs_no_network_when_the_trace_names_one(cross, capsys):
    root, trace = cross
    code, out, err = cli(capsys, "export", trace)  # FCD with the route file's vehicles and 'pos'
    assert code == 0, err
    fcd = ET.parse(root / "mine" / "ep.fcd.xml").getroot()
    assert {v.get("id") for v in fcd.iter("vehicle")} == {"ego", "human"}
    assert all(v.get("pos") is not None for v in fcd.iter("vehicle"))
    code, out, err = cli(capsys, "plot", trace)
    assert code == 0, err
    code, _, err = cli(capsys, "export", trace, "--format", "csv", "-o", root / "copy.csv")
    assert code == 0 and trace_file.read_metadata(root / "copy.csv").scenario == "cross"


def test_the_readme_cross_example_exports_a_replay_that_sumo_plays(cross, capsys):
    root, trace = cross
    code, out, err = cli(capsys, "export", trace, "--format", "replay")
    assert code == 0, err
    config = root / "mine" / "ep.replay.sumocfg"
    assert str(config) in out
    check_sumocfg(config)
    done = subprocess.run([str(SUMO), "-c", str(config), "--end", "1", "--no-step-log"], capture_output=True,
                          text=True, timeout=60)
    assert done.returncode == 0, done.stderr


def test_a_trace_moved_with_its_files_still_resolves(cross, tmp_path, capsys):
    root, _ = cross
    moved = tmp_path / "moved"
    shutil.copytree(root / "mine", moved)
    shutil.move(root / "mine" / "routes", root / "mine" / "routes.away")  # (same depth: its own relative paths hold)
    try:
        meta = trace_file.read_metadata(moved / "ep.parquet")
        assert meta.find("scenario_file", moved / "ep.parquet") == (moved / "routes/cross.scenario.toml").resolve()
        code, _, err = cli(capsys, "export", moved / "ep.parquet", "--format", "replay", "-o", tmp_path / "r.sumocfg")
        assert code == 0, err
        # moved alone, its scenario is nowhere: one line naming the fix
        alone = tmp_path / "alone.parquet"
        shutil.copy(moved / "ep.parquet", alone)
        shutil.rmtree(moved / "routes")
        code, _, err = cli(capsys, "export", alone, "--format", "replay")
        assert code == 2
        one_line(err, r"scenario file the trace's metadata names, .* is not found .*pass --scenario FILE")
        code, _, err = cli(capsys, "export", alone, "--format", "replay", "--scenario",
                           root / "mine" / "routes.away" / "cross.scenario.toml")
        assert code == 0, err
    finally:
        shutil.move(root / "mine" / "routes.away", root / "mine" / "routes")


def test_an_old_trace_takes_scenario(cross, tmp_path, capsys):
    root, trace = cross
    old = trace_file.save(trace_file.load(trace), tmp_path / "old.parquet")  # no metadata
    code, _, err = cli(capsys, "export", old, "--format", "replay")
    assert code == 2
    one_line(err, "pass --scenario FILE")
    # --network alone looks for ../routes/cross.scenario.toml beside the network: not there
    code, _, err = cli(capsys, "export", old, "--format", "replay", "--network", CROSS)
    assert code == 2
    one_line(err, "pass --scenario FILE")
    code, _, err = cli(capsys, "export", old, "--format", "replay", "--scenario", root / "mine/routes/cross.scenario.toml")
    assert code == 0, err
    code, out, err = cli(capsys, "plot", old, "--scenario", root / "mine/routes/cross.scenario.toml")
    assert code == 0, err


def test_an_explicit_network_wins_and_a_mismatch_is_refused(cross, capsys):
    _, trace = cross
    code, _, err = cli(capsys, "export", trace, "--network", NETWORKS / "intersection.net.xml")
    assert code == 2
    assert err.count("\n") == 1 and "Traceback" not in err, err


def _with_meta(src: Path, dst: Path, raw: bytes) -> Path:
    table = pq.read_table(src)
    pq.write_table(table.replace_schema_metadata({**table.schema.metadata, trace_file.META_KEY: raw}), dst)
    return dst


@pytest.mark.parametrize("raw, message", [
    (b"{not json", "is not JSON"),
    (b'{"format": "somebody-else/2"}', "is not sumo-ipl's .*format 'somebody-else/2'"),
    (b"[1, 2]", "is not sumo-ipl's"),
    (json.dumps({"format": trace_file.META_FORMAT, "scenario": "x"}).encode(), "'sumo_ipl_version' is missing"),
    (json.dumps({"format": trace_file.META_FORMAT, "sumo_ipl_version": "1", "sumo_version": "1", "scenario": "x",
                 "seed": "one"}).encode(), "'seed' should be a valid integer"),
])
def test_damaged_or_foreign_metadata_is_one_line(cross, tmp_path, capsys, raw, message):
    _, trace = cross
    bad = _with_meta(trace, tmp_path / "bad.parquet", raw)
    with pytest.raises(InputError, match=message):
        trace_file.read_metadata(bad)
    code, _, err = cli(capsys, "export", bad, "--format", "replay")
    assert code == 2
    one_line(err, "metadata of trace file .*" + message)
    assert not (tmp_path / "bad.replay.sumocfg").exists()


def test_a_damaged_csv_metadata_file_is_one_line(cross, tmp_path, capsys):
    _, trace = cross
    src = trace_file.save(trace_file.load(trace), tmp_path / "t.csv", meta=trace_file.read_metadata(trace))
    (tmp_path / "t.csv.json").write_text("{\"format\": ")
    code, _, err = cli(capsys, "export", src)
    assert code == 2
    one_line(err, r"trace metadata file .*t\.csv\.json' is not JSON")


# --- .sumocfg files against SUMO's schema --------------------------------------------------------------

def _xsd_elements(complex_type: ET.Element) -> dict[str, str]:
    ns = "{http://www.w3.org/2001/XMLSchema}"
    return {e.get("name"): e.get("type") for e in complex_type.iter(f"{ns}element")}


def check_sumocfg(path: Path) -> None:
    """``path`` is valid by SUMO's ``sumoConfiguration.xsd``: with lxml where it is installed, else by the
    schema's structure (the root element it declares, each topic one of that root's, each option one of
    its topic's, a ``value`` attribute only); and SUMO loads it, validating the files it names."""
    try:
        from lxml import etree
    except ImportError:
        etree = None
    if etree is not None:
        schema = etree.XMLSchema(etree.parse(str(XSD / "sumoConfiguration.xsd")))
        assert schema.validate(etree.parse(str(path))), schema.error_log
    ns = "{http://www.w3.org/2001/XMLSchema}"
    top = ET.parse(XSD / "sumoConfiguration.xsd").getroot()
    types = {t.get("name"): t for t in ET.parse(XSD / "types" / "sumoConfigurationType.xsd").getroot()
             .iter(f"{ns}complexType")}
    roots = _xsd_elements(top)
    root = ET.parse(path).getroot()
    assert root.tag in roots, f"{path.name}: root <{root.tag}>, the schema declares {sorted(roots)}"
    topics = _xsd_elements(types[roots[root.tag]])
    for topic in root:
        assert topic.tag in topics, f"{path.name}: <{topic.tag}> is not a topic of the schema"
        allowed = _xsd_elements(types[topics[topic.tag]])
        for option in topic:
            assert option.tag in allowed, f"{path.name}: <{option.tag}> is not an option of <{topic.tag}>"
            assert set(option.attrib) <= {"value", "synonymes", "type", "help"}, option.attrib
    # SUMO validates the files a configuration names (routes, additionals) with --xml-validation always, but
    # cannot validate an FCD file it replays (its own --fcd-output included: "no declaration found for element
    # 'fcd-export'"), so a replay is loaded with the default validation (auto)
    replay = root.find("fcd_replay_device") is not None
    done = subprocess.run([str(SUMO), "-c", str(path), "--xml-validation", "auto" if replay else "always",
                           "--end", "1", "--no-step-log"], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr


@pytest.mark.parametrize("config", sorted((ROOT / "routes").glob("*.sumocfg")), ids=lambda p: p.name)
def test_the_committed_sumocfg_files_validate(config):
    check_sumocfg(config)


def test_written_sumocfg_files_validate(cross, tmp_path, capsys):
    root, _ = cross
    check_sumocfg(root / "mine" / "routes" / "cross.sumocfg")
    # a lane drop (sublane: lateral-resolution) and a lane-switch replay
    code, _, err = cli(capsys, "scenario", NETWORKS / "lane_switch.net.xml", "--ego", "road exit", "--human",
                       "road exit", "--ego-lane", "0", "--human-lane", "1", "--name", "ls", "--out", tmp_path)
    assert code == 0, err
    assert "lateral-resolution" in (tmp_path / "ls.sumocfg").read_text()
    check_sumocfg(tmp_path / "ls.sumocfg")
    src = tmp_path / "ls.parquet"
    assert main(["run", str(NETWORKS / "lane_switch.net.xml"), "--human", "sumo", "--seed", "1", "--trace", str(src)]) == 0
    assert main(["export", str(src), "--format", "replay"]) == 0
    check_sumocfg(tmp_path / "ls.replay.sumocfg")
    capsys.readouterr()


# --- route ids that are also edge ids (sumo-ipl scenario --routes) -------------------------------------

RAMP = SUMO_HOME / "tools" / "game" / "ramp"


def test_a_name_that_is_both_an_edge_and_a_route_is_refused_with_the_fix(tmp_path, capsys):
    args = ["scenario", RAMP / "ramp.net.xml", "--routes", RAMP / "ramp.rou.xml", "--out", tmp_path]
    code, _, err = cli(capsys, *args, "--ego", "offramp", "--human", "route:onramp")
    assert code == 2
    one_line(err, "--ego 'offramp' is both an edge of the network and a route of .*; give --ego route:offramp "
                  "for the route or --ego \"offramp,\" for the edge")
    assert list(tmp_path.iterdir()) == []
    code, out, err = cli(capsys, *args, "--ego", "route:offramp", "--human", "route:onramp", "--name", "r")
    assert code == 0, err
    assert "ego gneE2 offramp gneE4" in out
    code, _, err = cli(capsys, *args, "--ego", "route:nope", "--human", "route:onramp", "--name", "r2")
    assert code == 2
    one_line(err, "no route 'nope' in")
    code, _, err = cli(capsys, "scenario", RAMP / "ramp.net.xml", "--ego", "route:offramp", "--human", "gneE15",
                       "--out", tmp_path, "--name", "r3")
    assert code == 2
    one_line(err, "names a route, and no route file is given; pass --routes FILE")
