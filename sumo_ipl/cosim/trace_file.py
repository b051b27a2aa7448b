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
| ``ego_lateral_m`` | m | lane-switch: the ego's offset from its lane's centre towards the human's lane (0 elsewhere); its change from the row before over one step is the lateral speed the planners read (SUMO's ``getLateralSpeed``, to rounding (1e-15), while the ego stays in its lane) |
| ``action_R`` | - | the ego's action in force (``accelerate`` ...; empty on the last row) |
| ``a_R_mps2``, ``a_H_mps2`` | m/s^2 | acceleration commanded for the next step (``a_H`` NaN when SUMO drives the human) |
| ``intention`` | - | the human's true intention |
| ``collision`` | bool | SUMO detected a contact of the ego in the step that led to this row, or the ego ran out of road (``collision_with``) |
| ``at_goal`` | bool | the ego has reached its goal |
| ``tmtc_s`` | s | time-measured-to-collision of the ego and the human along their paths (inf: they never touch at constant speed) |
| ``ssm_ttc_s`` | s | SUMO's SSM TTC against the human (only with ``run --ssm``) |
| ``nearest_id``, ``nearest_tmtc_s`` | -, s | the other car within reach of the ego with the smallest TMTC to it, and that TMTC ("", inf: none) |
| ``collision_with`` | - | on the collision row, the car the ego touched, or ``lane_end``: the ego reached its lane's end faster than its emergencyDecel could stop it there; "" elsewhere |
| ``collisions_other`` | - | contacts without the ego SUMO detected in the step that led to this row, ``collider>victim`` separated by ``;`` ("" when none) |
| ``human_held`` | bool | the car ahead of the human held it back on the step from this row: the safe gap behind it (:func:`~sumo_ipl.world.state.follow_accel_cap_mps2`) left it slower than its own a_H would have, so its a_H is not its own answer to the ego (False when SUMO drives it) |
| ``human_leader_gap_m`` | m | the bumper gap to the car ahead of the human that it follows on the step from this row (another human, background traffic, or the ego once past its point; within 50 m, `LEADER_LOOKAHEAD_M`): inf when none, or when SUMO drives the human (its demonstration rows' ``leader_gap_m``) |
| ``human_left`` | bool | the human has left the network (only after passing its conflict): from then on its row keeps where it left, at rest, and its TMTC is inf |
| ``plan_time_s`` | s | wall time of the planner's call (decision rows; NaN elsewhere) |
| other columns | - | what the planner reported (belief, bonus, p_G, ...) on decision rows |

Further humans (``Scenario.others``) have the human's car columns under their role (``human2_x_m``,
...) and the per-human ones with the role as a suffix (``d_H_m_human2``, ``d_R_m_human2`` -- the ego's
distance to that human's point --, ``intention_human2``, ``a_H_mps2_human2``, ``tmtc_s_human2``,
``human2_held``, ``human2_leader_gap_m``, ``human2_left``, ``belief_conservative_human2``, ...; :func:`sumo_ipl.world.state.human_column`).

``plan_time_s`` is wall-clock time and differs from run to run; :func:`save` leaves it out unless
asked (``timing=True``), so that the same seed gives a byte-identical file.

A trace describes itself (docs/formats.md, "Trace metadata"): :func:`describe` gathers what the run knew
(scenario, its files, seed, setting, planner and its parameters, human, intentions, SUMO and sumo-ipl
versions) and :func:`save` stores it in the Parquet file's key-value metadata under :data:`META_KEY`, or
for a CSV in a JSON file beside it (``X.csv`` -> ``X.csv.json``). :func:`read_metadata` reads it back,
checked (:class:`TraceMeta`); :meth:`TraceMeta.find` resolves its paths, relative to the trace first.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any, Iterable, Literal, Mapping

import numpy as np
import pandas as pd

from ..errors import InputError
from ..files import atomic_file, atomic_write, check_input, check_output
from ..parsing import Strict, parse

if TYPE_CHECKING:
    from ..world.scenario import Scenario

FORMATS = (".parquet", ".csv")
TIMING_COLUMNS = ("plan_time_s",)
#: Text columns whose empty value ("") CSV cannot tell from a missing one: restored on reading.
EMPTY_TEXT_COLUMNS = ("nearest_id", "collision_with", "collisions_other")


#: The Parquet key-value metadata key of a trace's description, and the ``format`` value it holds.
META_KEY = b"sumo_ipl.trace"
META_FORMAT = "sumo_ipl.trace/1"
META_FIX = "write the trace again with `sumo-ipl run --trace`"


