"""Studies under faults, by class: a worker killed, the main process terminated, two writers on one
folder, records damaged, a start that fails, an episode past its time limit, bad Dask addresses.
Every one ends with every episode recorded exactly once, or one line, exit 2 and nothing left behind."""

from __future__ import annotations

import contextlib
import json
import os
import random
import re
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import psutil
import pytest

from sumo_ipl.cli import main
from sumo_ipl.study import load_config, run_study
from sumo_ipl.study.episode import run_task
from sumo_ipl.study import execute as execute_module
from sumo_ipl.study.execute import execute, live_workers
from sumo_ipl.study.outputs import write_outputs
from sumo_ipl.study.records import read_records
from sumo_ipl.study.tasks import Task, main_tasks

from conftest import NETWORKS

STUDY = f"""
name = "faults"
networks = "{NETWORKS}"
scenarios = ["intersection", "lane_merge"]
planners = ["heuristic", "go", "myopic"]
runs = 6
seed = 5
humans = ["constant"]
[heuristic]
k = [1, 2]
"""
N_EPISODES = 2 * 2 * 6 * 4


@pytest.fixture
def study_file(tmp_path):
    path = tmp_path / "faults.toml"
    path.write_text(STUDY)
    return path


def _eval(study_file, out, *extra):
    cmd = [sys.executable, "-m", "sumo_ipl", "eval", str(study_file), "--out", str(out), "--no-progress", *extra]
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _wait_for_records(out, n, proc, timeout=90):
    deadline = time.time() + timeout
    while time.time() < deadline and proc.poll() is None:
        try:
            if len(read_records(out)) >= n:
                return
        except Exception:  # the file is being appended to
            pass
        time.sleep(0.05)


def _keys(out):
    return [r["key"] for r in read_records(out)]



def test_a_killed_worker_never_hangs_the_study(study_file, tmp_path):
    out = tmp_path / "out"
    proc = _eval(study_file, out, "--workers", "2")
    _wait_for_records(out, 5, proc)
    workers = live_workers(proc.pid)
    assert workers, "no worker processes found"
    os.kill(workers[0].pid, signal.SIGKILL)
    _, err = proc.communicate(timeout=120)  # it finishes by itself
    assert proc.returncode == 0, err
    keys = _keys(out)
    assert len(keys) == len(set(keys)) == N_EPISODES  # every episode recorded exactly once


CHAOS = f"""
name = "chaos"
networks = "{NETWORKS}"
scenarios = ["intersection", "lane_merge", "lane_switch"]
planners = ["go", "heuristic"]
runs = 25
seed = 11
humans = ["constant"]
[heuristic]
k = [2]
"""  # 300 episodes, ~8 s on one core


def _retries_done(out, notices: list[str]) -> bool:
    """Has every episode that the study announced it is running again (its stderr lines so far) been
    recorded?"""
    again = {m.group(1) for line in list(notices) if (m := re.search(r"episode (\S+): .*running it again", line))}
    if not again:
        return True
    try:
        return again <= {r["key"] for r in read_records(out)}
    except Exception:  # the file is being appended to
        return False


def test_chaos_a_worker_killed_every_few_seconds_costs_nothing(tmp_path):
    """300 episodes on 2 workers, a worker SIGKILLed every 1.5 s (the third time both, then a pause
    for their successors to start): every episode recorded once, no errors, and the summary and
    report byte-identical to an undisturbed run. A kill waits until every episode being run again has
    been recorded: an episode is retried once, so a kill landing on its retry would (by design) record
    an error, and on a loaded machine a successor can take longer to start than the time between kills."""
    study = tmp_path / "chaos.toml"
    study.write_text(CHAOS)
    base = tmp_path / "base"
    write_outputs(run_study(load_config(study), base, workers=1, bar=False), base)
    out = tmp_path / "out"
    proc = _eval(study, out, "--workers", "2")
    notices: list[str] = []
    readers = [threading.Thread(target=lambda: notices.extend(proc.stderr), daemon=True),
               threading.Thread(target=proc.stdout.read, daemon=True)]  # (so that no pipe fills up)
    for r in readers:
        r.start()
    rng, kills, rounds = random.Random(0), 0, 0
    while proc.poll() is None:
        time.sleep(4.0 if rounds == 3 else 1.5)  # (after both: time for the retries on their successors)
        while proc.poll() is None and not _retries_done(out, notices):
            time.sleep(0.1)
        rounds += 1
        workers = live_workers(proc.pid)
        for w in workers if rounds == 3 else rng.sample(workers, min(1, len(workers))):
            try:
                w.kill()
            except psutil.Error:
                continue
            kills += 1
    proc.wait(timeout=60)
    for r in readers:
        r.join(timeout=60)
    err = "".join(notices)
    assert proc.returncode == 0, err
    recs = read_records(out)
    keys = [r["key"] for r in recs]
    assert len(keys) == len(set(keys)) == 300
    assert not [r["error"] for r in recs if r["outcome"] == "error"], err
    retried = err.count("running it again")
    assert kills >= 3 and retried >= 2, (kills, err)  # the kills did land on running episodes
    for name in ("summary.csv", "summary.md", "report.md"):
        assert (out / name).read_bytes() == (base / name).read_bytes(), name


