"""Human drivers: what drives the human car in the co-simulation (not the planner's model of it)."""

from .base import HumanDriver, make_human, HUMANS
from .sumo_driver import SumoHuman
from .simple import ConstantSpeedHuman
from .learned import GPHuman, TableHuman
from .participants import ParticipantHuman

__all__ = ["HumanDriver", "SumoHuman", "ConstantSpeedHuman", "TableHuman", "GPHuman", "ParticipantHuman", "make_human", "HUMANS"]
