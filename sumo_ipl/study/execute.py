"""Executing a study's episodes: in the main process, in worker processes, or on a Dask cluster.

Worker processes (``spawn``: a fresh interpreter and one SUMO each) may die or hang without
costing an episode. Each worker has a pipe of its own and holds one episode at a time, so the
main process always knows which episode a dead worker was running: that episode is run again on
another worker (a fresh one replaces the dead), and only an episode whose worker died twice
running it is recorded as an error, with both reasons. A worker past the per-episode time limit
is killed and counts as dead. A worker that dies while starting or idle costs nothing, and so does one
that hangs while starting (it is killed once it is not ready WORKER_START_TIMEOUT_S after its start). (pebble's
pool, used before, shares one channel and its locks between its workers: a kill landing between
two tasks broke the whole pool, one landing inside a hand-over could lose a task.) On a Dask
cluster, Dask itself reruns the tasks of a worker that died (up to its ``allowed-failures``),
then the episode is an error.
"""

from __future__ import annotations

import multiprocessing as mp
import re
import signal
import threading
import time
from collections import deque
from dataclasses import dataclass
from multiprocessing.connection import wait
from typing import Callable, Iterator

from ..errors import InputError, SimulationError
from .episode import READY, error_record, run_task, serve
from .tasks import Task

DEFAULT_EPISODE_TIMEOUT_S = 300.0
DASK_CONNECT_TIMEOUT_S = 10.0
RETRIES_AFTER_WORKER_DEATH = 1
STARTS_WITHOUT_READY = 5  # workers in a row that die before they are ready: the study cannot run
#: A worker that has not said it is ready (its interpreter up, sumo_ipl imported) this long after its start is
#: taken for hung: killed and replaced, at no cost (the per-episode time limit, when longer, is the bound).
WORKER_START_TIMEOUT_S = 60.0
_DASK_ADDRESS = re.compile(r"^(?:(?:tcp|tls|ucx)://)?(?:\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9_.-]+):\d{1,5}$")

Result = tuple[dict, dict | None]  # an episode's record and its timings (None if it never ran)
Notify = Callable[[str], None]


def _in_process(tasks: list[Task]) -> Iterator[Result]:
    for t in tasks:
        yield run_task(t)


@dataclass
class _Worker:
    """A worker process, its end of the pipe, and the episode it runs (with why it failed before)."""

    proc: mp.process.BaseProcess
    conn: mp.connection.Connection
    ready: bool = False
    job: tuple[Task, list[str]] | None = None
    deadline: float = float("inf")

    @classmethod
    def start(cls, ctx, start_timeout_s: float) -> "_Worker":
        conn, child = ctx.Pipe()
        proc = ctx.Process(target=serve, args=(child,), daemon=True, name="sumo-ipl worker")
        proc.start()
        child.close()
        return cls(proc, conn, deadline=time.monotonic() + start_timeout_s)

    def receive(self):
        """The worker's next message, or None if it is dead (its pipe at EOF or cut mid-message)."""
        try:
            return self.conn.recv() if self.conn.poll(0) else None
        except (EOFError, OSError, ValueError, TypeError, AttributeError, ImportError, IndexError):
            return None  # (unpickling a message cut short raises any of these)

    def stop(self) -> str:
        """Kill and reap the process; how it ended, in words."""
        self.conn.close()
        if self.proc.is_alive():
            self.proc.kill()
        self.proc.join()
        code = self.proc.exitcode
        if code is not None and code < 0:
            try:
                return f"killed by {signal.Signals(-code).name}"
            except ValueError:
                return f"killed by signal {-code}"
        return f"exit code {code}"


