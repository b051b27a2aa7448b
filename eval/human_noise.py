"""How jerky is each human, and how persistent? Mean |change of a_H| between consecutive decisions [m/s^2], in SUMO.

The learned table human with independent draws (correlation 0), with the AR(1) correlation 0.8 per decision
(``table-80``, the shipped value before training fitted one) and with the one training fitted (``table``),
beside the live participants it was learned from. Episodes: heuristic-2 against each human, both
settings, ``--runs`` seeds per scenario.

Then what the demonstrations say of the correlation, per scenario (no SUMO): the mean log-likelihood [nats
per decision] of the held-out interactions' classes under the table driver's class draw (inverse CDF at
Phi(z_t), z an AR(1) process with correlation rho; the cells' own probabilities, which already hold the
human's last k = 2 classes) at rho = 0, 0.8 and the fitted (best) rho, as training computed it
(``correlation`` in the policy sidecar, sumo_ipl.demos.persistence); and the lag-1 correlation of the
GP's standardised residuals (a_H - mean) / std over consecutive decisions on the approach, per intention.

And over several decisions, in closed loop: the demonstrated humans' streaks of the decelerate class on the
approach (mean length of a run of consecutive decelerate decisions, and the share of runs of 3 or more)
beside the table human's at several rho and at the fitted one, driven in the demonstrations' own setup
(the expert robot, safe and unsafe by turns, both intentions, ``--streak-episodes`` per intention and rho).

    python eval/human_noise.py --runs 40 [--streak-episodes 60]
"""

from __future__ import annotations

import argparse

import numpy as np
import pandas as pd

from sumo_ipl import cosim
from sumo_ipl.demos import schema
from sumo_ipl.demos.collect import episode_rows
from sumo_ipl.demos.expert import ExpertPlanner
from sumo_ipl.intention.bins import Bins
from sumo_ipl.demos.train import design
from sumo_ipl.intention.tables import is_past
from sumo_ipl.world import scenario
from sumo_ipl.humans import make_human
from sumo_ipl.humans.learned import TableHuman, gp_for, policy_for
from sumo_ipl.planners import make_planner
from sumo_ipl.world.state import INTENTIONS
from sumo_ipl.world.sumo import Sumo


def jerk(ep, spd: int) -> list[float]:
    a = ep.trace.loc[ep.trace["step"] % spd == 0, "a_H_mps2"].dropna().to_numpy()
    return list(np.abs(np.diff(a)))


STREAMS = ("routes/intersection_platoon.scenario.toml", "routes/lane_merge_dense.scenario.toml")


def _consecutive(d: pd.DataFrame) -> np.ndarray:
    """Indices i of rows whose next row is the same interaction's next decision."""
    ep, dec = d.groupby(schema.interaction_keys(d), sort=False).ngroup().to_numpy(), d["decision"].to_numpy()
    return np.flatnonzero((ep[1:] == ep[:-1]) & (dec[1:] == dec[:-1] + 1))


def gp_residual_lag1(d: pd.DataFrame, sc) -> dict[str, float]:
    """Lag-1 correlation of the GP's standardised residuals on the approach, per intention."""
    models, meta = gp_for(sc)
    out = {}
    for intention, gp in models.items():
        rows = d[d["intention"] == intention].reset_index(drop=True)
        X, y = design(rows, int(meta["k"]))
        mean, std = gp.predict(X)
        z = (y - mean) / std
        # (on the approach, the human's own answers: not held back by the car ahead)
        approach = ~is_past(rows["d_H_m"].to_numpy(float), rows["d_R_m"].to_numpy(float)) & schema.answers(rows)
        i = _consecutive(rows)
        i = i[approach[i] & approach[i + 1]]
        out[intention] = float(np.corrcoef(z[i], z[i + 1])[0, 1])
    return out


STREAK_RHOS = (0.0, 0.4, 0.6, 0.8, 0.9)


