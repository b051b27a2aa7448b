"""The learned human drivers: ``table`` (the policy table, the default) and ``gp`` (the GP itself).

At each decision the driver finds its input from the current Observation -- x = (d_H, d_R, v_H,
v_R) and the last k realised (a_R, a_H) pairs, zero-padded (section 4.2). ``table`` draws an action
class with the table's probabilities and applies what that class means (:class:`TableHuman`: the
planner's own model); ``gp`` applies an acceleration drawn with the episode's own random stream from
N(mean, s^2) for its intention, the GP's prediction at the exact input (slower; the held-out check of
the table).

For ``gp`` the spread s is, by default, the GP's predictive std. The draws may be correlated in time, as a
person's deviations from the average driver can be (a style that lasts seconds, beyond the k = 2 decisions
the model's history holds): a_H = mean + s * z_t with the AR(1) process z_t = rho * z_{t-1} +
sqrt(1 - rho^2) * e_t, e_t ~ N(0, 1), z_0 ~ N(0, 1). Each z_t is N(0, 1), so every single decision has
the model's distribution whatever rho is. rho = ``correlation`` if given (``table-R``: R / 100), else the
one training fitted to the held-out demonstrations for this driver (the model file's ``correlation.rho``:
the policy table's, by maximum likelihood of the table driver's class draws; the GP file's, of the GP
driver's standardised residuals; :mod:`sumo_ipl.demos.persistence`), else 0 for a model trained before
that fit. ``noise="aleatoric"`` draws with
the GP's noise std only (the spread of the demonstrated drivers around the learned function): a
smoother driver, but one the planner's model (the table's class probabilities) no longer matches. The draw is clipped to the range of a_H seen in training, so a
tail draw never asks for more than the demonstrated drivers did. Models are read from the models
folder of the scenario (``Scenario.models_dir``: ``<scenario>.policy.npz``, ``.gp.npz``), validated,
and cached per process.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..errors import ModelError
from ..world.scenario import Scenario
from ..world.state import HISTORY_LEN, Observation
from .base import HumanDriver
from ..intention.tables import PolicyTable, cached, is_past, load_policy, model_paths

if TYPE_CHECKING:
    from ..intention.gp import HumanGP

def _check_scenario(meta: dict, path: Path, scenario: Scenario) -> None:
    trained_for = meta.get("scenario")
    if trained_for != scenario.model_name:
        raise ModelError(f"{str(path)!r} was trained for scenario {trained_for!r}, not {scenario.model_name!r}; "
                         "restore the right file or retrain with `sumo-ipl train`")


def policy_for(scenario: Scenario, models_dir: Path | None = None) -> PolicyTable:
    """The validated policy table of ``scenario`` (from ``models_dir``, default: the scenario's)."""
    path = model_paths(models_dir or scenario.models_dir, scenario.model_name)[0]
    table = cached(path, load_policy)
    _check_scenario(table.meta, path, scenario)
    if table.bins.history_len > HISTORY_LEN:
        raise ModelError(f"{str(path)!r} uses history length {table.bins.history_len}, the co-simulation keeps "
                         f"{HISTORY_LEN}; retrain with k <= {HISTORY_LEN}")
    return table


def gp_for(scenario: Scenario, models_dir: Path | None = None) -> "tuple[dict[str, HumanGP], dict]":
    """The rebuilt GPs of ``scenario`` and their metadata."""
    from ..intention.gp import load_gp  # scikit-learn is only imported when the GP is really used

    path = (models_dir or scenario.models_dir) / f"{scenario.model_name}.gp.npz"
    models, meta = cached(path, load_gp)
    _check_scenario(meta, path, scenario)
    if int(meta["k"]) > HISTORY_LEN:
        raise ModelError(f"{str(path)!r} uses history length {meta['k']} > {HISTORY_LEN}; retrain")
    return models, meta


NOISE_MODES = ("aleatoric", "predictive")


def fitted_correlation(meta: dict) -> float:
    """The AR(1) correlation per decision training fitted for the driver of a model file (its metadata
    ``meta``: the policy table's for ``table``, the GP file's for ``gp``); 0 if it has none."""
    return float((meta.get("correlation") or {}).get("rho", 0.0))


def noise_std(meta: dict, intention: str) -> float:
    """The GP's noise standard deviation [m/s^2] for an intention (sqrt of the WhiteKernel variance)."""
    try:  # policy tables keep kernels under "kernel", GP files under "intentions"
        kernel = meta["kernel"][intention] if "kernel" in meta else meta["intentions"][intention]["kernel"]
        return float(np.sqrt(kernel["noise"]))
    except (KeyError, TypeError, ValueError):
        raise ModelError("the model's metadata lacks the GP noise level (kernel.<intention>.noise); "
                         "retrain with `sumo-ipl train`") from None


def _clip(a: float, meta: dict, intention: str) -> float:
    lo, hi = meta.get("a_H_range_mps2", {}).get(intention, (-np.inf, np.inf))
    return float(np.clip(a, lo, hi))


class _LearnedHuman(HumanDriver):
    """Shared by the table and GP drivers: load the model at reset, draw a_H around its mean."""

    def __init__(self, models_dir: str | Path | None = None, noise: str = "predictive",
                 correlation: float | None = None):
        if noise not in NOISE_MODES:
            raise ModelError(f"noise {noise!r} is unknown; use one of {', '.join(NOISE_MODES)}")
        if correlation is not None and not 0.0 <= correlation < 1.0:
            raise ModelError(f"correlation {correlation} must be in [0, 1)")
        self.models_dir = Path(models_dir) if models_dir else None
        #: as given; None: the models' own (``rho``, set at reset, is the one in use)
        self.noise, self.correlation = noise, None if correlation is None else float(correlation)

    def _load(self, scenario: Scenario, intention: str) -> dict:
        """Load and validate the model; return its metadata."""
        raise NotImplementedError

    def vtype(self, scenario: Scenario, intention: str) -> str:
        self._load(scenario, intention)  # refuse a bad model before SUMO inserts anything
        return super().vtype(scenario, intention)

    def reset(self, scenario, intention, rng) -> None:
        super().reset(scenario, intention, rng)
        self.meta = self._load(scenario, intention)
        self.spread = noise_std(self.meta, intention) if self.noise == "aleatoric" else None  # None: std
        self.rho = fitted_correlation(self.meta) if self.correlation is None else self.correlation
        self.z = float(rng.normal())

    def params(self) -> dict:
        """The noise and the correlation in use (after a reset: the models' own unless one was given), so
        a trace says which rho drove it even after the models are retrained."""
        rho = getattr(self, "rho", self.correlation)
        return {"noise": self.noise, **({} if rho is None else {"correlation": rho})}

    def gaussian(self, obs: Observation) -> tuple[float, float]:
        """(mean, predictive std) [m/s^2] of a_H at the observation."""
        raise NotImplementedError

    def _advance(self, obs: Observation) -> None:
        """The AR(1) draw of this decision: z_t = rho z_{t-1} + sqrt(1 - rho^2) e_t (z_0 drawn at reset)."""
        if obs.decision > 0:
            self.z = self.rho * self.z + np.sqrt(1.0 - self.rho * self.rho) * float(self.rng.normal())

    def act(self, obs: Observation) -> float:
        mean, std = self.gaussian(obs)
        self._advance(obs)
        return _clip(mean + (self.spread or std) * self.z, self.meta, self.intention)


class TableHuman(_LearnedHuman):
    """Drives by the policy table as the planner models it: at each decision a class with the table's
    probabilities for its intention and cell (the past table once a car is past the point), and the
    acceleration that class means in its role and at its distance and speed bins (``class_accel_mps2``; the role:
    whether it follows a car ahead, ``Observation.human_leader_gap_m``), so that it does
    exactly what the planner's search predicts (issue 17). The class is drawn by inverse CDF from the AR(1)
    draw z_t, u = Phi(z_t): each decision has the table's class distribution, and a cautious or bold streak
    lasts a few seconds. ``noise="aleatoric"`` instead draws a_H ~ N(mean[theta, cell], s^2) with the GP's noise std
    (a smoother driver, which the planner's class probabilities no longer describe).
    """

    name = "table"

    def act(self, obs: Observation) -> float:
        if self.noise == "aleatoric":
            return super().act(obs)
        self._advance(obs)
        t, bins = self.table, self.table.bins
        v = int(bins.speed_bin(obs.v_h_mps))
        if is_past(obs.d_h_m, obs.d_r_m):
            p = t.past_probs[v]
        else:
            p = t.probs[self.i, int(bins.cell(obs.d_h_m, obs.d_r_m, obs.v_h_mps, obs.v_r_mps,
                                              bins.padded_history(obs.history)))]
        u = 0.5 * math.erfc(-self.z / math.sqrt(2.0))  # Phi(z)
        c = min(int(np.searchsorted(np.cumsum(p), u, side="right")), len(p) - 1)
        return float(t.class_accel(obs.d_h_m, obs.v_h_mps, obs.human_leader_gap_m)[c])

    def _load(self, scenario, intention) -> dict:
        self.table = policy_for(scenario, self.models_dir)
        self.i = self.table.intention_index(intention)
        return self.table.meta

    def gaussian(self, obs: Observation) -> tuple[float, float]:
        return self.table.gaussian(self.i, obs.d_h_m, obs.d_r_m, obs.v_h_mps, obs.v_r_mps,
                                   self.table.bins.padded_history(obs.history))


class GPHuman(_LearnedHuman):
    """Drives by the GP at the exact input (x_t, h_t^k): slower than the table, for checking it."""

    name = "gp"

    def _load(self, scenario, intention) -> dict:
        models, meta = gp_for(scenario, self.models_dir)
        self.gp, self.k = models[intention], int(meta["k"])
        self.table = policy_for(scenario, self.models_dir)  # for the states past the point
        return meta

    def gaussian(self, obs: Observation) -> tuple[float, float]:
        if is_past(obs.d_h_m, obs.d_r_m):
            return self.table.gaussian(0, obs.d_h_m, obs.d_r_m, obs.v_h_mps, obs.v_r_mps, ())
        hist = np.zeros((self.k, 2))
        recent = list(obs.history)[-self.k:] if self.k else []
        if recent:
            hist[self.k - len(recent):] = recent
        g = np.concatenate([[obs.d_h_m, obs.d_r_m, obs.v_h_mps, obs.v_r_mps], hist.reshape(-1)])
        mean, std = self.gp.predict(g[None, :])
        return float(mean[0]), float(std[0])
