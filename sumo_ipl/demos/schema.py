"""The public schema of demonstration files (D_H and D_G of section 4.1): columns, validation, I/O.

One row per decision of one interaction (one human in one episode). The same rows hold both data sets of the paper:
D_H_i = theta_i + {(x_t, a_R_t, a_H_t)} (the human's data) and D_G_i = {(x_t, a_R_t)} (the
expert's data, with the robot's discrete action). Files are Parquet or CSV, chosen by extension;
anyone with real recorded data (a driving simulator, say) writes these columns and trains on them.

| column | type | unit | meaning |
|---|---|---|---|
| ``scenario`` | str | - | task name (``intersection``, ``lane_merge``, ``lane_switch``) |
| ``episode`` | int | - | run id, unique within a scenario: one interaction per human of the run (``human``, below) |
| ``participant`` | str | - | who drove the human car |
| ``intention`` | str | - | ``aggressive`` or ``conservative`` (theta_i) |
| ``decision`` | int | - | decision index t in the interaction: 0, 1, 2, ... consecutive |
| ``t_s`` | float | s | time of the decision since the start of the episode |
| ``d_H_m``, ``d_R_m`` | float | m | each car's distance to the potential colliding point (< 0: past it) |
| ``v_H_mps``, ``v_R_mps`` | float | m/s | each car's speed |
| ``a_R_mps2``, ``a_H_mps2`` | float | m/s^2 | each car's mean acceleration over the decision period that starts at t |
| ``action_R`` | str | - | the robot's discrete action at t (``accelerate``, ``keep``, ``decelerate``, ``switch_left``, ``switch_right``) |

In a stream every human's rows are its own interaction with the robot: ``episode`` numbers the run and
the optional ``human`` names the car in it (``human``, ``human2``, ...; default ``human``), so an
interaction is one (``scenario``, ``episode``, ``human``) and the 80/20 split of training (by episode,
per intention) keeps a run's humans of one intention together. The optional bool ``held`` (default
False) marks a decision period in which the car ahead of that human held it back (the co-simulation's
follow cap, trace column ``human_held``): its a_H is not the human's answer to the robot, so the row is
kept for the history of the rows after it but is not a target of the human's model. The optional float
``leader_gap_m`` (default inf) is the bumper gap [m] to the car ahead that the human followed at t (trace
column ``human_leader_gap_m``; inf: none within ``LEADER_LOOKAHEAD_M``): whether it led or followed, its
role, by which a class's acceleration is learned (:func:`follows`).

Other optional columns are kept but not used for training (e.g. ``setting``). Our synthetic participants
also write ``a_H_intended_mps2`` (what the person meant to do at t, before its execution noise) and
``a_H_noise_mps2`` (the std of that noise): the participant's own distribution of a_H, the floor of a
model's log-loss (:mod:`sumo_ipl.demos.prediction`); recorded data need not have them. The history h_t^k of a row is the
(a_R, a_H) of the k rows before it in its interaction, which is why decisions must be consecutive.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd

from ..errors import InputError
from ..intention.tables import ROLES, role_index
from ..world.state import INTENTIONS, SWITCH_CLAIM_MPS2, RobotAction, switch_claims

COLUMNS: dict[str, str] = {  # name -> kind ("str", "int", "float")
    "scenario": "str", "episode": "int", "participant": "str", "intention": "str", "decision": "int",
    "t_s": "float", "d_H_m": "float", "d_R_m": "float", "v_H_mps": "float", "v_R_mps": "float",
    "a_R_mps2": "float", "a_H_mps2": "float", "action_R": "str",
}
#: Optional columns that training reads, and their default when a file has none.
OPTIONAL: dict[str, tuple[str, object]] = {"human": ("str", "human"), "held": ("bool", False),
                                           "leader_gap_m": ("gap", math.inf)}
#: The columns that identify one interaction of one human with the robot.
INTERACTION = ["scenario", "episode", "human"]
STATE_COLUMNS = ("d_H_m", "d_R_m", "v_H_mps", "v_R_mps")  # the paper's x = (d_H, d_R, v_H, v_R)
FORMATS = (".parquet", ".csv")
#: Physically possible ranges; values outside almost always mean another unit (km/h, cm, g).
LIMITS = {
    "d_H_m": (-1000.0, 5000.0, "metres"), "d_R_m": (-1000.0, 5000.0, "metres"),
    "v_H_mps": (0.0, 70.0, "m/s (not km/h)"), "v_R_mps": (0.0, 70.0, "m/s (not km/h)"),
    "a_R_mps2": (-15.0, 15.0, "m/s^2 (not g)"), "a_H_mps2": (-15.0, 15.0, "m/s^2 (not g)"),
    "t_s": (0.0, 86400.0, "seconds"),
}
#: Parquet key of the provenance metadata (a JSON object: synthetic or not, how it was made).
META_KEY = b"sumo_ipl.demonstrations"


def validate(df: pd.DataFrame, where: str = "demonstrations") -> pd.DataFrame:
    """Check a demonstration table against the schema; return it typed and sorted, or raise InputError."""
    missing = [c for c in COLUMNS if c not in df.columns]
    if missing:
        raise InputError(f"{where} lacks column(s) {', '.join(missing)}; write every column of the schema "
                         "(docs/human_model.md, 'Demonstration files')")
    if len(df) == 0:
        raise InputError(f"{where} has no rows; record at least one episode")
    out = df.copy()
    for col, kind in COLUMNS.items():
        s = out[col]
        bad = s.isna()
        if kind != "str":
            num = pd.to_numeric(s, errors="coerce")
            bad |= num.isna() | ~np.isfinite(num.astype(float).fillna(0.0))
            if bad.any():
                i = int(np.flatnonzero(bad.to_numpy())[0])
                raise InputError(f"{where}: column {col} has {int(bad.sum())} empty, NaN, infinite or "
                                 f"non-numeric value(s) (first at row {i}: {s.iloc[i]!r}); fix or drop those rows")
            if kind == "int":
                if np.any(num != np.round(num)):
                    raise InputError(f"{where}: column {col} must hold whole numbers; fix it")
                num = num.astype(np.int64)
            out[col] = num
        else:
            if bad.any():
                i = int(np.flatnonzero(bad.to_numpy())[0])
                raise InputError(f"{where}: column {col} has {int(bad.sum())} empty value(s) (first at row {i}); "
                                 "fill or drop those rows")
            out[col] = s.astype(str)
    for col, (lo, hi, unit) in LIMITS.items():
        v = out[col].to_numpy(float)
        off = (v < lo) | (v > hi)
        if off.any():
            i = int(np.flatnonzero(off)[0])
            raise InputError(f"{where}: {col} = {v[i]:g} at row {i} is outside the possible range [{lo:g}, {hi:g}]; "
                             f"give it in {unit}")
    for col, allowed in (("intention", INTENTIONS), ("action_R", tuple(a.value for a in RobotAction))):
        unknown = sorted(set(out[col]) - set(allowed))
        if unknown:
            raise InputError(f"{where}: column {col} has unknown value(s) {unknown[:3]}; use one of {', '.join(allowed)}")
    for col, (kind, default) in OPTIONAL.items():
        if col not in out.columns:
            out[col] = default
        elif kind == "bool":
            values = out[col].map({True: True, False: False, "True": True, "False": False})  # (1 == True, 0 == False)
            if values.isna().any():
                i = int(np.flatnonzero(values.isna().to_numpy())[0])
                raise InputError(f"{where}: column {col} must be True or False (first other at row {i}: "
                                 f"{out[col].iloc[i]!r}); fix it")
            out[col] = values.astype(bool)
        elif kind == "gap":
            num = pd.to_numeric(out[col], errors="coerce").astype(float)
            bad = num.isna() | (num == -math.inf)
            if bad.any():
                i = int(np.flatnonzero(bad.to_numpy())[0])
                raise InputError(f"{where}: column {col} has {int(bad.sum())} empty, NaN or non-numeric value(s) "
                                 f"(first at row {i}: {out[col].iloc[i]!r}); write inf where no car was ahead")
            out[col] = num
        elif out[col].isna().any():
            raise InputError(f"{where}: column {col} has empty value(s); name every row's car (e.g. human)")
        else:
            out[col] = out[col].astype(str)
    out = out.sort_values([*INTERACTION, "decision"], kind="stable").reset_index(drop=True)
    for (sc, ep, human), g in out.groupby(INTERACTION, sort=False):
        which = f"episode {ep} of {sc}" + (f" ({human})" if human != "human" else "")
        if g["intention"].nunique() != 1 or g["participant"].nunique() != 1:
            raise InputError(f"{where}: {which} mixes intentions or participants; the intention is fixed for "
                             "a whole interaction (give each interaction its own episode id or human)")
        dec = g["decision"].to_numpy()
        if not np.array_equal(dec, np.arange(len(dec))):
            raise InputError(f"{where}: decisions of {which} are not 0, 1, 2, ... without gaps or "
                             "repeats; the history h_t^k is read from the rows before, so keep every decision")
        if np.any(np.diff(g["t_s"].to_numpy()) <= 0):
            raise InputError(f"{where}: t_s of {which} does not increase with decision; fix the times")
    return out


def interaction_keys(df: pd.DataFrame) -> list[str]:
    """The columns of :data:`INTERACTION` that ``df`` has (validated rows have all)."""
    return [c for c in INTERACTION if c in df.columns]


def answers(df: pd.DataFrame) -> np.ndarray:
    """The rows whose a_H is the human's own (not ``held`` back by the car ahead of it): the targets of
    its model."""
    return ~df["held"].to_numpy(bool) if "held" in df.columns else np.ones(len(df), dtype=bool)


def follows(df: pd.DataFrame) -> np.ndarray:
    """The rows in which the human followed a car ahead (a finite ``leader_gap_m``): the role "follows" of
    :func:`sumo_ipl.intention.tables.role_index`."""
    if "leader_gap_m" not in df.columns:
        return np.zeros(len(df), dtype=bool)
    return role_index(df["leader_gap_m"].to_numpy(float)) == ROLES.index("follows")


def history_columns(k: int) -> list[str]:
    """Names of the padded history inputs, oldest first: a_R_lag{k}, a_H_lag{k}, ..., a_R_lag1, a_H_lag1."""
    return [f"{q}_lag{j}" for j in range(k, 0, -1) for q in ("a_R", "a_H")]


def with_history(df: pd.DataFrame, k: int) -> pd.DataFrame:
    """Add h_t^k as columns: the (a_R, a_H) of the k previous decisions of each interaction, 0 when t < k
    (the paper's zero padding, section 4.2) -- what :class:`sumo_ipl.world.state.Observation` holds at run time:
    a lane switch's robot entry is the claim it is (:meth:`~sumo_ipl.world.state.RobotAction.history_mps2`)."""
    out = df.copy()
    claims = out["action_R"].isin([RobotAction.SWITCH_LEFT.value, RobotAction.SWITCH_RIGHT.value]) \
        & switch_claims(out["d_H_m"].to_numpy(float), out["d_R_m"].to_numpy(float))
    robot = out["a_R_mps2"].where(~claims, SWITCH_CLAIM_MPS2)
    grp = out.assign(_robot_hist=robot).groupby(interaction_keys(out), sort=False)
    for j in range(k, 0, -1):
        for q, col in (("a_R", "_robot_hist"), ("a_H", "a_H_mps2")):
            out[f"{q}_lag{j}"] = grp[col].shift(j).fillna(0.0).to_numpy(float)
    return out


def read(path: str | Path) -> tuple[pd.DataFrame, dict]:
    """Read and validate a demonstration file; return the rows and its provenance metadata (may be {})."""
    path = Path(path)
    if path.suffix.lower() not in FORMATS:
        raise InputError(f"demonstration file {str(path)!r} must end in .parquet or .csv")
    if not path.is_file():
        raise InputError(f"demonstration file {str(path)!r} not found; run `sumo-ipl collect` or give your own file")
    meta: dict = {}
    try:
        if path.suffix.lower() == ".parquet":
            import pyarrow.parquet as pq

            table = pq.read_table(path)
            raw = (table.schema.metadata or {}).get(META_KEY)
            meta = json.loads(raw) if raw else {}
            df = table.to_pandas()
        else:
            df = pd.read_csv(path)
    except InputError:
        raise
    except Exception as exc:  # pyarrow / pandas raise many kinds on a damaged file
        raise InputError(f"demonstration file {str(path)!r} could not be read ({type(exc).__name__}); "
                         "is it a complete Parquet or CSV file?") from None
    return validate(df, f"demonstration file {str(path)!r}"), meta


def write(df: pd.DataFrame, path: str | Path, meta: dict) -> Path:
    """Write validated demonstrations (Parquet with ``meta`` as provenance, or CSV), atomically."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    from ..files import atomic_write

    path = Path(path)
    df = validate(df)[[*COLUMNS, *[c for c in df.columns if c not in COLUMNS]]]
    if path.suffix.lower() == ".parquet":
        table = pa.Table.from_pandas(df, preserve_index=False)
        table = table.replace_schema_metadata({**(table.schema.metadata or {}),
                                               META_KEY: json.dumps(meta, sort_keys=True).encode()})
        atomic_write(path, lambda tmp: pq.write_table(table, tmp, compression="zstd"))
    elif path.suffix.lower() == ".csv":
        atomic_write(path, lambda tmp: df.to_csv(tmp, index=False, float_format="%.6g"))
    else:
        raise InputError(f"demonstration file {str(path)!r} must end in .parquet or .csv")
    return path
