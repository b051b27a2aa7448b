"""Shared fixtures: the repository's folders and small planners for constructed encounters."""

from __future__ import annotations

from pathlib import Path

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
