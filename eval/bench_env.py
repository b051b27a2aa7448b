"""Benchmark: ``env.step`` of our Gymnasium environments beside HighwayEnv's ``intersection-v0``, on one core.

    taskset -c 0 python eval/bench_env.py [--steps N] [--highway-steps N] [--highway-venv DIR]

Times each ``env.step`` (one decision; the policy's choice and every ``reset`` are outside the timing)
of ``gymnasium.make("sumo_ipl/<scenario>-v0")`` under uniformly random actions (seeded), episode after
episode, and prints median, 99th percentile and steps per second (the mean's inverse) per scenario.
Then the same for HighwayEnv's ``intersection-v0`` (``highway-env`` from PyPI, pinned), in the same run
but in a virtual environment of its own, so that it never becomes a dependency of ours: it is made once
under ``--highway-venv`` (default ``~/.cache/sumo-ipl/highway-venv``) and the timing snippet runs in it
as a subprocess (with the same CPU affinity). Both are made through ``gymnasium.make``, wrappers and all,
as a user gets them, and with their default configurations.

The two steps do not cover the same simulated time: ours is one decision period (0.5 s: 5 SUMO steps
of 0.1 s), HighwayEnv's default ``policy_frequency`` 1 Hz makes one step 1 s (15 steps at 15 Hz), with
about ten IDM cars around the ego against our two cars. Both figures are printed: per ``env.step`` (what
a learner waits for) and per simulated second. The last line holds the figures as key=value.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
import warnings
from pathlib import Path

import gymnasium
import numpy as np

import sumo_ipl.envs  # noqa: F401  (registers the ids)

HIGHWAY_ENV = "highway-env==1.12.1"
DEFAULT_VENV = Path.home() / ".cache" / "sumo-ipl" / "highway-venv"
SCENARIOS = ("intersection", "lane_merge", "lane_switch")

#: Run inside the highway venv: time env.step of intersection-v0 under random actions; print JSON.
HIGHWAY_SNIPPET = r"""
import json, sys, time, warnings
warnings.filterwarnings("ignore")
import gymnasium, highway_env  # noqa: F401
n, seed = int(sys.argv[1]), int(sys.argv[2])
env = gymnasium.make("intersection-v0")
env.action_space.seed(seed)
env.reset(seed=seed)
cfg = env.unwrapped.config
times, episode = [], 0
for _ in range(5):  # warm-up
    if any(env.step(env.action_space.sample())[2:4]):
        env.reset(seed=seed + 1000)
while len(times) < n:
    a = env.action_space.sample()
    t0 = time.perf_counter()
    _, _, terminated, truncated, _ = env.step(a)
    times.append(time.perf_counter() - t0)
    if terminated or truncated:
        episode += 1
        env.reset(seed=seed + episode)
print(json.dumps({"times": times, "simulated_s": 1.0 / cfg["policy_frequency"],
                  "version": __import__("importlib.metadata").metadata.version("highway-env")}))
"""


def ensure_highway_venv(venv: Path) -> Path:
    """The venv's python, with highway-env installed (made on first use)."""
    python = venv / "bin" / "python"
    if python.is_file() and subprocess.run([str(python), "-c", "import highway_env"],
                                           capture_output=True).returncode == 0:
        return python
    print(f"making {venv} with {HIGHWAY_ENV} (once; later runs reuse it) ...", flush=True)
    venv.parent.mkdir(parents=True, exist_ok=True)
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    subprocess.run([str(python), "-m", "pip", "install", "-q", HIGHWAY_ENV], check=True)
    return python


def time_ours(name: str, n: int, seed: int) -> tuple[list[float], list[float]]:
    """Seconds of each of ``n`` env.step calls of sumo_ipl/<name>-v0 under random actions, and of those
    that ended an episode (they also build the episode's trace and its metrics for ``info``)."""
    env = gymnasium.make(f"sumo_ipl/{name}-v0")
    env.action_space.seed(seed)
    env.reset(seed=seed)
    times: list[float] = []
    ends: list[float] = []
    episode = 0
    for _ in range(5):  # warm-up
        if any(env.step(env.action_space.sample())[2:4]):
            env.reset(seed=seed + 1000)
    while len(times) < n:
        a = env.action_space.sample()
        t0 = time.perf_counter()
        _, _, terminated, truncated, _ = env.step(a)
        times.append(time.perf_counter() - t0)
        if terminated or truncated:
            ends.append(times[-1])
            episode += 1
            env.reset(seed=seed + episode)
    env.close()
    return times, ends


