"""Benchmark: the co-simulation's own cost per SUMO step, and heuristic episodes per second on one core.

    python eval/bench_cosim.py [--episodes N] [--repeats R] [--background N]

Runs heuristic-2 episodes against the SUMO-driven human over all three scenarios and both
settings, reusing one SUMO process (``simulation.load`` per episode). ``--background N`` runs the
intersection alone with N more SUMO-driven cars in its route file (inserted at 0 s, spread over the
two roads leaving the junction ahead of the ego and the human, and two routes into the junction that
turn away from both): the cost of reading and recording background traffic. It separates the time inside
libsumo (``simulationStep``, ``load``) from everything else the loop does (observing, planning,
applying actions, recording, the TMTC of the trace), and reports medians over the repeats.
The last line holds the figures as key=value.

"ours" is everything ``run_episode`` (and making its planner and human) takes besides those two
libsumo calls, divided by the SUMO steps: the per-step loop (the cars' subscription results, the
other libsumo calls, the planner's decisions, the actions, the recorder) and what an episode does
once (inserting the cars, the random streams, the TMTC columns, the trace's DataFrame), the latter
spread over an episode's ~115 steps (~200 with ``--background``). It is timed as it runs, between
SUMO's steps, whose work evicts ours from the CPU caches: the per-episode parts take about 1.5 times
as long as when timed alone on a warm cache. ``planner_us_per_step`` is the part of "ours" inside the
planner's ``plan()`` (the trace's ``plan_time_s``, per SUMO step): a planner's cost, not the
co-simulation's, shown so the two can be told apart.
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import tempfile
import time
from pathlib import Path

from sumo_ipl import cosim
from sumo_ipl.world import scenario
from sumo_ipl.humans import make_human
from sumo_ipl.planners import make_planner
from sumo_ipl.world.sumo import Sumo

ROOT = Path(__file__).resolve().parent.parent


def one_batch(scenarios, n_episodes: int, seed0: int) -> dict:
    sim = Sumo()
    sim.step_time_s = sim.load_time_s = 0.0
    sim.steps = 0
    plan_s = 0.0
    t0 = time.perf_counter()
    for i in range(n_episodes):
        sc = scenarios[i % len(scenarios)]
        ep = cosim.run_episode(sc, make_planner("heuristic-2"), make_human("sumo"),
                               setting=("safe", "unsafe")[(i // len(scenarios)) % 2], seed=seed0 + i, sim=sim)
        plan_s += float(ep.trace["plan_time_s"].sum())
    wall = time.perf_counter() - t0
    ours = wall - sim.step_time_s - sim.load_time_s
    return {"wall_s": wall, "episodes_per_s": n_episodes / wall, "steps": sim.steps,
            "overhead_us_per_step": 1e6 * ours / sim.steps,
            "planner_us_per_step": 1e6 * plan_s / sim.steps,
            "sumo_step_us": 1e6 * sim.step_time_s / sim.steps,
            "load_ms_per_episode": 1e3 * sim.load_time_s / n_episodes}


#: (edges, how far along the first edge the cars start [m]) of the background routes of the intersection
BACKGROUND_ROUTES = (("C2E", 5.0), ("C2N", 5.0), ("E2C C2W", 5.0), ("N2C C2W", 5.0))


def background_routes(n: int, folder: Path) -> Path:
    """The intersection's route file with ``n`` more cars on :data:`BACKGROUND_ROUTES`."""
    per_route = math.ceil(n / len(BACKGROUND_ROUTES))
    spacing = 85.0 / max(per_route, 1)  # spread along the ~95 m of each first edge
    lines = [f'    <route id="bg{i}" edges="{edges}"/>' for i, (edges, _) in enumerate(BACKGROUND_ROUTES)]
    for k in range(n):
        r = k % len(BACKGROUND_ROUTES)
        pos = BACKGROUND_ROUTES[r][1] + spacing * (k // len(BACKGROUND_ROUTES))
        lines.append(f'    <vehicle id="bg.{k}" type="ego" route="bg{r}" depart="0" departPos="{pos:.1f}" '
                     'departSpeed="max"/>')
    src = (ROOT / "routes" / "intersection.rou.xml").read_text()
    out = folder / "intersection_background.rou.xml"
    out.write_text(src.replace("</routes>", "\n".join(lines) + "\n</routes>"))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=300, help="episodes per repeat (default 300)")
    ap.add_argument("--repeats", type=int, default=5, help="repeats; medians are reported (default 5)")
    ap.add_argument("--background", type=int, default=0, metavar="N",
                    help="run the intersection alone with N SUMO-driven background cars (default 0: the three "
                         "scenarios with their two cars)")
    args = ap.parse_args()
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})  # one core
    if args.background:
        tmp = tempfile.TemporaryDirectory(prefix="bench-cosim-")
        routes = background_routes(args.background, Path(tmp.name))
        scenarios = [scenario.load(ROOT / "networks" / "intersection.net.xml", routes=routes)]
        print(f"intersection with {args.background} background cars")
    else:
        scenarios = [scenario.load(ROOT / "networks" / f"{n}.net.xml")
                     for n in ("intersection", "lane_merge", "lane_switch")]
    one_batch(scenarios, 6, 10_000)  # warm-up: start SUMO, fill caches
    runs = []
    for r in range(args.repeats):
        res = one_batch(scenarios, args.episodes, 1000 * r)
        runs.append(res)
        print(f"repeat {r}: {res['episodes_per_s']:.1f} episodes/s, {res['steps'] / args.episodes:.0f} steps/episode, "
              f"ours {res['overhead_us_per_step']:.1f} us/step (of it heuristic-2's plan() "
              f"{res['planner_us_per_step']:.1f}), simulationStep {res['sumo_step_us']:.1f} us/step, "
              f"load {res['load_ms_per_episode']:.2f} ms/episode")
    med = {k: statistics.median(r[k] for r in runs) for k in runs[0]}
    print(f"median over {args.repeats} repeats of {args.episodes} episodes (one core):")
    print(" ".join(f"{k}={med[k]:.2f}" for k in ("episodes_per_s", "overhead_us_per_step", "planner_us_per_step",
                                                 "sumo_step_us", "load_ms_per_episode")) +
          f" ratio_overhead_to_step={med['overhead_us_per_step'] / med['sumo_step_us']:.2f}")


if __name__ == "__main__":
    main()