def test_sigterm_ends_like_ctrl_c_and_resume_completes(study_file, tmp_path):
    out = tmp_path / "out"
    proc = _eval(study_file, out, "--workers", "2")
    _wait_for_records(out, 5, proc)
    workers = psutil.Process(proc.pid).children(recursive=True)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130
    assert err.count("\n") == 1 and "interrupted" in err and "Traceback" not in err
    psutil.wait_procs(workers, timeout=10)
    assert not any(w.is_running() and w.status() != psutil.STATUS_ZOMBIE for w in workers)  # none left behind
    partial = _keys(out)
    assert 0 < len(partial) < N_EPISODES
    run_study(load_config(study_file), out, workers=1, resume=True, bar=False)
    keys = _keys(out)
    assert len(keys) == len(set(keys)) == N_EPISODES and keys[: len(partial)] == partial


def test_a_second_writer_is_refused_in_one_line(study_file, tmp_path, capfd):
    out = tmp_path / "out"
    first = _eval(study_file, out, "--workers", "1", "--runs", "500", "--planners", "myopic")  # minutes long
    _wait_for_records(out, 1, first)
    assert first.poll() is None
    for extra in ((), ("--resume",), ("--overwrite",)):
        argv = ["eval", str(study_file), "--out", str(out), "--runs", "500", "--planners", "myopic", "--no-progress"]
        assert main([*argv, *extra]) == 2
        err = capfd.readouterr().err
        assert err.count("\n") == 1 and "another sumo-ipl eval is writing" in err, err
    assert first.poll() is None  # the writer was not disturbed
    first.send_signal(signal.SIGTERM)
    first.communicate(timeout=60)
    keys = _keys(out)
    assert len(keys) == len(set(keys)) > 0


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    """A small finished study (4 episodes) to damage."""
    tmp = tmp_path_factory.mktemp("finished")
    study = tmp / "s.toml"
    study.write_text(STUDY.replace('scenarios = ["intersection", "lane_merge"]', 'scenarios = ["intersection"]')
                     .replace("runs = 6", "runs = 2").replace('planners = ["heuristic", "go", "myopic"]',
                                                              'planners = ["go"]'))
    out = tmp / "out"
    assert main(["eval", str(study), "--out", str(out), "--workers", "1", "--no-progress"]) == 0
    return study, out


def _copy(finished, tmp_path):
    import shutil

    study, out = finished
    shutil.copytree(out, tmp_path / "out")
    return study, tmp_path / "out"


def _snapshot(folder):
    return {p.name: p.read_bytes() for p in folder.iterdir() if p.is_file() and p.name != ".lock"}


@pytest.mark.parametrize("damage, message", [
    (lambda lines: [lines[0], b"42", *lines[1:]], "line 2 is not an episode record"),
    (lambda lines: [lines[0], b"{}", *lines[1:]], "line 2 is not an episode record"),
    (lambda lines: [b"\xff\xfe\x00binary", *lines], "line 1 is not a JSON line"),
    (lambda lines: [lines[0], lines[1][:40], *lines[2:]], "line 2 is not a JSON line"),
    (lambda lines: [*lines, lines[0]], "a second record of episode"),
])
def test_a_damaged_record_stops_resume_with_its_line_number(finished, tmp_path, capfd, damage, message):
    study, out = _copy(finished, tmp_path)
    lines = (out / "episodes.jsonl").read_bytes().split(b"\n")[:-1]
    (out / "episodes.jsonl").write_bytes(b"".join(l + b"\n" for l in damage(lines)))
    before = _snapshot(out)
    assert main(["eval", str(study), "--out", str(out), "--resume", "--no-progress", "--workers", "1"]) == 2
    err = capfd.readouterr().err
    assert message in err and "--repair" in err and err.count("\n") == 1 and "Traceback" not in err
    assert _snapshot(out) == before  # nothing written
    # --repair quarantines the bad line and completes the study.
    assert main(["eval", str(study), "--out", str(out), "--resume", "--repair", "--no-progress", "--workers", "1"]) == 0
    keys = _keys(out)
    assert len(keys) == len(set(keys)) == 4
    assert (out / "episodes.quarantine.jsonl").is_file()


