"""Scripted human drivers for constructed encounters: they ignore the ego entirely."""

from __future__ import annotations

from ..world.state import Observation
from .base import HumanDriver


class ConstantSpeedHuman(HumanDriver):
    """Keeps its initial speed whatever happens (a distracted driver; also a reproducible test foe)."""

    name = "constant"

    def act(self, obs: Observation) -> float:
        return 0.0
