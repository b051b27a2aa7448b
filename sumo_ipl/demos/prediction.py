"""How well the learned human model predicts the participants' actions: held-out log-loss (issue 17).

Fig. 3 reports the GP's mean squared error of a_H; the planner uses *classes* (decelerate, keep,
accelerate) and their probabilities, so what matters to it is the log-loss of the observed class, in
nats per decision, on the interactions held out of training (the same 80/20 split by episode as
``sumo-ipl train``, per intention), on the approach (both cars before the point). Per scenario,
intention and subset ("all", and "after a claim": the robot's last action was accelerate), on the rows
where the human's a_H is its own (not held back by the car ahead of it, :func:`schema.answers`):

- ``floor``: the participant's own distribution, N(intended a_H, its execution noise) over the classes
  (the demonstrations' ``a_H_intended_mps2`` and ``a_H_noise_mps2``; NaN for data without them). No model
  can do better on average, up to speed clipping within the period.
- ``table``: the policy table's class probabilities for the row's cell and the true intention (what the
  oracle-myopic planner uses).
- ``gp``: the GP's Gaussian at the row's own inputs (no binning), over the classes.
- ``blind``: the table with the intention unknown (the 0.5 / 0.5 mixture: what myopic starts from).
- ``marginal``: the class frequencies of the intention's training rows (a model that ignores the state).

Probabilities are floored at 1e-6 so that one impossible class costs 13.8 nats rather than infinity.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from . import schema
from ..intention.gp import load_gp
from ..intention.tables import PolicyTable, class_probs, is_past, load_policy, model_paths
from .train import TrainConfig, design, split

PROB_FLOOR = 1e-6
MODELS = ("floor", "table", "gp", "blind", "marginal")


def _nll(p: np.ndarray, cls: np.ndarray) -> np.ndarray:
    return -np.log(np.maximum(p[np.arange(len(cls)), cls], PROB_FLOOR))


def held_out(df: pd.DataFrame, scenario: str, config: TrainConfig = TrainConfig()
             ) -> dict[str, tuple[pd.DataFrame, pd.DataFrame]]:
    """Per intention, (training rows, held-out rows on the approach that are the human's own answers,
    :func:`schema.answers`) of one scenario's demonstrations, split as ``sumo-ipl train`` splits them
    (:func:`sumo_ipl.demos.train.split`)."""
    out = {}
    for intention, (rows, is_train, approach, _) in split(df, scenario, config).items():
        rows = schema.with_history(rows, config.bins.history_len)
        out[intention] = rows[is_train], rows[~is_train & approach]
    return out


def log_loss(df: pd.DataFrame, models_dir: str | Path, scenario: str, config: TrainConfig = TrainConfig()
             ) -> pd.DataFrame:
    """The module docstring's table for one scenario: one row per intention and subset."""
    policy: PolicyTable = load_policy(model_paths(models_dir, scenario)[0])
    gps, _ = load_gp(Path(models_dir) / f"{scenario}.gp.npz")
    bins, k = policy.bins, policy.bins.history_len
    rows = []
    for intention, (train, test) in held_out(df, scenario, config).items():
        i = policy.intention_index(intention)
        cls = np.asarray(bins.accel_bin(test["a_H_mps2"].to_numpy(float)), dtype=np.int64)
        hist = test[schema.history_columns(k)].to_numpy(float)
        cells = bins.cell(*(test[c].to_numpy(float) for c in schema.STATE_COLUMNS), hist)
        mean, std = gps[intention].predict(design(test, k)[0]) if len(test) else (np.zeros(0), np.zeros(0))
        if {"a_H_intended_mps2", "a_H_noise_mps2"} <= set(test.columns):
            floor = class_probs(test["a_H_intended_mps2"].to_numpy(float), test["a_H_noise_mps2"].to_numpy(float), bins)
        else:
            floor = np.full((len(test), bins.n_accel), np.nan)
        seen = train.loc[~is_past(train["d_H_m"], train["d_R_m"]) & schema.answers(train), "a_H_mps2"]
        freq = np.bincount(bins.accel_bin(seen), minlength=bins.n_accel) / max(1, len(seen))
        probs = {"floor": floor, "table": policy.probs[i, cells], "gp": class_probs(mean, std, bins),
                 "blind": policy.probs[:, cells].mean(axis=0), "marginal": np.tile(freq, (len(test), 1))}
        claim = hist[:, -2] > bins.accel_mps2[-1] if k else np.zeros(len(test), dtype=bool)
        for subset, pick in (("all", np.ones(len(test), dtype=bool)), ("after a claim", claim)):
            rows.append({"scenario": scenario, "intention": intention, "subset": subset, "n": int(pick.sum()),
                         **{m: float(_nll(p[pick], cls[pick]).mean()) if pick.any() else np.nan
                            for m, p in probs.items()}})
    return pd.DataFrame(rows, columns=["scenario", "intention", "subset", "n", *MODELS])
