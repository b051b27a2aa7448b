"""Planners for the ego car, behind one interface (:class:`Planner`), by name from one table (:mod:`.registry`)."""

from .base import Decision, Planner
from .registry import PLANNERS, make_planner, register_planner

__all__ = ["Decision", "Planner", "PLANNERS", "make_planner", "register_planner"]
