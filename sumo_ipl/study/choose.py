"""Choosing the free parameters as the paper did: beta per scenario by a sweep on IPL (the paper
tuned it per task), the heuristic's k by its results. Both use one documented score, the mean *time cost* of an episode:

    cost = T(goal) if the ego reached its goal, else the time limit;  plus the time limit again
           for a collision (a collision is never worth the time it saves).

Lower is better; ties go to fewer near-misses, then to the smaller value.
"""

from __future__ import annotations

import math
from collections import defaultdict

from ..errors import InputError


def episode_cost(rec: dict) -> float:
    """The time cost [s] of one episode record."""
    limit = float(rec.get("time_limit_s", 40.0))
    base = rec["t_goal_s"] if rec.get("outcome") == "goal" else limit
    return float(base) + (limit if rec.get("collision") else 0.0)


def _score(recs: list[dict]) -> tuple[float, float]:
    ok = [r for r in recs if r.get("outcome") != "error"]
    if not ok:
        return math.inf, math.inf
    # math.fsum is exactly rounded, so the score (and the choice) cannot depend on the order the records came in
    return (math.fsum(episode_cost(r) for r in ok) / len(ok), sum(bool(r.get("near_miss")) for r in ok) / len(ok))


def choose_betas(records: list[dict], cfg) -> dict[str, float]:
    """Per scenario, the beta whose IPL sweep episodes (pooled over the settings; the sweep meets
    the first human listed) have the lowest mean time cost."""
    by_beta: dict[str, dict[float, list[dict]]] = defaultdict(lambda: defaultdict(list))
    for r in records:
        if r["phase"] == "sweep" and r["planner"].startswith("ipl@"):
            by_beta[r["scenario"]][float(r["params"]["beta"])].append(r)
    missing = [sc for sc in cfg.scenarios if not by_beta.get(sc)]
    if missing:
        raise InputError(f"no beta sweep results for {', '.join(missing)} to choose beta from; "
                         "give [beta] value or a sweep")
    return {sc: min(by_beta[sc], key=lambda b: (*_score(by_beta[sc][b]), b)) for sc in cfg.scenarios}


def choose_k(records: list[dict]) -> int | None:
    """The heuristic k with the lowest mean time cost over all main-phase episodes."""
    by_k: dict[int, list[dict]] = defaultdict(list)
    for r in records:
        if r["phase"] == "main" and r["planner"].startswith("heuristic-"):
            by_k[int(r["planner"].split("-")[1])].append(r)
    if not by_k:
        return None
    return min(by_k, key=lambda k: (*_score(by_k[k]), k))


def sweep_table(records: list[dict]) -> list[dict]:
    """Score of every beta of the sweep per scenario (for the report)."""
    groups: dict[tuple[str, float], list[dict]] = defaultdict(list)
    for r in records:
        if r["phase"] == "sweep":
            groups[(r["scenario"], float(r["params"]["beta"]))].append(r)
    return [{"scenario": sc, "beta": b, "episodes": len(v), "mean_cost_s": _score(v)[0], "near_miss_rate": _score(v)[1]}
            for (sc, b), v in sorted(groups.items())]
