"""What a study is: a small TOML file (e.g. eval/paper.toml), plus command-line overrides.

Format (paths relative to the file)::

    name = "paper"
    networks = "../networks"               # folder with <scenario>.net.xml
    scenarios = ["intersection", "lane_merge", "lane_switch"]
    settings = ["safe", "unsafe"]
    planners = ["myopic", "heuristic", "ipl", "ipl-g"]
    runs = 200                             # per scenario and setting
    seed = 2018                            # base seed; every episode's seed derives from it
    human = "table"                        # the driver of the human car
    p_conservative = 0.5                   # P(the human is conservative) per run

    [heuristic]
    k = [1, 2, 3, 4]                       # all run; the best k is reported as "heuristic"

    [beta]                                 # the exploration weight of IPL / IPL-G
    sweep = [0.5, 1, 2, 4, 8, 16]          # chosen by a sweep on IPL (the paper's protocol)
    sweep_runs = 40                        # runs per scenario and setting in the sweep
    # value = 4.0                          # or fix it and skip the sweep

Every planner meets the same initial states, intentions and human seeds (a paired comparison):
run ``r`` of a scenario and setting has one seed, whatever the planner.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import re
import tomllib
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

from ..errors import InputError
from ..scenario import SETTINGS

@dataclass(frozen=True)
class StudyConfig:
    """A resolved study description."""

    name: str
    networks_dir: Path
    scenarios: tuple[str, ...]
    settings: tuple[str, ...] = SETTINGS
    planners: tuple[str, ...] = ("myopic", "heuristic", "ipl", "ipl-g")
    runs: int = 200
    seed: int = 2018
    human: str = "table"
    p_conservative: float = 0.5
    heuristic_k: tuple[int, ...] = (1, 2, 3, 4)
    beta_sweep: tuple[float, ...] = ()
    beta_sweep_runs: int = 40
    beta: float | None = None
    keep_traces: bool = False
    extra: dict = field(default_factory=dict)

    def network(self, scenario: str) -> Path:
        return self.networks_dir / f"{scenario}.net.xml"

    def fingerprint(self) -> str:
        """A hash of everything that decides the episodes' results (not workers or output folder)."""
        d = asdict(self)
        # The networks by content, not by where this checkout happens to lie.
        d["networks_dir"] = {sc: hashlib.sha256(self.network(sc).read_bytes()).hexdigest() for sc in self.scenarios}
        d.pop("keep_traces")
        d.pop("extra")
        return hashlib.sha256(json.dumps(d, sort_keys=True, default=str).encode()).hexdigest()[:16]

    def to_json(self, relative_to: Path | None = None) -> dict:
        """The config as JSON data; the networks folder relative to ``relative_to`` when given."""
        d = asdict(self)
        d.pop("extra")
        d["networks_dir"] = (os.path.relpath(self.networks_dir, relative_to) if relative_to
                             else str(self.networks_dir))
        return d


def _check(cond: bool, msg: str) -> None:
    if not cond:
        raise InputError(msg)


def load_config(path: str | Path, *, runs: int | None = None, scenarios: list[str] | None = None,
                planners: list[str] | None = None, settings: list[str] | None = None,
                keep_traces: bool | None = None) -> StudyConfig:
    """Read a study TOML and apply command-line overrides; validate everything."""
    path = Path(path)
    _check(path.is_file(), f"study file {str(path)!r} not found; give a TOML such as eval/paper.toml")
    try:
        doc = tomllib.loads(path.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise InputError(f"study file {str(path)!r} is not valid TOML ({exc}); fix its syntax") from None
    where = f"study file {str(path)!r}"
    known = {"name", "networks", "scenarios", "settings", "planners", "runs", "seed", "human",
             "p_conservative", "heuristic", "beta", "keep_traces"}
    unknown = sorted(set(doc) - known)
    _check(not unknown, f"{where}: unknown keys {unknown}; see the format in sumo_ipl/study/config.py")
    heur, beta = doc.get("heuristic", {}), doc.get("beta", {})
    try:
        cfg = StudyConfig(
            name=str(doc.get("name", path.stem)),
            networks_dir=(path.parent / doc.get("networks", "../networks")).resolve(),
            scenarios=tuple(scenarios or doc.get("scenarios", ("intersection", "lane_merge", "lane_switch"))),
            settings=tuple(settings or doc.get("settings", SETTINGS)),
            planners=tuple(planners or doc.get("planners", StudyConfig.planners)),
            runs=int(runs if runs is not None else doc.get("runs", 200)),
            seed=int(doc.get("seed", 2018)),
            human=str(doc.get("human", "table")),
            p_conservative=float(doc.get("p_conservative", 0.5)),
            heuristic_k=tuple(int(k) for k in heur.get("k", (1, 2, 3, 4))),
            beta_sweep=tuple(float(b) for b in beta.get("sweep", ())),
            beta_sweep_runs=int(beta.get("sweep_runs", 40)),
            beta=float(beta["value"]) if "value" in beta else None,
            keep_traces=bool(keep_traces if keep_traces is not None else doc.get("keep_traces", False)),
        )
    except (TypeError, ValueError) as exc:
        raise InputError(f"{where}: a value has the wrong type ({exc}); fix it") from None
    _check(cfg.runs >= 1, f"runs = {cfg.runs}: give at least 1 run")
    _check(0 <= cfg.seed < 2**31, f"{where}: seed {cfg.seed} must be in 0..2**31-1")
    _check(0.0 <= cfg.p_conservative <= 1.0, f"{where}: p_conservative = {cfg.p_conservative} must be in [0, 1]")
    _check(all(s in SETTINGS for s in cfg.settings), f"settings {cfg.settings}: use safe and/or unsafe")
    for sc in cfg.scenarios:
        _check(cfg.network(sc).is_file(), f"scenario {sc!r}: no network {str(cfg.network(sc))!r}; "
               "fix 'scenarios' or 'networks'")
    _check(len(cfg.planners) > 0, "no planners to run; list some in 'planners' or --planners")
    from ..human import HUMANS
    from ..planning import PLANNERS

    bad = [p for p in cfg.planners if p not in PLANNERS and not re.fullmatch(r"heuristic-\d+", p)]
    _check(not bad, f"unknown planner(s) {bad}; choose from {', '.join(sorted(PLANNERS))} or heuristic-K")
    _check(cfg.human in HUMANS, f"{where}: unknown human driver {cfg.human!r}; choose from {', '.join(sorted(HUMANS))}")
    _check(all(1 <= k <= 20 for k in cfg.heuristic_k) and cfg.heuristic_k,
           f"{where}: heuristic k {cfg.heuristic_k} must be whole numbers in 1..20")
    needs_beta = any(p in ("ipl", "ipl-g") for p in cfg.planners)
    if needs_beta:
        _check(cfg.beta is not None or len(cfg.beta_sweep) > 0,
               f"{where}: IPL planners need [beta] value = ... or a sweep = [...]")
        _check(all(math.isfinite(b) and b >= 0 for b in cfg.beta_sweep + ((cfg.beta,) if cfg.beta is not None else ())),
               f"{where}: beta values must be finite and >= 0")
        _check(cfg.beta_sweep_runs >= 1, f"{where}: beta sweep_runs must be >= 1")
    return cfg


def with_overrides(cfg: StudyConfig, **kw) -> StudyConfig:
    """A copy with some fields replaced."""
    return replace(cfg, **kw)