@pytest.mark.parametrize("meta", [None, b"{not json", b"[]", b'{"fingerprint": "0000"}'])
def test_resume_needs_a_matching_study_json(finished, tmp_path, capfd, meta):
    study, out = _copy(finished, tmp_path)
    if meta is None:
        (out / "study.json").unlink()
    else:
        (out / "study.json").write_bytes(meta)
    before = _snapshot(out)
    assert main(["eval", str(study), "--out", str(out), "--resume", "--no-progress"]) == 2
    err = capfd.readouterr().err
    assert err.count("\n") == 1 and ("study.json" in err or "other settings" in err)
    assert _snapshot(out) == before


def test_a_failed_start_leaves_nothing_that_blocks_the_retry(study_file, tmp_path, capfd, monkeypatch):
    from sumo_ipl.study import execute

    monkeypatch.setattr(execute, "DASK_CONNECT_TIMEOUT_S", 1.0)
    out = tmp_path / "out"
    assert main(["eval", str(study_file), "--out", str(out), "--scheduler", "tcp://127.0.0.1:9",
                 "--no-progress"]) == 2
    assert "cannot reach a Dask scheduler" in capfd.readouterr().err
    assert not out.exists()
    study_file.write_text(STUDY.replace("runs = 6", "runs = 1").replace('scenarios = ["intersection", "lane_merge"]',
                                                                        'scenarios = ["intersection"]'))
    assert main(["eval", str(study_file), "--out", str(out), "--no-progress", "--workers", "1"]) == 0


def test_an_episode_past_its_time_limit_is_an_error_and_the_study_finishes(study_file, tmp_path):
    cfg = load_config(study_file, scenarios=["intersection"], planners=["go"], settings=["safe"], runs=2)
    recs = run_study(cfg, tmp_path / "out", workers=2, episode_timeout_s=0.001, bar=False)
    assert len(recs) == 2 and all(r["outcome"] == "error" and "time limit" in r["error"] for r in recs)


@pytest.mark.parametrize("address", ["notaurl:::", "tcp://", "http://host:8786", "tcp://host:99999", "host"])
def test_bad_dask_addresses_are_one_line(study_file, tmp_path, capfd, address):
    assert main(["eval", str(study_file), "--out", str(tmp_path / "o"), "--scheduler", address]) == 2
    err = capfd.readouterr().err
    assert "is not a Dask scheduler address" in err and err.count("\n") == 1
    assert not (tmp_path / "o").exists()


def test_workers_are_capped_by_the_episodes(study_file, tmp_path, capfd):
    cfg = load_config(study_file, scenarios=["intersection"], planners=["go"], settings=["safe"], runs=2)
    notes = []
    run_study(cfg, tmp_path / "out", workers=64, bar=False, notify=notes.append)
    assert notes == ["episodes: 2 episodes, so 2 worker(s) instead of 64"]
    assert main(["eval", str(study_file), "--workers", "100000"]) == 2
    assert "out of range 1..512" in capfd.readouterr().err


@dataclass(frozen=True)
class CrashingTask(Task):
    """An episode that kills its worker (exit code 3, as it is handed over) the first ``times`` times;
    ``marks`` is a folder that counts them."""

    marks: str = ""
    times: int = 1

    def __setstate__(self, state):  # runs in the worker, unpickling the task
        marks = Path(state["marks"])
        n = len(list(marks.iterdir()))
        if n < state["times"]:
            (marks / str(n)).touch()
            os._exit(3)
        for k, v in state.items():
            object.__setattr__(self, k, v)


