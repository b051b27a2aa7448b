"""Check (c) of docs/human_model.md and the adequacy gate, by episodes: what knowing the intention is
worth in a scenario, and whether the planner's model can take it.

Before a study asks whether exploring pays, a world must let knowing the intention pay at all, and the
planner's model must be able to use what it knows. For every setting, ``runs`` paired runs (run r: seed
``seed + r``, the human aggressive on even runs and conservative on odd ones, so both are met equally
often; every further human of a stream with its own intention, drawn with p = 0.5) of five planners:

- ``myopic``: the mean MDP of its current belief (eq. 4 with beta = 0);
- ``oracle-myopic``: the belief fixed to the true intention (the upper bound of what exploring can gain);
- ``prior-myopic``: the belief never leaves the prior (what updating the belief adds);
- ``yield``: wait until every human has passed (knows nothing, risks nothing);
- ``oracle-rule``: claim against a conservative human, wait for an aggressive one it could not go ahead of
  (by passing behind it; sees the intention).

Check (c) (issue 9): the value of perfect information VPI = T(myopic) - T(oracle-myopic), with its 95 %
t-interval, and what updating is worth T(prior-myopic) - T(myopic), each over the runs where both of its
planners reached the goal (as the study's report pairs them); oracle-myopic's mean T(goal) against each
intention; the share of runs over at the first decision. Target: VPI >= :data:`VPI_TARGET_S` in safe
settings (printed, not gated).

The gate (issue 17), written down before any study: cost = T(goal), a run that does not reach the goal
counted as the scenario's time limit; the world's **stake** = cost(yield) - cost(oracle-rule) (means over
all runs; printed with its 95 % t-interval over the paired runs, which the gate does not read). Where the
stake is at least :data:`STAKE_MIN_S`, oracle-myopic must realise at least :data:`SHARE_MIN` of it,
(cost(yield) - cost(oracle-myopic)) / stake (printed with its 95 % interval over the paired runs,
:func:`~.paired.share_ci`, which the gate does not read either: the verdict is the rule as written, the
interval says how far the runs bear it out); in every cell it may collide no more often than ``yield``
(never, in the safe settings). A cell with a smaller stake passes the gate but is "not testable": there is
nothing there for knowing the intention to win, so no finding about exploration can show.
"""

from __future__ import annotations

import math
import shlex
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import cosim
from ..humans import make_human
from ..planners import PLANNERS as REGISTERED, make_planner
from ..world.scenario import Scenario
from ..world.sumo import Sumo
from ..world.state import INTENTIONS
from .paired import mean_ci, share_ci

#: The planners check (c) and the gate compare (the module docstring), in the order they run.
COMPARED = ("myopic", "oracle-myopic", "prior-myopic", "yield", "oracle-rule")
VPI_TARGET_S = 1.5
STAKE_MIN_S = 1.0
SHARE_MIN = 0.8


def episode_cost_s(outcome, t_goal_s, time_limit_s):
    """The gate's cost of episodes [s]: T(goal), a run that did not reach the goal counted as its time limit
    (numbers, or arrays of episodes)."""
    return np.where(np.asarray(outcome) == "goal", t_goal_s, time_limit_s)


def stake(cost_s):
    """The world's stake, cost(yield) - cost(oracle-rule) [s], from each planner's cost: its mean (a number), or
    run by run (arrays of the same runs)."""
    return cost_s["yield"] - cost_s["oracle-rule"]


def oracle_share(cost_s: dict) -> float:
    """What of the :func:`stake` oracle-myopic realises, from each planner's mean cost [s] (nan without a stake)."""
    s = stake(cost_s)
    return (cost_s["yield"] - cost_s["oracle-myopic"]) / s if s > 0 else math.nan