def decelerate_runs(frames) -> np.ndarray:
    """Lengths of the runs of consecutive decelerate decisions of a human on the approach, over
    demonstration-like rows (one frame per interaction); a period in which the car ahead held the human
    back (``held``) breaks a run."""
    bins, runs = Bins(), []
    for d in frames:
        approach = ~is_past(d["d_H_m"].to_numpy(float), d["d_R_m"].to_numpy(float))
        c = np.where(schema.answers(d), bins.accel_bin(d["a_H_mps2"].to_numpy(float)), -1)[approach]
        edges = np.diff(np.r_[0, (c == 0).astype(int), 0])
        runs += list(np.flatnonzero(edges == -1) - np.flatnonzero(edges == 1))
    return np.asarray(runs)


def table_streaks(sc, rho: float | None, episodes: int, sim) -> np.ndarray:
    """decelerate_runs of the table human (correlation ``rho``; None: the fitted one) against the
    demonstrations' expert."""
    rng, frames = np.random.default_rng(7), []
    for k in range(episodes):
        for intention in INTENTIONS:
            ep = cosim.run_episode(sc, ExpertPlanner(), TableHuman(correlation=rho), setting=("safe", "unsafe")[k % 2],
                                   intention=intention, seed=int(rng.integers(2**31)), sim=sim)
            frames += [episode_rows(ep, sc, i) for i in range(len(sc.pairs))]
    return decelerate_runs(frames)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=40)
    ap.add_argument("--streak-episodes", type=int, default=60)
    args = ap.parse_args()
    sim = Sumo()
    humans = {"table, independent (rho 0)": lambda: TableHuman(correlation=0.0),
              "table, AR(1) (rho 0.8)": lambda: TableHuman(correlation=0.8),
              "table (fitted rho)": lambda: TableHuman(),
              "participant": lambda: make_human("participant")}
    print(f"{'scenario':13s} " + "  ".join(f"{h:>28s}" for h in humans))
    for name in ("intersection", "lane_merge", "lane_switch"):
        sc = scenario.load(f"networks/{name}.net.xml")
        cells = []
        for make in humans.values():
            d = []
            for setting in ("safe", "unsafe"):
                for s in range(args.runs):
                    d += jerk(cosim.run_episode(sc, make_planner("heuristic-2"), make(), setting=setting,
                                                seed=s, sim=sim), sc.steps_per_decision)
            cells.append(f"{np.mean(d):28.2f}")
        print(f"{name:13s} " + "  ".join(cells))
    print(f"\n{'scenario':22s} | held-out sequence log-likelihood [nats per decision]: rho 0 | rho 0.8 | "
          "fitted rho | GP residuals' lag-1 correlation: aggressive / conservative")
    for spec in ("intersection", "lane_merge", "lane_switch") + STREAMS:
        sc = scenario.resolve(spec)
        d = pd.read_parquet(sc.models_dir.parent / "data" / f"{sc.model_name}.demos.parquet")
        d = schema.with_history(d, policy_for(sc).bins.history_len).sort_values([*schema.INTERACTION, "decision"])
        fit = policy_for(sc).meta.get("correlation")
        if fit is None:
            raise SystemExit(f"{sc.model_name}: its policy table has no fitted correlation; retrain it")
        ll = dict(zip(fit["rhos"], fit["loglik_per_decision"]))
        r = gp_residual_lag1(d, sc)
        print(f"{sc.model_name:22s} | {ll[0.0]:.4f} | {ll[0.8]:.4f} | {fit['rho']:.2f} ({ll[fit['rho']]:.4f}) | "
              f"{r['aggressive']:+.3f} / {r['conservative']:+.3f}")
    print(f"\n{'scenario':22s} | decelerate streaks: mean length, share >= 3 -- demonstrations | "
          + " | ".join(f"table rho {rho}" for rho in STREAK_RHOS) + " | table, fitted rho")
    for spec in ("intersection", "lane_merge", "lane_switch") + STREAMS:
        sc = scenario.resolve(spec)
        demos = pd.read_parquet(sc.models_dir.parent / "data" / f"{sc.model_name}.demos.parquet")
        cells = [decelerate_runs(g for _, g in demos.groupby(schema.INTERACTION))]
        cells += [table_streaks(sc, rho, args.streak_episodes, sim) for rho in STREAK_RHOS + (None,)]
        print(f"{sc.model_name:22s} | " + " | ".join(f"{r.mean():.2f}, {(r >= 3).mean():.2f}" for r in cells))


if __name__ == "__main__":
    main()
