"""Write a study's outputs next to its records: summary (CSV, Markdown), Fig. 7, Fig. 8, report."""

from __future__ import annotations

import json
from pathlib import Path

from .choose import choose_k, sweep_table
from .figures import fig7, fig8
from .report import report
from .summary import summary_table, to_markdown


def write_outputs(records: list[dict], out: str | Path) -> dict[str, Path]:
    """Write every output file into ``out``; return their paths by name."""
    out = Path(out)
    meta_path = out / "study.json"
    meta = json.loads(meta_path.read_text()) if meta_path.is_file() else {}
    meta["heuristic_k"] = choose_k(records)
    meta["beta_sweep"] = sweep_table(records)
    meta_path.write_text(json.dumps(meta, indent=2, default=str) + "\n")
    table = summary_table(records)
    paths = {"summary_csv": out / "summary.csv", "summary_md": out / "summary.md",
             "fig7": out / "fig7_performance.png", "fig8": out / "fig8_lane_switch_trajectories.png",
             "report": out / "report.md"}
    table.to_csv(paths["summary_csv"], index=False, float_format="%.6g")
    paths["summary_md"].write_text(to_markdown(table))
    if len(table):
        fig7(table, paths["fig7"])
    if fig8(records, paths["fig8"]) is None:
        paths.pop("fig8")
    paths["report"].write_text(report(records, table, meta))
    return paths
