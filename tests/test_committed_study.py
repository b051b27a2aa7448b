"""The committed study (eval/paper/) is what the code does: a sample of its records, run again by
eval/replay_study.py as the study ran them, comes out identical to the bit. A change of behaviour has to
run the study again (and the README's results follow it)."""

import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.sumo

ROOT = Path(__file__).resolve().parent.parent
PLANNERS = ("oracle-myopic", "ipl-g", "oracle-rule")


def test_a_sample_of_the_committed_study_runs_again_to_the_bit():
    done = subprocess.run([sys.executable, "eval/replay_study.py", "--runs", "1", "--planners", *PLANNERS],
                          cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    lines = done.stdout.strip().splitlines()
    figures = dict(item.split("=") for item in lines[-1].split())
    # every scenario, setting and human of the study, one run of each planner
    assert int(figures["runs"]) == 6 * 2 * 2 * len(PLANNERS), lines
    assert figures["same"] == figures["runs"], "\n".join(lines)


def test_the_replay_refuses_records_that_are_not_a_study_s(tmp_path):
    bad = tmp_path / "episodes.jsonl"
    bad.write_text('{"key": "main/x"}\n')
    done = subprocess.run([sys.executable, "eval/replay_study.py", "--records", str(bad)], cwd=ROOT,
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 2
    assert done.stderr.startswith("error: ") and "line 1 is not an episode record" in done.stderr
    assert "Traceback" not in done.stderr and done.stderr.count("\n") == 1

def test_a_run_that_never_reached_its_goal_is_the_same_as_its_record():
    """T(goal) of a collision or a timeout is NaN, and NaN != NaN: the replay's comparison must still call it the
    same (it did not, and a study whose first run of a cell collided could not be replayed to the bit)."""
    sys.path.insert(0, str(ROOT / "eval"))
    from replay_study import same
    rec = {"outcome": "collision", "t_goal_s": float("nan"), "min_tmtc_s": 0.0, "other_intentions": ["aggressive"]}
    assert same(rec, dict(rec))
    assert not same(rec, dict(rec, outcome="timeout"))
    assert not same(rec, dict(rec, t_goal_s=5.0))
