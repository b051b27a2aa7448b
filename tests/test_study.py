"""Studies: paired seeds, resumable results, the same table on 1 worker, N workers and a Dask cluster."""

from __future__ import annotations

import json
import math
import subprocess
import sys
import time

import pandas as pd
import pytest

from sumo_ipl.cli import main
from sumo_ipl.study import StudyConfig, load_config, run_study
from sumo_ipl.study.outputs import write_outputs
from sumo_ipl.study.records import read_records, read_timings
from sumo_ipl.study.tasks import main_tasks
from sumo_ipl.study.summary import wilson

from conftest import NETWORKS

STUDY = f"""
name = "tiny"
networks = "{NETWORKS}"
scenarios = ["intersection", "lane_switch"]
planners = ["heuristic", "go"]
runs = 4
seed = 3
human = "sumo"
[heuristic]
k = [1, 2]
"""


@pytest.fixture
def study_file(tmp_path):
    path = tmp_path / "tiny.toml"
    path.write_text(STUDY)
    return path


def test_every_planner_meets_the_same_runs(study_file):
    cfg = load_config(study_file)
    tasks = main_tasks(cfg, beta=None)
    by_run = {}
    for t in tasks:
        by_run.setdefault((t.scenario, t.setting, t.run), set()).add((t.seed, t.intention))
    assert all(len(v) == 1 for v in by_run.values())  # paired: one seed and intention per run
    assert len(tasks) == 2 * 2 * 4 * 3  # scenarios x settings x runs x (heuristic-1, heuristic-2, go)
    # Dropping a scenario leaves the other scenario's seeds unchanged.
    fewer = main_tasks(load_config(study_file, scenarios=["lane_switch"]), beta=None)
    assert {(t.key, t.seed) for t in fewer} <= {(t.key, t.seed) for t in tasks}


def test_study_writes_records_table_figures_report(study_file, tmp_path):
    out = tmp_path / "out"
    assert main(["eval", str(study_file), "--out", str(out), "--workers", "1", "--no-progress"]) == 0
    recs = read_records(out)
    assert len(recs) == 48 and all(r["outcome"] in ("goal", "collision", "timeout") for r in recs)
    for name in ("summary.csv", "summary.md", "report.md", "fig7_performance.png", "study.json"):
        assert (out / name).is_file(), name
    meta = json.loads((out / "study.json").read_text())
    assert meta["heuristic_k"] in (1, 2)
    table = pd.read_csv(out / "summary.csv")
    assert {"heuristic", "go"} <= set(table.planner)
    # Running again without --resume is refused; with it, nothing is redone.
    assert main(["eval", str(study_file), "--out", str(out), "--no-progress"]) == 2
    assert main(["eval", str(study_file), "--out", str(out), "--resume", "--no-progress"]) == 0
    assert len(read_records(out)) == 48
    # --overwrite runs it again from nothing, to the same records.
    before = sorted((r["key"], r["outcome"], r["min_tmtc_s"]) for r in read_records(out))
    assert main(["eval", str(study_file), "--out", str(out), "--overwrite", "--no-progress", "--workers", "1"]) == 0
    assert sorted((r["key"], r["outcome"], r["min_tmtc_s"]) for r in read_records(out)) == before


def _summary_bytes(out):
    write_outputs(read_records(out), out)
    return (out / "summary.csv").read_bytes()


def test_one_worker_equals_two_workers_byte_for_byte(study_file, tmp_path):
    cfg = load_config(study_file)
    run_study(cfg, tmp_path / "one", workers=1, bar=False)
    run_study(cfg, tmp_path / "two", workers=2, bar=False)
    assert _summary_bytes(tmp_path / "one") == _summary_bytes(tmp_path / "two")
    assert "plan_ms" not in (tmp_path / "one" / "summary.csv").read_text()  # timings have their own file
    assert "plan_ms_median" in (tmp_path / "two" / "timings.csv").read_text()


