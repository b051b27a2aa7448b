"""Hand-made human-model tables with a known answer, for tests and demos (not learned from data).

The synthetic conservative human brakes when the robot pushed (accelerated over the last decision) or
when the robot is near the colliding point; otherwise it keeps its speed. The aggressive one keeps its
speed whatever the robot does, and so do both once a car is past the point. Their difference shows only after the robot accelerates, which is what
makes exploring informative. The synthetic expert (safe table) accelerates or switches only when the
robot is slow or far from the point.
"""

from __future__ import annotations

import numpy as np

from .bins import Bins
from .tables import ROLES, PolicyTable, SafeTable, class_probs
from ..world.state import INTENTIONS, LANE_SWITCH_ACTIONS, SPEED_ACTIONS, RobotAction

BRAKE_MPS2 = -1.5
SPREAD_MPS2 = 0.25


def synthetic_policy(bins: Bins = Bins(), brake_mps2: float = BRAKE_MPS2, spread_mps2: float = SPREAD_MPS2
                     ) -> PolicyTable:
    """Policy table of the synthetic aggressive and conservative humans (module docstring)."""
    g = np.indices(bins.cell_shape).reshape(len(bins.cell_shape), -1)
    d_r_bin = g[1]
    pushed = g[-2] == bins.n_accel - 1 if bins.history_len else np.zeros(g.shape[1], dtype=bool)
    near = d_r_bin == 0
    mean = np.zeros((len(INTENTIONS), bins.n_cells))
    mean[INTENTIONS.index("conservative")] = np.where(pushed | near, brake_mps2, 0.0)
    std = np.full_like(mean, spread_mps2)
    past_mean, past_std = np.zeros(bins.n_speed), np.full(bins.n_speed, spread_mps2)  # past the point: keep
    return PolicyTable(bins, INTENTIONS, mean, std, class_probs(mean, std, bins), past_mean, past_std,
                       class_probs(past_mean, past_std, bins), {"synthetic": True},
                       class_accel_mps2=synthetic_class_accel(bins, brake_mps2))


def synthetic_class_accel(bins: Bins = Bins(), brake_mps2: float = BRAKE_MPS2) -> np.ndarray:
    """What each class means for the synthetic humans, in either role and at every speed: they brake at
    ``brake_mps2``; "accelerate" (which they never choose) is taken as +1 m/s^2."""
    return np.tile([brake_mps2, 0.0, 1.0], (len(ROLES), bins.n_distance, bins.n_speed, 1))


def synthetic_safe(bins: Bins = Bins(), lane_switch: bool = False, n_demo: float = 50.0) -> SafeTable:
    """Safe table of the synthetic expert: exploring actions only when slow or far (module docstring)."""
    actions = LANE_SWITCH_ACTIONS if lane_switch else SPEED_ACTIONS
    g = np.indices(bins.state_shape).reshape(4, -1)
    d_r_far, v_r_high = g[1] == bins.n_distance - 1, g[3] == bins.n_speed - 1
    explore_ok = d_r_far | ~v_r_high
    counts = np.full((bins.n_states, len(actions)), n_demo)
    for a in (RobotAction.ACCELERATE, RobotAction.SWITCH_LEFT, RobotAction.SWITCH_RIGHT):
        if a in actions:
            counts[:, actions.index(a)] = np.where(explore_ok, n_demo, 0.0)
    return SafeTable(bins, tuple(a.value for a in actions), counts, meta={"synthetic": True})