class TracePath(Strict):
    """A file the trace names: absolute when written, and relative to the trace's folder."""

    path: str
    relative: str | None = None


class TraceMeta(Strict):
    """What a trace was run from (docs/formats.md, "Trace metadata")."""

    format: Literal["sumo_ipl.trace/1"]
    sumo_ipl_version: str
    sumo_version: str
    scenario: str
    scenario_file: TracePath | None = None
    network: TracePath | None = None
    routes: TracePath | None = None
    models: TracePath | None = None
    ego: str | None = None
    humans: list[str] = []
    seed: int | None = None
    setting: str | None = None
    planner: str | None = None
    planner_params: dict[str, Any] = {}
    human: str | None = None
    human_params: dict[str, Any] = {}
    intentions: list[str] = []
    warmup_s: float = 0.0  # the user's demand ran this long before the cars were inserted (written when > 0)

    def find(self, key: str, trace_path: str | Path) -> Path | None:
        """The file ``key`` names (``scenario_file``, ``network``, ``routes``, ``models``): relative to
        the trace's folder if it is there (the trace moved with its files), else the absolute path if that
        exists; None when the metadata names none or neither exists."""
        entry = getattr(self, key)
        if entry is None:
            return None
        here = Path(trace_path).resolve().parent
        for cand in ([here / entry.relative] if entry.relative else []) + [Path(entry.path)]:
            if cand.exists():
                return cand.resolve()
        return None


def _versions() -> tuple[str, str]:
    from importlib import metadata

    def version(*dists: str) -> str:
        for d in dists:
            try:
                return metadata.version(d)
            except metadata.PackageNotFoundError:
                pass
        return "unknown"
    return version("sumo-ipl"), version("eclipse-sumo", "libsumo", "sumolib")


def describe(sc: Scenario, *, seed: int | None = None, setting: str | None = None, planner: str | None = None,
             planner_params: Mapping[str, Any] | None = None, human: str | None = None,
             human_params: Mapping[str, Any] | None = None, intentions: tuple[str, ...] | list[str] = ()) -> dict:
    """The metadata of a trace of ``sc`` (a plain dict, paths absolute; :func:`save` adds the relative ones)."""
    ours, sumo_v = _versions()
    files = {"scenario_file": sc.scenario_path, "network": sc.network_path, "routes": sc.routes_path,
             "models": sc.models_dir}
    return {"format": META_FORMAT, "sumo_ipl_version": ours, "sumo_version": sumo_v, "scenario": sc.name,
            **{k: {"path": str(Path(p).resolve())} for k, p in files.items() if p is not None},
            "ego": sc.ego.id, "humans": [p.human.id for p in sc.pairs], "seed": seed, "setting": setting,
            "planner": planner, "planner_params": {k: _plain(v) for k, v in dict(planner_params or {}).items()},
            "human": human, "human_params": {k: _plain(v) for k, v in dict(human_params or {}).items()},
            "intentions": list(intentions)}


def describe_episode(sc: Scenario, episode, planner: str | None = None,
                     planner_params: Mapping[str, Any] | None = None, warmup_s: float = 0.0) -> dict:
    """:func:`describe` with what a finished :class:`~sumo_ipl.cosim.stepper.Episode` knows, and the
    warm-up it started after (``warmup_s``, kept out of the metadata at 0 so earlier traces stay as they were)."""
    meta = describe(sc, seed=episode.seed, setting=episode.setting, planner=planner or episode.planner,
                    planner_params=planner_params, human=episode.human, human_params=episode.human_params,
                    intentions=tuple(episode.intentions or (episode.intention,)))
    return {**meta, "warmup_s": float(warmup_s)} if warmup_s else meta


def _plain(v: Any) -> Any:
    """A parameter value as JSON holds it (numpy scalars -> Python)."""
    return v.item() if isinstance(v, np.generic) else v


def metadata_path(path: str | Path) -> Path:
    """Where a CSV trace's metadata lies: ``X.csv`` -> ``X.csv.json``."""
    path = Path(path)
    return path.with_name(path.name + ".json")