def time_highway(python: Path, n: int, seed: int) -> dict:
    run = subprocess.run([str(python), "-c", HIGHWAY_SNIPPET, str(n), str(seed)], capture_output=True, text=True)
    if run.returncode:
        sys.exit(f"HighwayEnv's timing failed in {python}: {run.stderr.strip().splitlines()[-1:]}; "
                 "remove that venv to have it made again")
    return json.loads(run.stdout.strip().splitlines()[-1])


def summary(times: list[float], simulated_s: float) -> dict:
    ms = sorted(1e3 * t for t in times)
    return {"median_ms": statistics.median(ms), "p99_ms": float(np.percentile(ms, 99)),
            "steps_per_s": len(ms) / (sum(ms) / 1e3), "simulated_s_per_step": simulated_s,
            "sim_s_per_wall_s": simulated_s * len(ms) / (sum(ms) / 1e3)}


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=3000, help="timed env.step calls per scenario of ours (default 3000)")
    ap.add_argument("--highway-steps", type=int, default=300, help="timed env.step calls of HighwayEnv (default 300)")
    ap.add_argument("--highway-venv", type=Path, default=DEFAULT_VENV,
                    help=f"HighwayEnv's venv, made there if missing (default {DEFAULT_VENV})")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    warnings.filterwarnings("ignore")
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    if cores != 1:
        print(f"note: {cores} cores available; run under `taskset -c 0` for the one-core figure")
    python = ensure_highway_venv(args.highway_venv)
    load0 = os.getloadavg()[0]

    rows, ends = {}, {}
    for name in SCENARIOS:
        times, ends[name] = time_ours(name, args.steps, args.seed)
        env = gymnasium.make(f"sumo_ipl/{name}-v0")
        rows[f"sumo_ipl/{name}-v0"] = summary(times, env.unwrapped.scenario.decision_period_s)
        env.close()
    hw = time_highway(python, args.highway_steps, args.seed)
    rows[f"highway-env {hw['version']} intersection-v0"] = summary(hw["times"], hw["simulated_s"])

    print(f"load average {load0:.1f} before, {os.getloadavg()[0]:.1f} after (other work on the core slows both)")
    print(f"{'env':<36} {'median ms':>10} {'p99 ms':>8} {'steps/s':>9} {'sim s/step':>10} {'sim s per s':>12}")
    for label, r in rows.items():
        print(f"{label:<36} {r['median_ms']:>10.3f} {r['p99_ms']:>8.3f} {r['steps_per_s']:>9.0f} "
              f"{r['simulated_s_per_step']:>10.1f} {r['sim_s_per_wall_s']:>12.0f}")
    print("an episode's last env.step also builds its trace and metrics: median "
          + ", ".join(f"{n} {1e3 * statistics.median(e):.2f} ms ({len(e)} episodes)" for n, e in ends.items()))
    ours, theirs = rows["sumo_ipl/intersection-v0"], rows[f"highway-env {hw['version']} intersection-v0"]
    ratio_step = theirs["median_ms"] / ours["median_ms"]
    ratio_sim = ours["sim_s_per_wall_s"] / theirs["sim_s_per_wall_s"]
    print(f"intersection-v0: ours is {ratio_step:.1f}x faster per env.step (median), "
          f"{ratio_sim:.1f}x per simulated second")
    print(f"ours_median_ms={ours['median_ms']:.4f} ours_p99_ms={ours['p99_ms']:.4f} "
          f"ours_steps_per_s={ours['steps_per_s']:.0f} highway_median_ms={theirs['median_ms']:.4f} "
          f"highway_p99_ms={theirs['p99_ms']:.4f} highway_steps_per_s={theirs['steps_per_s']:.0f} "
          f"ratio_per_step={ratio_step:.2f} ratio_per_simulated_s={ratio_sim:.2f}")


if __name__ == "__main__":
    main()
