"""Choosing the free parameters as the paper did: beta by a sweep on IPL, the heuristic's k by its
results. Both use one documented score, the mean *time cost* of an episode:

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
    return (sum(episode_cost(r) for r in ok) / len(ok), sum(bool(r.get("near_miss")) for r in ok) / len(ok))


def choose_beta(records: list[dict], cfg) -> float:
    """The beta whose IPL sweep episodes have the lowest mean time cost."""
    by_beta: dict[float, list[dict]] = defaultdict(list)
    for r in records:
        if r["phase"] == "sweep" and r["planner"].startswith("ipl@"):
            by_beta[float(r["params"]["beta"])].append(r)
    if not by_beta:
        if any(p in ("ipl", "ipl-g") for p in cfg.planners):
            raise InputError("no beta sweep results to choose beta from; give [beta] value or sweep")
        return math.nan
    return min(by_beta, key=lambda b: (*_score(by_beta[b]), b))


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
    """Score of every beta of the sweep (for the report)."""
    by_beta: dict[float, list[dict]] = defaultdict(list)
    for r in records:
        if r["phase"] == "sweep":
            by_beta[float(r["params"]["beta"])].append(r)
    return [{"beta": b, "episodes": len(v), "mean_cost_s": _score(v)[0], "near_miss_rate": _score(v)[1]}
            for b, v in sorted(by_beta.items())]
