"""How jerky is each human? Mean |change of a_H| between consecutive decisions [m/s^2], in SUMO.

The learned table human with independent draws (correlation 0, the former behaviour) and with the
AR(1) noise (correlation 0.8, the default), beside the live participants it was learned from.
Episodes: heuristic-2 against each human, both settings, ``--runs`` seeds per scenario.

Then what the demonstrations say of the correlation, per scenario (no SUMO): the mean log-likelihood
[nats per decision] of each demonstrated class given the one before, log P(c_t+1 | c_t), under the table
driver's class draw (inverse CDF at Phi(z_t), z an AR(1) process with correlation rho; the cells' own
probabilities, which already hold the human's last k = 2 classes) at rho = 0, 0.8 and the best of a grid;
and the lag-1 correlation of the GP's standardised residuals (a_H - mean) / std over consecutive
decisions on the approach, per intention. A correlation the cells and the GP's history already explain
does not show here; one they miss would.

And over several decisions: the demonstrated humans' streaks of the decelerate class on the approach (mean
length of a run of consecutive decelerate decisions, and the share of runs of 3 or more) beside the table
human's at several rho, driven in the demonstrations' own setup (the expert robot, safe and unsafe by turns,
both intentions, ``--streak-episodes`` per intention and rho).

    python eval/human_noise.py --runs 40 [--streak-episodes 60]
"""

from __future__ import annotations

import argparse

import numpy as np
import pandas as pd
from scipy.stats import multivariate_normal, norm

from sumo_ipl import cosim
from sumo_ipl.demos import schema
from sumo_ipl.demos.collect import episode_rows
from sumo_ipl.demos.expert import ExpertPlanner
from sumo_ipl.intention.bins import Bins
from sumo_ipl.demos.train import design
from sumo_ipl.intention.tables import PolicyTable, is_past
from sumo_ipl.world import scenario
from sumo_ipl.humans import make_human
from sumo_ipl.humans.learned import TableHuman, gp_for, policy_for
from sumo_ipl.planners import make_planner
from sumo_ipl.world.state import INTENTIONS
from sumo_ipl.world.sumo import Sumo


def jerk(ep, spd: int) -> list[float]:
    a = ep.trace.loc[ep.trace["step"] % spd == 0, "a_H_mps2"].dropna().to_numpy()
    return list(np.abs(np.diff(a)))


RHOS = (0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9)
STREAMS = ("routes/intersection_platoon.scenario.toml", "routes/lane_merge_dense.scenario.toml")


def _consecutive(d: pd.DataFrame) -> np.ndarray:
    """Indices i of rows whose next row is the same interaction's next decision."""
    ep, dec = d["episode"].to_numpy(), d["decision"].to_numpy()
    return np.flatnonzero((ep[1:] == ep[:-1]) & (dec[1:] == dec[:-1] + 1))


def pair_loglik(d: pd.DataFrame, table: PolicyTable, rhos=RHOS) -> dict[float, float]:
    """Mean log P(c_t+1 | c_t) of the demonstrated classes under the table driver's AR(1) class draw."""
    b = table.bins
    cell = b.cell(*(d[c].to_numpy(float) for c in schema.STATE_COLUMNS),
                  d[schema.history_columns(b.history_len)].to_numpy(float))
    p = table.probs[[table.intention_index(i) for i in d["intention"]], cell]
    past = is_past(d["d_H_m"].to_numpy(float), d["d_R_m"].to_numpy(float))
    p = np.where(past[:, None], table.past_probs[b.speed_bin(d["v_H_mps"].to_numpy(float))], p)
    c = b.accel_bin(d["a_H_mps2"].to_numpy(float))
    cum = np.concatenate([np.zeros((len(p), 1)), np.cumsum(p, axis=1)], axis=1)
    rows = np.arange(len(p))
    lo, hi = (np.clip(norm.ppf(np.clip(cum[rows, c + k], 0.0, 1.0)), -8.0, 8.0) for k in (0, 1))
    i = _consecutive(d)
    j = i + 1
    marginal = norm.cdf(hi[i]) - norm.cdf(lo[i])
    out = {}
    for rho in rhos:
        cdf = multivariate_normal(mean=[0.0, 0.0], cov=[[1.0, rho], [rho, 1.0]]).cdf
        both = (cdf(np.c_[hi[i], hi[j]]) - cdf(np.c_[lo[i], hi[j]]) - cdf(np.c_[hi[i], lo[j]])
                + cdf(np.c_[lo[i], lo[j]]))
        out[rho] = float(np.mean(np.log(np.maximum(both, 1e-300)) - np.log(np.maximum(marginal, 1e-300))))
    return out


