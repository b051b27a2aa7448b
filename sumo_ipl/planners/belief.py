"""The belief over the human's intention and its Bayes update (section 3.3), and the bonus r_B.

The belief b is a probability vector over the policy table's intentions (in the table's order).
After each decision the robot sees the human's realised acceleration a_H and updates

    b'(theta) ∝ b(theta) * pi_H(class(a_H) | x, h^k, theta)              (Bayes' rule, tau in eq. 3)

with the likelihood the policy table gives for the cell (x, h^k) the human acted in. Two floors make
the update numerically safe: every likelihood is at least ``LIKELIHOOD_FLOOR`` (a table that says
"never" is a model, not the truth), and after renormalising every intention keeps at least
``BELIEF_FLOOR`` of mass, so that one surprising action cannot rule an intention out for good.

The exploration bonus of POMDP-lite (eq. 4) is the expected L1 distance between the next belief and
the current one, r_B(b, x) = E_{a_H ~ b}[ ||tau(b, a_H) - b||_1 ], the expectation taken under the
belief's mean human model. It depends on the cell the human acts in, not on the robot's action at that
decision (the human's action at t is drawn from pi_H(. | x_t, h_t^k, theta)); the robot's action
changes the bonus of the decisions after it, through x and h^k.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError

#: Smallest likelihood of any acceleration class under any intention.
LIKELIHOOD_FLOOR = 1e-3
#: Smallest posterior mass of any intention (before the final renormalisation).
BELIEF_FLOOR = 1e-2


def uniform(n_intentions: int) -> np.ndarray:
    """The prior: every intention equally likely (the experiment draws each with probability 0.5)."""
    return np.full(n_intentions, 1.0 / n_intentions)


def bayes_update(belief: np.ndarray, likelihood: np.ndarray, *, likelihood_floor: float = LIKELIHOOD_FLOOR,
                 belief_floor: float = BELIEF_FLOOR) -> np.ndarray:
    """The posterior of ``belief`` (..., n) after an observation of likelihood (..., n) per intention.

    Vectorised over leading axes. Likelihoods are floored, the product renormalised, each intention
    floored at ``belief_floor`` and renormalised again: the result is non-negative and sums to 1.
    """
    b = np.asarray(belief, dtype=float)
    lik = np.maximum(np.asarray(likelihood, dtype=float), likelihood_floor)
    post = b * lik
    post = post / post.sum(axis=-1, keepdims=True)
    post = np.maximum(post, belief_floor)
    return post / post.sum(axis=-1, keepdims=True)


def _per_cell(belief: np.ndarray, probs: np.ndarray) -> np.ndarray:
    """``belief`` (..., n_intentions) shaped to broadcast against the cells of ``probs``
    (..., cells..., n_intentions, n_classes): its leading axes are the leading axes of ``probs`` (one
    belief per pair), broadcast over the cell axes that follow them; a single belief (n,) fits all."""
    b = np.asarray(belief, dtype=float)
    extra = np.ndim(probs) - 2 - (b.ndim - 1)
    return b.reshape(b.shape[:-1] + (1,) * extra + b.shape[-1:])


def class_posteriors(belief: np.ndarray, probs: np.ndarray, **floors) -> tuple[np.ndarray, np.ndarray]:
    """For cells' class probabilities ``probs`` (..., n_intentions, n_classes): the mean-model class
    probabilities P(c | b) (..., n_classes) and the posterior after each class (..., n_classes, n_intentions).
    ``belief`` is one belief (n_intentions,) or one per leading axis of ``probs`` (:func:`_per_cell`)."""
    p = np.asarray(probs, dtype=float)
    b = _per_cell(belief, p)
    mix = np.einsum("...i,...ic->...c", b, p)
    post = bayes_update(b[..., None, :], np.swapaxes(p, -1, -2), **floors)  # (..., n_classes, n_intentions)
    return mix, post


def reward_bonus(belief: np.ndarray, probs: np.ndarray, **floors) -> np.ndarray:
    """r_B(b, x) = E_{c ~ P(c | b)} ||tau(b, c) - b||_1 for cells' class probabilities (..., n_int, n_cls);
    ``belief`` is one belief or one per leading axis of ``probs`` (a pair's, :func:`_per_cell`)."""
    b, p = np.asarray(belief, dtype=float), np.asarray(probs, dtype=float)
    if b.shape[-1] == 2 and p.shape[-2] == 2:  # the planner's case, written out (3x faster; same numbers)
        bc = _per_cell(b, p)[..., None, :]  # (..., 1, 1, 2): against the (..., n_classes) of one intention
        return reward_bonus_2(bc[..., 0], bc[..., 1], p[..., 0, :], p[..., 1, :],
                              floors.get("likelihood_floor", LIKELIHOOD_FLOOR), floors.get("belief_floor", BELIEF_FLOOR))
    mix, post = class_posteriors(b, p, **floors)
    l1 = np.abs(post - _per_cell(b, p)[..., None, :]).sum(axis=-1)
    return (mix * l1).sum(axis=-1)


def reward_bonus_2(b0, b1, p0: np.ndarray, p1: np.ndarray, likelihood_floor: float = LIKELIHOOD_FLOOR,
                   belief_floor: float = BELIEF_FLOOR, mix: np.ndarray | None = None) -> np.ndarray:
    """:func:`reward_bonus` for two intentions, given apart: the belief's b0, b1 (broadcast against) each
    intention's class probabilities p0, p1 (..., n_classes). The posterior of the first after each class,
    floored as :func:`bayes_update` does; the L1 distance of two-point distributions is twice one difference.
    ``mix``: the classes' probabilities under the belief, b0 p0 + b1 p1, where the caller has them already."""
    n0 = b0 * np.maximum(p0, likelihood_floor)
    n1 = b1 * np.maximum(p1, likelihood_floor)
    q0 = n0 / (n0 + n1)
    q0f, q1f = np.maximum(q0, belief_floor), np.maximum(1.0 - q0, belief_floor)
    l1 = 2.0 * np.abs(q0f / (q0f + q1f) - b0)
    # (the expectation over the classes as an einsum: numpy's sum over a short last axis is several times slower)
    return np.einsum("...c,...c->...", b0 * p0 + b1 * p1 if mix is None else mix, l1)


def observed_likelihood(probs: np.ndarray, observed_class: int, v0_mps: float, v_max_mps: float, period_s: float,
                        accel_edges_mps2: tuple[float, ...]) -> np.ndarray:
    """Likelihood per intention of a *realised* acceleration class, from a cell's class probabilities
    (n_intentions, 3).

    The world clips speeds to [0, v_max], so over a period starting at ``v0`` the realised acceleration
    is the intended one clipped to [-v0/T, (v_max - v0)/T]. A car at rest that means to brake is seen
    to "keep"; one at its top speed that means to speed up, too. Such a "keep" is explained by every
    class that would have been seen as "keep", and the likelihood sums them.
    """
    p = np.asarray(probs, dtype=float)
    lik = p[:, observed_class].copy()
    if observed_class == 1:
        if -v0_mps / period_s >= accel_edges_mps2[0]:
            lik += p[:, 0]
        if (v_max_mps - v0_mps) / period_s <= accel_edges_mps2[-1]:
            lik += p[:, 2]
    return lik


class IntentionBelief:
    """The belief b over the intentions, updated from each observed human acceleration class."""

    def __init__(self, intentions: tuple[str, ...], prior: np.ndarray | None = None,
                 likelihood_floor: float = LIKELIHOOD_FLOOR, belief_floor: float = BELIEF_FLOOR):
        if not 0.0 < likelihood_floor < 1.0 or not 0.0 <= belief_floor < 1.0 / len(intentions):
            raise InputError(f"belief floors must satisfy 0 < likelihood floor < 1 and "
                             f"0 <= belief floor < 1/{len(intentions)}; got {likelihood_floor}, {belief_floor}")
        self.intentions = tuple(intentions)
        self.likelihood_floor, self.belief_floor = likelihood_floor, belief_floor
        self.probs = uniform(len(intentions)) if prior is None else np.asarray(prior, dtype=float).copy()
        if self.probs.shape != (len(intentions),) or np.any(self.probs < 0) or not np.isclose(self.probs.sum(), 1.0):
            raise InputError(f"prior {prior} must be {len(intentions)} non-negative numbers summing to 1")

    def update(self, likelihood: np.ndarray) -> np.ndarray:
        """Apply Bayes' rule with one likelihood per intention; return the new belief."""
        self.probs = bayes_update(self.probs, likelihood, likelihood_floor=self.likelihood_floor,
                                  belief_floor=self.belief_floor)
        return self.probs

    def p(self, intention: str) -> float:
        """The probability of one intention."""
        return float(self.probs[self.intentions.index(intention)])
