"""The learned human model as tables: the policy table pi_H and the safe-probability table p_G.

Both are first-class, documented objects that the planner reads (never the GP itself, which is
too slow inside a search). They are stored as ``.npz`` (read with ``allow_pickle=False``, so loading runs no code)
plus a JSON sidecar of metadata; loading validates version, bins, shapes and finite values.

Policy table (section 4.2): for every intention and every cell of :class:`sumo_ipl.intention.bins.Bins`
(k = 2: 3^8 cells), the GP's predicted human acceleration ``mean_mps2``/``std_mps2`` [m/s^2] and
``probs``, the probabilities of the three acceleration classes (decelerate, keep, accelerate) under
that Gaussian. These cells describe the *approach*: both cars before the colliding point (d >= 0; the
paper's "near" bin is [0, 5)). Once either front bumper is past the point the interaction is over and
the intention no longer shows, so those states have their own small table, pooled over the
intentions and indexed by the human's speed bin only: ``past_mean_mps2``, ``past_std_mps2`` and
``past_probs`` (the 3^8 layout of the approach is kept; "past" never shares the "near" cells).

What a class means in m/s^2 (``class_accel_mps2``, by the human's role and its distance and speed bins): the
mean realised a_H of the training demonstrations that fall in each class, both intentions pooled. By distance
too, because a class means different things at different distances: 20 m from the point a yielding human
brakes hard, far back in a stream a "decelerate" is a cruising car's wobble (pooled over the distances,
the streams' decelerate meant -0.6 m/s^2, too little to yield with). By role (:data:`ROLES`: the human
leads, no car ahead of it within ``LEADER_LOOKAHEAD_M``, or follows one), because a stream's head answers a
claim with its own brakes and its followers, eight rows in ten, with a car's gap ahead of them (in the shipped
platoon's demonstrations a decelerate 5-20 m before the point at high speed means -1.52 m/s^2 for a human that
leads and -0.43 for one that follows; format 5, docs/human_model.md). The planner's search moves
a predicted human by these (:mod:`sumo_ipl.planners.search`), so a predicted "decelerate" slows the car
as the demonstrated humans slowed, not at a fixed rate. Pooled over the intentions, because the intention
shows in *which* class a human chooses (``probs``); pooling keeps each predicted human's motion a function
of its own class sequence, which the search's factored tree needs (see there); the role is read once per
decision (the human's leader then), so it is fixed in a pair's whole search and keeps the tree factored too.

Safe-probability table (section 4.3): p_G(x, a_R) = (alpha + n) / (alpha + beta + n) with the
Beta prior alpha = 0.05, beta = 5 in every cell and n the count of (state cell, a_R) in the expert
demonstrations D_G.
"""

from __future__ import annotations

import hashlib
import json
import math
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .bins import Bins
from ..errors import ModelError
from ..files import atomic_text, atomic_write, check_input
from .table_format import parse_meta
from ..world.state import INTENTIONS, RobotAction

FORMAT_VERSION = 5  # 3: class_accel_mps2; 4: by distance and speed bin; 5: by role too
#: The roles of a human by which a class's acceleration is learned: no car ahead of it that it follows
#: (within ``LEADER_LOOKAHEAD_M``), or one (:func:`role_index`)
ROLES = ("leads", "follows")
PRIOR_ALPHA = 0.05
PRIOR_BETA = 5.0


def is_past(d_h_m, d_r_m):
    """Is either front bumper past the colliding point (the interaction over)? Vectorised."""
    return (np.asarray(d_h_m) < 0) | (np.asarray(d_r_m) < 0)


def role_index(leader_gap_m):
    """The human's role (index into :data:`ROLES`) from the bumper gap to the car ahead that it follows (inf:
    none): 0 leads, 1 follows. Vectorised."""
    return np.isfinite(np.asarray(leader_gap_m, dtype=float)).astype(np.int64)


