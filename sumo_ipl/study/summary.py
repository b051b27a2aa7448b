"""The study's summary table: per scenario x setting x human x planner, T(goal) with its standard
error, the near-miss rate with a 95 % confidence interval (Wilson score), collisions, timeouts, humans
that left the network, episodes over at their first decision, errors, and the beta IPL / IPL-G ran
with. Results only: wall-clock figures are in :func:`timing_table` (``timings.csv``), so the same
seeds give a byte-identical ``summary.csv``."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from .choose import choose_k

Z95 = 1.959963984540054
PLANNER_ORDER = ("myopic", "oracle-myopic", "prior-myopic", "heuristic", "ipl", "ipl-g")
GROUP = ["scenario", "setting", "human"]


def wilson(k: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion k/n."""
    if n == 0:
        return math.nan, math.nan
    p = k / n
    den = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return max(0.0, centre - half), min(1.0, centre + half)


def episodes_frame(records: list[dict]) -> pd.DataFrame:
    """Main-phase records as a DataFrame in key order (so sums do not depend on completion order),
    with the best heuristic labelled ``heuristic``."""
    df = pd.DataFrame(sorted((r for r in records if r["phase"] == "main"), key=lambda r: r["key"]))
    if df.empty:
        return df
    for col, default in (("t_goal_s", math.nan), ("min_tmtc_s", math.nan), ("near_miss", False),
                         ("collision", False), ("error", "")):
        if col not in df:  # a study whose every episode failed has no metric columns
            df[col] = default
    df["t_goal_s"] = df.t_goal_s.astype(float)
    k = choose_k(records)
    df["reported"] = df.planner.where(df.planner != f"heuristic-{k}", "heuristic")
    return df


def ordered(labels) -> list[str]:
    """Planners in the paper's order, then the others by name (not the unreported heuristic-k)."""
    present = set(labels)
    return [p for p in PLANNER_ORDER if p in present] + sorted(
        p for p in present - set(PLANNER_ORDER) if not p.startswith("heuristic-"))


def summary_table(records: list[dict]) -> pd.DataFrame:
    """One row per scenario, setting, human and planner; the best heuristic-k is the row ``heuristic``."""
    df = episodes_frame(records)
    if df.empty:
        return pd.DataFrame()
    rows = []
    labels = ordered(df.reported) + sorted(p for p in set(df.reported) if p.startswith("heuristic-"))
    for (sc, st, h), g in df.groupby(GROUP, sort=True):
        for label in labels:
            sel = g[g.reported == label]
            if sel.empty:
                continue
            ok = sel[sel.outcome != "error"]
            goal = ok[ok.outcome == "goal"].t_goal_s
            n, k_nm = len(ok), int(ok.near_miss.astype(bool).sum())
            lo, hi = wilson(k_nm, n)
            first = sel.iloc[0]
            rows.append({
                "scenario": sc, "setting": st, "human": h, "planner": label,
                "k": first.planner.split("-")[1] if first.planner.startswith("heuristic-") else "",
                "beta": first.params.get("beta", "") if isinstance(first.params, dict) else "",
                "episodes": len(sel), "goal": len(goal),
                "t_goal_mean_s": goal.mean() if len(goal) else math.nan,
                "t_goal_se_s": goal.std(ddof=1) / math.sqrt(len(goal)) if len(goal) > 1 else math.nan,
                "near_miss_rate": k_nm / n if n else math.nan, "near_miss_ci_low": lo, "near_miss_ci_high": hi,
                "collisions": int(ok.collision.astype(bool).sum()), "timeouts": int((ok.outcome == "timeout").sum()),
                "human_left": int((ok.outcome == "human_left").sum()), "errors": int((sel.outcome == "error").sum()),
                # episodes over at their first decision: the "decided at once" share
                "first_decision": int((ok.decisions == 1).sum()) if "decisions" in ok else 0,
            })
    return pd.DataFrame(rows)


def timing_table(records: list[dict], timings: list[dict]) -> pd.DataFrame:
    """Wall-clock figures per scenario, setting, human and planner (main phase): the median over
    episodes of each episode's median and 99th-percentile planning time, and the total wall time."""
    df = episodes_frame(records)
    if df.empty or not timings:
        return pd.DataFrame()
    t = pd.DataFrame(timings).drop_duplicates("key", keep="last")
    df = df[["key", *GROUP, "reported"]].merge(t, on="key", how="inner")
    rows = []
    for (sc, st, h, p), g in df.groupby([*GROUP, "reported"], sort=True):
        rows.append({"scenario": sc, "setting": st, "human": h, "planner": p, "episodes": len(g),
                     "plan_ms_median": float(np.nanmedian(g.plan_ms_median)) if g.plan_ms_median.notna().any() else math.nan,
                     "plan_ms_p99_median": float(np.nanmedian(g.plan_ms_p99)) if g.plan_ms_p99.notna().any() else math.nan,
                     "wall_s_total": float(g.wall_s.sum())})
    return pd.DataFrame(rows)


def to_markdown(table: pd.DataFrame) -> str:
    """The summary as a Markdown table (no extra dependency)."""
    cols = ["scenario", "setting", "human", "planner", "episodes", "T(goal) [s]", "near-miss rate (95 % CI)",
            "collisions", "timeouts", "human left", "over at 1st decision", "errors"]
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for r in table.itertuples():
        name = (f"{r.planner} (k={r.k})" if r.planner == "heuristic"
                else f"{r.planner} (beta={r.beta:g})" if isinstance(r.beta, float) else r.planner)
        t = "–" if math.isnan(r.t_goal_mean_s) else (
            f"{r.t_goal_mean_s:.2f} ± {r.t_goal_se_s:.2f}" if not math.isnan(r.t_goal_se_s) else f"{r.t_goal_mean_s:.2f}")
        nm = f"{r.near_miss_rate:.3f} ({r.near_miss_ci_low:.3f}–{r.near_miss_ci_high:.3f})"
        lines.append(f"| {r.scenario} | {r.setting} | {r.human} | {name} | {r.episodes} | {t} | {nm} | "
                     f"{r.collisions} | {r.timeouts} | {r.human_left} | {r.first_decision} | {r.errors} |")
    return "\n".join(lines) + "\n"
