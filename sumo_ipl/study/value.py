"""Check (c) of docs/human_model.md, by episodes: what knowing the intention is worth in a scenario.

Before a study asks whether exploring pays, a world must let knowing the intention pay at all. For
every setting, ``runs`` paired runs (run r: seed ``seed + r``, the human aggressive on even runs and
conservative on odd ones, so both are met equally often) of three planners with the same look-ahead:

- ``myopic``: the mean MDP of its current belief (eq. 4 with beta = 0);
- ``oracle-myopic``: the belief fixed to the true intention (the upper bound of what exploring can gain);
- ``prior-myopic``: the belief never leaves the prior (what updating the belief adds).

It reports, each difference over the runs where both of its planners reached the goal (as the study's
report pairs them): the value of perfect information VPI = T(myopic) - T(oracle-myopic) with its 95 %
t-interval, what updating is worth T(prior-myopic) - T(myopic), oracle-myopic's mean T(goal) against
each intention (the stake: what the intention changes for a robot that knows it), and the share of
runs over at the first decision.
The target (issue 9): VPI of at least :data:`VPI_TARGET_S` in every safe setting.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import cosim
from ..human import make_human
from ..planning import make_planner
from ..scenario import Scenario
from ..sumo import Sumo
from .paired import mean_ci

PLANNERS = ("myopic", "oracle-myopic", "prior-myopic")
VPI_TARGET_S = 1.5


@dataclass(frozen=True)
class ValueResult:
    """One scenario and setting."""

    scenario: str
    setting: str
    human: str
    runs: int
    pairs: int  # runs where myopic and oracle-myopic both reached the goal (the VPI's)
    myopic_s: float  # over the VPI's pairs
    oracle_s: float
    prior_s: float  # over the runs where prior-myopic and myopic both reached the goal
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
        vpi_pairs = np.isfinite(t["myopic"]) & np.isfinite(t["oracle-myopic"])
        upd_pairs = np.isfinite(t["prior-myopic"]) & np.isfinite(t["myopic"])
        vpi, vpi_half = mean_ci(t["myopic"][vpi_pairs] - t["oracle-myopic"][vpi_pairs])
        upd, upd_half = mean_ci(t["prior-myopic"][upd_pairs] - t["myopic"][upd_pairs])
        by = [t["oracle-myopic"][vpi_pairs & (np.array(intentions) == i)] for i in ("aggressive", "conservative")]
        out.append(ValueResult(
            sc.name, setting, human, runs, int(vpi_pairs.sum()),
            _mean(t["myopic"][vpi_pairs]), _mean(t["oracle-myopic"][vpi_pairs]), _mean(t["prior-myopic"][upd_pairs]),
            vpi, vpi_half, upd, upd_half, *(_mean(v) for v in by), first / (runs * len(PLANNERS))))
    return out


def _mean(v: np.ndarray) -> float:
    return float(v.mean()) if len(v) else math.nan


def report(results: list[ValueResult]) -> str:
    """The figures as a plain-text table, with the safe settings' verdicts."""
    w = max([len("scenario"), *(len(r.scenario) for r in results)])
    lines = [f"{'scenario':{w}s} {'setting':7s} {'human':11s} | pairs | T myopic / oracle / prior [s] | "
             f"VPI [s] (95 % CI)      | updating worth [s] | oracle aggr / cons [s] | first decision | "
             f"VPI >= {VPI_TARGET_S} s"]
    for r in results:
        verdict = ("pass" if r.ok else "FAIL") if r.setting == "safe" else "-"
        lines.append(
            f"{r.scenario:{w}s} {r.setting:7s} {r.human:11s} | {r.pairs:5d} | "
            f"{r.myopic_s:6.2f} / {r.oracle_s:6.2f} / {r.prior_s:6.2f}  | "
            f"{r.vpi_s:+5.2f} ({r.vpi_s - r.vpi_half_s:+5.2f} to {r.vpi_s + r.vpi_half_s:+5.2f}) | "
            f"{r.updating_s:+5.2f} +- {r.updating_half_s:4.2f}      | {r.oracle_aggressive_s:6.2f} / "
            f"{r.oracle_conservative_s:6.2f}        | {r.first_decision_share:14.2f} | {verdict}")
    return "\n".join(lines)
