"""The human-driver interface: at each decision, an acceleration for the human car (or SUMO drives it)."""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import ClassVar

import numpy as np

from ..world.scenario import Scenario
from ..world.state import Observation


class HumanDriver(ABC):
    """Drives the human car. ``external = False`` means SUMO's own driver model moves it."""

    name: ClassVar[str]
    external: ClassVar[bool] = True

    def vtype(self, scenario: Scenario, intention: str) -> str:
        """The vType the human car is inserted with."""
        return scenario.human_vtype

    def reset(self, scenario: Scenario, intention: str, rng: np.random.Generator) -> None:
        """Start an episode with a fixed intention and the driver's own random stream."""
        self.scenario, self.intention, self.rng = scenario, intention, rng

    def params(self) -> dict:
        """What shaped how this driver drove its last episode beyond its name (JSON values; a trace's
        ``human_params``): ``make_human`` of its base name and these remakes it. {} if the name says all."""
        return {}

    @abstractmethod
    def act(self, obs: Observation) -> float:
        """Acceleration [m/s^2] held until the next decision (ignored when ``external`` is False)."""