def class_probs(mean_mps2: np.ndarray, std_mps2: np.ndarray, bins: Bins) -> np.ndarray:
    """P(decelerate), P(keep), P(accelerate) of N(mean, std^2) over the acceleration bins: shape (..., 3)."""
    from scipy.stats import norm

    edges = np.asarray(bins.accel_mps2)
    std = np.maximum(np.asarray(std_mps2, dtype=float), 1e-6)
    cdf = norm.cdf((edges[None, :] - np.asarray(mean_mps2, dtype=float).reshape(-1, 1)) / std.reshape(-1, 1))
    p = np.diff(np.concatenate([np.zeros((cdf.shape[0], 1)), cdf, np.ones((cdf.shape[0], 1))], axis=1), axis=1)
    return p.reshape(np.shape(mean_mps2) + (len(edges) + 1,))


@dataclass(frozen=True)
class PolicyTable:
    """pi_H(a_H | x, h^k, theta) tabulated: arrays indexed [intention, cell]."""

    bins: Bins
    intentions: tuple[str, ...]
    mean_mps2: np.ndarray  # (n_intentions, n_cells)
    std_mps2: np.ndarray  # (n_intentions, n_cells)
    probs: np.ndarray  # (n_intentions, n_cells, n_accel_bins)
    past_mean_mps2: np.ndarray  # (n_speed,): either car past the point, by the human's speed bin
    past_std_mps2: np.ndarray  # (n_speed,)
    past_probs: np.ndarray  # (n_speed, n_accel_bins)
    meta: dict = field(default_factory=dict)
    #: (n_roles, n_distance, n_speed, n_accel_bins): the mean a_H [m/s^2] of each class by the human's role
    #: (:data:`ROLES`) and distance and speed bins (module docstring)
    class_accel_mps2: np.ndarray = field(kw_only=True)

    def __post_init__(self):
        n_i, n_c, n_a, n_v = len(self.intentions), self.bins.n_cells, self.bins.n_accel, self.bins.n_speed
        n_d = self.bins.n_distance
        for name, shape in (("mean_mps2", (n_i, n_c)), ("std_mps2", (n_i, n_c)), ("probs", (n_i, n_c, n_a)),
                            ("past_mean_mps2", (n_v,)), ("past_std_mps2", (n_v,)), ("past_probs", (n_v, n_a)),
                            ("class_accel_mps2", (len(ROLES), n_d, n_v, n_a))):
            arr = getattr(self, name)
            if arr.shape != shape:
                raise ModelError(f"policy table {name} has shape {arr.shape}, expected {shape} for its bins; retrain")
            if not np.all(np.isfinite(arr)):
                raise ModelError(f"policy table {name} holds NaN or inf; retrain the model")
        for std, probs in ((self.std_mps2, self.probs), (self.past_std_mps2, self.past_probs)):
            if np.any(std < 0) or np.any(probs < 0) or not np.allclose(probs.sum(-1), 1.0, atol=1e-6):
                raise ModelError("policy table has negative std or class probabilities that do not sum to 1; retrain")
        if np.any(self.bins.accel_bin(self.class_accel_mps2) != np.arange(n_a)):
            raise ModelError("policy table class_accel_mps2 holds a value outside its own class; retrain")

    @property
    def expected_mps2(self) -> np.ndarray:
        """(n_intentions, n_cells): the mean a_H [m/s^2] the table's class probabilities imply for a human that
        leads, each class meaning ``class_accel_mps2`` at the cell's human distance and speed bins (what the
        planner and the table human use; ``mean_mps2`` is the GP's, the prior of the probabilities)."""
        cell = np.unravel_index(np.arange(self.bins.n_cells), self.bins.cell_shape)
        return np.sum(self.probs * self.class_accel_mps2[0, cell[0], cell[2]][None], axis=-1)

    def class_accel(self, d_h_m, v_h_mps, leader_gap_m=np.inf) -> np.ndarray:
        """What each class means [m/s^2] for a human at distance ``d_h_m`` and speed ``v_h_mps`` (their bins;
        past the point, d < 0, is the "near" bin) with the car it follows ``leader_gap_m`` ahead (inf: none;
        :func:`role_index`): shape (..., n_accel)."""
        return self.class_accel_mps2[role_index(leader_gap_m), self.bins.distance_bin(d_h_m),
                                     self.bins.speed_bin(v_h_mps)]

    def gaussian(self, intention_index: int, d_h_m: float, d_r_m: float, v_h_mps: float, v_r_mps: float,
                 history_flat) -> tuple[float, float]:
        """(mean, std) [m/s^2] of a_H: the approach cell, or the past table once a car is past the point."""
        if is_past(d_h_m, d_r_m):
            v = int(self.bins.speed_bin(v_h_mps))
            return float(self.past_mean_mps2[v]), float(self.past_std_mps2[v])
        c = int(self.bins.cell(d_h_m, d_r_m, v_h_mps, v_r_mps, history_flat))
        return float(self.mean_mps2[intention_index, c]), float(self.std_mps2[intention_index, c])

    def intention_index(self, intention: str) -> int:
        try:
            return self.intentions.index(intention)
        except ValueError:
            raise ModelError(f"the policy table has no intention {intention!r} (it has {self.intentions})") from None


