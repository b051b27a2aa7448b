"""The paper's discretisation (section 4.2) of state and actions into table cells, kept as data.

distance [m]: near [0, 5), middle [5, 20), far [20, inf); speed [m/s]: low [0, 1), middle [1, 5),
high [5, inf); acceleration [m/s^2]: decelerate (< -0.2), keep [-0.2, 0.2], accelerate (> 0.2).
A negative distance (the car is past the colliding point) falls in the first bin, "near".

A policy-table cell is the 8-tuple (d_H, d_R, v_H, v_R, a_R[t-2], a_H[t-2], a_R[t-1], a_H[t-1]) of bin
indices (k = 2: 3^8 = 6561 cells), a missing history entry (t < k) padded with 0 m/s^2 ("keep"), as
the paper pads the GP's input. A state cell is the first four (3^4 = 81 cells). Bins are stored with
every model file, so a model trained on other bins is refused or used with its own.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ModelError


@dataclass(frozen=True)
class Bins:
    """Bin edges: ``x < edges[0]`` is bin 0, ``edges[i-1] <= x < edges[i]`` bin i, the rest the last."""

    distance_m: tuple[float, ...] = (5.0, 20.0)
    speed_mps: tuple[float, ...] = (1.0, 5.0)
    accel_mps2: tuple[float, ...] = (-0.2, 0.2)  # "keep" is closed at both ends, see accel_bin
    history_len: int = 2

    def __post_init__(self):
        for name in ("distance_m", "speed_mps", "accel_mps2"):
            edges = np.asarray(getattr(self, name), dtype=float)
            if edges.ndim != 1 or len(edges) < 1 or not np.all(np.isfinite(edges)) or np.any(np.diff(edges) <= 0):
                raise ModelError(f"bin edges {name} = {getattr(self, name)} must be finite and increasing")
        if not 0 <= self.history_len <= 8:
            raise ModelError(f"history length {self.history_len} must be in 0..8")

    # -- single quantities ---------------------------------------------------------------
    def distance_bin(self, d_m):
        """Bin index of distances (negative = past the point -> "near")."""
        return np.searchsorted(self.distance_m, d_m, side="right")

    def speed_bin(self, v_mps):
        """Bin index of speeds."""
        return np.searchsorted(self.speed_mps, v_mps, side="right")

    def accel_bin(self, a_mps2):
        """Bin index of accelerations; the middle ("keep") bin includes both of its edges."""
        a = np.asarray(a_mps2, dtype=float)
        lo, hi = self.accel_mps2[0], self.accel_mps2[-1]
        if len(self.accel_mps2) == 2:
            return np.where(a < lo, 0, np.where(a > hi, 2, 1))
        return np.searchsorted(self.accel_mps2, a, side="right")

    # -- cells ---------------------------------------------------------------------------
    @property
    def n_distance(self) -> int:
        return len(self.distance_m) + 1

    @property
    def n_speed(self) -> int:
        return len(self.speed_mps) + 1

    @property
    def n_accel(self) -> int:
        return len(self.accel_mps2) + 1

    @property
    def state_shape(self) -> tuple[int, ...]:
        """Shape of the state grid (d_H, d_R, v_H, v_R)."""
        return (self.n_distance, self.n_distance, self.n_speed, self.n_speed)

    @property
    def cell_shape(self) -> tuple[int, ...]:
        """Shape of the policy-table grid: state, then (a_R, a_H) for each history step, oldest first."""
        return self.state_shape + (self.n_accel,) * (2 * self.history_len)

    @property
    def n_states(self) -> int:
        return int(np.prod(self.state_shape))

    @property
    def n_cells(self) -> int:
        return int(np.prod(self.cell_shape))

    def state_cell(self, d_h_m, d_r_m, v_h_mps, v_r_mps):
        """Flat state-cell index (vectorised)."""
        idx = (self.distance_bin(d_h_m), self.distance_bin(d_r_m), self.speed_bin(v_h_mps), self.speed_bin(v_r_mps))
        return np.ravel_multi_index(idx, self.state_shape)

    def padded_history(self, history) -> np.ndarray:
        """The last ``history_len`` (a_R, a_H) pairs, oldest first, zero-padded at the front: shape (2k,)."""
        h = np.zeros((self.history_len, 2))
        recent = list(history)[-self.history_len:] if self.history_len else []
        if recent:
            h[self.history_len - len(recent):] = np.asarray(recent, dtype=float)
        return h.reshape(-1)

    def cell(self, d_h_m, d_r_m, v_h_mps, v_r_mps, history_flat) -> np.ndarray:
        """Flat policy-table cell index; ``history_flat`` has shape (..., 2k) as from padded_history."""
        hist = np.asarray(history_flat, dtype=float)
        idx = [self.distance_bin(d_h_m), self.distance_bin(d_r_m), self.speed_bin(v_h_mps), self.speed_bin(v_r_mps)]
        idx += [self.accel_bin(hist[..., j]) for j in range(2 * self.history_len)]
        return np.ravel_multi_index(tuple(np.broadcast_arrays(*idx)), self.cell_shape)

    def to_dict(self) -> dict:
        return {"distance_m": list(self.distance_m), "speed_mps": list(self.speed_mps),
                "accel_mps2": list(self.accel_mps2), "history_len": self.history_len}

    @classmethod
    def from_dict(cls, d: dict) -> "Bins":
        try:
            return cls(tuple(map(float, d["distance_m"])), tuple(map(float, d["speed_mps"])),
                       tuple(map(float, d["accel_mps2"])), int(d["history_len"]))
        except (KeyError, TypeError, ValueError) as exc:
            raise ModelError(f"bins in the model's metadata are malformed ({exc}); retrain the model") from None
