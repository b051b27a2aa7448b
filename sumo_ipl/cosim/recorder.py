"""Recording the co-simulation trace column by column: a few list appends per step, one DataFrame at the end.

The columns and their meaning are :mod:`sumo_ipl.cosim.trace_file`'s. Cars are kept as the
:class:`~sumo_ipl.world.sumo.CarState` tuples SUMO's subscriptions gave (one append per car and step), the rest of a
row as a few tuples, and all turned into columns once; what is the same on every row (footprints, the
intention) is not stored per step; the planner's numbers, which exist on decision rows only, are kept sparse
and filled with NaN elsewhere, as a table built row by row would hold them.
"""

from __future__ import annotations

import math
from typing import Mapping, Sequence

import numpy as np

from ..world.scenario import CarSpec
from ..world.sumo import CarState
from ..world.state import human_column, human_role

#: The CarState fields recorded per car, as trace columns ``<prefix>_<name>`` (in trace order).
_CAR_FIELDS = (("x_m", 0), ("y_m", 1), ("angle_deg", 2), ("speed_mps", 3), ("accel_mps2", 4), ("lane", 5),
               ("lane_pos_m", 7))


class TraceRecorder:
    """The trace of one episode: call :meth:`state` once per step, then :meth:`decided` on decision rows,
    then :meth:`act` (or :meth:`no_action` on the last row); :meth:`columns` gives the table's columns.

    ``cars`` are the ego and the humans in order (``ego``, ``human``, ``human2``, ...), ``intentions`` one
    per human; the per-human quantities (d_H, d_R to that human's point, a_H) come as one value per human,
    the first human's under the plain column names and the others' under :func:`~sumo_ipl.world.state.human_column`.
    """

    def __init__(self, dt_s: float, cars: Mapping[str, CarSpec], intentions: Sequence[str]):
        self.dt_s, self.cars, self.intentions = dt_s, dict(cars), tuple(intentions)
        self.n_humans = len(self.intentions)
        self._states: dict[str, list[CarState]] = {p: [] for p in self.cars}
        self._car_lists = list(self._states.values())  # ego first, then the humans, as ``cars``
        # one tuple per row: (decision, ego_lateral_m, collision, at_goal), the (d_H, d_R) of every human,
        # and (action_R, a_R_mps2, the a_H of every human or None, whether each was held back or None, the gap
        # to the car ahead of each or None)
        self._flags: list[tuple[int, float, bool, bool]] = []
        self._distances: list[Sequence[tuple[float, float]]] = []
        self._actions: list[tuple[str, float, Sequence[float] | None, Sequence[bool] | None,
                                  Sequence[float] | None]] = []
        self._sparse: dict[str, dict[int, float]] = {}  # name -> {row: value}, in order of first appearance
        self._sparse_first_row: list[str] = []  # sparse columns on row 0: they come before the actions
        self.rows = 0

    def state(self, decision: int, ego: CarState, humans: Sequence[CarState],
              distances: Sequence[tuple[float, float]], lateral_m: float, collision: bool, at_goal: bool) -> None:
        """Start a row: the state after this step (``humans`` and their ``(d_H, d_R)``: one per human)."""
        self._car_lists[0].append(ego)
        for states, s in zip(self._car_lists[1:], humans):
            states.append(s)
        self._distances.append(distances)
        self._flags.append((decision, lateral_m, collision, at_goal))
        self.rows += 1

    def decided(self, values: Mapping[str, float]) -> None:
        """The planner's numbers on this (decision) row."""
        row = self.rows - 1
        for name, v in values.items():
            col = self._sparse.get(name)
            if col is None:
                col = self._sparse[name] = {}
                if row == 0:
                    self._sparse_first_row.append(name)
            col[row] = v

    def act(self, action: str, a_r_mps2: float, a_h_mps2: Sequence[float] | None = None,
            held: Sequence[bool] | None = None, leader_gap_m: Sequence[float] | None = None) -> None:
        """End the row with the actions applied from its state (``a_h_mps2``: one per human; None: NaN;
        ``held``: whether the car ahead held that human back on this step; None: no one was;
        ``leader_gap_m``: the bumper gap to the car ahead of each human it follows, inf for none; None: inf)."""
        self._actions.append((action, a_r_mps2, a_h_mps2, held, leader_gap_m))

    def no_action(self) -> None:
        """End the last row of an episode: no action follows it (replaces one already recorded)."""
        if not self.rows:
            return
        if len(self._actions) == self.rows:
            self._actions.pop()
        self.act("", math.nan)

    def columns(self) -> dict[str, list | np.ndarray]:
        """The trace so far as columns, name -> values (in :mod:`sumo_ipl.cosim.trace_file`'s order), from which the
        co-simulation computes its further columns and then builds one DataFrame. Numbers come as arrays
        of their column's type (cheaper for pandas than lists)."""
        n = self.rows
        decision, lateral, collision, at_goal = _transposed(self._flags, 4)
        data: dict[str, list | np.ndarray] = {
            "step": np.arange(n, dtype=np.int64), "time_s": np.array([round(i * self.dt_s, 9) for i in range(n)]),
            "decision": np.array(decision, dtype=np.int64)}
        for prefix, spec in self.cars.items():
            fields = _transposed(self._states[prefix], len(CarState._fields))
            for name, i in _CAR_FIELDS:
                data[f"{prefix}_{name}"] = list(fields[i]) if name == "lane" else np.array(fields[i], dtype=float)
            data[f"{prefix}_length_m"] = np.full(n, spec.length_m)
            data[f"{prefix}_width_m"] = np.full(n, spec.width_m)
        per_human = [np.array([d[i] for d in self._distances], dtype=float).reshape(n, 2)
                     for i in range(self.n_humans)]  # (d_H, d_R) per row
        data["d_H_m"], data["d_R_m"] = per_human[0].T
        data["ego_lateral_m"] = np.array(lateral, dtype=float)
        for i in range(1, self.n_humans):
            data[human_column("d_H_m", i)], data[human_column("d_R_m", i)] = per_human[i].T
        for i, intention in enumerate(self.intentions):
            data[human_column("intention", i)] = [intention] * n
        data["collision"], data["at_goal"] = np.array(collision, dtype=bool), np.array(at_goal, dtype=bool)
        late = [k for k in self._sparse if k not in self._sparse_first_row]
        for name in self._sparse_first_row:
            data[name] = self._filled(name)
        actions, a_r, a_h, held, gaps = _transposed(self._actions, 5)
        data["action_R"], data["a_R_mps2"] = list(actions), np.array(a_r, dtype=float)
        for i in range(self.n_humans):
            data[human_column("a_H_mps2", i)] = np.array([math.nan if a is None else a[i] for a in a_h], dtype=float)
        for i in range(self.n_humans):
            data[f"{human_role(i)}_held"] = np.array([h is not None and h[i] for h in held], dtype=bool)
        for i in range(self.n_humans):
            data[f"{human_role(i)}_leader_gap_m"] = np.array([math.inf if g is None else g[i] for g in gaps],
                                                             dtype=float)
        for name in late:
            data[name] = self._filled(name)
        return data

    def _filled(self, name: str) -> list:
        col = [math.nan] * self.rows
        for row, v in self._sparse[name].items():
            col[row] = v
        return col


def _transposed(rows: Sequence[Sequence], width: int) -> list[tuple]:
    """Columns of a list of equal-length rows (``width`` empty columns when there are none)."""
    return list(zip(*rows)) if rows else [()] * width
