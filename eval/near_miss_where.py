"""Where do a planner's near-misses happen? The moment of each near-miss episode's least TMTC, classified.

Runs ``--runs`` episodes (seeds 0, 1, ...) of one scenario, planner, human and setting, and for every episode with a
near-miss (least TMTC below 1 s, the evaluator's) takes the SUMO step and the human of the least TMTC over all
humans, and reports there: whether that human is ahead of the ego (nearer its colliding point, d_H < d_R) or behind
it, how far apart the two are along their paths (|d_H - d_R|), whether the ego is still before its point, and
both cars' speeds. Counts by class and the median speeds per
class are printed (a near-miss with a background car only is counted apart), then one ``key=value`` line.
Each episode is a real co-simulation (about 0.1 s)::

    python eval/near_miss_where.py [--scenario routes/lane_merge_dense.scenario.toml] [--planner ipl-g]
                                   [--human table] [--setting unsafe] [--runs 40]
"""

from __future__ import annotations

import argparse
import collections
import sys
from pathlib import Path

import numpy as np

from sumo_ipl import cosim
from sumo_ipl.cosim.metrics import NEAR_MISS_THRESHOLD_S
from sumo_ipl.humans import HUMANS, make_human
from sumo_ipl.planners import PLANNERS
from sumo_ipl.world import scenario
from sumo_ipl.world.state import human_column, human_role
from sumo_ipl.world.sumo import Sumo

ROOT = Path(__file__).resolve().parent.parent


def least_tmtc(trace, n_humans: int) -> tuple[int, int, float]:
    """(row, human index, TMTC [s]) of the least TMTC over every human of a trace."""
    tm = np.stack([trace[human_column("tmtc_s", i)].to_numpy(float) for i in range(n_humans)], axis=1)
    row, human = np.unravel_index(np.nanargmin(tm), tm.shape)
    return int(row), int(human), float(tm[row, human])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="routes/lane_merge_dense.scenario.toml",
                    help="scenario file, network or name (as `sumo-ipl run` takes)")
    ap.add_argument("--planner", default="ipl-g", choices=sorted(PLANNERS))
    ap.add_argument("--human", default="table", choices=sorted(HUMANS))
    ap.add_argument("--setting", default="unsafe", choices=("safe", "unsafe"))
    ap.add_argument("--runs", type=int, default=40)
    args = ap.parse_args(argv)
    spec = ROOT / args.scenario if (ROOT / args.scenario).exists() else args.scenario
    sc = scenario.resolve(spec, networks_dir=ROOT / "networks")
    n = len(sc.pairs)
    sim = Sumo()
    classes: dict[tuple[str, str], list[tuple[float, float, float, float]]] = collections.defaultdict(list)
    near = background = 0
    for seed in range(args.runs):
        ep = cosim.run_episode(sc, PLANNERS[args.planner](), make_human(args.human), setting=args.setting,
                               seed=seed, sim=sim)
        if not ep.metrics.near_miss:
            continue
        near += 1
        row, i, tmtc = least_tmtc(ep.trace, n)
        if not tmtc < NEAR_MISS_THRESHOLD_S:  # the background traffic's (nearest_tmtc_s), not a human's
            background += 1
            continue
        r = ep.trace.iloc[row]
        d_h, d_r = float(r[human_column("d_H_m", i)]), float(r[human_column("d_R_m", i)])
        key = ("human ahead of the ego" if d_h < d_r else "human behind the ego",
               "ego before its point" if d_r > 0 else "ego past its point")
        classes[key].append((tmtc, float(r["ego_speed_mps"]), float(r[f"{human_role(i)}_speed_mps"]), abs(d_h - d_r)))
    print(f"{sc.name}, {args.planner} against {args.human}, {args.setting}: {near} near-misses in {args.runs} runs"
          + (f" ({background} with background traffic only)" if background else ""))
    for key, vals in sorted(classes.items(), key=lambda kv: -len(kv[1])):
        v = np.array(vals)
        print(f"  {key[0]}, {key[1]}: {len(v)}; median TMTC {np.median(v[:, 0]):.2f} s, ego {np.median(v[:, 1]):.1f} "
              f"m/s, human {np.median(v[:, 2]):.1f} m/s, apart {np.median(v[:, 3]):.1f} m "
              f"(at most {v[:, 3].max():.1f})")
    print(f"near_misses={near} background={background} runs={args.runs} " + " ".join(
        f"{k[0].split()[1]}_{k[1].split()[1]}={len(v)}" for k, v in sorted(classes.items())))
    return 0


if __name__ == "__main__":
    sys.exit(main())
