"""Executing a study's episodes: in the main process, in worker processes, or on a Dask cluster.

Worker processes (pebble's process pool, ``spawn``: a fresh interpreter and one SUMO each) may die
or hang without hanging the study: an episode whose worker died is run once more on a new worker,
and recorded as an error if that one dies too; an episode that runs past the per-episode time
limit has its worker killed and is recorded as an error. On a Dask cluster, Dask itself reruns
the tasks of a worker that died (up to its ``allowed-failures``), then the episode is an error.
"""

from __future__ import annotations

import multiprocessing as mp
import re
import threading
from concurrent.futures import FIRST_COMPLETED, TimeoutError as FutureTimeout, wait
from typing import Iterator

from ..errors import InputError
from .episode import error_record, init_worker, run_task
from .tasks import Task

DEFAULT_EPISODE_TIMEOUT_S = 300.0
DASK_CONNECT_TIMEOUT_S = 10.0
RETRIES_AFTER_WORKER_DEATH = 1
_DASK_ADDRESS = re.compile(r"^(?:(?:tcp|tls|ucx)://)?(?:\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9_.-]+):\d{1,5}$")

Result = tuple[dict, dict | None]  # an episode's record and its timings (None if it never ran)


def _in_process(tasks: list[Task]) -> Iterator[Result]:
    for t in tasks:
        yield run_task(t)


def _processes(tasks: list[Task], workers: int, timeout_s: float) -> Iterator[Result]:
    from pebble import ProcessExpired, ProcessPool

    pool = ProcessPool(max_workers=workers, context=mp.get_context("spawn"), initializer=init_worker)
    try:
        pending = {pool.schedule(run_task, args=(t,), timeout=timeout_s): (t, 0) for t in tasks}
        while pending:
            done, _ = wait(pending, return_when=FIRST_COMPLETED)
            for fut in done:
                task, deaths = pending.pop(fut)
                try:
                    yield fut.result()
                except ProcessExpired as exc:
                    if deaths < RETRIES_AFTER_WORKER_DEATH:
                        pending[pool.schedule(run_task, args=(task,), timeout=timeout_s)] = (task, deaths + 1)
                    else:
                        yield error_record(task, f"the worker process died (exit code {exc.exitcode}) running "
                                                 f"this episode, {deaths + 1} times"), None
                except FutureTimeout:
                    yield error_record(task, f"did not finish within the per-episode time limit of {timeout_s:g} s "
                                             "(its worker was killed)"), None
                except Exception as exc:  # the task could not even be sent or returned
                    yield error_record(task, f"{type(exc).__name__}: {exc}"), None
    finally:
        pool.stop()  # also on Ctrl-C / SIGTERM: the workers are ended, not left running
        pool.join()


def check_dask_address(address: str) -> str:
    """``address`` if it looks like ``[tcp://]HOST:PORT``; else a one-line InputError."""
    if not _DASK_ADDRESS.match(address) or not 0 < int(address.rsplit(":", 1)[1]) < 65536:
        raise InputError(f"--scheduler {address!r} is not a Dask scheduler address; give tcp://HOST:PORT "
                         "(e.g. tcp://10.0.0.1:8786)")
    return address


def connect_dask(address: str):
    """A Dask client on ``address``, or a one-line InputError within about 10 s."""
    try:
        from distributed import Client
    except ImportError:
        raise InputError("--scheduler needs dask.distributed; pip install 'sumo-ipl[dask]'") from None
    check_dask_address(address)
    box: dict = {}

    def connect():  # in a thread: a listener that is not a Dask scheduler may never answer
        try:
            box["client"] = Client(address, timeout=f"{DASK_CONNECT_TIMEOUT_S:g}s")
        except Exception as exc:
            box["error"] = exc

    th = threading.Thread(target=connect, daemon=True)
    th.start()
    th.join(DASK_CONNECT_TIMEOUT_S + 5)
    if "client" not in box:
        why = (f"{type(box['error']).__name__}: {str(box['error']).splitlines()[0] if str(box['error']) else ''}"
               if "error" in box else f"no answer within {DASK_CONNECT_TIMEOUT_S + 5:g} s")
        raise InputError(f"cannot reach a Dask scheduler at {address!r} ({why}); check the address and "
                         "that `dask scheduler` runs there")
    client = box["client"]
    if any(n != 1 for n in client.nthreads().values()):
        client.close()
        raise InputError("every Dask worker must run one thread (libsumo holds one simulation per "
                         "process): start them with --nthreads 1 --nworkers N")
    return client


def _dask(tasks: list[Task], client) -> Iterator[Result]:
    from distributed import as_completed

    futures = {client.submit(run_task, t, pure=False): t for t in tasks}
    for fut in as_completed(futures):
        try:
            yield fut.result()
        except Exception as exc:  # e.g. KilledWorker: the episode's workers died too often
            yield error_record(futures[fut], f"{type(exc).__name__} on the Dask cluster: {exc}"), None


def execute(tasks: list[Task], workers: int = 1, client=None,
            timeout_s: float = DEFAULT_EPISODE_TIMEOUT_S) -> Iterator[Result]:
    """Run ``tasks`` and yield (record, timing) as they finish, in completion order: on ``client``
    (Dask) if given, else in ``workers`` processes, else (``workers == 1``) in this process, where
    registrations made at run time are seen and no time limit applies."""
    if not tasks:
        return iter(())
    if client is not None:
        return _dask(tasks, client)
    if workers <= 1:
        return _in_process(tasks)
    return _processes(tasks, workers, timeout_s)
