"""Planners for the ego car, behind one interface (:class:`Planner`)."""

from .base import Decision, Planner, PLANNERS, make_planner, register_planner
from . import simple  # noqa: F401  (registers go, yield, heuristic-k)

__all__ = ["Decision", "Planner", "PLANNERS", "make_planner", "register_planner"]
