"""Run a study: enumerate paired episodes (:mod:`.tasks`), execute them (:mod:`.execute`), append
one record per episode as it finishes (:mod:`.records`), resume without redoing finished ones,
one writer per folder (:mod:`.folder`).

Each worker process owns one SUMO (libsumo holds one simulation per process) and reuses it
across its episodes.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Callable

from ..errors import InputError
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
        client = connect_dask(scheduler) if scheduler else None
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
                with (out / RESULTS).open("a", encoding="utf-8") as fh, \
                        (out / TIMINGS).open("a", encoding="utf-8") as th, _progress(len(todo), desc, bar) as pbar:
                    for rec, timing in execute(todo, n, client, episode_timeout_s, notify):
                        fh.write(json.dumps(rec) + "\n")
                        fh.flush()
                        if timing is not None:
                            th.write(json.dumps({"key": rec["key"], **timing}) + "\n")
                            th.flush()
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
