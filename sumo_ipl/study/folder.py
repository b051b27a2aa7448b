"""A study folder: one writer at a time, and never two studies mixed in it.

The writer holds ``OUT/.lock`` (the ``filelock`` package: an OS file lock, released by the
kernel when its process dies, so a killed study never leaves a stale lock). ``OUT/study.json``
names the study its records belong to; resuming needs it to match.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
from pathlib import Path
from typing import Iterator

from filelock import FileLock, Timeout

from ..errors import InputError
from ..files import atomic_text, check_output_dir
from .records import QUARANTINE, RESULTS, TIMINGS, cut_partial_line, read_records

META = "study.json"
LOCK = ".lock"
TRACES = "traces"  # the kept traces' folder (--keep-traces)


@contextlib.contextmanager
def writer(out: Path) -> Iterator[None]:
    """Hold ``out``'s lock for the block. A folder this call created and that holds no records
    when the block ends (a start that failed) is removed again, so it cannot block the retry."""
    check_output_dir(out, "study folder")
    for name in (LOCK, META, RESULTS, TIMINGS, QUARANTINE, TRACES):
        path = out / name
        if path.is_symlink():  # appending to it, or writing traces into it, would write outside --out
            raise InputError(f"{str(path)!r} is a symbolic link (to {os.readlink(path)!r}); a study writes only "
                             "inside its folder: remove the link or choose another --out")
        if name != TRACES and path.exists() and not path.is_file():
            raise InputError(f"{str(path)!r} is a folder, not the study's file; move it away or choose "
                             "another --out")
        if name == TRACES and path.exists() and not path.is_dir():
            raise InputError(f"{str(path)!r} is a file, not the folder of the kept traces; move it away or "
                             "choose another --out")
    created = not out.exists()
    out.mkdir(parents=True, exist_ok=True)
    lock = FileLock(out / LOCK)
    try:
        lock.acquire(timeout=0)
    except Timeout:
        raise InputError(f"another sumo-ipl eval is writing to {str(out)!r} (it holds {LOCK}); wait for it "
                         "to finish or choose another --out") from None
    try:
        yield
    finally:
        empty = not (out / RESULTS).is_file() or (out / RESULTS).stat().st_size == 0
        if empty:
            with contextlib.suppress(OSError):  # (the folder may have been made read-only)
                for name in (META, RESULTS, TIMINGS):
                    (out / name).unlink(missing_ok=True)
        lock.release()
        if created and empty:
            shutil.rmtree(out, ignore_errors=True)


def open_study(out: Path, fingerprint: str, resume: bool, overwrite: bool, repair: bool) -> list[dict]:
    """The records already in ``out`` (validated) if this study may write there; else an InputError.
    Call inside :func:`writer`."""
    if overwrite:  # the user asked to run it all again: the old records go first
        for name in (RESULTS, TIMINGS, META, QUARANTINE):
            (out / name).unlink(missing_ok=True)
    if repair and not resume:
        raise InputError("--repair only applies with --resume")
    records = read_records(out, repair=repair)
    if records:
        if not resume:
            raise InputError(f"{str(out)!r} already holds a study; pass --resume to complete it, "
                             "--overwrite to run it again from nothing, or choose another --out")
        try:
            meta = json.loads((out / META).read_bytes().decode("utf-8"))
            theirs = meta["fingerprint"]
        except (OSError, ValueError, TypeError, KeyError):
            raise InputError(f"{str(out)!r} holds records but no readable {META} saying which study they "
                             "belong to; --overwrite to start over, or choose another --out") from None
        if theirs != fingerprint:
            raise InputError(f"the study in {str(out)!r} was started with other settings or other learned "
                             "models; resume it with the same study file, options and models, or choose another --out")
    for name in (RESULTS, TIMINGS):
        cut_partial_line(out / name)
    return records


def write_meta(out: Path, meta: dict) -> None:
    atomic_text(out / META, json.dumps(meta, indent=2, default=str) + "\n")
