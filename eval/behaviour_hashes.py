"""Fingerprint the program's behaviour: SHA-256 of traces, study records and summaries, demos and models.

A refactoring that claims "behaviour unchanged" runs this before and after and compares the two
lists (``diff``). Everything goes through the CLI (``sumo_ipl.cli.main``), the one interface a
restructuring keeps, so the same script runs on both sides of the change. What is hashed:

- traces of ``sumo-ipl run`` for every scenario of ``networks/`` and the stream and traffic route
  files, several planners, both humans and settings, two seeds (Parquet bytes and the frame's content);
- a small study over every planner of ``eval/paper.toml`` (records sorted by key, summary, report);
- a small ``collect`` + ``train`` (demonstrations and model files) and one FCD export.

Wall-clock timings are not behaviour and are left out. Provenance text (which module wrote a
file) names the code's layout, so demonstrations and FCD files are also hashed without it. Usage::

    python eval/behaviour_hashes.py > before.txt   # ... change the code ...
    python eval/behaviour_hashes.py > after.txt && diff before.txt after.txt
"""

from __future__ import annotations

import argparse
import contextlib
import hashlib
import io
import json
import re
import sys
import tempfile
from pathlib import Path

import pandas as pd

from sumo_ipl.cli import main

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = ["networks/intersection.net.xml", "networks/lane_merge.net.xml", "networks/lane_switch.net.xml",
             "routes/intersection_platoon.scenario.toml", "routes/lane_merge_dense.scenario.toml",
             "routes/intersection_traffic.scenario.toml"]
PLANNERS = ["myopic", "oracle-myopic", "ipl", "ipl-g", "heuristic-2", "yield", "oracle-rule"]
STUDY = """
name = "hashes"
networks = "{root}/networks"
scenarios = ["intersection", "lane_merge", "lane_switch", "{root}/routes/intersection_traffic.scenario.toml",
             "{root}/routes/intersection_platoon.scenario.toml", "{root}/routes/lane_merge_dense.scenario.toml"]
settings = ["safe", "unsafe"]
planners = ["myopic", "oracle-myopic", "prior-myopic", "heuristic", "ipl", "ipl-g", "ipl-g-shared", "yield",
            "oracle-rule"]
runs = {runs}
seed = 7
humans = ["table", "participant"]
[heuristic]
k = [1, 2]
[beta]
sweep = [0.5, 2]
sweep_runs = 2
"""


def _sha(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()[:16]


def _cli(*argv: str) -> str:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main([str(a) for a in argv])
    if code != 0:
        sys.exit(f"sumo-ipl {' '.join(map(str, argv))} failed ({code}): {err.getvalue().strip()}")
    return out.getvalue()


def _frame(path: Path) -> str:
    df = pd.read_parquet(path)
    return _sha(df.to_csv(index=False, float_format="%.17g").encode())


def traces(tmp: Path, seeds: int) -> None:
    for scenario in SCENARIOS:
        for planner in PLANNERS:
            for human in ("table", "participant"):
                for setting in ("safe", "unsafe"):
                    for seed in range(seeds):
                        path = tmp / "t.parquet"
                        printed = _cli("run", ROOT / scenario, "--planner", planner, "--human", human,
                                       "--setting", setting, "--seed", seed, "--trace", path)
                        printed = printed.replace(str(tmp), "TMP")
                        key = f"trace {scenario} {planner} {human} {setting} {seed}"
                        print(key, _sha(path.read_bytes()), _frame(path), _sha(printed.encode()))
    fcd = tmp / "t.fcd.xml"
    _cli("export", tmp / "t.parquet", "--format", "fcd", "-o", fcd)
    text = fcd.read_text()
    print("export fcd", _sha(text.encode()), "without comments", _sha(re.sub(r"<!--.*?-->", "", text).encode()))


def study(tmp: Path, runs: int) -> None:
    config = tmp / "hashes.toml"
    config.write_text(STUDY.format(root=ROOT, runs=runs))
    out = tmp / "study"
    _cli("eval", config, "--out", out, "--workers", 2, "--no-progress")
    records = sorted(json.dumps(json.loads(line), sort_keys=True)
                     for line in (out / "episodes.jsonl").read_text().splitlines())
    print("study records", len(records), _sha("\n".join(records).encode()))
    for name in ("summary.csv", "summary.md", "report.md"):
        print("study", name, _sha((out / name).read_bytes()))


def models(tmp: Path) -> None:
    data, model = tmp / "data", tmp / "models"
    data.mkdir()
    _cli("collect", "--scenarios", "intersection", "lane_switch", "--participants", 3, "--seed", 5,
         "--networks", ROOT / "networks", "--out", data)
    _cli("train", "--data", data, "--scenarios", "intersection", "lane_switch", "--networks", ROOT / "networks",
         "--out", model, "--seed", 5, "--n-fit", 200, "--ks", 2, "--workers", 1)
    for folder in (data, model):
        for path in sorted(folder.rglob("*")):
            if path.is_file():
                content = _frame(path) if path.suffix == ".parquet" else ""  # the rows, without the provenance
                print("file", path.relative_to(tmp), _sha(path.read_bytes()), content)


def run() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, default=2, help="seeds per trace cell (default 2)")
    parser.add_argument("--runs", type=int, default=2, help="runs per study cell (default 2)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        traces(Path(tmp), args.seeds)
        study(Path(tmp), args.runs)
        models(Path(tmp))


if __name__ == "__main__":
    run()
