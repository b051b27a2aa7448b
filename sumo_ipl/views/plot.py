"""A PNG of one episode: speeds, distances to the colliding point, TMTC and the belief over time.

matplotlib with the Agg backend (no display, no global pyplot state): the figure is built as an
object and saved atomically, so ``sumo-ipl plot`` works on a headless machine and never leaves a
half-written picture.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from ..cosim.trace_file import require_columns
from ..files import atomic_file, check_output
from ..cosim.metrics import NEAR_MISS_THRESHOLD_S

COLUMNS = ("time_s", "ego_speed_mps", "human_speed_mps", "d_H_m", "d_R_m", "tmtc_s")
EGO_COLOUR, HUMAN_COLOUR = "#0080d0", "#f07800"
TMTC_CAP_S = 10.0  # TMTC axis top [s]: beyond this the encounter is not close
ACTION_COLOURS = {"accelerate": "#2ca02c", "keep": "#bbbbbb", "decelerate": "#d62728",
                  "switch_left": "#9467bd", "switch_right": "#8c564b"}


def check_png_path(path: str | Path) -> Path:
    """Validate a picture path before any work: ``.png`` in an existing folder."""
    return check_output(path, (".png",), "plot file")


def outcome(trace: pd.DataFrame) -> str:
    """How the episode ended, read off its last row (goal, collision or timeout)."""
    last = trace.iloc[-1]
    if bool(last.get("collision", False)):
        return "collision"
    return "goal" if bool(last.get("at_goal", False)) else "timeout"


def figure(trace: pd.DataFrame, title: str = "") -> Figure:
    """The episode's figure: speeds, d_H/d_R, TMTC with the 1 s line, and the belief when present."""
    require_columns(trace, COLUMNS)
    has_belief = "belief_conservative" in trace and trace["belief_conservative"].notna().any()
    n = 4 if has_belief else 3
    fig = Figure(figsize=(9.5, 2.1 * n + 0.6), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(n, 1, sharex=True)
    t = trace["time_s"].to_numpy(float)

    ax = axes[0]
    _action_bands(ax, trace)
    ax.plot(t, trace["ego_speed_mps"], color=EGO_COLOUR, label="ego v_R")
    ax.plot(t, trace["human_speed_mps"], color=HUMAN_COLOUR, label="human v_H")
    ax.set_ylabel("speed [m/s]")
    ax.set_ylim(bottom=0.0)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize="small")

    ax = axes[1]
    ax.plot(t, trace["d_R_m"], color=EGO_COLOUR, label="ego d_R")
    ax.plot(t, trace["d_H_m"], color=HUMAN_COLOUR, label="human d_H")
    ax.axhline(0.0, color="k", lw=0.8, ls=":")
    ax.set_ylabel("to colliding point [m]")
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize="small")

    ax = axes[2]
    tmtc = trace["tmtc_s"].to_numpy(float)
    shown = np.where(np.isfinite(tmtc), np.minimum(tmtc, TMTC_CAP_S), np.nan)
    ax.plot(t, shown, color="#7000c0", label="TMTC")
    ax.axhline(NEAR_MISS_THRESHOLD_S, color="#d62728", ls="--", lw=1.0,
               label=f"near miss ({NEAR_MISS_THRESHOLD_S:g} s)")
    ax.set_ylim(0.0, TMTC_CAP_S)
    ax.set_ylabel("TMTC [s]")
    if not np.isfinite(tmtc).any():
        ax.text(0.5, 0.5, "TMTC = inf throughout (never on a collision course)", transform=ax.transAxes,
                ha="center", va="center", fontsize="small", color="0.4")
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize="small")

    if has_belief:
        ax = axes[3]
        ax.step(*_held(trace, "belief_conservative"), where="post", color="#2ca02c", label="P(conservative)")
        if "p_G" in trace and trace["p_G"].notna().any():
            ax.step(*_held(trace, "p_G"), where="post", color="0.5", ls="--", label="p_G of the action")
        ax.set_ylim(-0.02, 1.02)
        ax.set_ylabel("probability")
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize="small")

    axes[-1].set_xlabel("time [s]")
    for ax in axes:
        ax.grid(True, alpha=0.3)
    fig.suptitle(title or describe(trace), fontsize="medium")
    return fig


def write_png(trace: pd.DataFrame, path: str | Path, title: str = "", dpi: int = 110) -> Path:
    """Save the episode's figure as a PNG, atomically."""
    path = check_png_path(path)
    fig = figure(trace, title)
    with atomic_file(path) as tmp:
        fig.savefig(tmp, format="png", dpi=dpi, metadata={"Software": "sumo-ipl plot"})
    return path


def describe(trace: pd.DataFrame, meta=None, scenario=None) -> str:
    """One line about the episode: the human's intention and how and when it ended; with the trace's
    metadata (:class:`~sumo_ipl.cosim.trace_file.TraceMeta`) first its scenario, setting, planner, human
    and seed, with only a ``scenario`` its name."""
    intention = str(trace["intention"].iloc[0]) if "intention" in trace else "?"
    line = f"{intention} human, outcome {outcome(trace)} at t = {trace['time_s'].iloc[-1]:.1f} s"
    if meta is not None:
        params = "".join(f" {k}={v}" for k, v in sorted(meta.planner_params.items()))
        parts = [scenario.name if scenario is not None else meta.scenario, meta.setting and f"setting {meta.setting}",
                 meta.planner and f"{meta.planner}{params}", meta.human and f"human {meta.human}",
                 meta.seed is not None and f"seed {meta.seed}"]
        return ", ".join(p for p in parts if p) + f"; {line}"
    return f"{scenario.name}: {line}" if scenario is not None else line


def _held(trace: pd.DataFrame, column: str) -> tuple[np.ndarray, np.ndarray]:
    """A decision-row column as a step series held until the episode's end."""
    rows = trace[column].notna().to_numpy()
    t = trace["time_s"].to_numpy(float)
    v = trace[column].to_numpy(float)
    return np.append(t[rows], t[-1]), np.append(v[rows], v[rows][-1])


def _action_bands(ax, trace: pd.DataFrame) -> None:
    """Shade the speed panel by the ego's action in force (one band per decision)."""
    if "action_R" not in trace:
        return
    t = trace["time_s"].to_numpy(float)
    actions = trace["action_R"].fillna("").astype(str).to_numpy()
    start, seen = 0, set()
    for i in range(1, len(t) + 1):
        if i == len(t) or actions[i] != actions[start]:
            a = actions[start]
            if a:
                end = t[i] if i < len(t) else t[-1]
                ax.axvspan(t[start], end, color=ACTION_COLOURS.get(a, "#eeeeee"), alpha=0.18, lw=0,
                           label=None if a in seen else f"action: {a}")
                seen.add(a)
            start = i