def gp_residual_lag1(d: pd.DataFrame, sc) -> dict[str, float]:
    """Lag-1 correlation of the GP's standardised residuals on the approach, per intention."""
    models, meta = gp_for(sc)
    out = {}
    for intention, gp in models.items():
        rows = d[d["intention"] == intention].reset_index(drop=True)
        X, y = design(rows, int(meta["k"]))
        mean, std = gp.predict(X)
        z = (y - mean) / std
        approach = ~is_past(rows["d_H_m"].to_numpy(float), rows["d_R_m"].to_numpy(float))
        i = _consecutive(rows)
        i = i[approach[i] & approach[i + 1]]
        out[intention] = float(np.corrcoef(z[i], z[i + 1])[0, 1])
    return out


STREAK_RHOS = (0.0, 0.4, 0.6, 0.8, 0.9)


def decelerate_runs(frames) -> np.ndarray:
    """Lengths of the runs of consecutive decelerate decisions of the first human on the approach, over
    demonstration-like rows (one frame per interaction)."""
    bins, runs = Bins(), []
    for d in frames:
        c = bins.accel_bin(d.loc[~is_past(d["d_H_m"].to_numpy(float), d["d_R_m"].to_numpy(float)),
                                 "a_H_mps2"].to_numpy(float))
        edges = np.diff(np.r_[0, (c == 0).astype(int), 0])
        runs += list(np.flatnonzero(edges == -1) - np.flatnonzero(edges == 1))
    return np.asarray(runs)


def table_streaks(sc, rho: float, episodes: int, sim) -> np.ndarray:
    """decelerate_runs of the table human (correlation ``rho``) against the demonstrations' expert."""
    rng, frames = np.random.default_rng(7), []
    for k in range(episodes):
        for intention in INTENTIONS:
            ep = cosim.run_episode(sc, ExpertPlanner(), TableHuman(correlation=rho), setting=("safe", "unsafe")[k % 2],
                                   intention=intention, seed=int(rng.integers(2**31)), sim=sim)
            frames.append(episode_rows(ep, sc))
    return decelerate_runs(frames)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=40)
    ap.add_argument("--streak-episodes", type=int, default=60)
    args = ap.parse_args()
    sim = Sumo()
    humans = {"table, independent (rho 0)": lambda: TableHuman(correlation=0.0),
              "table, AR(1) (rho 0.8)": lambda: TableHuman(),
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
    print(f"\n{'scenario':22s} | log P(c_t+1 | c_t) [nats]: rho 0 | rho 0.8 | best rho | GP residuals' lag-1 "
          "correlation: aggressive / conservative")
    for spec in ("intersection", "lane_merge", "lane_switch") + STREAMS:
        sc = scenario.resolve(spec)
        d = pd.read_parquet(sc.models_dir.parent / "data" / f"{sc.model_name}.demos.parquet")
        d = schema.with_history(d, policy_for(sc).bins.history_len).sort_values(["episode", "decision"])
        ll = pair_loglik(d.reset_index(drop=True), policy_for(sc))
        best = max(ll, key=ll.get)
        r = gp_residual_lag1(d, sc)
        print(f"{sc.model_name:22s} | {ll[0.0]:.4f} | {ll[0.8]:.4f} | {best:.1f} ({ll[best]:.4f}) | "
              f"{r['aggressive']:+.3f} / {r['conservative']:+.3f}")
    print(f"\n{'scenario':22s} | decelerate streaks: mean length, share >= 3 -- demonstrations | "
          + " | ".join(f"table rho {rho}" for rho in STREAK_RHOS))
    for spec in ("intersection", "lane_merge", "lane_switch") + STREAMS:
        sc = scenario.resolve(spec)
        demos = pd.read_parquet(sc.models_dir.parent / "data" / f"{sc.model_name}.demos.parquet")
        cells = [decelerate_runs(g for _, g in demos.groupby("episode"))]
        cells += [table_streaks(sc, rho, args.streak_episodes, sim) for rho in STREAK_RHOS]
        print(f"{sc.model_name:22s} | " + " | ".join(f"{r.mean():.2f}, {(r >= 3).mean():.2f}" for r in cells))


if __name__ == "__main__":
    main()
