"""The human-driver interface: at each decision, an acceleration for the human car (or SUMO drives it)."""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Callable, ClassVar

import numpy as np

from ..errors import InputError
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

    @abstractmethod
    def act(self, obs: Observation) -> float:
        """Acceleration [m/s^2] held until the next decision (ignored when ``external`` is False)."""


HUMANS: dict[str, Callable[[], HumanDriver]] = {}


def register_human(name: str, factory: Callable[[], HumanDriver]) -> None:
    """Make a human driver available by name (``--human NAME``)."""
    HUMANS[name] = factory


def make_human(name: str) -> HumanDriver:
    """A new human driver by name."""
    try:
        return HUMANS[name]()
    except KeyError:
        raise InputError(f"unknown human driver {name!r}; choose one of {', '.join(sorted(HUMANS))}") from None
