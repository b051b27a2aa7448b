"""Benchmark: the per-episode cost of TMTC, along the heading (tmtc_s) and along the paths (what the
co-simulation records), on real traces of the shipped scenarios and of a left turn.

    python eval/bench_tmtc.py [--episodes N] [--repeats R]

Runs heuristic-2 against the SUMO-driven human (intersection, lane-merge, lane-switch, both
settings) and keep-speed encounters on a left-turn network built with netconvert, then times
``metrics.tmtc_series`` on each trace without and with the scenario's tracks. Prints medians per
scenario (ms per episode, and per 100 rows) and the ratio; the last line holds them as key=value.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import sumo as sumo_pkg

from sumo_ipl import cosim

from sumo_ipl.cosim import metrics
from sumo_ipl.world import scenario
from sumo_ipl.humans import make_human
from sumo_ipl.planners import make_planner
from sumo_ipl.world.scenario import InitialState
from sumo_ipl.world.sumo import Sumo

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))
from test_ssm import EDGES, NODES  # noqa: E402  (the left-turn network the SSM test builds)


def left_turn(tmp: Path) -> scenario.Scenario:
    (tmp / "networks").mkdir()
    (tmp / "routes").mkdir()
    (tmp / "lt.nod.xml").write_text(NODES)
    (tmp / "lt.edg.xml").write_text(EDGES)
    subprocess.run([str(Path(sumo_pkg.SUMO_HOME) / "bin" / "netconvert"), "-n", str(tmp / "lt.nod.xml"), "-e",
                    str(tmp / "lt.edg.xml"), "-o", str(tmp / "networks" / "left_turn.net.xml"),
                    "--offset.disable-normalization", "--no-turnarounds", "--default.lanewidth", "3.2"],
                   check=True, capture_output=True)
    routes = (ROOT / "routes" / "intersection.rou.xml").read_text()
    (tmp / "routes" / "left_turn.rou.xml").write_text(
        routes.replace('edges="W2C C2E"', 'edges="W2C C2N"').replace('edges="S2C C2N"', 'edges="E2C C2W"'))
    desc = (ROOT / "routes" / "intersection.scenario.toml").read_text().replace("intersection", "left_turn")
    (tmp / "routes" / "left_turn.scenario.toml").write_text(desc.replace("goal_clearance_m = 1.0", "goal_clearance_m = 30.0"))
    return scenario.load(tmp / "networks" / "left_turn.net.xml")


def traces(sc, n: int, sim: Sumo, keep: bool):
    from conftest import KeepPlanner

    out = []
    for i in range(n):
        if keep:
            init = InitialState(15.0 + i % 10, 3.0 + i % 4, 15.0 + (3 * i) % 15, 3.0 + (i // 3) % 4)
            ep = cosim.run_episode(sc, KeepPlanner(), make_human("constant"), initial=init, seed=i, sim=sim)
        else:
            ep = cosim.run_episode(sc, make_planner("heuristic-2"), make_human("sumo"),
                                   setting=("safe", "unsafe")[i % 2], seed=i, sim=sim)
        out.append(ep.trace)
    return out


def time_ms(trs, tracks, repeats: int) -> list[float]:
    per_episode = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for tr in trs:
            metrics.tmtc_series(tr, tracks)
        per_episode.append(1e3 * (time.perf_counter() - t0) / len(trs))
    return per_episode


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=40, help="traces per scenario (default 40)")
    ap.add_argument("--repeats", type=int, default=5, help="repeats; medians are reported (default 5)")
    args = ap.parse_args()
    sim = Sumo()
    figures = {}
    with tempfile.TemporaryDirectory() as tmp:
        cases = {n: (scenario.load(ROOT / "networks" / f"{n}.net.xml"), False)
                 for n in ("intersection", "lane_merge", "lane_switch")}
        cases["left_turn"] = (left_turn(Path(tmp)), True)
        for name, (sc, keep) in cases.items():
            trs = traces(sc, args.episodes, sim, keep)
            rows = statistics.mean(len(t) for t in trs)
            heading = statistics.median(time_ms(trs, None, args.repeats))
            path = statistics.median(time_ms(trs, sc.tracks, args.repeats))
            print(f"{name:12s} {rows:5.0f} rows/episode: heading {heading:6.2f} ms, along the paths {path:6.2f} ms "
                  f"per episode ({100 * path / rows:.2f} ms per 100 rows), ratio {path / heading:.1f}")
            figures |= {f"{name}_heading_ms": round(heading, 3), f"{name}_path_ms": round(path, 3)}
    sim.close()
    print(" ".join(f"{k}={v}" for k, v in figures.items()))


if __name__ == "__main__":
    main()
