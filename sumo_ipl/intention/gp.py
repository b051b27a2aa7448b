"""The GP human-behaviour model of section 4.2: fit, predict, and store it without pickle.

Input g = (x_t, h_t^k) = (d_H, d_R, v_H, v_R, a_R[t-k], a_H[t-k], ..., a_R[t-1], a_H[t-1]), zero-padded
for t < k; target a_H[t]. Covariance: signal variance x :class:`~sumo_ipl.intention.kernel.TiedRBF`
(the paper's eq. with sigma_d, sigma_v, sigma_a) + WhiteKernel (observation noise). The paper's
kernel has unit amplitude; we fit the amplitude too because accelerations are not unit-variance.
Mean function: the mean of the training targets ("set initially to be the mean of the training
data"); the GP models the residual. Predicted std includes the noise term, so it is the spread of
the human's next action, which is what the learned driver samples.

A fitted model is saved as arrays (training inputs, centred targets, kernel hyper-parameters) in
``models/<scenario>.gp.npz`` + ``.json``; :func:`load_gp` rebuilds each GP with ``optimizer=None``
and gets the same predictions, no code executed on reading.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from sklearn.exceptions import ConvergenceWarning
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import ConstantKernel, WhiteKernel

from ..errors import ModelError
from ..world.state import INTENTIONS
from .kernel import TiedRBF, groups_for
from .tables import _load, _save

JITTER = 1e-8  # GaussianProcessRegressor's alpha: numerical jitter only, the noise is the WhiteKernel
INITIAL = {"amplitude": 1.0, "sigma_d": 10.0, "sigma_v": 3.0, "sigma_a": 1.0, "noise": 0.5}
#: The noise variance is bounded below by 0.25 (m/s^2)^2, a std of 0.5 m/s^2. The demonstrated drivers
#: dawdle (Krauss sigma 0.1-0.4 of an accel of 1.5-2.6 m/s^2: random slow-downs of up to ~1 m/s^2), and
#: consecutive decisions of one interaction are nearly the same input, so with a lower bound the
#: optimiser interpolates single interactions (train MSE 0.001) instead of learning the policy.
#: Chosen by comparing held-out MSE on the intersection (k = 0, 2; 400 rows): floor 0.01 -> 0.46-1.00,
#: 0.1 -> 0.29-0.84, 0.3 -> 0.27-0.75 (m/s^2)^2; 0.25 was taken between the last two.
BOUNDS = {"amplitude": (1e-3, 1e2), "length_scale": (1e-1, 1e3), "noise": (0.25, 1e1)}


def make_kernel(k: int, params: dict | None = None):
    """amplitude * TiedRBF(sigma_d, sigma_v, sigma_a) + WhiteKernel(noise) for history length ``k``."""
    p = {**INITIAL, **(params or {})}
    return (ConstantKernel(p["amplitude"], BOUNDS["amplitude"])
            * TiedRBF((p["sigma_d"], p["sigma_v"], p["sigma_a"]), groups_for(k), BOUNDS["length_scale"])
            + WhiteKernel(p["noise"], BOUNDS["noise"]))


def kernel_params(kernel) -> dict:
    """The fitted hyper-parameters by name (amplitude is a variance, noise a variance [m^2/s^4])."""
    rbf = kernel.k1.k2
    return {"amplitude": float(kernel.k1.k1.constant_value), "sigma_d": float(rbf.length_scale[0]),
            "sigma_v": float(rbf.length_scale[1]), "sigma_a": float(rbf.length_scale[2]),
            "noise": float(kernel.k2.noise_level)}


@dataclass
class HumanGP:
    """One intention's GP: ``fit(X, y)`` then ``predict(X) -> (mean, std)`` [m/s^2]."""

    k: int
    random_state: int = 0
    optimize: bool = True
    params: dict = field(default_factory=dict)  # starting (or, with optimize=False, fixed) hyper-parameters

    def fit(self, X: np.ndarray, y: np.ndarray) -> "HumanGP":
        X, y = np.asarray(X, float), np.asarray(y, float)
        if X.ndim != 2 or X.shape[1] != 4 + 2 * self.k or len(X) != len(y) or len(y) < 2:
            raise ModelError(f"GP input has shape {X.shape} for k = {self.k}; need (n >= 2, {4 + 2 * self.k})")
        self.y_mean_ = float(y.mean())  # mean function, section 4.2
        self.gp_ = GaussianProcessRegressor(make_kernel(self.k, self.params), alpha=JITTER,
                                            optimizer="fmin_l_bfgs_b" if self.optimize else None,
                                            n_restarts_optimizer=0, random_state=self.random_state)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ConvergenceWarning)
            self.gp_.fit(X, y - self.y_mean_)
        self.params_ = kernel_params(self.gp_.kernel_)
        return self

    def predict(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        mean, std = self.gp_.predict(np.atleast_2d(np.asarray(X, float)), return_std=True)
        return mean + self.y_mean_, std

    @property
    def X_train_(self) -> np.ndarray:
        return self.gp_.X_train_


def save_gp(models: dict[str, HumanGP], path: str | Path, meta: dict) -> None:
    """Write the GPs of every intention (training subsample + hyper-parameters) as ``.npz`` + ``.json``."""
    arrays, per = {}, {}
    for intention, m in models.items():
        arrays[f"X_{intention}"] = m.X_train_
        arrays[f"y_{intention}"] = m.gp_.y_train_ + m.y_mean_
        per[intention] = {"y_mean_mps2": m.y_mean_, "kernel": m.params_, "n_train": int(len(m.X_train_))}
    k = {m.k for m in models.values()}.pop()
    _save(Path(path), "gp_model", arrays, {"k": k, "intentions": per, **meta})


def load_gp(path: str | Path) -> tuple[dict[str, HumanGP], dict]:
    """Rebuild the GPs of a ``.gp.npz`` (``optimizer=None``: the stored hyper-parameters are used as they are)."""
    names = tuple(f"{q}_{i}" for i in INTENTIONS for q in ("X", "y"))
    arrays, meta = _load(Path(path), "gp_model", names)
    try:
        k = int(meta["k"])
        per = {i: meta["intentions"][i] for i in INTENTIONS}
        params = {i: {n: float(per[i]["kernel"][n]) for n in INITIAL} for i in INTENTIONS}
    except (KeyError, TypeError, ValueError):
        raise ModelError(f"{str(path)!r} metadata lacks k or kernel hyper-parameters per intention; retrain") from None
    models = {}
    for i in INTENTIONS:
        X, y = arrays[f"X_{i}"].astype(float), arrays[f"y_{i}"].astype(float)
        if X.ndim != 2 or X.shape[1] != 4 + 2 * k or y.shape != (len(X),) or len(X) < 2:
            raise ModelError(f"{str(path)!r}: {i} training arrays have shapes {X.shape}, {y.shape}, not (n, {4 + 2 * k}) "
                             "and (n,); retrain")
        if not (np.all(np.isfinite(X)) and np.all(np.isfinite(y)) and all(np.isfinite(list(params[i].values())))
                and all(v > 0 for v in params[i].values())):
            raise ModelError(f"{str(path)!r}: {i} holds non-finite data or non-positive hyper-parameters; retrain")
        m = HumanGP(k, optimize=False, params=params[i])
        m.fit(X, y)
        m.y_mean_ = float(per[i]["y_mean_mps2"])  # the stored mean function, exactly
        models[i] = m
    return models, meta
