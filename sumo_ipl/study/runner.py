"""Run a study: enumerate paired episodes, execute them (in-process, worker processes or Dask),
append one record per episode as it finishes, resume without redoing finished ones.

Phases: ``sweep`` (IPL at every beta of the sweep, on runs held out from the evaluation), then
``main`` (every planner, heuristic at every k). Each worker process owns one SUMO (libsumo holds
one simulation per process) and reuses it across its episodes.
"""

from __future__ import annotations

import json
import math
import multiprocessing as mp
import os
import time
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator

import numpy as np

from ..errors import InputError, SumoIplError
from .config import StudyConfig

RESULTS = "episodes.jsonl"
META = "study.json"


@dataclass(frozen=True)
class Task:
    """One episode to run. Everything a worker needs, nothing it must look up elsewhere."""

    phase: str
    scenario: str
    network: str
    setting: str
    label: str  # planner as reported: "ipl-g", "heuristic-2", "ipl@beta=4"
    planner: str  # registered planner name
    params: tuple[tuple[str, float], ...]
    run: int
    seed: int
    intention: str
    human: str
    keep_trace_dir: str | None = None

    @property
    def key(self) -> str:
        return f"{self.phase}/{self.scenario}/{self.setting}/{self.label}/{self.run}"


def episode_seed(base: int, scenario: str, setting: str, run: int, phase: str) -> tuple[int, str]:
    """The seed of run ``run`` and the intention it draws — the same for every planner (paired).

    Derived from names, not list positions, so ``--scenarios`` or ``--planners`` leave the seeds
    of the remaining episodes unchanged; the sweep draws from its own stream (held-out runs).
    """
    key = [base, zlib.crc32(scenario.encode()), zlib.crc32(setting.encode()), run, zlib.crc32(phase.encode())]
    state = np.random.SeedSequence(key).generate_state(2)
    return int(state[0] % 2**31), float(state[1]) / 2**32


def _intention(u: float, p_conservative: float) -> str:
    return "conservative" if u < p_conservative else "aggressive"


def sweep_tasks(cfg: StudyConfig) -> list[Task]:
    """IPL at every beta of the sweep, for choosing beta."""
    if cfg.beta is not None or not any(p in ("ipl", "ipl-g") for p in cfg.planners):
        return []
    return [_task(cfg, "sweep", sc, st, f"ipl@beta={b:g}", "ipl", (("beta", b),), r)
            for sc in cfg.scenarios for st in cfg.settings for b in cfg.beta_sweep
            for r in range(cfg.beta_sweep_runs)]


def main_tasks(cfg: StudyConfig, beta: float | None) -> list[Task]:
    """Every planner on every run; heuristic expands to heuristic-k for each k."""
    out = []
    for sc in cfg.scenarios:
        for st in cfg.settings:
            for r in range(cfg.runs):
                for p in cfg.planners:
                    if p == "heuristic":
                        for k in cfg.heuristic_k:
                            out.append(_task(cfg, "main", sc, st, f"heuristic-{k}", f"heuristic-{k}", (), r))
                    elif p in ("ipl", "ipl-g"):
                        out.append(_task(cfg, "main", sc, st, p, p, (("beta", float(beta)),), r))
                    else:
                        out.append(_task(cfg, "main", sc, st, p, p, (), r))
    return out


def _task(cfg, phase, sc, st, label, planner, params, run) -> Task:
    seed, u = episode_seed(cfg.seed, sc, st, run, phase)
    traces = str(Path(cfg.extra["out"]) / "traces") if cfg.keep_traces and "out" in cfg.extra else None
    return Task(phase, sc, str(cfg.network(sc)), st, label, planner, params, run, seed,
                _intention(u, cfg.p_conservative), cfg.human, traces)


# -- the worker side -----------------------------------------------------------------------

_CACHE: dict = {}


