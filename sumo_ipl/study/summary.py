"""The study's summary table: per scenario x setting x planner, T(goal) with its standard error,
the near-miss rate with a 95 % confidence interval (Wilson score), collisions, timeouts, errors."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from .choose import choose_k

Z95 = 1.959963984540054
PLANNER_ORDER = ("myopic", "heuristic", "ipl", "ipl-g")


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
    """Main-phase records as a DataFrame, with the best heuristic labelled ``heuristic``."""
    df = pd.DataFrame([r for r in records if r["phase"] == "main"])
    if df.empty:
        return df
    for col, default in (("t_goal_s", math.nan), ("min_tmtc_s", math.nan), ("near_miss", False),
                         ("collision", False), ("plan_ms_median", math.nan), ("error", "")):
        if col not in df:  # a study whose every episode failed has no metric columns
            df[col] = default
    k = choose_k(records)
    df["reported"] = df.planner.where(df.planner != f"heuristic-{k}", "heuristic")
    return df


def summary_table(records: list[dict]) -> pd.DataFrame:
    """One row per scenario, setting and planner; the best heuristic-k is the row ``heuristic``."""
    df = episodes_frame(records)
    if df.empty:
        return pd.DataFrame()
    rows = []
    present = set(df.reported)
    labels = [p for p in PLANNER_ORDER if p in present] + sorted(present - set(PLANNER_ORDER))
    for (sc, st), g in df.groupby(["scenario", "setting"], sort=True):
        for label in labels:
            sel = g[g.reported == label]
            if sel.empty:
                continue
            ok = sel[sel.outcome != "error"]
            goal = ok[ok.outcome == "goal"].t_goal_s.astype(float)
            n, k_nm = len(ok), int(ok.near_miss.astype(bool).sum())
            lo, hi = wilson(k_nm, n)
            rows.append({
                "scenario": sc, "setting": st, "planner": label,
                "k": sel.planner.iloc[0].split("-")[1] if sel.planner.iloc[0].startswith("heuristic-") else "",
                "episodes": len(sel), "goal": len(goal),
                "t_goal_mean_s": goal.mean() if len(goal) else math.nan,
                "t_goal_se_s": goal.std(ddof=1) / math.sqrt(len(goal)) if len(goal) > 1 else math.nan,
                "near_miss_rate": k_nm / n if n else math.nan, "near_miss_ci_low": lo, "near_miss_ci_high": hi,
                "collisions": int(ok.collision.astype(bool).sum()), "timeouts": int((ok.outcome == "timeout").sum()),
                "errors": int((sel.outcome == "error").sum()),
                "plan_ms_median": float(np.nanmedian(ok.plan_ms_median)) if "plan_ms_median" in ok and ok.plan_ms_median.notna().any() else math.nan,
            })
    return pd.DataFrame(rows)


def to_markdown(table: pd.DataFrame) -> str:
    """The summary as a Markdown table (no extra dependency)."""
    cols = ["scenario", "setting", "planner", "episodes", "T(goal) [s]", "near-miss rate (95 % CI)",
            "collisions", "timeouts", "errors"]
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for r in table.itertuples():
        name = f"{r.planner} (k={r.k})" if r.planner == "heuristic" else r.planner
        t = "–" if math.isnan(r.t_goal_mean_s) else (
            f"{r.t_goal_mean_s:.2f} ± {r.t_goal_se_s:.2f}" if not math.isnan(r.t_goal_se_s) else f"{r.t_goal_mean_s:.2f}")
        nm = f"{r.near_miss_rate:.3f} ({r.near_miss_ci_low:.3f}–{r.near_miss_ci_high:.3f})"
        lines.append(f"| {r.scenario} | {r.setting} | {name} | {r.episodes} | {t} | {nm} | "
                     f"{r.collisions} | {r.timeouts} | {r.errors} |")
    return "\n".join(lines) + "\n"
