"""Every benchmark and study script in eval/ answers --help (usage, exit 0) without running its job."""

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
SCRIPTS = sorted((ROOT / "eval").glob("*.py"))


def test_there_are_scripts():
    assert len(SCRIPTS) >= 10


def _stamps() -> dict:
    return {p: p.stat().st_mtime_ns for p in (ROOT / "eval").rglob("*") if p.is_file()}


@pytest.mark.parametrize("script", SCRIPTS, ids=lambda p: p.name)
def test_help(script, tmp_path):
    before = _stamps()
    done = subprocess.run([sys.executable, str(script), "--help"], cwd=tmp_path, capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.startswith("usage:") and not done.stderr, (done.stdout[:200], done.stderr[-500:])
    assert not any(tmp_path.iterdir()) and _stamps() == before  # it wrote nothing: here or beside it
