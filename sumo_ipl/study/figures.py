"""The paper's figures from a study's records: Fig. 7 (T(goal) and near-miss rate per task and
planner, with the 0.35 daily-traffic line) and Fig. 8 (belief P(conservative) and remaining
distance to the goal over time, lane-switch, mean and standard error)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd

from .summary import episodes_frame, ordered

DAILY_TRAFFIC_NEAR_MISS = 0.35  # Hayward 1972, as quoted in the paper's section 5
COLORS = {"myopic": "#7f7f7f", "oracle-myopic": "#9467bd", "heuristic": "#ff7f0e", "ipl": "#1f77b4",
          "ipl-g": "#2ca02c", "prior-myopic": "#c5b0d5"}
OTHER_COLORS = ("#8c564b", "#e377c2", "#bcbd22", "#17becf", "#d62728")  # none of the above
LINESTYLES = ("-", "--", ":", "-.")


def _color(planner: str, i: int) -> str:
    return COLORS.get(planner, OTHER_COLORS[i % len(OTHER_COLORS)])


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def fig7(table: pd.DataFrame, path: Path) -> Path:
    """Bars of T(goal) (± SE) and near-miss rate (95 % CI) per scenario (and human, if several) and
    planner, safe and unsafe."""
    plt = _plt()
    planners = ordered(table.planner)
    humans = list(dict.fromkeys(table.human))
    groups = [(sc, h) for sc in dict.fromkeys(table.scenario) for h in humans]
    ticks = [sc if len(humans) == 1 else f"{sc}\n{h}" for sc, h in groups]
    fig, axes = plt.subplots(2, 2, figsize=(11, 7), constrained_layout=True)
    width = 0.8 / max(len(planners), 1)
    for row, setting in enumerate(("safe", "unsafe")):
        sub = table[table.setting == setting]
        for col, (metric, err, label) in enumerate((("t_goal_mean_s", "t_goal_se_s", "T(goal) [s]"),
                                                    ("near_miss_rate", None, "P(near-miss)"))):
            ax = axes[row][col]
            for i, p in enumerate(planners):
                vals, errs = [], []
                for sc, h in groups:
                    r = sub[(sub.scenario == sc) & (sub.human == h) & (sub.planner == p)]
                    v = float(r[metric].iloc[0]) if len(r) else math.nan
                    vals.append(v)
                    if err:
                        errs.append(float(r[err].iloc[0]) if len(r) and not math.isnan(r[err].iloc[0]) else 0.0)
                    else:
                        lo = float(r.near_miss_ci_low.iloc[0]) if len(r) else math.nan
                        hi = float(r.near_miss_ci_high.iloc[0]) if len(r) else math.nan
                        errs.append([max(v - lo, 0.0), max(hi - v, 0.0)])
                x = np.arange(len(groups)) + (i - (len(planners) - 1) / 2) * width
                yerr = np.array(errs).T if not err else errs
                ax.bar(x, vals, width, yerr=yerr, capsize=2, label=p, color=_color(p, i))
            if not err:
                ax.axhline(DAILY_TRAFFIC_NEAR_MISS, ls="--", color="k", lw=1, label="daily traffic (0.35)")
                ax.set_ylim(0, 1)
            ax.set_xticks(range(len(groups)), ticks)
            ax.set_ylabel(label)
            ax.set_title(f"{'safe' if setting == 'safe' else 'unsafe'} to explore: {label}")
    axes[0][1].legend(loc="upper right", fontsize=8)
    fig.suptitle("Performance (cf. the paper's Fig. 7)")
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _series_frame(df: pd.DataFrame, key: str, t_grid: np.ndarray) -> np.ndarray:
    """Each episode's series on a common time grid, held at its last value after the episode ended."""
    out = np.full((len(df), len(t_grid)), np.nan)
    for i, s in enumerate(df.series):
        if not isinstance(s, dict) or not s.get("t_s"):
            continue
        # A row without a planner decision (the episode's last) keeps the value before it.
        vals = pd.Series([np.nan if v is None else v for v in s[key]], dtype=float).ffill().to_numpy()
        idx = np.clip(np.searchsorted(np.asarray(s["t_s"]), t_grid, side="right") - 1, 0, len(vals) - 1)
        out[i] = vals[idx]
    return out


def fig8_episodes(records: list[dict], scenario: str = "lane_switch") -> pd.DataFrame | None:
    """The episodes Fig. 8 draws (main phase, ``scenario``, not errors), or None if there are none."""
    df = episodes_frame(records)
    if df.empty or "series" not in df:
        return None
    df = df[(df.scenario == scenario) & (df.outcome != "error")]
    return None if df.empty else df


def fig8(df: pd.DataFrame, path: Path, scenario: str = "lane_switch") -> Path:
    """Mean ± SE of P(conservative) and D(goal) over time per planner (and human), safe and unsafe."""
    plt = _plt()
    t_max = max((max(s["t_s"]) for s in df.series if isinstance(s, dict) and s.get("t_s")), default=10.0)
    t_grid = np.arange(0.0, min(t_max, 20.0) + 1e-9, 0.5)
    humans = list(dict.fromkeys(df.human))
    fig, axes = plt.subplots(2, 2, figsize=(11, 7), constrained_layout=True)
    for row, setting in enumerate(("safe", "unsafe")):
        for col, (key, label) in enumerate((("belief_conservative", "P(conservative)"), ("d_goal_m", "D(goal) [m]"))):
            ax = axes[row][col]
            for i, p in enumerate(ordered(df.reported)):
                for j, h in enumerate(humans):
                    sel = df[(df.setting == setting) & (df.reported == p) & (df.human == h)]
                    if sel.empty:
                        continue
                    vals = _series_frame(sel, key, t_grid)
                    if np.all(np.isnan(vals)):
                        continue
                    mean = np.nanmean(vals, axis=0)
                    se = np.nanstd(vals, axis=0, ddof=1) / np.sqrt(np.sum(~np.isnan(vals), axis=0).clip(1))
                    name = p if len(humans) == 1 else f"{p} ({h})"
                    ax.plot(t_grid, mean, label=name, color=_color(p, i), ls=LINESTYLES[j % len(LINESTYLES)])
                    ax.fill_between(t_grid, mean - se, mean + se, alpha=0.25, color=_color(p, i))
            ax.set_xlabel("time [s]")
            ax.set_ylabel(label)
            ax.set_title(f"{scenario}, {setting} to explore: {label}")
            if key == "belief_conservative":
                ax.set_ylim(0, 1)
    if axes[0][1].get_legend_handles_labels()[0]:
        axes[0][1].legend(fontsize=8)
    fig.suptitle("Averaged robot trajectories (cf. the paper's Fig. 8)")
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