def gate(setting: str, cost_s: dict, collisions: dict) -> str:
    """The gate's verdict for one cell from each planner's mean cost [s] and collisions (``yield``,
    ``oracle-rule``, ``oracle-myopic``): ``pass``, ``FAIL: ...`` or ``not testable: ...``."""
    allowed = 0 if setting == "safe" else collisions["yield"]
    if collisions["oracle-myopic"] > allowed:
        return f"FAIL: oracle-myopic collides {collisions['oracle-myopic']} times, yield {collisions['yield']}"
    s = stake(cost_s)
    if s < STAKE_MIN_S:
        return f"not testable: stake {s:.2f} s < {STAKE_MIN_S:g} s"
    share = oracle_share(cost_s)
    return "pass" if share >= SHARE_MIN else f"FAIL: oracle-myopic realises {share:.0%} < {SHARE_MIN:.0%}"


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
    cost_s: dict  # per planner: mean cost over all runs (T(goal), a failure counted as the time limit)
    collisions: dict  # per planner: runs that ended in a collision
    #: Half-width of the stake's 95 % t-interval over the paired runs (the gate reads the stake itself).
    stake_half_s: float = math.nan
    #: The share's 95 % interval over the paired runs (:func:`~.paired.share_ci`; the gate reads the share itself).
    share_ci: tuple[float, float] = (math.nan, math.nan)
    #: A ``sumo-ipl run`` command line per run in which oracle-myopic collided: the same episode, to replay it.
    replays: tuple[str, ...] = ()

    @property
    def vpi_ok(self) -> bool:
        """Check (c): only a safe setting has a target, VPI at least VPI_TARGET_S."""
        return self.setting != "safe" or self.vpi_s >= VPI_TARGET_S

    @property
    def stake_s(self) -> float:
        return stake(self.cost_s)

    @property
    def share(self) -> float:
        """What of the stake oracle-myopic realises (nan without a stake)."""
        return oracle_share(self.cost_s)

    @property
    def testable(self) -> bool:
        return self.stake_s >= STAKE_MIN_S

    @property
    def gate(self) -> str:
        """``pass``, ``FAIL`` (with the reason) or ``not testable`` (the module docstring)."""
        return gate(self.setting, self.cost_s, self.collisions)

    @property
    def ok(self) -> bool:
        return not self.gate.startswith("FAIL")


def paired_intentions(seed: int, run: int, n_others: int) -> tuple[str, ...]:
    """Every human's intention in run ``run`` (seed ``seed``) of the check: the first human alternates,
    aggressive on even runs; every further human's is its own, drawn with p = 0.5 from the seed (as in a
    study), so a stream is never all of one intention by construction."""
    others = np.random.default_rng([seed, 17]).integers(2, size=n_others)
    return (("aggressive", "conservative")[run % 2], *(INTENTIONS[int(i)] for i in others))


def value_of_information(sc: Scenario, models_dir: str | Path, human: str = "participant", runs: int = 40,
                         seed: int = 0, settings: tuple[str, ...] = ("safe", "unsafe"), sim: Sumo | None = None,
                         progress=None) -> list[ValueResult]:
    """The figures of the module docstring for every setting of ``sc``."""
    sim = sim or Sumo()
    out = []
    for setting in settings:
        t = {p: np.full(runs, np.nan) for p in COMPARED}
        cost = {p: np.full(runs, sc.time_limit_s) for p in COMPARED}
        collisions = dict.fromkeys(COMPARED, 0)
        replays = []
        first = 0
        drawn = [paired_intentions(seed + r, r, len(sc.others)) for r in range(runs)]
        intentions = [d[0] for d in drawn]
        for name in COMPARED:
            kw = {"models_dir": models_dir} if REGISTERED.has(name, "needs_models") else {}
            for r in range(runs):
                ep = cosim.run_episode(sc, make_planner(name, **kw), make_human(human),
                                       setting=setting, intention=drawn[r], seed=seed + r, sim=sim)
                if ep.outcome == "goal":
                    t[name][r] = cost[name][r] = ep.metrics.t_goal_s
                collisions[name] += int(ep.outcome == "collision")
                if ep.outcome == "collision" and name == "oracle-myopic":
                    replays.append(replay_command(sc, models_dir, human, name, setting, seed + r, drawn[r]))
                first += int(ep.trace["decision"].iloc[-1] == 0)
                if progress is not None:
                    progress.update(1)
        vpi_pairs = np.isfinite(t["myopic"]) & np.isfinite(t["oracle-myopic"])
        upd_pairs = np.isfinite(t["prior-myopic"]) & np.isfinite(t["myopic"])
        vpi, vpi_half = mean_ci(t["myopic"][vpi_pairs] - t["oracle-myopic"][vpi_pairs])
        upd, upd_half = mean_ci(t["prior-myopic"][upd_pairs] - t["myopic"][upd_pairs])
        by = [t["oracle-myopic"][vpi_pairs & (np.array(intentions) == i)] for i in ("aggressive", "conservative")]
        stake_runs = stake(cost)  # run r of each: the same seed and humans
        _, stake_half = mean_ci(stake_runs)
        out.append(ValueResult(
            sc.name, setting, human, runs, int(vpi_pairs.sum()),
            _mean(t["myopic"][vpi_pairs]), _mean(t["oracle-myopic"][vpi_pairs]), _mean(t["prior-myopic"][upd_pairs]),
            vpi, vpi_half, upd, upd_half, *(_mean(v) for v in by), first / (runs * len(COMPARED)),
            {p: float(cost[p].mean()) for p in COMPARED}, collisions, stake_half,
            share_ci(cost["yield"] - cost["oracle-myopic"], stake_runs, seed), tuple(replays)))
    return out


