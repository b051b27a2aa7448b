"""Planners for the ego car, behind one interface (:class:`Planner`)."""

from .base import Decision, Planner, PLANNERS, make_planner, register_planner
from . import simple  # noqa: F401  (registers go, yield, heuristic-k)
from . import ipl  # noqa: F401  (registers ipl-g, ipl, myopic)

__all__ = ["Decision", "Planner", "PLANNERS", "make_planner", "register_planner"]