@dataclass(frozen=True)
class SafeTable:
    """p_G(x, a_R) over state cells and the scenario's robot actions: arrays indexed [state, action]."""

    bins: Bins
    actions: tuple[str, ...]  # RobotAction values
    counts: np.ndarray  # (n_states, n_actions), n(x, a_R) in D_G
    alpha: float = PRIOR_ALPHA
    beta: float = PRIOR_BETA
    meta: dict = field(default_factory=dict)

    def __post_init__(self):
        shape = (self.bins.n_states, len(self.actions))
        if self.counts.shape != shape:
            raise ModelError(f"safe table counts have shape {self.counts.shape}, expected {shape}; retrain")
        if not np.all(np.isfinite(self.counts)) or np.any(self.counts < 0):
            raise ModelError("safe table counts must be finite and non-negative; retrain")
        if not (self.alpha > 0 and self.beta > 0):
            raise ModelError("safe table prior alpha and beta must be positive")
        for a in self.actions:
            RobotAction(a)

    @property
    def p_safe(self) -> np.ndarray:
        """Posterior mean (alpha + n) / (alpha + beta + n), section 4.3."""
        return (self.alpha + self.counts) / (self.alpha + self.beta + self.counts)

    def action_index(self, action: RobotAction) -> int:
        try:
            return self.actions.index(action.value)
        except ValueError:
            raise ModelError(f"the safe table has no action {action.value!r}") from None


# -- files ---------------------------------------------------------------------------------

