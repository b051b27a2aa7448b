"""A person's persistence beyond the model's memory: the AR(1) correlation of the learned drivers' draws,
fitted to the held-out demonstrations by maximum likelihood (issue 17, item 2).

The learned table driver (:class:`sumo_ipl.humans.learned.TableHuman`) draws its class at decision t by
inverse CDF at u_t = Phi(z_t) from its cell's probabilities p_t, with z an AR(1) process,
z_t = rho z_{t-1} + sqrt(1 - rho^2) e_t, e_t ~ N(0, 1), z_0 ~ N(0, 1). Each single decision has the
cell's distribution whatever rho is; rho says how much of a person's deviation from the average
driver carries over to the next decision beyond what the cell's k = 2 decisions of history already
carry. The likelihood of one interaction's classes c_0..c_T is then

    P(c_0..c_T) = integral over z of  prod_t 1[Phi(z_t) in [F_t(c_t - 1), F_t(c_t))]  p(z_0..z_T; rho),

F_t the cumulative class probabilities of row t's cell. We compute it with the forward algorithm on
``GRID`` equal-probability bins of the stationary N(0, 1): the emission of a bin is the share of its
u-interval that lies in the class's interval (exact at rho = 0, where the likelihood is prod_t p_t(c_t)),
the transition from a bin is the AR(1)'s conditional normal from the bin's centre (error O(1/GRID)).
The fitted rho maximises the mean log-likelihood per decision over ``RHOS`` on the interactions
held out of training (the 80/20 split by episode of :mod:`sumo_ipl.demos.train`; whole interactions,
on the approach and past the point, each row with the probabilities the driver would use). A row in which
the car ahead held the human back is not one of its draws: it is left out, and its interaction is split
there into two sequences.

The GP driver draws a_H = mean_t + std_t z_t with the same AR(1) z at its own inputs (the GP's Gaussian
on the approach, the past table's past the point), so its rho is fitted by maximum likelihood too, to its
own standardised residuals r_t = (a_H - mean_t) / std_t, whose likelihood is Gaussian: r_0 ~ N(0, s^2),
r_t | r_t-1 ~ N(rho r_t-1, s^2 (1 - rho^2)) (:func:`fit_gp_correlation`; the driver's clipping to the
demonstrated a_H range is left out). The scale s^2 is profiled out (its maximum-likelihood value at each
rho): the GP's predictive std overstates the residuals' spread (their mean square is 0.49-0.84 on the
shipped demonstrations), and with s^2 = 1 held fixed the likelihood would raise rho to shrink the
conditional variance, not because the residuals are correlated.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from scipy.stats import norm

from ..intention.tables import PolicyTable, is_past
from . import schema

#: The candidate correlations [per decision]: the fit is one of them (0.05 apart; ``table-R`` names each; a fit
#: of 0.9 is the grid's edge, and says only "at least").
RHOS = tuple(round(0.05 * i, 2) for i in range(19))  # 0.0 .. 0.9
GRID = 200
#: Floor of a decision's likelihood, as the log-loss's (sumo_ipl.demos.prediction): one impossible class
#: costs 13.8 nats rather than infinity.
LIKELIHOOD_FLOOR = 1e-6


def _emission(probs: np.ndarray, classes: np.ndarray) -> np.ndarray:
    """(n_rows, GRID): the share of each latent bin's u-interval in which the row's class is drawn."""
    cum = np.concatenate([np.zeros((len(probs), 1)), np.cumsum(probs, axis=1)], axis=1)
    rows = np.arange(len(probs))
    lo, hi = cum[rows, classes], cum[rows, classes + 1]
    edges = np.linspace(0.0, 1.0, GRID + 1)
    share = np.minimum(hi[:, None], edges[None, 1:]) - np.maximum(lo[:, None], edges[None, :-1])
    return np.clip(share, 0.0, None) * GRID


def _transition(rho: float) -> np.ndarray:
    """(GRID, GRID): P(z_t+1 in bin j | z_t at bin i's centre) of the AR(1)."""
    q = norm.ppf(np.linspace(0.0, 1.0, GRID + 1))
    centres = norm.ppf((np.arange(GRID) + 0.5) / GRID)
    return np.diff(norm.cdf((q[None, :] - rho * centres[:, None]) / np.sqrt(1.0 - rho * rho)), axis=1)


def sequence_loglik(probs: np.ndarray, classes: np.ndarray, episodes: np.ndarray,
                    rhos=RHOS) -> np.ndarray:
    """Mean log-likelihood per decision [nats] of the rows' classes at each of ``rhos``; rows in the order of
    their interaction (``episodes``, contiguous) and decision, ``probs`` (n_rows, n_classes) each row's class
    probabilities."""
    episodes = np.asarray(episodes)
    starts = np.flatnonzero(np.r_[True, episodes[1:] != episodes[:-1]])
    lengths = np.diff(np.r_[starts, len(episodes)])
    emission = _emission(np.asarray(probs, float), np.asarray(classes, int))
    out = []
    for rho in rhos:
        trans = _transition(rho)
        alpha, total = np.full((len(starts), GRID), 1.0 / GRID), 0.0
        for t in range(int(lengths.max())):
            on = lengths > t
            before = alpha[on] @ trans if t else alpha[on]
            a = before * emission[starts[on] + t]
            s = a.sum(axis=1)
            total += float(np.log(np.maximum(s, LIKELIHOOD_FLOOR)).sum())
            # the posterior over z; where the class was impossible (s = 0), the prediction before it
            alpha[on] = np.where(s[:, None] > 0, a / np.where(s > 0, s, 1.0)[:, None], before)
        out.append(total / len(episodes))
    return np.asarray(out)


def row_probs(table: PolicyTable, rows: pd.DataFrame, intention: str) -> np.ndarray:
    """The class probabilities the table driver uses at each row (its history columns filled): its cell's
    on the approach, the past table's once a car is past the point."""
    b = table.bins
    cell = b.cell(*(rows[c].to_numpy(float) for c in schema.STATE_COLUMNS),
                  rows[schema.history_columns(b.history_len)].to_numpy(float))
    p = table.probs[table.intention_index(intention), cell]
    past = is_past(rows["d_H_m"].to_numpy(float), rows["d_R_m"].to_numpy(float))
    return np.where(past[:, None], table.past_probs[b.speed_bin(rows["v_H_mps"].to_numpy(float))], p)


def _interactions(held_out: dict[str, pd.DataFrame], k: int):
    """Per intention: its rows in interaction and decision order with their history columns, without the
    rows in which the car ahead held the human back (:func:`schema.answers`), and each row's sequence
    number (one numbering over the intentions): an interaction's rows, split where such a row was left out
    (its a_H was not the driver's draw, so the chain of draws is broken there)."""
    n = 0
    for intention, rows in held_out.items():
        keys = schema.interaction_keys(rows)
        d = schema.with_history(rows.sort_values([*keys, "decision"], kind="stable"), k)
        key, own = d.groupby(keys, sort=False).ngroup().to_numpy(), schema.answers(d)
        seq = np.cumsum(np.r_[True, (key[1:] != key[:-1]) | ~own[:-1]])[own]
        ids, index = np.unique(seq, return_inverse=True)
        yield intention, d[own], n + index
        n += len(ids)


def _fit(ll: np.ndarray, episodes: list[np.ndarray], method: str) -> dict:
    """The sidecar's ``correlation`` (:mod:`sumo_ipl.intention.table_format`): the best rho and its curve."""
    ep = np.concatenate(episodes)
    return {"rho": float(RHOS[int(np.argmax(ll))]), "rhos": list(RHOS),
            "loglik_per_decision": [round(float(x), 6) for x in ll], "n_decisions": int(len(ep)),
            "n_interactions": int(len(np.unique(ep))), "method": method + " (sumo_ipl.demos.persistence)"}


def fit_correlation(table: PolicyTable, held_out: dict[str, pd.DataFrame]) -> dict:
    """The maximum-likelihood rho of ``held_out`` (per intention, whole interactions) for the table driver."""
    probs, classes, episodes = [], [], []
    for intention, d, ep in _interactions(held_out, table.bins.history_len):
        probs.append(row_probs(table, d, intention))
        classes.append(table.bins.accel_bin(d["a_H_mps2"].to_numpy(float)))
        episodes.append(ep)
    ll = sequence_loglik(np.concatenate(probs), np.concatenate(classes), np.concatenate(episodes))
    return _fit(ll, episodes, "maximum held-out sequence likelihood of the table driver's AR(1) class draw")


def ar1_loglik(r: np.ndarray, episodes: np.ndarray, rhos=RHOS) -> np.ndarray:
    """Mean log-likelihood per decision of residuals ``r`` (rows in interaction and decision order) under a
    stationary Gaussian AR(1), at each of ``rhos``, its variance s^2 profiled out: with w_t = 1 for an
    interaction's first row and 1 - rho^2 after, e_t = r_t - rho r_t-1, s^2 = mean(e_t^2 / w_t) and the
    log-likelihood -(log(2 pi s^2) + 1 + mean(log w_t)) / 2."""
    r, episodes = np.asarray(r, float), np.asarray(episodes)
    first = np.r_[True, episodes[1:] != episodes[:-1]]
    prev = np.where(first, 0.0, np.r_[0.0, r[:-1]])
    out = []
    for rho in rhos:
        w = np.where(first, 1.0, 1.0 - rho * rho)
        s2 = max(float(np.mean((r - rho * prev) ** 2 / w)), 1e-12)
        out.append(-0.5 * (np.log(2 * np.pi * s2) + 1.0 + float(np.mean(np.log(w)))))
    return np.asarray(out)


def fit_gp_correlation(models: dict, table: PolicyTable, held_out: dict[str, pd.DataFrame], k: int) -> dict:
    """The maximum-likelihood rho of ``held_out`` for the GP driver (``models``: its GP per intention, of
    history length ``k``; ``table`` for the rows past the point, as the driver)."""
    cols = list(schema.STATE_COLUMNS) + schema.history_columns(k)
    residuals, episodes = [], []
    for intention, d, ep in _interactions(held_out, k):
        mean, std = models[intention].predict(d[cols].to_numpy(float))
        past = is_past(d["d_H_m"].to_numpy(float), d["d_R_m"].to_numpy(float))
        v = table.bins.speed_bin(d["v_H_mps"].to_numpy(float))
        mean = np.where(past, table.past_mean_mps2[v], mean)
        std = np.maximum(np.where(past, table.past_std_mps2[v], std), 1e-6)
        residuals.append((d["a_H_mps2"].to_numpy(float) - mean) / std)
        episodes.append(ep)
    ll = ar1_loglik(np.concatenate(residuals), np.concatenate(episodes))
    return _fit(ll, episodes, "maximum held-out likelihood of the GP driver's standardised residuals as a "
                "Gaussian AR(1), their scale profiled out")
