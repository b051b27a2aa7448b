"""Write a study's outputs next to its records: summary (CSV, Markdown), timings, Fig. 7, Fig. 8,
report — each atomically."""

from __future__ import annotations

import json
from pathlib import Path

from ..files import atomic_text, atomic_write
from .choose import choose_k, sweep_table
from .figures import fig7, fig8, fig8_episodes
from .folder import META, write_meta
from .records import read_timings
from .report import report
from .summary import summary_table, timing_table, to_markdown


def write_outputs(records: list[dict], out: str | Path) -> dict[str, Path]:
    """Write every output file into ``out``; return their paths by name."""
    out = Path(out)
    meta_path = out / META
    meta = json.loads(meta_path.read_text()) if meta_path.is_file() else {}
    meta["heuristic_k"] = choose_k(records)
    meta["beta_sweep"] = sweep_table(records)
    write_meta(out, meta)
    table = summary_table(records)
    paths = {"summary_csv": out / "summary.csv", "summary_md": out / "summary.md", "timings": out / "timings.csv",
             "fig7": out / "fig7_performance.png", "fig8": out / "fig8_lane_switch_trajectories.png",
             "report": out / "report.md"}
    atomic_write(paths["summary_csv"], lambda tmp: table.to_csv(tmp, index=False, float_format="%.6g"))
    atomic_text(paths["summary_md"], to_markdown(table))
    timings = timing_table(records, read_timings(out))
    atomic_write(paths["timings"], lambda tmp: timings.to_csv(tmp, index=False, float_format="%.6g"))
    if len(table):
        atomic_write(paths["fig7"], lambda tmp: fig7(table, tmp))
    else:
        paths.pop("fig7")
    lane_switch = fig8_episodes(records)
    if lane_switch is not None:
        atomic_write(paths["fig8"], lambda tmp: fig8(lane_switch, tmp))
    else:
        paths.pop("fig8")
    atomic_text(paths["report"], report(records, table, meta))
    return paths

