"""Property-based fuzzing (hypothesis) of what users write and what we read back: study files,
scenario files, episode records, ``run``'s arguments and damaged route files. Whatever is wrong, the
command ends with exit status 2, one line, no traceback, and nothing written."""

from __future__ import annotations

import contextlib
import io
import json
import shutil
import tomllib
from pathlib import Path

import pytest
from hypothesis import HealthCheck, event, given, settings, strategies as st

from sumo_ipl.cli import main
from sumo_ipl.study.records import EpisodeRecord

from conftest import NETWORKS, ROOT

FUZZ = settings(max_examples=40, deadline=None, suppress_health_check=list(HealthCheck))

STUDY = {"name": "fuzz", "networks": str(NETWORKS), "scenarios": ["intersection"], "settings": ["safe"],
         "planners": ["go"], "runs": 1, "seed": 1, "humans": ["constant"], "p_conservative": 0.5,
         "keep_traces": False, "heuristic": {"k": [1, 2]}, "beta": {"sweep": [0.5], "sweep_runs": 1}}
SCENARIO = tomllib.loads((ROOT / "routes" / "intersection.scenario.toml").read_text())
SCENARIO["routes"] = str(ROOT / "routes" / "intersection.rou.xml")


def _toml(value) -> str:
    """A TOML value (enough for the fuzzed documents: no tables inside arrays)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return repr(value)  # inf, -inf and nan are TOML too
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, list):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    raise TypeError(value)


def dump_toml(doc: dict) -> str:
    top = [f"{json.dumps(k)} = {_toml(v)}" for k, v in doc.items() if not isinstance(v, dict)]
    out = "\n".join(top) + "\n"
    for k, v in doc.items():
        if isinstance(v, dict):
            out += f"[{json.dumps(k)}]\n" + dump_toml(v)
    return out


scalars = st.one_of(st.booleans(), st.integers(-10**20, 10**20), st.floats(allow_nan=True),
                    st.text(max_size=12), st.lists(st.integers(-5, 5), max_size=3),
                    st.lists(st.text(max_size=5), max_size=3))


def _paths(doc, prefix=()):
    for k, v in doc.items():
        yield (*prefix, k)
        if isinstance(v, dict):
            yield from _paths(v, (*prefix, k))


def _mutate(doc: dict, draw) -> dict:
    """One change to a valid document: a value replaced, a key added, or a key removed."""
    doc = json.loads(json.dumps(doc))
    path = draw(st.sampled_from(list(_paths(doc))))
    parent = doc
    for k in path[:-1]:
        parent = parent[k]
    kind = draw(st.sampled_from(["replace", "add", "remove"]))
    if kind == "replace":
        parent[path[-1]] = draw(scalars)
    elif kind == "add":
        parent[draw(st.text("abcdefghijklmnopqrstuvwxyz_", min_size=1, max_size=8))] = draw(scalars)
    else:
        del parent[path[-1]]
    return doc


def _run(argv) -> tuple[int, str]:
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = main(argv)
    return code, err.getvalue()


def _one_line_exit_2(code, err):
    assert code == 2, err
    assert err.count("\n") == 1 and err.startswith("sumo-ipl") and "Traceback" not in err, err


def _runs_or_refuses_writing_nothing(argv, tmp: Path) -> None:
    """The command runs (exit 0), or refuses in one line with exit 2 and nothing written in ``tmp``."""
    code, err = _run(argv)
    event(f"exit {code}")
    if code != 0:
        _one_line_exit_2(code, err)
        assert not any(tmp.iterdir())


def _invalid_file(tmp: Path, name: str, base: dict, draw, load) -> Path | None:
    """A file holding ``base`` changed once, or None if ``load`` still accepts it (not the point here)."""
    from sumo_ipl.errors import InputError

    path = tmp / name
    path.write_text(dump_toml(_mutate(base, draw)))
    try:
        load(path)
    except InputError:
        return path
    event("still valid")
    return None


@FUZZ
@given(st.data())
def test_fuzzed_study_files(tmp_path_factory, data):
    from sumo_ipl.study import load_config

    tmp = tmp_path_factory.mktemp("study")
    path = _invalid_file(tmp, "s.toml", STUDY, data.draw, load_config)
    if path is None:
        return
    code, err = _run(["eval", str(path), "--out", str(tmp / "out"), "--no-progress", "--workers", "1"])
    _one_line_exit_2(code, err)
    assert sorted(p.name for p in tmp.iterdir()) == ["s.toml"]  # nothing written


@FUZZ
@given(st.data())
def test_fuzzed_scenario_files(tmp_path_factory, data):
    from sumo_ipl.world import scenario

    tmp = tmp_path_factory.mktemp("scenario")
    net = NETWORKS / "intersection.net.xml"
    path = _invalid_file(tmp, "x.scenario.toml", SCENARIO, data.draw,
                         lambda p: scenario.load(net, scenario_file=p))
    if path is None:
        return
    code, err = _run(["run", str(net), "--scenario", str(path), "--trace", str(tmp / "t.csv")])
    _one_line_exit_2(code, err)
    assert sorted(p.name for p in tmp.iterdir()) == ["x.scenario.toml"]


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("finished")
    study = tmp / "s.toml"
    study.write_text(dump_toml(STUDY))
    assert main(["eval", str(study), "--out", str(tmp / "out"), "--no-progress", "--workers", "1"]) == 0
    return study, tmp / "out"


json_values = st.recursive(st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=8),
                           lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=5), inner, max_size=3),
                           max_leaves=6)


@st.composite
def bad_lines(draw, good: dict) -> bytes:
    kind = draw(st.sampled_from(["bytes", "json", "field", "extra", "missing"]))
    if kind == "bytes":
        return draw(st.binary(min_size=1, max_size=40).filter(lambda b: b"\n" not in b))
    if kind == "json":
        return json.dumps(draw(json_values)).encode()
    rec = dict(good)
    key = draw(st.sampled_from(sorted(rec)))
    if kind == "field":
        rec[key] = draw(json_values)
    elif kind == "extra":
        rec[draw(st.text(min_size=1, max_size=6).filter(lambda k: k not in good))] = draw(json_values)
    else:
        del rec[key]
    return json.dumps(rec).encode()


def _valid(line: bytes) -> bool:
    try:
        EpisodeRecord.model_validate(json.loads(line.decode("utf-8")))
        return True
    except Exception:
        return False


@FUZZ
@given(data=st.data())
def test_fuzzed_episode_records(finished, tmp_path_factory, data):
    study, done = finished
    out = tmp_path_factory.mktemp("rec") / "out"
    shutil.copytree(done, out)
    lines = (out / "episodes.jsonl").read_bytes().split(b"\n")[:-1]
    good = json.loads(lines[0])
    bad = data.draw(bad_lines(good))
    if _valid(bad):
        event("still valid")
        return
    where = data.draw(st.integers(0, len(lines)))
    lines.insert(where, bad)
    (out / "episodes.jsonl").write_bytes(b"".join(l + b"\n" for l in lines))
    before = {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()}
    code, err = _run(["eval", str(study), "--out", str(out), "--resume", "--no-progress", "--workers", "1"])
    _one_line_exit_2(code, err)
    assert f"line {where + 1} " in err
    assert {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()} == before


# -- the command line's arguments ----------------------------------------------------------------------

words = st.one_of(st.text(max_size=12), st.sampled_from(["", "-", "--", "..", "../..", "/", "auto", "inf", "nan",
                                                         "-1", "1e309", "0", "ego", "human", "human2", "a,,b"]))
RUN_OPTIONS = {  # option -> its values: plausible ones, and anything at all
    "--setting": st.sampled_from(["safe", "unsafe"]) | words,
    "--intention": st.sampled_from(["aggressive", "conservative", "random"]) | words,
    "--planner": st.sampled_from(["go", "yield", "heuristic-1", "heuristic-99"]) | words,
    "--human": st.sampled_from(["constant", "sumo"]) | words,
    "--beta": st.floats(allow_nan=True).map(repr) | words,
    "--seed": st.integers(-2, 2**32).map(str) | words,
    "--humans": st.sampled_from(["auto", "human2", "ego", "human2,human2", "nobody"]) | words,
    "--sumo-args": st.sampled_from(["--remote-port 1", "--seed 1", "--no-such-option", "'", "x", "--step-length",
                                    "--output-prefix p", "--tripinfo-output.write-unfinished"]) | words,
    "--trace": st.sampled_from(["t.csv", "t.parquet", "t.txt", "", ".", "../t.csv", "no/such/t.csv"]) | words,
}


@FUZZ
@given(st.data())
def test_fuzzed_run_arguments(tmp_path_factory, data):
    """``run`` with any options and values: it runs (exit 0) or refuses in one line (exit 2), and a
    refusal writes nothing."""
    tmp = tmp_path_factory.mktemp("args")
    chosen = data.draw(st.lists(st.sampled_from(sorted(RUN_OPTIONS)), max_size=4, unique=True))
    argv = ["run", str(ROOT / "routes" / "intersection_traffic.scenario.toml"), "--planner", "go", "--human",
            "constant"]
    for opt in chosen:
        value = data.draw(RUN_OPTIONS[opt])
        argv.append(f"{opt}={tmp / value if opt == '--trace' and value else value}")
    _runs_or_refuses_writing_nothing(argv, tmp)


# -- route and network files ---------------------------------------------------------------------------

@st.composite
def damaged(draw, text: bytes) -> bytes:
    """``text`` cut short, with bytes changed, or with a line repeated or dropped."""
    kind = draw(st.sampled_from(["cut", "bytes", "line"]))
    if kind == "cut":
        return text[:draw(st.integers(0, len(text) - 1))]
    if kind == "bytes":
        out = bytearray(text)
        for _ in range(draw(st.integers(1, 4))):
            out[draw(st.integers(0, len(out) - 1))] = draw(st.integers(0, 255))
        return bytes(out)
    lines = text.split(b"\n")
    at = draw(st.integers(0, len(lines) - 1))
    return b"\n".join(lines[:at] + ([lines[at]] * 2 if draw(st.booleans()) else []) + lines[at + 1:])


ROUTES = (ROOT / "routes" / "intersection.rou.xml").read_bytes()


@FUZZ
@given(st.data())
def test_fuzzed_route_files(tmp_path_factory, data):
    """A damaged route file given to ``run --routes`` and to ``scenario --routes``: it runs, or one line."""
    tmp = tmp_path_factory.mktemp("routes")
    routes = tmp / "r.rou.xml"
    routes.write_bytes(data.draw(damaged(ROUTES)))
    for argv in (["run", str(NETWORKS / "intersection.net.xml"), "--routes", str(routes), "--planner", "go",
                  "--human", "constant", "--scenario", str(ROOT / "routes" / "intersection.scenario.toml")],
                 ["scenario", str(NETWORKS / "intersection.net.xml"), "--ego", "ego_route", "--human", "S2C C2N",
                  "--routes", str(routes), "--out", str(tmp), "--name", "fz"]):
        code, err = _run(argv)
        event(f"{argv[0]} exit {code}")
        if code != 0:
            _one_line_exit_2(code, err)
    if not (tmp / "fz.scenario.toml").exists():
        assert sorted(p.name for p in tmp.iterdir()) == ["r.rou.xml"]


NETWORK = (NETWORKS / "intersection.net.xml").read_bytes()


@FUZZ
@given(st.data())
def test_fuzzed_network_files(tmp_path_factory, data):
    """A damaged network given to ``run`` (with the shipped routes and scenario file): it runs, or one line,
    exit 2 -- never a crash of libsumo inside the process (a ``sumo`` subprocess loads it first,
    ``Sumo.check_files``) and nothing written."""
    tmp = tmp_path_factory.mktemp("network")
    net = tmp / "n.net.xml"
    net.write_bytes(data.draw(damaged(NETWORK)))
    code, err = _run(["run", str(net), "--routes", str(ROOT / "routes" / "intersection.rou.xml"), "--scenario",
                      str(ROOT / "routes" / "intersection.scenario.toml"), "--planner", "go", "--human", "constant",
                      "--trace", str(tmp / "t.parquet")])
    event(f"run exit {code}")
    if code != 0:
        _one_line_exit_2(code, err)
        assert sorted(p.name for p in tmp.iterdir()) == ["n.net.xml"]


SCENARIO_OPTIONS = {  # `sumo-ipl scenario` (issue 18: the CLI's other commands fuzzed too)
    "--ego": st.sampled_from(["W2C C2E", "W2C,C2E", "route:ego_route", "ego_route", "C2E W2C", "nowhere"]) | words,
    "--human": st.sampled_from(["S2C C2N", "S2C", "route:x"]) | words,
    "--routes": st.sampled_from([str(ROOT / "routes" / "intersection.rou.xml"), str(NETWORKS / "intersection.net.xml"),
                                 str(ROOT / "routes" / "intersection.sumocfg"), "missing.rou.xml"]) | words,
    "--ego-lane": st.integers(-2, 3).map(str) | words,
    "--human-lane": st.integers(-2, 3).map(str) | words,
    "--name": st.sampled_from(["cross", "a.b-c_d", "../x", "/abs", ".hidden", "-dash"]) | words,
    "--safe": st.sampled_from(["v_R=1:3", "d_R_m=28:36,v_R=1:3", "v_R=1:200", "v_R=3:1", "x=1:2", "v_R=nan:1"])
    | words,
    "--unsafe": st.sampled_from(["v_H=4:6", "d_H=0:1e300", "v_R=-1:2", "v_R=1:3,v_R=2:3"]) | words,
}


@FUZZ
@given(st.data())
def test_fuzzed_scenario_arguments(tmp_path_factory, data):
    """``scenario`` with any options and values: it writes its files (exit 0) or refuses in one line (exit 2)
    and writes nothing."""
    tmp = tmp_path_factory.mktemp("scen")
    argv = ["scenario", str(NETWORKS / "intersection.net.xml"), "--ego", "W2C C2E", "--human", "S2C C2N",
            "--out", str(tmp / "out")]
    for opt in data.draw(st.lists(st.sampled_from(sorted(SCENARIO_OPTIONS)), max_size=4, unique=True)):
        argv.append(f"{opt}={data.draw(SCENARIO_OPTIONS[opt])}")
    _runs_or_refuses_writing_nothing(argv, tmp)


@pytest.fixture(scope="module")
def a_trace(tmp_path_factory):
    trace = tmp_path_factory.mktemp("trace") / "ep.parquet"
    assert main(["run", str(NETWORKS / "intersection.net.xml"), "--planner", "go", "--human", "constant",
                 "--trace", str(trace)]) == 0
    return trace


EXPORT_OPTIONS = {
    "--format": st.sampled_from(["fcd", "replay", "parquet", "csv"]) | words,
    "-o": st.sampled_from(["x.fcd.xml", "x.csv", "x.parquet", "x", "", ".", "no/such/x.xml"]) | words.filter(
        lambda w: ".." not in w),
    "--network": st.sampled_from([str(NETWORKS / f"{n}.net.xml") for n in ("intersection", "lane_merge")]
                                 + [str(ROOT / "routes" / "intersection.rou.xml"), "missing.net.xml"]) | words,
    "--scenario": st.sampled_from([str(ROOT / "routes" / "intersection.scenario.toml"),
                                   str(ROOT / "routes" / "lane_merge.scenario.toml"), "missing.toml"]) | words,
}


@FUZZ
@given(st.data())
def test_fuzzed_export_arguments(a_trace, tmp_path_factory, data):
    """``export`` of a good trace with any options and values: it writes (exit 0) or refuses in one line."""
    tmp = tmp_path_factory.mktemp("export")
    argv = ["export", str(a_trace)]
    for opt in data.draw(st.lists(st.sampled_from(sorted(EXPORT_OPTIONS)), max_size=3, unique=True)):
        value = data.draw(EXPORT_OPTIONS[opt])
        argv += ["-o", str(tmp / value.lstrip("/")) if value else value] if opt == "-o" else [f"{opt}={value}"]
    if "-o" not in argv:
        argv += ["-o", str(tmp / "x.fcd.xml")]
    _runs_or_refuses_writing_nothing(argv, tmp)


@pytest.mark.parametrize("tail", [b"\xc2", b"\n    <vehicle id=\"late\"/>\n"], ids=["a cut UTF-8 byte", "an element"])
def test_a_route_file_with_bytes_after_its_root_is_one_line(tmp_path, tail):
    """Found by the fuzzing above: SUMO runs a route file with a cut UTF-8 byte after ``</routes>`` that
    Python's XML reader cannot read; ``run`` said so with a traceback (a UnicodeDecodeError; a ParseError
    in another draw), now in one line (an element after the root SUMO refuses itself, in one line too)."""
    routes = tmp_path / "r.rou.xml"
    routes.write_bytes(ROUTES + tail)
    code, err = _run(["run", str(NETWORKS / "intersection.net.xml"), "--routes", str(routes), "--planner", "go",
                      "--human", "constant", "--scenario", str(ROOT / "routes" / "intersection.scenario.toml")])
    _one_line_exit_2(code, err)
    assert "r.rou.xml" in err


def test_export_with_a_nul_in_the_network_name_is_one_line(a_trace, tmp_path):
    """Found by the export fuzzing above (400 examples): ``--network`` with a NUL was a ValueError traceback."""
    code, err = _run(["export", str(a_trace), "--network=a\0.net.xml", "-o", str(tmp_path / "x.fcd.xml")])
    _one_line_exit_2(code, err)
    assert "NUL" in err and not any(tmp_path.iterdir())


def test_a_route_file_in_an_unknown_encoding_is_one_line(tmp_path):
    """Found by the route-file fuzzing (400 examples): ``encoding="aTF-8"`` was a LookupError traceback."""
    routes = tmp_path / "r.rou.xml"
    routes.write_bytes(ROUTES.replace(b'encoding="UTF-8"', b'encoding="aTF-8"', 1))
    for argv in (["run", str(NETWORKS / "intersection.net.xml"), "--routes", str(routes), "--planner", "go",
                  "--human", "constant", "--scenario", str(ROOT / "routes" / "intersection.scenario.toml")],
                 ["scenario", str(NETWORKS / "intersection.net.xml"), "--ego", "ego_route", "--human", "S2C C2N",
                  "--routes", str(routes), "--out", str(tmp_path), "--name", "fz"]):
        code, err = _run(argv)
        _one_line_exit_2(code, err)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.rou.xml"]


def test_sumo_args_that_sumo_echoes_in_bytes_that_are_not_utf8_are_one_line():
    """Found by the run-argument fuzzing (400 examples): ``--sumo-args=-\\x80`` made SUMO echo the option in
    bytes that are not UTF-8, and reading its error was a UnicodeDecodeError traceback."""
    code, err = _run(["run", str(NETWORKS / "intersection.net.xml"), "--sumo-args=-\x80"])
    _one_line_exit_2(code, err)
    assert "SUMO refused" in err