def _processes(tasks: list[Task], workers: int, timeout_s: float, notify: Notify) -> Iterator[Result]:
    ctx = mp.get_context("spawn")
    queue: deque[tuple[Task, list[str]]] = deque((t, []) for t in tasks)
    start_s = max(WORKER_START_TIMEOUT_S, timeout_s)
    pool = [_Worker.start(ctx, start_s) for _ in range(workers)]
    unready_deaths = 0
    try:
        while queue or any(w.job for w in pool):
            for w in pool:
                if w.ready and w.job is None and queue:
                    w.job, w.deadline = queue.popleft(), time.monotonic() + timeout_s
                    try:
                        w.conn.send(w.job[0])
                    except OSError:
                        pass  # it has just died: seen below
            deadlines = [w.deadline for w in pool if w.job or not w.ready]  # an episode's, or a start's
            left = max(0.0, min(deadlines) - time.monotonic()) if deadlines else None
            seen = set(wait([w.conn for w in pool] + [w.proc.sentinel for w in pool], left))
            for i, w in enumerate(pool):
                why, hung = None, False
                if w.conn in seen or w.proc.sentinel in seen:
                    msg = w.receive()
                    if msg is None:
                        why = "its worker process died ({})"
                    elif msg == READY:
                        w.ready, w.deadline, unready_deaths = True, float("inf"), 0
                        continue
                    elif isinstance(msg, Exception):  # an OutputError: the study cannot go on
                        raise msg
                    else:
                        w.job = None
                        yield msg
                        continue
                elif w.job and time.monotonic() >= w.deadline:
                    why = f"it ran past the per-episode time limit of {timeout_s:g} s (its worker was killed, {{}})"
                elif not w.ready and time.monotonic() >= w.deadline:
                    hung = True
                    why = (f"a worker was not ready {start_s:g} s after it started (killed, {{}}); a fresh one "
                           "takes its place")
                if why is None:
                    continue
                how = w.stop()
                if not w.ready:
                    unready_deaths += 1
                    if unready_deaths >= STARTS_WITHOUT_READY:
                        raise SimulationError(f"{unready_deaths} worker processes in a row died or hung while "
                                              f"starting ({how}); run with --workers 1 to see why")
                    if hung and w.job is None:
                        notify(why.format(how))
                pool[i] = _Worker.start(ctx, start_s)
                if w.job:
                    task, reasons = w.job
                    reasons.append(why.format(how))
                    if len(reasons) > RETRIES_AFTER_WORKER_DEATH:
                        yield error_record(task, f"{len(reasons)} workers failed running this episode: "
                                                 + "; ".join(reasons)), None
                    else:
                        notify(f"episode {task.key}: {reasons[-1]}; running it again")
                        queue.appendleft((task, reasons))  # on the next worker that is free
    finally:  # also on Ctrl-C / SIGTERM: the workers are ended, not left running
        for w in pool:
            w.stop()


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


def execute(tasks: list[Task], workers: int = 1, client=None, timeout_s: float = DEFAULT_EPISODE_TIMEOUT_S,
            notify: Notify | None = None) -> Iterator[Result]:
    """Run ``tasks`` and yield (record, timing) as they finish, in completion order: on ``client``
    (Dask) if given, else in ``workers`` processes, else (``workers == 1``) in this process, where
    registrations made at run time are seen and no time limit applies. ``notify`` hears of each
    episode run again because its worker died."""
    if not tasks:
        return iter(())
    if client is not None:
        return _dask(tasks, client)
    if workers <= 1:
        return _in_process(tasks)
    return _processes(tasks, workers, timeout_s, notify or (lambda msg: None))


def live_workers(pid: int) -> list:
    """The live worker processes of the study running in process ``pid`` (``psutil.Process`` objects; a
    killed one not yet reaped is left out), for chaos tools and tests that kill them
    (``eval/chaos_study.py``, ``tests/test_study_faults.py``). Needs psutil (the test extras)."""
    import psutil  # noqa: PLC0415  (only the chaos tools need it)

    def is_worker(c) -> bool:
        try:  # our workers are multiprocessing's spawn children
            return c.status() != psutil.STATUS_ZOMBIE and "spawn_main" in " ".join(c.cmdline())
        except psutil.Error:  # it ended meanwhile
            return False
    try:
        return [c for c in psutil.Process(pid).children() if is_worker(c)]
    except psutil.Error:  # the study ended meanwhile
        return []
