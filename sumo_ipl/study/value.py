"""Check (c) of docs/human_model.md, by episodes: what knowing the intention is worth in a scenario.

Before a study asks whether exploring pays, a world must let knowing the intention pay at all. For
every setting, ``runs`` paired runs (run r: seed ``seed + r``, the human aggressive on even runs and
conservative on odd ones, so both are met equally often) of three planners with the same look-ahead:

- ``myopic``: the mean MDP of its current belief (eq. 4 with beta = 0);
- ``oracle-myopic``: the belief fixed to the true intention (the upper bound of what exploring can gain);
- ``prior-myopic``: the belief never leaves the prior (what updating the belief adds).

It reports, over the runs where all three reached the goal: the value of perfect information
VPI = T(myopic) - T(oracle-myopic) with its 95 % t-interval, what updating is worth
T(prior-myopic) - T(myopic), oracle-myopic's mean T(goal) against each intention (the stake: what
the intention changes for a robot that knows it), and the share of runs over at the first decision.
The target (issue 9): VPI of at least :data:`VPI_TARGET_S` in every safe setting.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy import stats

from .. import cosim
from ..human import make_human
from ..planning import make_planner
from ..scenario import Scenario
from ..sumo import Sumo

PLANNERS = ("myopic", "oracle-myopic", "prior-myopic")
VPI_TARGET_S = 1.5


@dataclass(frozen=True)
class ValueResult:
    """One scenario and setting."""

    scenario: str
    setting: str
    human: str
    runs: int
    pairs: int  # runs where all three planners reached the goal
    myopic_s: float
    oracle_s: float
    prior_s: float
    vpi_s: float
    vpi_half_s: float  # half-width of the 95 % t-interval
    updating_s: float
    updating_half_s: float
    oracle_aggressive_s: float
    oracle_conservative_s: float
    first_decision_share: float  # runs of any planner that ended at the first decision

    @property
    def ok(self) -> bool:
        """Only a safe setting has a target: there knowing must be worth at least VPI_TARGET_S."""
        return self.setting != "safe" or self.vpi_s >= VPI_TARGET_S


def _mean_half(d: np.ndarray) -> tuple[float, float]:
    if len(d) < 2:
        return (float(d.mean()) if len(d) else math.nan), math.nan
    return float(d.mean()), float(stats.t.ppf(0.975, len(d) - 1) * d.std(ddof=1) / math.sqrt(len(d)))


def value_of_information(sc: Scenario, models_dir: str | Path, human: str = "participant", runs: int = 40,
                         seed: int = 0, settings: tuple[str, ...] = ("safe", "unsafe"), sim: Sumo | None = None,
                         progress=None) -> list[ValueResult]:
    """The figures of the module docstring for every setting of ``sc``."""
    sim = sim or Sumo()
    out = []
    for setting in settings:
        t = {p: np.full(runs, np.nan) for p in PLANNERS}
        first = 0
        intentions = [("aggressive", "conservative")[r % 2] for r in range(runs)]
        for name in PLANNERS:
            for r in range(runs):
                ep = cosim.run_episode(sc, make_planner(name, models_dir=models_dir), make_human(human),
                                       setting=setting, intention=intentions[r], seed=seed + r, sim=sim)
                if ep.outcome == "goal":
                    t[name][r] = ep.metrics.t_goal_s
                first += int(ep.trace["decision"].iloc[-1] == 0)
                if progress is not None:
                    progress.update(1)
        both = np.all([np.isfinite(t[p]) for p in PLANNERS], axis=0)
        vpi, vpi_half = _mean_half(t["myopic"][both] - t["oracle-myopic"][both])
        upd, upd_half = _mean_half(t["prior-myopic"][both] - t["myopic"][both])
        by = {i: t["oracle-myopic"][both & (np.array(intentions) == i)] for i in ("aggressive", "conservative")}
        out.append(ValueResult(
            sc.name, setting, human, runs, int(both.sum()),
            *(float(t[p][both].mean()) if both.any() else math.nan for p in PLANNERS),
            vpi, vpi_half, upd, upd_half,
            *(float(v.mean()) if len(v) else math.nan for v in by.values()),
            first / (runs * len(PLANNERS))))
    return out


def report(results: list[ValueResult]) -> str:
    """The figures as a plain-text table, with the safe settings' verdicts."""
    lines = [f"{'scenario':13s} {'setting':7s} {'human':11s} | pairs | T myopic / oracle / prior [s] | "
             f"VPI [s] (95 % CI)     | updating worth [s] | oracle aggr / cons [s] | first decision | "
             f"VPI >= {VPI_TARGET_S} s"]
    for r in results:
        verdict = ("pass" if r.ok else "FAIL") if r.setting == "safe" else "-"
        lines.append(
            f"{r.scenario:13s} {r.setting:7s} {r.human:11s} | {r.pairs:5d} | "
            f"{r.myopic_s:6.2f} / {r.oracle_s:6.2f} / {r.prior_s:6.2f} | "
            f"{r.vpi_s:+5.2f} ({r.vpi_s - r.vpi_half_s:+5.2f} to {r.vpi_s + r.vpi_half_s:+5.2f}) | "
            f"{r.updating_s:+5.2f} +- {r.updating_half_s:4.2f}      | {r.oracle_aggressive_s:6.2f} / "
            f"{r.oracle_conservative_s:6.2f}        | {r.first_decision_share:14.2f} | {verdict}")
    return "\n".join(lines)
