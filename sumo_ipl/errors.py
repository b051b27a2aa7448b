"""The package's own exceptions: library code raises these, only the CLI turns them into exit codes."""

from __future__ import annotations


class SumoIplError(Exception):
    """Base class of every error sumo-ipl raises on purpose; its message names the problem and the fix."""


class InputError(SumoIplError):
    """A file, id or option given by the user is missing, malformed or out of range."""


class OutputError(SumoIplError):
    """A file could not be written: its disk is full, or its folder was made read-only meanwhile."""


class SimulationError(SumoIplError):
    """SUMO refused or failed an operation (start, insertion, stepping)."""


class VehicleLeft(SimulationError):
    """A car is no longer in the simulation (it drove off the end of its route)."""


class ModelError(SumoIplError):
    """A model file is missing, corrupt, or does not match what the code expects."""


class RegistryError(SumoIplError):
    """A registry (:mod:`sumo_ipl.registry`) refused an entry: its name is taken, or it claims a trait
    its kind does not declare."""


class TraceError(InputError, ValueError):
    """A trace lacks columns or holds values the metrics cannot use (also a ValueError)."""