def _write_npz(path: str, arrays: dict) -> None:
    """Like ``np.savez_compressed`` but byte-for-byte reproducible: numpy stamps each zip member with
    the current time, so the same arrays gave a different file (and checksum) on every run."""
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for name, arr in arrays.items():
            info = zipfile.ZipInfo(f"{name}.npy", date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            with zf.open(info, "w", force_zip64=True) as fh:
                np.lib.format.write_array(fh, np.asarray(arr), allow_pickle=False)


def _save(path: Path, kind: str, arrays: dict, meta: dict) -> None:
    path = Path(path)
    meta = {"format": kind, "format_version": FORMAT_VERSION, **meta}

    atomic_write(path, lambda tmp: _write_npz(tmp, arrays))
    meta["sha256"] = hashlib.sha256(path.read_bytes()).hexdigest()
    side = path.with_suffix(".json")
    atomic_text(side, json.dumps(meta, indent=2, sort_keys=True) + "\n")


def _load(path: Path, kind: str, names: tuple[str, ...]) -> tuple[dict, dict]:
    path = Path(path)
    side = path.with_suffix(".json")
    for p in (path, side):
        if not p.exists():
            name, folder = p.name.split(".")[0], str(p.parent)
            raise ModelError(f"no models for scenario {name!r} in {folder!r} ({p.name} is missing): run "
                             f"`sumo-ipl collect --scenarios {name}` then `sumo-ipl train --scenarios {name} "
                             f"--out {folder}` (NAME or its scenario file), or pass --models DIR")
        check_input(p, "model file")
    try:
        meta = json.loads(side.read_bytes().decode("utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ModelError(f"model metadata {str(side)!r} is not valid JSON ({exc}); retrain or restore it") from None
    if isinstance(meta, dict) and meta.get("format_version") != FORMAT_VERSION:
        raise ModelError(f"{str(path)!r} has format version {meta.get('format_version')}, this sumo-ipl reads "
                         f"{FORMAT_VERSION}; retrain with `sumo-ipl train`")
    meta = parse_meta(meta, kind, f"model metadata {str(side)!r}")
    digest = hashlib.sha256(path.read_bytes()).hexdigest()
    if meta.get("sha256") != digest:
        raise ModelError(f"{str(path)!r} does not match the checksum in its metadata (corrupt or replaced); "
                         "retrain or restore it")
    try:
        with np.load(path, allow_pickle=False) as z:
            missing = [n for n in names if n not in z.files]
            if missing:
                raise ModelError(f"{str(path)!r} lacks arrays {missing}; retrain")
            arrays = {n: z[n] for n in names}
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as exc:
        raise ModelError(f"{str(path)!r} is not a readable .npz ({type(exc).__name__}); retrain or restore it") from None
    return arrays, meta


def save_policy(table: PolicyTable, path: str | Path) -> None:
    """Write a policy table (``.npz`` + ``.json``)."""
    _save(Path(path), "policy_table", {"mean_mps2": table.mean_mps2, "std_mps2": table.std_mps2, "probs": table.probs,
                                       "past_mean_mps2": table.past_mean_mps2, "past_std_mps2": table.past_std_mps2,
                                       "past_probs": table.past_probs, "class_accel_mps2": table.class_accel_mps2},
          {"bins": table.bins.to_dict(), "intentions": list(table.intentions), **table.meta})


def load_policy(path: str | Path) -> PolicyTable:
    """Read and validate a policy table."""
    names = ("mean_mps2", "std_mps2", "probs", "past_mean_mps2", "past_std_mps2", "past_probs")
    arrays, meta = _load(Path(path), "policy_table", names + ("class_accel_mps2",))
    bins = Bins.from_dict(meta.get("bins", {}))
    intentions = tuple(meta.get("intentions", ()))
    if set(intentions) != set(INTENTIONS):
        raise ModelError(f"{str(path)!r} covers intentions {intentions}, expected {INTENTIONS}; retrain")
    extra = {k: v for k, v in meta.items() if k not in ("bins", "intentions")}
    return PolicyTable(bins, intentions, *(arrays[n].astype(float) for n in names), extra,
                       class_accel_mps2=arrays["class_accel_mps2"].astype(float))


def save_safe(table: SafeTable, path: str | Path) -> None:
    """Write a safe-probability table (``.npz`` + ``.json``)."""
    _save(Path(path), "safe_table", {"counts": table.counts},
          {"bins": table.bins.to_dict(), "actions": list(table.actions), "alpha": table.alpha,
           "beta": table.beta, **table.meta})


def load_safe(path: str | Path) -> SafeTable:
    """Read and validate a safe-probability table."""
    arrays, meta = _load(Path(path), "safe_table", ("counts",))
    bins = Bins.from_dict(meta.get("bins", {}))
    try:
        alpha, beta = float(meta["alpha"]), float(meta["beta"])
        actions = tuple(meta["actions"])
    except (KeyError, TypeError, ValueError):
        raise ModelError(f"{str(path)!r} metadata lacks alpha, beta or actions; retrain") from None
    if not (math.isfinite(alpha) and math.isfinite(beta)):
        raise ModelError(f"{str(path)!r} has a non-finite prior; retrain")
    try:
        extra = {k: v for k, v in meta.items() if k not in ("bins", "actions", "alpha", "beta")}
        return SafeTable(bins, actions, arrays["counts"].astype(float), alpha, beta, extra)
    except ValueError as exc:
        raise ModelError(f"{str(path)!r} names an unknown robot action ({exc}); retrain") from None


_CACHE: dict[tuple, object] = {}


def cached(path: Path, loader):
    """``loader(path)``, kept per process: a model file is read and validated once, and again only when
    its array file or metadata sidecar changed (modification time or size)."""
    try:
        key = (str(Path(path).resolve()), loader.__name__,
               *((st.st_mtime_ns, st.st_size) for st in (Path(path).stat(), Path(path).with_suffix(".json").stat())))
    except OSError:  # missing: the loader says so, in one line
        key = None
    if key is None or key not in _CACHE:
        value = loader(path)
        if key is not None:
            _CACHE[key] = value
        return value
    return _CACHE[key]


def model_paths(models_dir: str | Path, scenario_name: str) -> tuple[Path, Path]:
    """Where the policy and safe tables of a scenario live: ``models/<scenario>.{policy,safe}.npz``."""
    d = Path(models_dir)
    return d / f"{scenario_name}.policy.npz", d / f"{scenario_name}.safe.npz"
