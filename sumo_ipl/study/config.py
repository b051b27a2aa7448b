"""What a study is: a small TOML file (e.g. eval/paper.toml), plus command-line overrides.

Format (paths relative to the file; schema :class:`StudyFile`, every key optional)::

    name = "paper"                         # letters, digits, . _ - (default: the file's name)
    networks = "../networks"               # folder with <scenario>.net.xml
    scenarios = ["intersection", "lane_merge", "lane_switch"]   # names in networks, or scenario files
                                           # ("mine.scenario.toml", e.g. from `sumo-ipl scenario`)
    # models = "../models"                 # models folder of every scenario (default: each one's own)
    settings = ["safe", "unsafe"]
    planners = ["myopic", "heuristic", "ipl", "ipl-g"]   # any registered planner, heuristic-K
    runs = 200                             # per scenario and setting (1..100000)
    seed = 2018                            # base seed (0..2**31-1); every episode's seed derives from it
    humans = ["table"]                     # the drivers of the human car; every run meets each (paired)
    # human = "table"                      # the older spelling of a one-element list
    p_conservative = 0.5                   # P(the human is conservative) per run
    keep_traces = false                    # also save every episode's trace in OUT/traces/
    # warmup_s = 60.0                      # the route files' other demand runs this long before each
                                           # episode's cars are inserted into it (0..86400 s, whole steps;
                                           # default 0: an empty network, as before)

    [heuristic]
    k = [1, 2, 3, 4]                       # all run; the best k is reported as "heuristic"

    [beta]                                 # the exploration weight of IPL / IPL-G
    sweep = [0.5, 1, 2, 4, 8, 16]          # chosen per scenario by a sweep on IPL (the paper's protocol)
    sweep_runs = 40                        # runs per scenario and setting in the sweep
    # value = 4.0                          # or fix it for every scenario and skip the sweep

Every planner meets the same initial states, intentions and human seeds (a paired comparison):
run ``r`` of a scenario and setting has one seed, whatever the planner and the human.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Annotated, Literal

from pydantic import AfterValidator, Field, model_validator

from ..errors import InputError
from ..files import check_input, read_toml
from ..planners import PLANNERS
from ..world.scenario import SETTINGS
from ..parsing import Name as FileName, Strict, parse

FORMAT_HELP = "see the format in sumo_ipl/study/config.py"
MAX_RUNS = 100_000
Name = Annotated[str, Field(min_length=1, max_length=64)]
ScenarioEntry = Annotated[str, Field(min_length=1, max_length=4096)]  # a name, or a scenario file (*.toml)
Beta = Annotated[float, Field(ge=0, allow_inf_nan=False)]


def _once(values: list) -> list:
    if len(set(values)) != len(values):
        raise ValueError("lists a value twice or more; name each once")
    return values


Once = AfterValidator(_once)


class HeuristicSection(Strict):
    k: Annotated[list[Annotated[int, Field(ge=1, le=20)]], Once] = Field(default=[1, 2, 3, 4], min_length=1)


class BetaSection(Strict):
    sweep: Annotated[list[Beta], Once] = []
    sweep_runs: Annotated[int, Field(ge=1, le=MAX_RUNS)] = 40
    value: Beta | None = None


class StudyFile(Strict):
    """The schema of a study TOML."""

    name: FileName | None = None
    networks: Annotated[str, Field(min_length=1)] = "../networks"
    models: Annotated[str, Field(min_length=1)] | None = None
    scenarios: Annotated[list[ScenarioEntry], Once] = Field(default=["intersection", "lane_merge", "lane_switch"], min_length=1)
    settings: Annotated[list[Literal["safe", "unsafe"]], Once] = Field(default=list(SETTINGS), min_length=1)
    planners: Annotated[list[Name], Once] = Field(default=["myopic", "heuristic", "ipl", "ipl-g"], min_length=1)
    runs: Annotated[int, Field(ge=1, le=MAX_RUNS)] = 200
    seed: Annotated[int, Field(ge=0, le=2**31 - 1)] = 2018
    humans: Annotated[list[Name], Once] | None = Field(default=None, min_length=1)
    human: Name | None = None
    p_conservative: Annotated[float, Field(ge=0, le=1)] = 0.5
    keep_traces: bool = False
    warmup_s: Annotated[float, Field(ge=0, le=86_400, allow_inf_nan=False)] = 0.0
    heuristic: HeuristicSection = HeuristicSection()
    beta: BetaSection = BetaSection()

    @model_validator(mode="after")
    def _one_spelling(self):
        if self.human is not None and self.humans is not None:
            raise ValueError("gives both 'human' and 'humans'; keep 'humans' only")
        return self


def explores(planner: str) -> bool:
    """Does ``planner`` (a name of a study's ``planners``) explore, so take the study's beta? The
    registry's trait ``explores``; False for a name it does not know (refused when a study is loaded)."""
    return PLANNERS.knows(planner) and PLANNERS.has(planner, "explores")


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
    humans: tuple[str, ...] = ("table",)
    p_conservative: float = 0.5
    heuristic_k: tuple[int, ...] = (1, 2, 3, 4)
    beta_sweep: tuple[float, ...] = ()
    beta_sweep_runs: int = 40
    beta: float | None = None
    keep_traces: bool = False
    #: Scenarios given as files, by name: (scenario file, its network); the rest are in networks_dir.
    scenario_files: dict = field(default_factory=dict)
    models_dir: Path | None = None  # None: each scenario's own models folder
    extra: dict = field(default_factory=dict)
    warmup_s: float = 0.0  # the route files' other demand runs this long before every episode

    @property
    def needs_beta(self) -> bool:
        """Does a planner of the study explore, so need the study's beta?"""
        return any(explores(p) for p in self.planners)

    def network(self, scenario: str) -> Path:
        if scenario in self.scenario_files:
            return self.scenario_files[scenario][1]
        return self.networks_dir / f"{scenario}.net.xml"

    def source(self, scenario: str) -> str:
        """What a worker loads the scenario from: its scenario file, or its network."""
        return str(self.scenario_files[scenario][0] if scenario in self.scenario_files else self.network(scenario))

    def fingerprint(self) -> str:
        """A hash of everything that decides the episodes' results (not workers or output folder)."""
        d = asdict(self)
        # The networks by content, not by where this checkout happens to lie.
        d["networks_dir"] = {sc: hashlib.sha256(self.network(sc).read_bytes()).hexdigest() for sc in self.scenarios}
        d.pop("keep_traces")
        d.pop("extra")
        d.pop("models_dir")  # where the models lie, like where the networks lie, is not a result (what they are is)
        if not self.warmup_s:  # (absent without a warm-up: earlier studies keep their fingerprint)
            d.pop("warmup_s")
        if self.scenario_files:  # (absent for named scenarios: earlier studies keep their fingerprint)
            d["scenario_files"] = {sc: hashlib.sha256(f.read_bytes()).hexdigest()
                                   for sc, (f, _) in self.scenario_files.items()}
        else:
            d.pop("scenario_files")
        d["models"] = self.models_fingerprint()
        if not d["models"]:  # (nothing of the study reads models: earlier such studies keep their fingerprint)
            d.pop("models")
        return hashlib.sha256(json.dumps(d, sort_keys=True, default=str).encode()).hexdigest()[:16]

    def models_fingerprint(self) -> dict:
        """Per scenario, the sha256 of each of its learned-model sidecars (policy, safe, GP; None: not there)
        when a planner or human of the study reads models, by content: records made with other models
        (retrained, or another folder's) are another study's. {} when none reads models."""
        from ..humans import HUMANS
        from ..world.scenario import default_scenario_path, model_sidecars

        if not (any(PLANNERS.has(p, "needs_models") for p in self.planners)
                or any(HUMANS.has(h, "needs_models") for h in self.humans)):
            return {}
        out = {}
        for sc in self.scenarios:
            path = self.scenario_files[sc][0] if sc in self.scenario_files else default_scenario_path(self.network(sc))
            files = model_sidecars(path, self.models_dir) if Path(path).is_file() else []
            out[sc] = {f.name: hashlib.sha256(f.read_bytes()).hexdigest() if f.is_file() else None for f in files}
        return out

    def to_json(self, relative_to: Path | None = None) -> dict:
        """The config as JSON data; the networks folder relative to ``relative_to`` when given."""
        d = asdict(self)
        d.pop("extra")
        if not self.warmup_s:
            d.pop("warmup_s")

        def rel(p):
            return os.path.relpath(p, relative_to) if relative_to else str(p)
        for key, value in (("scenario_files", {sc: rel(f) for sc, (f, _) in self.scenario_files.items()}),
                           ("models_dir", self.models_dir and rel(self.models_dir))):
            if value:
                d[key] = value
            else:
                d.pop(key)
        d["networks_dir"] = (os.path.relpath(self.networks_dir, relative_to) if relative_to
                             else str(self.networks_dir))
        return d


def _check(cond: bool, msg: str) -> None:
    if not cond:
        raise InputError(msg)


def load_config(path: str | Path, *, runs: int | None = None, scenarios: list[str] | None = None,
                planners: list[str] | None = None, settings: list[str] | None = None,
                humans: list[str] | None = None, keep_traces: bool | None = None,
                models: str | None = None) -> StudyConfig:
    """Read a study TOML and apply command-line overrides (None: keep the file's); validate everything."""
    path = Path(path)
    doc = read_toml(path, "study file")
    where = f"study file {str(path)!r}"
    overrides = {"runs": runs, "scenarios": scenarios, "planners": planners, "settings": settings,
                 "humans": humans, "keep_traces": keep_traces, "models": models}
    for key, val in overrides.items():
        if val is not None:
            doc[key] = val
            if key == "humans":
                doc.pop("human", None)
    f = parse(StudyFile, doc, where, FORMAT_HELP)
    from ..world.scenario import is_scenario_file, load as load_scenario

    names, files = [], {}
    models_dir = (path.parent / f.models).resolve() if f.models else None
    for entry in f.scenarios:
        if is_scenario_file(entry):
            sc = load_scenario(None, scenario_file=(path.parent / entry).resolve(), models_dir=models_dir)
            _check(sc.name not in names, f"{where}: 'scenarios' names scenario {sc.name!r} twice; name each once")
            files[sc.name] = (sc.scenario_path, sc.network_path.resolve())
            entry = sc.name
        names.append(entry)
    cfg = StudyConfig(
        name=f.name or re.sub(r"[^A-Za-z0-9_.-]", "_", path.stem).lstrip(".-")[:64] or "study",
        networks_dir=(path.parent / f.networks).resolve(),
        scenarios=tuple(names), settings=tuple(f.settings), planners=tuple(f.planners),
        runs=f.runs, seed=f.seed, humans=tuple(f.humans or [f.human or "table"]),
        p_conservative=f.p_conservative, heuristic_k=tuple(f.heuristic.k),
        beta_sweep=tuple(float(b) for b in f.beta.sweep), beta_sweep_runs=f.beta.sweep_runs,
        beta=None if f.beta.value is None else float(f.beta.value), keep_traces=f.keep_traces,
        scenario_files=files, models_dir=models_dir, warmup_s=float(f.warmup_s),
    )
    _check(models_dir is None or models_dir.is_dir(), f"{where}: models folder {str(models_dir)!r} does not exist; "
           "fix 'models' (relative to the study file) or train into it (`sumo-ipl train --out DIR`)")
    for sc in cfg.scenarios:
        _check(cfg.network(sc).is_file(), f"scenario {sc!r}: no network {str(cfg.network(sc))!r}; "
               "fix 'scenarios' or 'networks'")
        check_input(cfg.network(sc), "network file")
    from ..humans import HUMANS

    bad = [p for p in cfg.planners if not PLANNERS.knows(p)]
    _check(not bad, f"unknown planner(s) {bad}; choose from {PLANNERS.choices()}")
    for h in cfg.humans:  # an unknown name, or a numbered one out of range (table-100), says why
        try:
            HUMANS.resolve(h)
        except InputError as exc:
            _check(False, f"{where}: {exc}")
    if cfg.needs_beta:
        _check(cfg.beta is not None or len(cfg.beta_sweep) > 0,
               f"{where}: IPL planners need [beta] value = ... or a sweep = [...]")
    return cfg