def run_task(task: Task) -> dict:
    """Run one episode and return its record; an episode that fails becomes an "error" record."""
    from .. import cosim, scenario as scenario_mod, trace as trace_mod
    from ..human import make_human
    from ..planning import make_planner
    from ..sumo import Sumo

    rec = {"key": task.key, "phase": task.phase, "scenario": task.scenario, "setting": task.setting,
           "planner": task.label, "params": dict(task.params), "run": task.run, "seed": task.seed,
           "intention": task.intention, "worker_pid": os.getpid()}
    t0 = time.perf_counter()
    try:
        sim = _CACHE.setdefault("sim", Sumo())
        sc = _CACHE.get(task.network)
        if sc is None:
            sc = _CACHE[task.network] = scenario_mod.load(task.network)
        ep = cosim.run_episode(sc, make_planner(task.planner, **dict(task.params)), make_human(task.human),
                               setting=task.setting, intention=task.intention, seed=task.seed, sim=sim)
        m = ep.metrics
        tr = ep.trace
        plan = tr["plan_time_s"].dropna().to_numpy() if "plan_time_s" in tr else np.array([])
        rec |= {"outcome": ep.outcome, "t_goal_s": m.t_goal_s, "min_tmtc_s": m.min_tmtc_s,
                "near_miss": m.near_miss, "collision": m.collision, "duration_s": float(tr.time_s.iloc[-1]),
                "decisions": int(len(plan)),
                "plan_ms_median": float(np.median(plan) * 1e3) if len(plan) else math.nan,
                "plan_ms_p99": float(np.percentile(plan, 99) * 1e3) if len(plan) else math.nan,
                "plan_ms_max": float(plan.max() * 1e3) if len(plan) else math.nan,
                "time_limit_s": sc.time_limit_s, "error": ""}
        if task.phase == "main":
            # Every decision, and the row where the episode ended (so D(goal) reaches 0 at the goal).
            dec = tr[(tr.step % sc.steps_per_decision == 0) | (tr.index == tr.index[-1])]
            belief = dec["belief_conservative"] if "belief_conservative" in dec else None
            rec["series"] = {
                "t_s": dec.time_s.round(3).tolist(),
                "belief_conservative": [None if belief is None or not np.isfinite(b) else round(float(b), 6)
                                        for b in (belief if belief is not None else [math.nan] * len(dec))],
                "d_goal_m": [0.0 if g else round(max(float(d), 0.0), 4) for d, g in zip(dec.d_R_m, dec.at_goal)],
            }
        if task.keep_trace_dir:
            Path(task.keep_trace_dir).mkdir(parents=True, exist_ok=True)
            trace_mod.save(tr, Path(task.keep_trace_dir) / (task.key.replace("/", "__") + ".parquet"))
    except SumoIplError as exc:
        rec |= {"outcome": "error", "error": str(exc)}
    except Exception as exc:  # fault isolation: one broken episode must not stop the study
        rec |= {"outcome": "error", "error": f"{type(exc).__name__}: {exc}"}
    rec["wall_s"] = time.perf_counter() - t0
    return rec


# -- execution -------------------------------------------------------------------------------

def _execute_local(tasks: list[Task], workers: int) -> Iterator[dict]:
    if workers <= 1:
        for t in tasks:
            yield run_task(t)
        return
    ctx = mp.get_context("spawn")  # a fresh interpreter per worker: no inherited SUMO state
    with ctx.Pool(workers, maxtasksperchild=None) as pool:
        yield from pool.imap_unordered(run_task, tasks, chunksize=4)


def _execute_dask(tasks: list[Task], scheduler: str) -> Iterator[dict]:
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise InputError("--scheduler needs dask.distributed; pip install 'sumo-ipl[dask]'") from None
    try:
        client = Client(scheduler, timeout="10s")
    except (OSError, TimeoutError) as exc:
        raise InputError(f"cannot reach the Dask scheduler at {scheduler!r} ({exc}); check the address") from None
    try:
        threads = client.nthreads()
        if any(n != 1 for n in threads.values()):
            raise InputError("every Dask worker must run one thread (libsumo holds one simulation per "
                             "process): start them with --nthreads 1 --nworkers N")
        futures = client.map(run_task, tasks, pure=False)
        for fut in as_completed(futures):
            yield fut.result()
    finally:
        client.close()


