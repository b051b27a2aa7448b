"""Run a study: enumerate paired episodes (:mod:`.tasks`), execute them (:mod:`.execute`), append
one record per episode as it finishes (:mod:`.records`), resume without redoing finished ones,
one writer per folder (:mod:`.folder`).

Each worker process owns one SUMO (libsumo holds one simulation per process) and reuses it
across its episodes.
"""

from __future__ import annotations

import contextlib
import json
from pathlib import Path
from typing import Callable, Iterator

from ..errors import InputError, OutputError
from ..files import write_failed
from .choose import choose_betas
from .config import StudyConfig
from .execute import DEFAULT_EPISODE_TIMEOUT_S, connect_dask, execute
from .folder import open_study, write_meta, writer
from .records import RESULTS, TIMINGS
from .tasks import Task, main_tasks, sweep_tasks


def run_study(cfg: StudyConfig, out: str | Path, *, workers: int = 1, scheduler: str | None = None,
              resume: bool = False, overwrite: bool = False, repair: bool = False, bar: bool = True,
              episode_timeout_s: float = DEFAULT_EPISODE_TIMEOUT_S,
              notify: Callable[[str], None] | None = None,
              finish: Callable[[list[dict]], object] | None = None) -> list[dict]:
    """Run (or complete, or with ``overwrite`` run again) a study into ``out``; return all its records,
    sorted by key. ``notify`` receives one-line notes (e.g. that fewer workers than asked are used);
    ``finish`` is called with the records while the folder is still locked (e.g. to write the
    outputs, which no other writer may then interleave with)."""
    out = Path(out)
    if resume and overwrite:
        raise InputError("--resume and --overwrite contradict each other; choose one")
    fingerprint = cfg.fingerprint()
    with writer(out):
        records = open_study(out, fingerprint, resume, overwrite, repair)
        done = {r["key"] for r in records}
        client = connect_dask(scheduler) if scheduler is not None else None
        try:
            meta = {"fingerprint": fingerprint, "config": cfg.to_json(relative_to=out.resolve())}
            write_meta(out, meta)

            def run_phase(tasks: list[Task], desc: str) -> None:
                todo = [t for t in tasks if t.key not in done]
                if not todo:
                    return
                n = min(workers, len(todo))
                if n < workers and client is None and notify:
                    notify(f"{desc}: {len(todo)} episodes, so {n} worker(s) instead of {workers}")
                with _appender(out / RESULTS) as fh, _appender(out / TIMINGS) as th, \
                        _progress(len(todo), desc, bar) as pbar:
                    for rec, timing in execute(todo, n, client, episode_timeout_s, notify):
                        fh(json.dumps(rec) + "\n")
                        if timing is not None:
                            th(json.dumps({"key": rec["key"], **timing}) + "\n")
                        records.append(rec)
                        done.add(rec["key"])
                        pbar.update(1)

            run_phase(sweep_tasks(cfg, out), "beta sweep (IPL)")
            beta = ({sc: cfg.beta for sc in cfg.scenarios} if cfg.beta is not None
                    else choose_betas(records, cfg) if cfg.needs_beta else {})
            run_phase(main_tasks(cfg, beta, out), "episodes")
        finally:
            if client is not None:
                client.close()
        meta["beta"] = beta
        write_meta(out, meta)
        records.sort(key=lambda r: r["key"])
        if finish is not None:
            finish(records)
    return records


@contextlib.contextmanager
def _appender(path: Path) -> Iterator[Callable[[str], None]]:
    """A function appending a line to ``path`` straight to the file (unbuffered: on the disk once it
    returns). A write that fails (disk full, folder or file made read-only) stops the study with one
    line; a line cut short by it is dropped on --resume."""
    def fail(exc: OSError) -> OutputError:
        return write_failed(path, exc, "resume the study with --resume")

    try:
        fh = path.open("ab", buffering=0)
    except OSError as exc:
        raise fail(exc) from None

    def append(line: str) -> None:
        data = memoryview(line.encode("utf-8"))
        try:
            while data:
                data = data[fh.write(data):]
        except OSError as exc:
            raise fail(exc) from None

    with fh:
        yield append


class _NoBar:
    def __init__(self, *a, **k): ...
    def __enter__(self): return self
    def __exit__(self, *exc): return False
    def update(self, n): ...


def _progress(total: int, desc: str, bar: bool):
    if not bar:
        return _NoBar()
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, unit="ep", smoothing=0.05, dynamic_ncols=True)
