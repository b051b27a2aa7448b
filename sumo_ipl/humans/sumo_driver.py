"""The SUMO-driven human: SUMO's car-following, junction and lane-change models with an
aggressive or a conservative vType (routes/*.rou.xml). Kept as a held-out driver."""

from __future__ import annotations

import math

from ..world.scenario import Scenario
from ..world.state import Observation
from .base import HumanDriver


class SumoHuman(HumanDriver):
    """SUMO moves the car; its intention is the vType it was inserted with."""

    name = "sumo"
    external = False

    def vtype(self, scenario: Scenario, intention: str) -> str:
        return scenario.human_sumo_vtypes[intention]

    def act(self, obs: Observation) -> float:
        return math.nan
