"""`sumo-ipl run` end to end: the summary each run must print, line by line, checked against the trace it
wrote; every kind of bad input: one line, exit status 2, no file left; and each exit status of the
table in `sumo-ipl --help`, caused as a user would meet it."""

from __future__ import annotations

import math
import re
import resource
import shutil
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from sumo_ipl.cli import main
from sumo_ipl.cosim.metrics import summarize
from sumo_ipl.errors import InputError, ModelError, OutputError, SimulationError, TraceError, VehicleLeft

from conftest import NETWORKS, ROOT

NET = str(NETWORKS / "intersection.net.xml")
#: the planners that report a belief (the trace's belief_conservative), which the summary then prints
BELIEVERS = {"ipl-g", "ipl", "myopic"}
_TIME = re.compile(r"\d+\.\d\d s|never|inf")


def _s(x: float) -> str:
    """A time as the summary writes it: two decimals and "s", "never" for no time, "inf" for no conflict."""
    return "never" if math.isnan(x) else "inf" if math.isinf(x) else f"{x:.2f} s"


def _summary_lines(out: str) -> tuple[str, dict[str, str]]:
    """The summary's header and its lines by label ("  LABEL      VALUE"), in the printed order."""
    header, *rest = out.splitlines()
    assert all(line[:2] == "  " and line[13:14] != " " for line in rest), out  # labels in one column
    lines = {line[2:13].strip(): line[13:] for line in rest}
    assert len(lines) == len(rest), out  # each label once
    return header, lines


def assert_summary(out: str, trace_path: Path, *, scenario: str, setting: str, planner: str, human: str,
                   seed: int, belief: bool, ssm: bool = False) -> None:
    """``out`` is the summary of the episode whose trace is at ``trace_path``: every line there, in order,
    in its format, and with the values that the trace gives."""
    trace = pd.read_parquet(trace_path)
    m = summarize(trace, tmtc=trace["tmtc_s"])
    header, lines = _summary_lines(out)
    intention = trace["intention"].iloc[0]
    assert header == f"{scenario}: setting {setting}, {intention} human ({human}), planner {planner}, seed {seed}"
    assert list(lines) == ["outcome", *(["belief"] if belief else []), "T(goal)", "min TMTC",
                           *(["SSM TTC"] if ssm else []), "near-miss", "collision", "trace"], out
    outcome = lines["outcome"]
    assert outcome in ("goal", "collision", "timeout", "human_left"), outcome
    assert (outcome == "collision") == m.collision and (outcome == "goal") == (not math.isnan(m.t_goal_s))
    if belief:
        b = trace["belief_conservative"].dropna().iloc[-1]
        assert lines["belief"] == f"human P(conservative) {b:.2f} (truth: {intention}) at the last decision"
    assert _TIME.fullmatch(lines["T(goal)"]) and lines["T(goal)"] == _s(m.t_goal_s)
    assert _TIME.fullmatch(lines["min TMTC"]) and lines["min TMTC"] == _s(m.min_tmtc_s)
    if ssm:
        assert lines["SSM TTC"] == (f"{_s(trace['ssm_ttc_s'].min())} (SUMO's SSM device, min; never: it saw no "
                                    "conflict)")
    assert lines["near-miss"] == f"{'yes' if m.near_miss else 'no'} (min TMTC < 1 s)"
    assert lines["collision"] == (f"yes (with {trace['collision_with'].iloc[-1]})" if m.collision else "no")
    assert lines["trace"] == f"{trace_path} ({len(trace)} rows, one per SUMO step)"


