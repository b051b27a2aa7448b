"""Shared fixtures: the repository's folders and small planners for constructed encounters; the markers.

Every test is marked either ``sumo`` (it drives SUMO: libsumo in this process, or sumo, netconvert,
netgenerate or sumo-ipl in a subprocess) or ``fast`` (it does not): ``pytest -m fast`` runs the quick
half in seconds, ``pytest -m sumo`` the rest; the README's ``pytest -q`` runs both. A test module is
``sumo`` by its ``pytestmark``; a ``fast`` test that starts SUMO anyway fails, naming the marker it needs.
"""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import libsumo
import pytest

from sumo_ipl.world import scenario
from sumo_ipl.planners.base import Decision, Planner
from sumo_ipl.world.state import RobotAction

ROOT = Path(__file__).resolve().parent.parent
NETWORKS = ROOT / "networks"
SCENARIOS = ("intersection", "lane_merge", "lane_switch")


class KeepPlanner(Planner):
    """Holds its speed: with the constant-speed human, an encounter that is fixed by its initial state."""

    name = "keep"

    def plan(self, obs):
        return Decision(RobotAction.KEEP)


@pytest.fixture(scope="session")
def scenarios():
    """The three shipped scenarios, loaded once."""
    return {name: scenario.load(NETWORKS / f"{name}.net.xml") for name in SCENARIOS}


#: the programs whose start makes a test a SUMO-driving one
SUMO_PROGRAMS = {"sumo", "sumo-gui", "netconvert", "netgenerate", "sumo-ipl"}


def pytest_configure(config):
    config.addinivalue_line("markers", "sumo: drives SUMO (libsumo, or a SUMO program or sumo-ipl in a subprocess)")
    config.addinivalue_line("markers", "fast: drives no SUMO (every test not marked sumo)")


#: test modules whose tests all (or nearly all) drive SUMO; elsewhere a test is marked one by one
SUMO_MODULES = {
    "test_attach", "test_background", "test_cli", "test_cosim", "test_envs", "test_export", "test_fuzz",
    "test_hostile", "test_human_data", "test_human_model", "test_lane_switch", "test_names", "test_own_network",
    "test_participants", "test_permissions", "test_planning_sumo", "test_readme", "test_several_humans",
    "test_ssm", "test_stepper", "test_study", "test_study_faults", "test_sumo_formats", "test_trace_metadata",
    "test_vehicles", "test_viz", "test_warmup",
}


def pytest_collection_modifyitems(config, items):
    for item in items:
        if item.module.__name__ in SUMO_MODULES:
            item.add_marker(pytest.mark.sumo)
        elif item.get_closest_marker("sumo") is None:
            item.add_marker(pytest.mark.fast)


def _starts_sumo(argv) -> bool:
    args = [str(a) for a in (argv if isinstance(argv, (list, tuple)) else [argv])]
    return bool(args) and (os.path.basename(args[0]) in SUMO_PROGRAMS or "sumo_ipl" in args[:3]
                           or any(os.path.basename(a) in SUMO_PROGRAMS for a in args[:2]))


@pytest.fixture(autouse=True)
def _fast_tests_drive_no_sumo(request, monkeypatch):
    """A test marked fast that starts SUMO fails: the marker would lie."""
    if request.node.get_closest_marker("sumo") is not None or request.node.module.__name__ in SUMO_MODULES:
        yield
        return

    def refuse(*args, **kwargs):
        raise AssertionError(f"{request.node.nodeid} drives SUMO: mark it (or its module) pytest.mark.sumo")

    popen = subprocess.Popen

    class Guarded(popen):
        def __init__(self, args, *rest, **kwargs):
            if _starts_sumo(args):
                refuse()
            super().__init__(args, *rest, **kwargs)

    monkeypatch.setattr(libsumo, "start", refuse)
    monkeypatch.setattr(libsumo.simulation, "load", refuse)
    monkeypatch.setattr(subprocess, "Popen", Guarded)
    yield