def test_a_study_is_not_resumed_with_other_models(tmp_path, capsys):
    """The fingerprint holds the learned models the episodes read, by content: after a retrain (here one
    sidecar changed in the study's own models folder) --resume is refused, records of two models never mix."""
    from conftest import ROOT

    models = tmp_path / "models"
    models.mkdir()
    for f in ROOT.joinpath("models").glob("intersection.*"):
        (models / f.name).write_bytes(f.read_bytes())
    study = tmp_path / "m.toml"
    study.write_text(STUDY.replace('scenarios = ["intersection", "lane_switch"]', 'scenarios = ["intersection"]')
                     .replace('human = "sumo"', 'human = "table"\nmodels = "models"').replace("runs = 4", "runs = 1"))
    before = load_config(study).fingerprint()
    out = tmp_path / "out"
    assert main(["eval", str(study), "--out", str(out), "--no-progress"]) == 0
    side = models / "intersection.policy.json"
    meta = json.loads(side.read_text())
    meta["correlation"]["rho"] = 0.3
    side.write_text(json.dumps(meta))
    assert load_config(study).fingerprint() != before
    capsys.readouterr()
    assert main(["eval", str(study), "--out", str(out), "--resume", "--no-progress"]) == 2
    assert "other learned models" in capsys.readouterr().err


def test_killed_study_resumes_to_the_same_table(study_file, tmp_path):
    ref, killed = tmp_path / "ref", tmp_path / "killed"
    run_study(load_config(study_file), ref, workers=1, bar=False)
    cmd = [sys.executable, "-m", "sumo_ipl", "eval", str(study_file), "--out", str(killed),
           "--workers", "1", "--no-progress"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 60
    while time.time() < deadline and len(read_records(killed)) < 10:
        time.sleep(0.05)
    proc.kill()
    proc.wait()
    partial = len(read_records(killed))
    assert 0 < partial < 48
    # A kill can leave half a line; resuming ignores it and redoes nothing that was complete.
    with (killed / "episodes.jsonl").open("a") as fh:
        fh.write('{"key": "main/half')
    run_study(load_config(study_file), killed, workers=1, resume=True, bar=False)
    assert len(read_records(killed)) == 48
    assert _summary_bytes(ref) == _summary_bytes(killed)


def test_dask_cluster_gives_the_local_table(study_file, tmp_path):
    import distributed  # (the test extra installs it: a missing one is a failure, not a skip)
    cfg = load_config(study_file, scenarios=["intersection"])
    run_study(cfg, tmp_path / "local", workers=1, bar=False)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                  dashboard_address=None) as cluster:
        run_study(cfg, tmp_path / "dask", scheduler=cluster.scheduler_address, bar=False)
    assert _summary_bytes(tmp_path / "local") == _summary_bytes(tmp_path / "dask")
    pids = {r["worker_pid"] for r in read_timings(tmp_path / "dask")}
    assert len(pids) == 2  # one SUMO per worker process, both used


def test_a_crashing_episode_is_recorded_and_the_study_goes_on(study_file, tmp_path):
    from sumo_ipl.planners import PLANNERS, Planner, register_planner

    class Boom(Planner):
        name = "boom"

        def plan(self, obs):
            raise RuntimeError("the planner broke")

    register_planner("boom", Boom)
    try:
        cfg = load_config(study_file, planners=["boom", "go"])
        out = tmp_path / "out"
        recs = run_study(cfg, out, workers=1, bar=False)  # in-process: the registration is seen
    finally:
        PLANNERS.unregister("boom")
    boom = [r for r in recs if r["planner"] == "boom"]
    assert len(recs) == 32 and len(boom) == 16 and all(r["outcome"] == "error" for r in boom)
    assert "RuntimeError: the planner broke" in boom[0]["error"]
    assert all(r["outcome"] != "error" for r in recs if r["planner"] == "go")  # the study went on
    write_outputs(recs, out)


