"""Every command of the README runs as written, and the README stays a front door (under 200 lines).

The ``bash`` blocks are read from README.md and run line by line with bash in a fresh folder that holds
the repository's inputs (networks, routes, models, eval, data) as links, so nothing is written into the
checkout. Two lines are not run here, with the reason: the setup line's venv creation and install
(CI runs exactly that on a fresh machine; the ``sumo-ipl run`` it ends with is run), and the test command
itself. ``sumo-ipl checks`` may answer 1 (a check failed: its result, documented in ``--help``). Each Python block is run as a script.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import ROOT

README = (ROOT / "README.md").read_text()
BIN = Path(sys.executable).parent
INPUTS = ("networks", "routes", "models", "eval", "data")


def _blocks(lang: str) -> list[str]:
    return re.findall(rf"```{lang}\n(.*?)```", README, flags=re.S)


def _commands(block: str) -> list[str]:
    """The block's commands: comment-only lines dropped (the tour's second-line comments)."""
    return [line for line in block.splitlines() if line.strip() and not line.lstrip().startswith("#")]


def _runnable(line: str) -> str | None:
    """The part of a README line this test runs (None: not run here, see the module docstring)."""
    if line.startswith("python3.11 -m venv"):
        assert line.endswith("&& .venv/bin/sumo-ipl run networks/intersection.net.xml"), line
        return "sumo-ipl run networks/intersection.net.xml"
    if line.strip() in (".venv/bin/python -m pytest -q", "source .venv/bin/activate"):
        return None
    if line.startswith("sumo-ipl checks"):  # exit 1 is its answer "a check failed", not a failure to run
        return f"{line.split('#')[0].strip()} || [ $? -eq 1 ]"
    return line


@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    work = tmp_path_factory.mktemp("readme")
    for name in INPUTS:
        if (ROOT / name).exists():
            (work / name).symlink_to(ROOT / name)
    (work / "docs").mkdir()
    return work


def test_the_readme_is_a_front_door():
    assert len(README.splitlines()) < 200
    assert "## Two commands" in README and "## Where to read more" in README
    for link in re.findall(r"\]\(((?:docs|eval)/[^)#]+)", README):
        assert (ROOT / link).exists(), f"README links to {link}, which does not exist"


def test_every_readme_command_runs_as_written(workdir):
    script = "\n".join(cmd for block in _blocks("bash") for line in _commands(block)
                       if (cmd := _runnable(line)) is not None)
    assert "sumo-ipl eval" in script and "sumo-ipl scenario" in script  # the blocks were found
    env = {**os.environ, "PATH": f"{BIN}{os.pathsep}{os.environ['PATH']}"}
    # set -e: the first command that fails stops the script, and names itself (set -x)
    res = subprocess.run(["bash", "-exc", script], cwd=workdir, env=env, capture_output=True, text=True,
                         timeout=1500)
    assert res.returncode == 0, res.stderr[-3000:]
    assert "outcome" in res.stdout and (workdir / "merge.png").exists() and (workdir / "study" / "report.md").exists()


@pytest.mark.parametrize("index", range(len(_blocks("python"))))
def test_the_readme_python_examples_run_as_written(workdir, index):
    """Each prints an outcome first (the attach example needs the grid the bash block above it makes)."""
    if not (workdir / "grid.rou.xml").exists():  # (run alone: make what the README's bash lines make)
        test_every_readme_command_runs_as_written(workdir)
    block = _blocks("python")[index]
    res = subprocess.run([sys.executable, "-c", block], cwd=workdir, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-3000:]
    assert res.stdout.split()[0] in ("goal", "collision", "timeout", "human_left"), res.stdout