def _placed(meta: Mapping, path: Path) -> bytes:
    """``meta`` checked, its paths given relative to ``path``'s folder too, as JSON bytes."""
    meta = dict(meta)
    folder = path.resolve().parent
    for key in ("scenario_file", "network", "routes", "models"):
        entry = meta.get(key)
        if isinstance(entry, Mapping):
            entry = dict(entry)
            try:
                entry["relative"] = os.path.relpath(entry["path"], folder)
            except ValueError:  # (another drive)
                entry.pop("relative", None)
            meta[key] = entry
    parse(TraceMeta, meta, "trace metadata", "a bug: report it")
    return json.dumps(meta, sort_keys=True, allow_nan=False).encode("utf-8")


def check_path(path: str | Path) -> Path:
    """Validate a trace path before any work is done: a known extension and an existing folder."""
    return check_output(path, FORMATS, "trace file")


def save(trace: pd.DataFrame, path: str | Path, timing: bool = False, meta: Mapping | TraceMeta | None = None) -> Path:
    """Write ``trace`` as Parquet or CSV (by extension), atomically: a failed write leaves nothing.

    ``meta`` (:func:`describe`, or a :class:`TraceMeta` read from another trace) goes into the Parquet
    metadata, or into the CSV's ``X.csv.json`` (both files written or neither); without it a CSV's old
    ``X.csv.json`` is removed, so that it never describes another trace."""
    path = check_path(path)
    if not timing:
        trace = trace.drop(columns=[c for c in TIMING_COLUMNS if c in trace.columns])
    if isinstance(meta, TraceMeta):
        meta = meta.model_dump(mode="json")
    blob = None if meta is None else _placed(meta, path)
    if path.suffix.lower() == ".parquet":
        if blob is None:
            return atomic_write(path, lambda tmp: trace.to_parquet(tmp, index=False))
        return atomic_write(path, lambda tmp: _write_parquet(trace, tmp, blob))
    side = metadata_path(path)
    if blob is None:
        atomic_write(path, lambda tmp: trace.to_csv(tmp, index=False))
        side.unlink(missing_ok=True)
        return path
    with atomic_file(side) as tmp_side:
        tmp_side.write_bytes(blob + b"\n")
        atomic_write(path, lambda tmp: trace.to_csv(tmp, index=False))
    return path


def _write_parquet(trace: pd.DataFrame, tmp: Path, blob: bytes) -> None:
    """As ``trace.to_parquet(tmp, index=False)``, with :data:`META_KEY` added to the file's metadata."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.Table.from_pandas(trace, preserve_index=False)
    table = table.replace_schema_metadata({**(table.schema.metadata or {}), META_KEY: blob})
    pq.write_table(table, tmp, compression="snappy")


def read_metadata(path: str | Path) -> TraceMeta | None:
    """The metadata :func:`save` stored with the trace at ``path``; None for a trace without (written
    before traces described themselves); a one-line InputError when it is damaged or not sumo-ipl's."""
    path = check_input(path, "trace file")
    where = f"the metadata of trace file {str(path)!r}"
    if path.suffix.lower() == ".parquet":
        import pyarrow.parquet as pq

        try:
            raw = (pq.read_schema(path).metadata or {}).get(META_KEY)
        except Exception as exc:
            raise InputError(f"trace file {str(path)!r} could not be read ({type(exc).__name__}); "
                             "give a .parquet or .csv written by sumo-ipl") from None
        where_ = where
    else:
        side = metadata_path(path)
        if not side.exists():
            return None
        where_ = f"trace metadata file {str(side)!r}"
        try:
            raw = side.read_bytes()
        except OSError as exc:
            raise InputError(f"{where_} cannot be read ({exc.strerror}); fix its permissions or remove it") from None
    if raw is None:
        return None
    try:
        data = json.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, ValueError):
        raise InputError(f"{where_} is not JSON (damaged); {META_FIX}") from None
    if not isinstance(data, dict) or data.get("format") != META_FORMAT:
        got = data.get("format") if isinstance(data, dict) else type(data).__name__
        raise InputError(f"{where_} is not sumo-ipl's (format {got!r}, expected {META_FORMAT!r}); {META_FIX}")
    return parse(TraceMeta, data, where_, META_FIX)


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


def require_columns(trace: pd.DataFrame, columns: Iterable[str]) -> None:
    """Raise :class:`InputError` unless ``trace`` has rows and every one of ``columns``."""
    missing = [c for c in columns if c not in trace.columns]
    if missing:
        raise InputError(f"the trace lacks column(s) {', '.join(missing)}; give a trace written by "
                         "`sumo-ipl run --trace`")
    if trace.empty:
        raise InputError("the trace has no rows; give a trace written by `sumo-ipl run --trace`")
