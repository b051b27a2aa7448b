"""Unreadable inputs and unwritable outputs, seen by a user without the permissions (root reads and
writes everything, so the commands run as ``nobody``): one line each, exit status 2, no traceback."""

from __future__ import annotations

import json
import os
import pwd
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

from conftest import NETWORKS, ROOT

pytestmark = pytest.mark.skipif(not hasattr(os, "geteuid") or os.geteuid() != 0 or not shutil.which("setpriv"),
                                reason="needs root and setpriv (util-linux), to run the commands as the user nobody")

SCRIPT = """
import contextlib, io, json, sys
from sumo_ipl.cli import main
for argv in json.loads(sys.argv[1]):
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = main(argv)
    print(json.dumps([code, err.getvalue()]))
"""


@pytest.fixture
def shared():
    """A folder everyone may enter and read, but only root may write."""
    path = Path(tempfile.mkdtemp(prefix="sumo-ipl-perm-"))
    path.chmod(0o755)
    (path / "home").mkdir(mode=0o777)  # matplotlib's config folder, apart from what the test watches
    (path / "home").chmod(0o777)
    yield path
    shutil.rmtree(path)


def test_permission_problems_are_one_line_exit_2(shared):
    nobody = pwd.getpwnam("nobody")
    study = shared / "s.toml"
    study.write_text(f'networks = "{NETWORKS}"\nscenarios = ["intersection"]\nplanners = ["go"]\nruns = 1\n')
    secret = shared / "secret"
    secret.mkdir(mode=0o700)
    shutil.copy(study, secret / "s.toml")
    locked = shared / "locked.toml"
    shutil.copy(study, locked)
    locked.chmod(0o000)
    scenario = shared / "x.scenario.toml"
    shutil.copy(ROOT / "routes" / "intersection.scenario.toml", scenario)
    scenario.chmod(0o000)
    net = str(NETWORKS / "intersection.net.xml")
    cases = [
        (["eval", str(locked), "--out", "/tmp/never"], "cannot be read (Permission denied)"),
        (["eval", str(secret / "s.toml"), "--out", "/tmp/never"], "cannot be reached (permission denied"),
        (["eval", str(study), "--out", str(shared / "out")], "is not writable"),
        (["run", net, "--scenario", str(scenario)], "cannot be read (Permission denied)"),
        (["run", net, "--trace", str(shared / "t.csv")], "is not writable"),
        (["plot", str(secret / "t.csv"), "-o", "/tmp/never.png"], "cannot be reached"),
    ]
    def files():
        return sorted(p for p in shared.rglob("*") if "home" not in p.parts)

    before = files()

    as_nobody = ["setpriv", f"--reuid={nobody.pw_uid}", f"--regid={nobody.pw_gid}", "--clear-groups"]
    res = subprocess.run([*as_nobody, sys.executable, "-c", SCRIPT, json.dumps([argv for argv, _ in cases])],
                         cwd="/tmp", capture_output=True, text=True, timeout=120,
                         env={**os.environ, "HOME": str(shared / "home"), "MPLCONFIGDIR": str(shared / "home")})
    assert res.returncode == 0, res.stderr
    for (argv, message), line in zip(cases, res.stdout.splitlines(), strict=True):
        code, err = json.loads(line)
        assert code == 2 and message in err and err.count("\n") == 1 and "Traceback" not in err, (argv, err)
    assert files() == before
    assert not Path("/tmp/never").exists() and not Path("/tmp/never.png").exists()