def execute(tasks: list[Task], workers: int = 1, scheduler: str | None = None) -> Iterator[dict]:
    """Run tasks and yield their records as they finish (in completion order)."""
    if not tasks:
        return iter(())
    return _execute_dask(tasks, scheduler) if scheduler else _execute_local(tasks, workers)


# -- results file ----------------------------------------------------------------------------

def read_records(out: Path) -> list[dict]:
    """Every complete record of ``out/episodes.jsonl`` (a line cut short by a kill is ignored)."""
    path = Path(out) / RESULTS
    if not path.is_file():
        return []
    recs = []
    with path.open(encoding="utf-8") as fh:
        for line in fh:
            try:
                recs.append(json.loads(line))
            except json.JSONDecodeError:
                continue
    return recs


def _open_results(out: Path, cfg: StudyConfig, resume: bool, overwrite: bool = False
                  ) -> tuple[set[str], list[dict]]:
    out.mkdir(parents=True, exist_ok=True)
    meta_path = out / META
    if overwrite:  # the user asked to run it all again: the old records go first
        for name in (RESULTS, META):
            (out / name).unlink(missing_ok=True)
    existing = read_records(out)
    if meta_path.is_file() or existing:
        if not resume:
            raise InputError(f"{str(out)!r} already holds a study; pass --resume to complete it, "
                             "--overwrite to run it again from nothing, or choose another --out")
        try:
            meta = json.loads(meta_path.read_text())
        except (OSError, json.JSONDecodeError):
            meta = {}
        if meta.get("fingerprint") not in (None, cfg.fingerprint()):
            raise InputError(f"the study in {str(out)!r} was started with other settings; resume it with "
                             "the same study file and options, or choose another --out")
    # A killed run may have left a half line at the end: cut it so appends start on a fresh line.
    path = out / RESULTS
    if path.is_file():
        data = path.read_bytes()
        if data and not data.endswith(b"\n"):
            path.write_bytes(data[: data.rfind(b"\n") + 1])
    return {r["key"] for r in existing}, existing


def run_study(cfg: StudyConfig, out: str | Path, *, workers: int = 1, scheduler: str | None = None,
              resume: bool = False, overwrite: bool = False, bar: bool = True) -> list[dict]:
    """Run (or complete, or with ``overwrite`` run again) a study into ``out``; return all its records,
    sorted by key."""
    from .choose import choose_beta

    out = Path(out)
    cfg = cfg.__class__(**{**cfg.__dict__, "extra": {**cfg.extra, "out": str(out)}})
    if resume and overwrite:
        raise InputError("--resume and --overwrite contradict each other; choose one")
    done, records = _open_results(out, cfg, resume, overwrite)
    meta = {"fingerprint": cfg.fingerprint(), "config": cfg.to_json(relative_to=out.resolve())}
    (out / META).write_text(json.dumps(meta, indent=2, default=str) + "\n")

    def run_phase(tasks: list[Task], desc: str) -> None:
        todo = [t for t in tasks if t.key not in done]
        if not todo:
            return
        with (out / RESULTS).open("a", encoding="utf-8") as fh, _progress(len(todo), desc, bar) as pbar:
            for rec in execute(todo, workers, scheduler):
                fh.write(json.dumps(rec) + "\n")
                fh.flush()
                records.append(rec)
                done.add(rec["key"])
                pbar.update(1)

    run_phase(sweep_tasks(cfg), "beta sweep (IPL)")
    beta = cfg.beta if cfg.beta is not None else choose_beta(records, cfg)
    run_phase(main_tasks(cfg, beta), "episodes")
    meta["beta"] = beta
    (out / META).write_text(json.dumps(meta, indent=2, default=str) + "\n")
    return sorted(records, key=lambda r: r["key"])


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
