"""The co-simulation trace: one row per SUMO step, its columns, and saving it without half-written files.

Row ``i`` holds the state after step ``i`` (row 0 is the inserted initial state) and the actions
applied from that state to the next row; the last row, where the episode ended, has no action.

| column | unit | meaning |
|---|---|---|
| ``step`` | - | SUMO step of the episode (0 = initial state) |
| ``time_s`` | s | episode time |
| ``decision`` | - | index of the decision in force |
| ``{ego,human}_x_m``, ``_y_m`` | m | front-bumper centre (SUMO position) |
| ``{ego,human}_angle_deg`` | deg | SUMO heading (0 = north, clockwise) |
| ``{ego,human}_speed_mps`` | m/s | speed |
| ``{ego,human}_accel_mps2`` | m/s^2 | acceleration SUMO reports for the last step |
| ``{ego,human}_lane`` | - | SUMO lane id |
| ``{ego,human}_lane_pos_m`` | m | front bumper's position along that lane (SUMO ``pos``) |
| ``{ego,human}_length_m``, ``_width_m`` | m | footprint |
| ``d_H_m``, ``d_R_m`` | m | distance of each front bumper to the colliding point along its path (< 0: past it) |
| ``ego_lateral_m`` | m | lane-switch: the ego's offset from its lane's centre towards the human's lane (0 elsewhere) |
| ``action_R`` | - | the ego's action in force (``accelerate`` ...; empty on the last row) |
| ``a_R_mps2``, ``a_H_mps2`` | m/s^2 | acceleration commanded for the next step (``a_H`` NaN when SUMO drives the human) |
| ``intention`` | - | the human's true intention |
| ``collision`` | bool | SUMO detected a contact in the step that led to this row |
| ``at_goal`` | bool | the ego has reached its goal |
| ``tmtc_s`` | s | time-measured-to-collision of the ego and the human along their paths (inf: they never touch at constant speed) |
| ``ssm_ttc_s`` | s | SUMO's SSM TTC against the human (only with ``run --ssm``) |
| ``nearest_id``, ``nearest_tmtc_s`` | -, s | the other car within reach of the ego with the smallest TMTC to it, and that TMTC ("", inf: none) |
| ``collision_with`` | - | on the collision row, the car the ego touched; "" elsewhere |
| ``collisions_other`` | - | contacts without the ego SUMO detected in the step that led to this row, ``collider>victim`` separated by ``;`` ("" when none) |
| ``human_left`` | bool | the human has left the network (only after passing its conflict): from then on its row keeps where it left, at rest, and its TMTC is inf |
| ``plan_time_s`` | s | wall time of the planner's call (decision rows; NaN elsewhere) |
| other columns | - | what the planner reported (belief, bonus, p_G, ...) on decision rows |

Further humans (``Scenario.others``) have the human's car columns under their role (``human2_x_m``,
...) and the per-human ones with the role as a suffix (``d_H_m_human2``, ``d_R_m_human2`` -- the ego's
distance to that human's point --, ``intention_human2``, ``a_H_mps2_human2``, ``tmtc_s_human2``, ``human2_left``,
``belief_conservative_human2``, ...; :func:`sumo_ipl.world.state.human_column`).

``plan_time_s`` is wall-clock time and differs from run to run; :func:`save` leaves it out unless
asked (``timing=True``), so that the same seed gives a byte-identical file.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from ..errors import InputError
from ..files import atomic_write, check_input, check_output

FORMATS = (".parquet", ".csv")
TIMING_COLUMNS = ("plan_time_s",)
#: Text columns whose empty value ("") CSV cannot tell from a missing one: restored on reading.
EMPTY_TEXT_COLUMNS = ("nearest_id", "collision_with", "collisions_other")


def check_path(path: str | Path) -> Path:
    """Validate a trace path before any work is done: a known extension and an existing folder."""
    return check_output(path, FORMATS, "trace file")


def save(trace: pd.DataFrame, path: str | Path, timing: bool = False) -> Path:
    """Write ``trace`` as Parquet or CSV (by extension), atomically: a failed write leaves nothing."""
    path = check_path(path)
    if not timing:
        trace = trace.drop(columns=[c for c in TIMING_COLUMNS if c in trace.columns])
    if path.suffix.lower() == ".parquet":
        return atomic_write(path, lambda tmp: trace.to_parquet(tmp, index=False))
    return atomic_write(path, lambda tmp: trace.to_csv(tmp, index=False))


def load(path: str | Path) -> pd.DataFrame:
    """Read a trace written by :func:`save`; a file cut short (e.g. a truncated CSV) is refused."""
    path = check_input(path, "trace file")
    try:
        df = pd.read_parquet(path) if path.suffix.lower() == ".parquet" else pd.read_csv(path)
    except Exception as exc:
        raise InputError(f"trace file {str(path)!r} could not be read ({type(exc).__name__}); "
                         "give a .parquet or .csv written by sumo-ipl") from None
    _check_whole(df, path)
    for c in EMPTY_TEXT_COLUMNS:
        if c in df.columns:
            df[c] = df[c].astype("str").fillna("")  # (all empty: CSV read them as a float column)
    return df


def _check_whole(df: pd.DataFrame, path: Path) -> None:
    """Every step from 0, an action on every row but the last, no TMTC missing: else the file is partial."""
    where = f"trace file {str(path)!r}"
    missing = [c for c in ("step", "action_R") if c not in df]
    if missing or len(df) == 0:
        raise InputError(f"{where}: the trace lacks column(s) {', '.join(missing) or '(none) but has no rows'}; "
                         "give a trace written by sumo-ipl")
    steps = pd.to_numeric(df["step"], errors="coerce")
    actions = df["action_R"].fillna("").astype(str)
    tmtc = pd.to_numeric(df["tmtc_s"], errors="coerce") if "tmtc_s" in df else pd.Series([0.0])
    if (not (steps.to_numpy() == np.arange(len(df))).all() or (actions.iloc[:-1] == "").any() or actions.iloc[-1] != ""
            or tmtc.isna().any()):
        raise InputError(f"{where} is incomplete (cut short, or rows missing or damaged); write it again with "
                         "`sumo-ipl run --trace`")
