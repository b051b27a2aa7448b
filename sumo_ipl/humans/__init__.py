"""Human drivers: what drives the human car in the co-simulation (not the planner's model of it), by name
from one table (:mod:`.registry`)."""

from .base import HumanDriver
from .sumo_driver import SumoHuman
from .simple import ConstantSpeedHuman
from .learned import GPHuman, TableHuman
from .participants import ParticipantHuman
from .registry import HUMANS, make_human, register_human

__all__ = ["HumanDriver", "SumoHuman", "ConstantSpeedHuman", "TableHuman", "GPHuman", "ParticipantHuman",
           "make_human", "register_human", "HUMANS"]
