"""A study's records: ``episodes.jsonl`` (one :class:`EpisodeRecord` per line, results only) and
``timings.jsonl`` (the same episodes' wall-clock figures, which differ run to run).

Reading validates every line. A line cut short at the end of the file (the main process was
killed while writing it) is ignored; any other bad line — not JSON, not a record, a repeated
episode — stops the reading with its line number, unless ``repair`` moves it to
``episodes.quarantine.jsonl`` (its episode is then run again).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated, Literal

from pydantic import Field, ValidationError

from ..errors import InputError
from ..files import atomic_write
from ..parsing import Strict, describe

RESULTS = "episodes.jsonl"
TIMINGS = "timings.jsonl"
QUARANTINE = "episodes.quarantine.jsonl"


class Series(Strict):
    t_s: list[float]
    belief_conservative: list[float | None]
    d_goal_m: list[float]


class EpisodeRecord(Strict):
    """One episode's result, as a line of ``episodes.jsonl``."""

    key: Annotated[str, Field(min_length=1)]
    phase: Literal["sweep", "main"]
    scenario: str
    setting: Literal["safe", "unsafe"]
    human: str
    planner: str
    params: dict[str, float]
    run: Annotated[int, Field(ge=0)]
    seed: Annotated[int, Field(ge=0)]
    intention: Literal["aggressive", "conservative"]
    #: the further humans' intentions (scenarios with several humans; absent with one)
    other_intentions: list[Literal["aggressive", "conservative"]] = []
    outcome: Literal["goal", "collision", "timeout", "human_left", "error"]  # cosim.OUTCOMES + error
    error: str
    t_goal_s: float | None = None
    min_tmtc_s: float | None = None
    near_miss: bool | None = None
    collision: bool | None = None
    duration_s: float | None = None
    decisions: Annotated[int, Field(ge=0)] | None = None
    time_limit_s: float | None = None
    series: Series | None = None


def _bad(path: Path, n: int, why: str) -> InputError:
    return InputError(f"{str(path)!r} line {n} is {why}; pass --resume --repair to move it to {QUARANTINE} "
                      "and run its episode again, or --overwrite to start over")


def _check_line(raw: bytes, seen: set[str]) -> tuple[dict | None, str]:
    """(record, "") if ``raw`` is a valid record of a new episode, else (None, why not)."""
    try:
        rec = json.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError):
        return None, "not a JSON line (corrupt)"
    try:
        EpisodeRecord.model_validate(rec)
    except ValidationError as exc:
        return None, f"not an episode record ({describe(exc)})"
    if rec["key"] in seen:
        return None, f"a second record of episode {rec['key']!r}"
    return rec, ""


def read_records(out: str | Path, repair: bool = False) -> list[dict]:
    """Every record of ``out/episodes.jsonl``, validated (see the module's docstring)."""
    path = Path(out) / RESULTS
    if not path.exists():
        return []
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise InputError(f"{str(path)!r} cannot be read ({exc.strerror}); fix its permissions") from None
    lines = data.split(b"\n")
    lines.pop()  # after the last newline: empty, or a line cut short by a kill
    recs, seen, good, bad = [], set(), [], []
    for n, raw in enumerate(lines, 1):
        rec, why = _check_line(raw, seen)
        if rec is None:
            if not repair:
                raise _bad(path, n, why)
            bad.append(raw + b"\n")
            continue
        recs.append(rec)
        good.append(raw + b"\n")
        seen.add(rec["key"])
    if bad:
        with (Path(out) / QUARANTINE).open("ab") as fh:
            fh.write(b"".join(bad))
        atomic_write(path, lambda tmp: Path(tmp).write_bytes(b"".join(good)))
    return recs


def read_timings(out: str | Path) -> list[dict]:
    """The wall-clock figures of ``out``'s episodes (best effort: a bad line is skipped)."""
    path = Path(out) / TIMINGS
    if not path.is_file():
        return []
    rows = []
    for line in path.read_bytes().split(b"\n"):
        try:
            row = json.loads(line)
        except (UnicodeDecodeError, json.JSONDecodeError):
            continue
        if isinstance(row, dict) and isinstance(row.get("key"), str):
            rows.append(row)
    return rows


def cut_partial_line(path: Path) -> None:
    """Drop a half-written last line (a kill mid-write), so appends start on a fresh line."""
    if path.is_file():
        data = path.read_bytes()
        if data and not data.endswith(b"\n"):
            with path.open("r+b") as fh:
                fh.truncate(data.rfind(b"\n") + 1)
