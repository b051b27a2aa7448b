"""Human drivers: what drives the human car in the co-simulation (not the planner's model of it)."""

from .base import HumanDriver, make_human, HUMANS
from .sumo_driver import SumoHuman

__all__ = ["HumanDriver", "SumoHuman", "make_human", "HUMANS"]