def test_unknown_planner_or_human_in_a_study_is_refused_before_running(study_file, tmp_path, capsys):
    assert main(["eval", str(study_file), "--planners", "ipl_g", "--out", str(tmp_path / "o"), "--no-progress"]) == 2
    assert "unknown planner(s) ['ipl_g']" in capsys.readouterr().err
    study_file.write_text(study_file.read_text().replace('human = "sumo"', 'human = "nobody"'))
    assert main(["eval", str(study_file), "--out", str(tmp_path / "o"), "--no-progress"]) == 2
    assert "unknown human driver 'nobody'; choose one of constant" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()
    study_file.write_text(study_file.read_text().replace('human = "nobody"', 'humans = ["table-100"]'))
    assert main(["eval", str(study_file), "--out", str(tmp_path / "o"), "--no-progress"]) == 2
    assert "table-100: R must be in 0..99" in capsys.readouterr().err
    study_file.write_text(study_file.read_text().replace('"table-100"', '"table", "table-0"'))
    assert load_config(study_file).humans == ("table", "table-0")  # a numbered name is a human of its own


def test_wilson_interval():
    lo, hi = wilson(0, 200)
    assert lo == pytest.approx(0.0, abs=1e-12) and hi == pytest.approx(0.01884, abs=1e-4)
    lo, hi = wilson(70, 200)  # p = 0.35
    assert lo == pytest.approx(0.2873, abs=1e-3) and hi == pytest.approx(0.4184, abs=1e-3)


