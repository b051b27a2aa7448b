"""The worker side of a study: run one episode, return its record and its wall-clock timings apart."""

from __future__ import annotations

import math
import os
import signal
import time
from pathlib import Path

import numpy as np

from ..errors import InputError, OutputError, SumoIplError
from ..files import check_output_in, write_failed
from .tasks import Task, further_intentions

_CACHE: dict = {}
READY = "ready"  # a worker's first message: it has started and takes episodes


def init_worker() -> None:
    """In a worker process: leave Ctrl-C to the main process, which stops the workers itself."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def serve(conn) -> None:
    """A worker process's life: say it is ready, then run each task the main process sends on
    ``conn`` and send back (record, timing), until the main process closes its end."""
    init_worker()
    conn.send(READY)
    while True:
        try:
            task = conn.recv()
        except (EOFError, OSError):
            return
        try:
            result = run_task(task)
        except OutputError as exc:
            result = exc  # the main process raises it
        try:
            conn.send(result)
        except (EOFError, OSError):
            return


def base_record(task: Task) -> dict:
    """What every record of ``task`` holds, whatever happened."""
    return {"key": task.key, "phase": task.phase, "scenario": task.scenario, "setting": task.setting,
            "human": task.human, "planner": task.label, "params": dict(task.params), "run": task.run,
            "seed": task.seed, "intention": task.intention}


def error_record(task: Task, message: str) -> dict:
    """The record of an episode that failed."""
    return base_record(task) | {"outcome": "error", "error": message}


def _timing(plan: np.ndarray, wall_s: float) -> dict:
    def ms(f):
        return float(f(plan) * 1e3) if len(plan) else math.nan
    return {"wall_s": wall_s, "plan_ms_median": ms(np.median), "plan_ms_p99": ms(lambda p: np.percentile(p, 99)),
            "plan_ms_max": ms(np.max), "worker_pid": os.getpid()}


def run_task(task: Task) -> tuple[dict, dict]:
    """Run one episode; return (record, timing). An episode that fails becomes an "error" record."""
    from .. import cosim
    from ..cosim import trace_file
    from ..world import scenario as scenario_mod
    from ..humans import make_human
    from ..planners import make_planner
    from ..world.sumo import Sumo

    rec = base_record(task)
    plan = np.array([])
    t0 = time.perf_counter()
    try:
        sim = _CACHE.setdefault("sim", Sumo())
        key = (task.network, task.models_dir)
        sc = _CACHE.get(key)
        if sc is None:
            sc = _CACHE[key] = scenario_mod.resolve(task.network, models_dir=task.models_dir)
        others = further_intentions(task, len(sc.pairs))
        ep = cosim.run_episode(sc, make_planner(task.planner, **dict(task.params)), make_human(task.human),
                               setting=task.setting, intention=(task.intention, *others), seed=task.seed, sim=sim,
                               warmup_s=task.warmup_s)
        if others:
            rec["other_intentions"] = list(others)
        m, tr = ep.metrics, ep.trace
        plan = tr["plan_time_s"].dropna().to_numpy() if "plan_time_s" in tr else plan
        rec |= {"outcome": ep.outcome, "t_goal_s": m.t_goal_s, "min_tmtc_s": m.min_tmtc_s,
                "near_miss": m.near_miss, "collision": m.collision, "duration_s": float(tr.time_s.iloc[-1]),
                "decisions": int(len(plan)), "time_limit_s": sc.time_limit_s, "error": ""}
        if task.phase == "main":
            # Every decision, and the row where the episode ended (so D(goal) reaches 0 at the goal).
            dec = tr[(tr.step % sc.steps_per_decision == 0) | (tr.index == tr.index[-1])]
            belief = dec["belief_conservative"] if "belief_conservative" in dec else [math.nan] * len(dec)
            rec["series"] = {
                "t_s": dec.time_s.round(3).tolist(),
                "belief_conservative": [None if not np.isfinite(b) else round(float(b), 6) for b in belief],
                "d_goal_m": [0.0 if g else round(max(float(d), 0.0), 4) for d, g in zip(dec.d_R_m, dec.at_goal)],
            }
        if task.keep_trace_dir:
            try:
                Path(task.keep_trace_dir).mkdir(parents=True, exist_ok=True)
                trace_file.save(tr, check_output_in(task.keep_trace_dir, task.key.replace("/", "__") + ".parquet",
                                                   (".parquet",), "trace file"),
                                meta=trace_file.describe_episode(sc, ep, task.planner, dict(task.params),
                                                                 task.warmup_s))
            except (InputError, OutputError, OSError) as exc:  # e.g. the folder was made read-only: not the episode's
                # fault (trace.save's atomic write says "run it again": the study is resumed instead)
                why = write_failed(task.keep_trace_dir, exc) if isinstance(exc, OSError) else exc
                raise OutputError(f"{str(why).split('; ')[0]}; fix it, then resume the study with --resume") from None
    except OutputError:
        raise  # not the episode's fault: a kept trace cannot be written, the study stops (one line)
    except SumoIplError as exc:
        rec = error_record(task, str(exc))
    except Exception as exc:  # fault isolation: one broken episode must not stop the study
        rec = error_record(task, f"{type(exc).__name__}: {exc}")
    return rec, _timing(plan, time.perf_counter() - t0)