@pytest.mark.parametrize("times, error", [(1, False), (2, True)])
def test_an_episode_is_an_error_only_if_it_kills_its_worker_twice(study_file, tmp_path, times, error):
    cfg = load_config(study_file, scenarios=["intersection"], planners=["go"], settings=["safe"], runs=3)
    tasks = main_tasks(cfg, {}, tmp_path)
    (tmp_path / "marks").mkdir()
    deadly = CrashingTask(**{f: getattr(tasks[0], f) for f in Task.__dataclass_fields__},
                          marks=str(tmp_path / "marks"), times=times)
    notes = []
    results = {rec["key"]: rec for rec, _ in execute([deadly, *tasks[1:]], workers=2, notify=notes.append)}
    assert len(results) == 3 and all(r["outcome"] != "error" for k, r in results.items() if k != deadly.key)
    rec = results[deadly.key]
    assert len(notes) == 1 and "exit code 3" in notes[0] and "running it again" in notes[0]
    if error:
        assert rec["outcome"] == "error"
        assert rec["error"] == ("2 workers failed running this episode: its worker process died (exit code 3); "
                                "its worker process died (exit code 3)")
    else:
        assert rec == run_task(tasks[0])[0]  # run again, as if nothing had happened


def test_the_lock_covers_the_outputs(study_file, tmp_path, capfd, monkeypatch):
    """From the first record to the last byte of the report, a second writer is refused."""
    from sumo_ipl.study import outputs

    out, seen = tmp_path / "out", []
    write = outputs.write_outputs

    def write_and_try_a_second_writer(records, folder):
        argv = ["eval", str(study_file), "--out", str(out), "--no-progress", "--workers", "1"]
        seen.append([main([*argv, "--overwrite"]), capfd.readouterr().err])
        paths = write(records, folder)
        seen.append([main([*argv, "--overwrite"]), capfd.readouterr().err])  # the report is written
        return paths

    monkeypatch.setattr(outputs, "write_outputs", write_and_try_a_second_writer)
    assert main(["eval", str(study_file), "--out", str(out), "--no-progress", "--workers", "1", "--runs", "1",
                 "--scenarios", "intersection", "--planners", "go"]) == 0
    assert [code for code, _ in seen] == [2, 2]
    assert all("another sumo-ipl eval is writing" in err for _, err in seen)
    assert (out / "report.md").is_file() and len(_keys(out)) == 2


def test_workers_that_hang_while_starting_are_replaced_at_no_cost(study_file, tmp_path, monkeypatch):
    """Issue 18: a worker stopped (SIGSTOP) before it is ready used to hang the study for ever, since only a
    worker holding an episode had a deadline. Now a start has one too: the hung workers are killed and
    replaced, and every episode comes back, none an error."""
    cfg = load_config(study_file, scenarios=["intersection"], planners=["go"], settings=["safe"], runs=4)
    tasks = main_tasks(cfg, {}, tmp_path)
    monkeypatch.setattr(execute_module, "WORKER_START_TIMEOUT_S", 2.0)  # (the episodes' limit, 5 s, bounds it)
    stopped: set[int] = set()
    done = threading.Event()

    def stop_the_first_two():
        while not done.is_set() and len(stopped) < 2:
            for w in live_workers(os.getpid()):
                if w.pid not in stopped and len(stopped) < 2:
                    os.kill(w.pid, signal.SIGSTOP)
                    stopped.add(w.pid)
            time.sleep(0.01)

    th = threading.Thread(target=stop_the_first_two, daemon=True)
    th.start()
    notes, results = [], []
    study = threading.Thread(target=lambda: results.extend(execute(tasks, workers=2, timeout_s=5.0,
                                                                   notify=notes.append)), daemon=True)
    study.start()
    study.join(45)  # (before: for ever)
    done.set()
    th.join()
    for pid in stopped:  # (let them go, should a regression leave them stopped)
        with contextlib.suppress(ProcessLookupError):
            os.kill(pid, signal.SIGCONT)
    assert not study.is_alive(), "the study hangs on workers stopped while starting"
    assert len(stopped) == 2
    assert sorted(r["key"] for r, _ in results) == sorted(t.key for t in tasks)
    assert all(r["outcome"] != "error" for r, _ in results)
    assert any("was not ready" in n for n in notes), notes  # the start's deadline did it (not an episode's)