def test_run_prints_a_summary_via_the_console_script(tmp_path):
    out = tmp_path / "t.parquet"
    res = subprocess.run([shutil.which("sumo-ipl") or sys.executable, "run", NET, "--trace", str(out)]
                         if shutil.which("sumo-ipl") else
                         [sys.executable, "-m", "sumo_ipl", "run", NET, "--trace", str(out)],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    assert res.stderr == ""  # importing libsumo prints no warning
    assert_summary(res.stdout, out, scenario="intersection", setting="safe", planner="ipl-g", human="table", seed=0,
                   belief=True)


@pytest.mark.parametrize("net", ["intersection", "lane_merge"])
@pytest.mark.parametrize("planner", ["ipl-g", "ipl", "myopic", "go", "heuristic-2", "yield"])
def test_cli_run_with_each_planner(tmp_path, capsys, net, planner):
    """Against SUMO's own driver in the unsafe setting: the summary of each planner, the belief where it has one."""
    trace = tmp_path / "t.parquet"
    assert main(["run", str(NETWORKS / f"{net}.net.xml"), "--planner", planner, "--human", "sumo", "--setting",
                 "unsafe", "--seed", "2", "--trace", str(trace)]) == 0
    captured = capsys.readouterr()
    assert captured.err == ""
    assert_summary(captured.out, trace, scenario=net, setting="unsafe", planner=planner, human="sumo", seed=2,
                   belief=planner in BELIEVERS)


@pytest.mark.parametrize("name", ["intersection", "lane_merge", "lane_switch"])
@pytest.mark.parametrize("setting", ["safe", "unsafe"])
def test_run_every_network_and_setting(tmp_path, capsys, name, setting):
    trace = tmp_path / "t.parquet"
    assert main(["run", str(NETWORKS / f"{name}.net.xml"), "--setting", setting, "--seed", "3",
                 "--trace", str(trace)]) == 0
    assert_summary(capsys.readouterr().out, trace, scenario=name, setting=setting, planner="ipl-g", human="table",
                   seed=3, belief=True)


def test_run_with_several_humans_names_each_and_its_belief(tmp_path, capsys):
    trace = tmp_path / "t.parquet"
    assert main(["run", str(ROOT / "routes" / "intersection_traffic.scenario.toml"), "--humans", "auto",
                 "--setting", "unsafe", "--trace", str(trace)]) == 0
    header, lines = _summary_lines(capsys.readouterr().out)
    df = pd.read_parquet(trace)
    truths = [df["intention"].iloc[0], df["intention_human2"].iloc[0]]
    assert header == (f"intersection_traffic: setting unsafe, humans {truths[0]}, {truths[1]} (table), "
                      "planner ipl-g, seed 0")
    beliefs = [df[c].dropna().iloc[-1] for c in ("belief_conservative", "belief_conservative_human2")]
    assert lines["belief"] == (f"human P(conservative) {beliefs[0]:.2f} (truth: {truths[0]}), human2 "
                               f"P(conservative) {beliefs[1]:.2f} (truth: {truths[1]}) at the last decision")
    assert lines["min TMTC"] == _s(summarize(df, tmtc=df["tmtc_s"]).min_tmtc_s)


def test_run_ssm_adds_sumos_ttc_column_only_when_asked(tmp_path, capsys):
    plain, with_ssm = tmp_path / "plain.parquet", tmp_path / "ssm.parquet"
    args = ["run", NET, "--planner", "go", "--setting", "unsafe", "--trace"]
    assert main([*args, str(plain)]) == 0
    assert "SSM TTC" not in capsys.readouterr().out
    assert main([*args, str(with_ssm), "--ssm"]) == 0
    assert_summary(capsys.readouterr().out, with_ssm, scenario="intersection", setting="unsafe", planner="go",
                   human="table", seed=0, belief=False, ssm=True)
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
    (["run", NET, "--intention", "angry"], "unknown intention 'angry'"),
    (["run", NET, "--intention", "aggressive,angry"], "unknown intention 'angry'"),
    (["run", NET, "--intention", "aggressive,conservative"], "2 intentions given for the 1 human(s)"),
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


# -- the exit statuses of `sumo-ipl --help`, one test per class -----------------------------------------

def _one_line(capsys) -> str:
    err = capsys.readouterr().err
    assert err.startswith("sumo-ipl") and err.count("\n") == 1 and "Traceback" not in err, err
    return err


def test_help_lists_every_exit_status(capsys):
    assert main(["--help"]) == 0
    out = capsys.readouterr().out
    table = out[out.index("exit status:"):].splitlines()[1:]
    assert [line.split()[0] for line in table if not line.startswith("       ")] == \
        ["0", "1", "2", "3", "4", "5", "130"]
    for code, words in (("1", "check"), ("2", "usage or input"), ("3", "simulation"), ("4", "model"),
                        ("5", "output"), ("130", "interrupted")):
        assert words in next(line for line in table if line.split()[0] == code)


def test_exit_1_when_a_check_ran_and_failed(capsys, monkeypatch):
    """(d) made to fail on the shipped intersection models: the checks ran, so exit status 1, not an error."""
    import dataclasses

    from sumo_ipl.demos import premises

    real = premises.check_scenario
    monkeypatch.setattr(premises, "check_scenario",
                        lambda sc, models: dataclasses.replace(real(sc, models), p_g_unsafe=2.0, p_g_safe=1.0))
    assert main(["checks", "--scenarios", "intersection"]) == 1
    out = capsys.readouterr().out
    assert "FAIL" in out and out.splitlines()[-1] == "checks FAIL for intersection"


@pytest.mark.parametrize("argv, message", [
    (["run"], "the following arguments are required: network"),  # argparse
    (["run", NET, "--bogus"], "unrecognized arguments: --bogus"),
    (["run", "networks/missing.net.xml"], "not found"),  # an InputError
    (["run", NET, "--sumo-args", "--no-such-sumo-option 1"], "SUMO refused the extra options"),  # given by the user
])
def test_exit_2_for_usage_and_input_errors(capsys, argv, message):
    assert main(argv) == 2
    assert message in _one_line(capsys)


def test_exit_3_when_sumo_cannot_start(tmp_path, capsys):
    """SUMO accepts the option but cannot open its output when it starts: a simulation failure."""
    assert main(["run", NET, "--planner", "go", "--sumo-args", f"--fcd-output {tmp_path}/no/such/dir/f.xml"]) == 3
    assert "SUMO could not load" in _one_line(capsys)


def test_exit_3_when_sumo_fails_mid_episode(capsys, monkeypatch):
    from sumo_ipl.world.sumo import Sumo

    step, calls = Sumo.step, []

    def failing_step(self):
        calls.append(1)
        if len(calls) > 5:
            raise SimulationError("SUMO failed to step: connection closed by SUMO")
        return step(self)

    monkeypatch.setattr(Sumo, "step", failing_step)
    assert main(["run", NET, "--planner", "go", "--human", "constant"]) == 3
    assert _one_line(capsys) == "sumo-ipl: error: SUMO failed to step: connection closed by SUMO\n"


def test_exit_4_when_the_models_are_missing_or_corrupt(tmp_path, capsys):
    (tmp_path / "none").mkdir()
    assert main(["run", NET, "--models", str(tmp_path / "none")]) == 4
    assert "no models for scenario 'intersection'" in _one_line(capsys)
    shutil.copytree(ROOT / "models", tmp_path / "m")
    policy = tmp_path / "m" / "intersection.policy.npz"
    policy.write_bytes(policy.read_bytes()[:1000])
    assert main(["run", NET, "--models", str(tmp_path / "m")]) == 4
    assert "does not match the checksum" in _one_line(capsys)


def test_exit_5_when_the_trace_cannot_be_written(tmp_path):
    """A disk that is full (a file size limit): the episode ran, its trace cannot be written; nothing is left."""
    def full_disk():
        resource.setrlimit(resource.RLIMIT_FSIZE, (4000, 4000))

    res = subprocess.run([sys.executable, "-m", "sumo_ipl", "run", NET, "--planner", "go", "--human", "constant",
                          "--trace", str(tmp_path / "t.csv")], preexec_fn=full_disk, capture_output=True, text=True,
                         timeout=120)
    assert res.returncode == 5, res.stderr
    assert res.stderr.count("\n") == 1 and res.stderr.startswith("sumo-ipl: error: cannot write") \
        and "File too large" in res.stderr, res.stderr
    assert "outcome" in res.stdout and not any(tmp_path.iterdir())


def test_exit_130_when_interrupted(capsys, monkeypatch):
    from sumo_ipl import cosim

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(cosim, "run_episode", interrupted)
    assert main(["run", NET, "--planner", "go", "--human", "constant"]) == 130
    assert "interrupted" in _one_line(capsys)


@pytest.mark.parametrize("error, code", [(InputError, 2), (TraceError, 2), (SimulationError, 3), (VehicleLeft, 3),
                                         (ModelError, 4), (OutputError, 5)])
def test_each_kind_of_error_has_its_exit_status(capsys, monkeypatch, error, code):
    """The mapping itself, for every kind of error in sumo_ipl.errors, whichever command raises it."""
    from sumo_ipl.cli import run

    def fails(opts):
        raise error("what went wrong; how to fix it")

    monkeypatch.setattr(run, "run_and_report", fails)
    assert main(["run", NET]) == code
    assert _one_line(capsys) == "sumo-ipl: error: what went wrong; how to fix it\n"