def replay_command(sc: Scenario, models_dir: str | Path, human: str, planner: str, setting: str, seed: int,
                   intentions: tuple[str, ...]) -> str:
    """The ``sumo-ipl run`` command line of one episode of the check (the same seed, humans and models)."""
    spec = sc.scenario_path or sc.network_path
    return " ".join(shlex.quote(str(x)) for x in (
        "sumo-ipl", "run", spec, "--models", models_dir, "--setting", setting, "--planner", planner, "--human", human,
        "--seed", seed, "--intention", ",".join(intentions)))


def _percent(low: float, high: float) -> str:
    """An interval of shares as 'low-high%', 9 characters wide."""
    return f"{'-':>9s}" if math.isnan(low) else f"{low * 100:4.0f}-{high * 100:3.0f}%".rjust(9)


def _mean(v: np.ndarray) -> float:
    return float(v.mean()) if len(v) else math.nan


def report(results: list[ValueResult]) -> str:
    """Check (c) and the gate as two plain-text tables."""
    w = max([len("scenario"), *(len(r.scenario) for r in results)])
    lines = [f"{'scenario':{w}s} {'setting':7s} {'human':11s} | pairs | T myopic / oracle / prior [s] | "
             f"VPI [s] (95 % CI)      | updating worth [s] | oracle aggr / cons [s] | first decision | "
             f"VPI >= {VPI_TARGET_S} s"]
    for r in results:
        verdict = ("pass" if r.vpi_ok else "miss") if r.setting == "safe" else "-"
        lines.append(
            f"{r.scenario:{w}s} {r.setting:7s} {r.human:11s} | {r.pairs:5d} | "
            f"{r.myopic_s:6.2f} / {r.oracle_s:6.2f} / {r.prior_s:6.2f}  | "
            f"{r.vpi_s:+5.2f} ({r.vpi_s - r.vpi_half_s:+5.2f} to {r.vpi_s + r.vpi_half_s:+5.2f}) | "
            f"{r.updating_s:+5.2f} +- {r.updating_half_s:4.2f}      | {r.oracle_aggressive_s:6.2f} / "
            f"{r.oracle_conservative_s:6.2f}        | {r.first_decision_share:14.2f} | {verdict}")
    lines += ["", f"The gate (cost = T(goal), a failure = the time limit; stake = cost(yield) - cost(oracle-rule); "
              f"oracle-myopic must realise >= {SHARE_MIN:.0%} of a stake >= {STAKE_MIN_S:g} s and collide no more "
              "than yield, never when safe)",
              f"{'scenario':{w}s} {'setting':7s} {'human':11s} | cost yield / oracle-rule / oracle-myopic / myopic [s] | "
              "stake [s] +- 95 % | share (95 % CI)  | collisions o-myopic / yield / o-rule | gate"]
    for r in results:
        c = r.cost_s
        share = f"{'-':>17s}" if math.isnan(r.share) else f"{r.share:5.0%} ({_percent(*r.share_ci)})"
        lines.append(f"{r.scenario:{w}s} {r.setting:7s} {r.human:11s} | {c['yield']:10.2f} / {c['oracle-rule']:11.2f} / "
                     f"{c['oracle-myopic']:13.2f} / {c['myopic']:6.2f}     | {r.stake_s:6.2f} +- {r.stake_half_s:5.2f} | {share} | "
                     f"{r.collisions['oracle-myopic']:19d} / {r.collisions['yield']:5d} / "
                     f"{r.collisions['oracle-rule']:6d} | {r.gate}")
    replays = [c for r in results for c in r.replays]
    if replays:
        lines += ["", "Replay a run in which oracle-myopic collided (add --trace FILE or --rerun FILE.rrd to look "
                  "at it):", *(f"  {c}" for c in replays)]
    return "\n".join(lines)