@pytest.mark.parametrize("edit, message", [
    ("runs = 4", "runs = 0"),
    ('scenarios = ["intersection", "lane_switch"]', 'scenarios = ["moon"]'),
    ("seed = 3", "seed = -3"),
    ("seed = 3", "sed = 3"),
    ("runs = 4", "runs = 1.7"),
    ("runs = 4", "runs = true"),
    ("seed = 3", "seed = 2.9"),
    ("seed = 3", 'keep_traces = "no"'),
    ("seed = 3", "beta = 0.5"),
    ('planners = ["heuristic", "go"]', "planners = [1, 2]"),
    ('planners = ["heuristic", "go"]', 'planners = ["heuristic-99"]'),
    ('planners = ["heuristic", "go"]', 'planners = ["go", "go"]'),
    ('scenarios = ["intersection", "lane_switch"]', "scenarios = []"),
    ("k = [1, 2]", "k = [1, 2]\nkk = 3"),
    ('human = "sumo"', 'human = "sumo"\nhumans = ["sumo"]'),
])
def test_bad_study_files(study_file, tmp_path, capsys, edit, message):
    study_file.write_text(study_file.read_text().replace(edit, message))
    assert main(["eval", str(study_file), "--out", str(tmp_path / "o"), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("argv, message", [
    (["--out", "{study}"], "is a file, not a folder"),
    (["--out", "{study}/o"], "lies under a file"),
    (["--planners", ","], "names nothing"),
    (["--runs", "0"], "out of range"),
    (["--repair"], "--repair only applies with --resume"),
    (["--resume", "--overwrite"], "contradict"),
])
def test_bad_eval_options(study_file, tmp_path, capsys, argv, message):
    argv = [a.format(study=study_file) for a in argv]
    if "--out" not in argv:
        argv += ["--out", str(tmp_path / "o")]
    assert main(["eval", str(study_file), "--no-progress", *argv]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1 and "Traceback" not in err, err
    assert not (tmp_path / "o").exists()


def test_every_human_meets_the_same_runs_and_beta_is_chosen_per_scenario(tmp_path):
    study = tmp_path / "humans.toml"
    study.write_text(f"""
name = "humans"
networks = "{NETWORKS}"
scenarios = ["intersection", "lane_merge"]
settings = ["unsafe"]
planners = ["ipl", "myopic", "oracle-myopic", "prior-myopic"]
runs = 2
humans = ["constant", "sumo"]
[beta]
sweep = [0.5, 4]
sweep_runs = 1
""")
    out = tmp_path / "out"
    recs = run_study(load_config(study), out, workers=1, bar=False)
    main_recs = [r for r in recs if r["phase"] == "main"]
    assert len(main_recs) == 2 * 2 * 2 * 4 and {r["human"] for r in main_recs} == {"constant", "sumo"}
    by_run = {}
    for r in main_recs:
        by_run.setdefault((r["scenario"], r["run"]), set()).add((r["seed"], r["intention"]))
    assert all(len(v) == 1 for v in by_run.values())  # paired across planners and humans
    assert {r["human"] for r in recs if r["phase"] == "sweep"} == {"constant"}  # the first human listed
    meta = json.loads((out / "study.json").read_text())
    assert set(meta["beta"]) == {"intersection", "lane_merge"} and set(meta["beta"].values()) <= {0.5, 4.0}
    for r in main_recs:
        if r["planner"] == "ipl":
            assert r["params"]["beta"] == meta["beta"][r["scenario"]]
    paths = write_outputs(recs, out)
    table = pd.read_csv(paths["summary_csv"])
    assert set(table.human) == {"constant", "sumo"} and len(table) == 2 * 2 * 4
    report = paths["report"].read_text()
    assert "Value of perfect information" in report and "lane_merge (sumo) | unsafe |" in report
    assert "updating worth [s]" in report and "## How soon the belief knows the intention" in report
    assert "beta per scenario: intersection" in report


def test_beta_is_the_best_per_scenario():
    from sumo_ipl.study.choose import choose_betas

    def rec(sc, beta, t):
        return {"phase": "sweep", "scenario": sc, "planner": f"ipl@beta={beta:g}", "params": {"beta": beta},
                "outcome": "goal", "t_goal_s": t, "collision": False, "near_miss": False, "time_limit_s": 40.0}

    cfg = StudyConfig(name="x", networks_dir=NETWORKS, scenarios=("a", "b"))
    recs = [rec("a", 0.5, 5.0), rec("a", 4.0, 6.0), rec("b", 0.5, 7.0), rec("b", 4.0, 6.5)]
    assert choose_betas(recs, cfg) == {"a": 0.5, "b": 4.0}


def test_old_human_key_is_a_one_element_list(study_file):
    assert load_config(study_file).humans == ("sumo",)
    study_file.write_text(study_file.read_text().replace('human = "sumo"', 'humans = ["sumo", "constant"]'))
    assert load_config(study_file).humans == ("sumo", "constant")


def test_sweep_scores_do_not_depend_on_the_order_records_came_in():
    """Workers finish in any order; the mean cost that chooses beta must be the same number."""
    from sumo_ipl.study.choose import sweep_table

    recs = [{"phase": "sweep", "scenario": "x", "params": {"beta": 1.0}, "outcome": "goal", "t_goal_s": t,
             "time_limit_s": 40.0, "collision": False, "near_miss": False} for t in (0.1, 0.2, 0.3)]
    assert sum(r["t_goal_s"] for r in recs) != sum(r["t_goal_s"] for r in recs[::-1])  # plain sums differ ...
    assert sweep_table(recs) == sweep_table(recs[::-1])  # ... the scores do not


def test_the_belief_knows_once_it_puts_0_9_on_the_true_intention():
    from sumo_ipl.study.report import know_time_s

    series = {"t_s": [0.0, 0.5, 1.0, 1.5], "belief_conservative": [0.5, 0.7, 0.92, None]}
    assert know_time_s(series, "conservative") == 1.0
    assert know_time_s(series, "aggressive") != know_time_s(series, "aggressive")  # NaN: it never did
    assert know_time_s({"t_s": [0.0, 0.5], "belief_conservative": [0.5, 0.05]}, "aggressive") == 0.5
    assert math.isnan(know_time_s(None, "aggressive"))  # a record without a series (e.g. an error)


def _rec(planner, run, t_goal, beliefs, intention="conservative"):
    return {"key": f"x/{planner}/{run}", "phase": "main", "scenario": "x", "setting": "safe", "human": "h",
            "planner": planner, "params": {}, "run": run, "seed": run, "intention": intention, "outcome": "goal",
            "t_goal_s": t_goal, "near_miss": False, "collision": False, "time_limit_s": 40.0,
            "series": {"t_s": [0.5 * i for i in range(len(beliefs))], "belief_conservative": beliefs}}


def test_report_sections_pair_the_same_runs_with_the_documented_signs():
    """VPI = myopic - oracle, updating worth = prior - myopic, and the belief comparison IPL-G vs myopic,
    on made-up records whose answers are known."""
    from sumo_ipl.study.report import time_to_know, value_of_information
    from sumo_ipl.study.summary import episodes_frame

    recs = []
    for run in range(4):
        recs += [_rec("myopic", run, 8.0 + run, [0.5, 0.6, 0.7, 0.95]),       # knows at 1.5 s
                 _rec("oracle-myopic", run, 6.0 + run, [1.0, 1.0, 1.0, 1.0]),
                 _rec("prior-myopic", run, 9.0 + run, [0.5, 0.5, 0.5, 0.5]),   # never knows
                 _rec("ipl-g", run, 7.0 + run, [0.5, 0.95, 0.95, 0.95] if run < 3 else [0.5, 0.5, 0.5, 0.5])]
    df = episodes_frame(recs)
    vpi_row = next(line for line in value_of_information(df, [("x", "h")], ["h"]) if line.startswith("| x"))
    cells = [c.strip() for c in vpi_row.split("|")[1:-1]]
    assert cells[2] == "4" and cells[5].startswith("2.00 (2.00 to 2.00)")  # myopic 2 s slower than the oracle
    assert cells[-1].startswith("1.00 (")  # prior-myopic 1 s slower than myopic
    know_row = next(line for line in time_to_know(df, [("x", "h")], ["h"], ["myopic", "ipl-g"])
                    if line.startswith("| x"))
    cells = [c.strip() for c in know_row.split("|")[1:-1]]
    assert cells[2] == "1.00, 1.50" and cells[3] == "0.75, 0.50"
    assert cells[4].startswith("-1 (")  # one run only myopic knew, none only ipl-g
    assert cells[5].startswith("-1.00 (")  # where both knew, ipl-g knew 1 s sooner


def test_a_finding_where_the_gate_does_not_pass_is_not_testable_here():
    """issue 17, item 3: a cell with a stake under 1 s, or failing the gate, has its findings reported as
    "not testable here" with the reason, never as "holds" or "does not hold"; a cell that passes keeps its
    verdict."""
    from sumo_ipl.study.report import _finding, _gates, adequacy_gate
    from sumo_ipl.study.summary import episodes_frame

    def rec(scenario, planner, run, t_goal, outcome="goal"):
        return {**_rec(planner, run, t_goal, [0.5]), "key": f"{scenario}/{planner}/{run}", "scenario": scenario,
                "outcome": outcome, "collision": outcome == "collision"}

    recs = []
    for run in range(4):  # "big": stake 10 s, oracle-myopic realises all of it (110 %, run by run); "small": 0.5 s
        for sc, costs in (("big", {"yield": 20 + 3 * run, "oracle-rule": 10 + 3 * run, "oracle-myopic": 9 + 3 * run,
                                   "myopic": 9}),
                          ("small", {"yield": 10, "oracle-rule": 9.5, "oracle-myopic": 9, "myopic": 9})):
            recs += [rec(sc, p, run, t) for p, t in costs.items()]
    recs.append(rec("crash", "yield", 0, 20.0))  # "crash": oracle-myopic collides in a safe setting
    recs += [rec("crash", p, 0, t) for p, t in (("oracle-rule", 10.0), ("myopic", 9.0))]
    recs.append(rec("crash", "oracle-myopic", 0, math.nan, outcome="collision"))
    df = episodes_frame(recs)
    cells = [("big", "h"), ("small", "h"), ("crash", "h")]
    gates = _gates(df, cells)
    assert [gates[c, "safe"][2] for c in cells][:2] == ["pass", "not testable: stake 0.50 s < 1 s"]
    assert gates[("big", "h"), "safe"][3] == pytest.approx((1.1, 1.1))  # each run's share 110 %: runs paired by run
    assert any(r.startswith("| big | safe |") and "| 110% (110% to 110%) |" in r for r in adequacy_gate(gates, ["h"]))
    rows = _finding("f", [(c, True, "evidence") for c in cells], ["h"], "safe", gates)
    assert rows[4] == "| big | **holds** | evidence |"
    assert rows[5] == "| small | not testable here (stake 0.50 s < 1 s) | evidence |"
    assert rows[6] == "| crash | not testable here (gate FAIL: oracle-myopic collides 1 times, yield 0) | evidence |"
    assert _finding("f", [(c, True, "e") for c in cells], ["h"], "unsafe", gates)[4:7] == [
        "| big | **holds** | e |", "| small | **holds** | e |", "| crash | **holds** | e |"]  # no unsafe cell ran
    # the report's gate table shows oracle-rule's collisions too: its stake counts each at the time limit
    recs += [rec("rule", p, 0, t) for p, t in (("yield", 20.0), ("oracle-myopic", 9.0), ("myopic", 9.0))]
    recs.append(rec("rule", "oracle-rule", 0, math.nan, outcome="collision"))
    gates = _gates(episodes_frame(recs), cells + [("rule", "h")])
    rows = adequacy_gate(gates, ["h"])
    assert any(r.startswith("| rule | safe |") and "| 0 / 0 / 1 |" in r for r in rows), rows


def test_ipl_is_the_fastest_only_alone():
    """Finding 3 (unsafe: IPL is the fastest): a tie with another planner is no win for IPL. Equal mean
    costs may differ in the last bits of their sums (the committed study had myopic 6.438 s = ipl 6.438 s
    in the unsafe lane merge against the table, "holds" by a float's last bit)."""
    from sumo_ipl.study.report import _cost, _unsafe_ipl_is_fastest
    from sumo_ipl.study.summary import episodes_frame, summary_table

    def recs(t_ipl):
        out = []
        for run, t in enumerate((3.8, 8.1, 7.6, 4.5, 6.0, 5.7)):
            for planner, tt in (("myopic", t), ("ipl", t_ipl[run])):
                out.append({**_rec(planner, run, tt, [0.5]), "setting": "unsafe", "key": f"x/{planner}/{run}"})
        return out

    same = (3.8, 8.1, 4.5, 6.0, 5.7, 7.6)  # myopic's costs in another order: a mean 1 ulp below myopic's 5.95
    df = episodes_frame(recs(same))
    assert _cost(df, ("x", "h"), "unsafe", "ipl") < _cost(df, ("x", "h"), "unsafe", "myopic")
    for t_ipl, holds in ((same, False), ((3.8, 8.1, 4.5, 6.0, 5.7, 7.5), True)):
        df = episodes_frame(recs(t_ipl))
        (cell, ok, evidence), = _unsafe_ipl_is_fastest(df, summary_table(recs(t_ipl)), [("x", "h")], {"myopic", "ipl"})
        assert ok is holds, evidence


def test_the_gate_share_interval_resamples_whole_runs_and_is_seeded():
    """The share's 95 % interval (the gate prints it beside the share it reads): a bootstrap over runs, a run's
    gain and stake drawn together, so a stake that moves with the gain from run to run gives a narrower
    interval than the same figures unpaired; the same runs and seed give the same interval."""
    import numpy as np

    from sumo_ipl.study.paired import share_ci

    rng = np.random.default_rng(3)
    stake = rng.normal(8.0, 3.0, 40)
    gain = 0.75 * stake + rng.normal(0.0, 0.5, 40)  # oracle-myopic takes three quarters of each run's stake
    low, high = share_ci(gain, stake)
    assert low < gain.mean() / stake.mean() < high and high - low < 0.15
    shuffled_low, shuffled_high = share_ci(gain, rng.permutation(stake))
    assert shuffled_high - shuffled_low > 2 * (high - low)
    assert share_ci(gain, stake) == (low, high) and share_ci(gain, stake, seed=1) != (low, high)
    assert all(np.isnan(share_ci([1.0], [2.0]))) and all(np.isnan(share_ci([1.0, 2.0], [-1.0, -2.0])))
