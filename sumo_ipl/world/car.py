"""One car as a route file defines it and SUMO builds it: :class:`CarSpec`, the one car type of the world
(read by :meth:`sumo_ipl.world.sumo.Sumo.vehicles`, held by :class:`sumo_ipl.world.scenario.Scenario`)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class CarSpec:
    """One car of a route file as SUMO built it: its (drawn) vType, route, lane and footprint."""

    id: str
    vtype: str  # the concrete vType (a member drawn from a vTypeDistribution)
    vclass: str
    edges: tuple[str, ...]
    depart_lane: int  # the lane index SUMO inserted it on
    length_m: float
    width_m: float
    max_speed_mps: float
    #: What SUMO lets the car do [m/s^2, > 0]: the vType's accel, decel and emergencyDecel. The ego's
    #: actions use them (:meth:`sumo_ipl.world.state.RobotAction.accel_mps2`), so the planner's model moves it
    #: as SUMO does.
    accel_mps2: float
    decel_mps2: float
    emergency_decel_mps2: float
