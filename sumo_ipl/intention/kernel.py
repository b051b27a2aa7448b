"""The paper's covariance function (section 4.2): an RBF with ONE length-scale per quantity.

    k(g, g') = exp(-1/2 [ ((d_H - d_H')/s_d)^2 + ((d_R - d_R')/s_d)^2 + ((v_H - v_H')/s_v)^2
                          + ((v_R - v_R')/s_v)^2 + sum_{(a_R, a_H) in h^k} ((a_R - a_R')/s_a)^2 + ((a_H - a_H')/s_a)^2 ])

scikit-learn's RBF has either one length-scale or one per column; :class:`TiedRBF` ties the columns
of a group (distances, speeds, accelerations) to one length-scale each, so the optimiser fits
exactly the paper's three (sigma_d, sigma_v, sigma_a), with the analytic gradient.
"""

from __future__ import annotations

import numpy as np
from sklearn.gaussian_process.kernels import Hyperparameter, Kernel, NormalizedKernelMixin, StationaryKernelMixin

QUANTITIES = ("distance", "speed", "accel")  # group 0, 1, 2: sigma_d, sigma_v, sigma_a


def groups_for(k: int) -> tuple[int, ...]:
    """Group of each GP input column (d_H, d_R, v_H, v_R, then (a_R, a_H) per history step)."""
    return (0, 0, 1, 1) + (2,) * (2 * k)


class TiedRBF(StationaryKernelMixin, NormalizedKernelMixin, Kernel):
    """RBF whose column ``j`` uses ``length_scale[groups[j]]``; groups without columns are ignored."""

    def __init__(self, length_scale=(10.0, 3.0, 1.0), groups=(0, 0, 1, 1), length_scale_bounds=(1e-2, 1e3)):
        self.length_scale = length_scale
        self.groups = groups
        self.length_scale_bounds = length_scale_bounds

    @property
    def hyperparameter_length_scale(self):
        return Hyperparameter("length_scale", "numeric", self.length_scale_bounds, len(self.length_scale))

    def _scaled(self, X):
        ls = np.asarray(self.length_scale, dtype=float)[np.asarray(self.groups, dtype=int)]
        return np.asarray(X, dtype=float) / ls

    def __call__(self, X, Y=None, eval_gradient=False):
        X = np.atleast_2d(X)
        groups = np.asarray(self.groups, dtype=int)
        if X.shape[1] != len(groups):
            raise ValueError(f"TiedRBF has {len(groups)} groups but X has {X.shape[1]} columns")
        if Y is not None and eval_gradient:
            raise ValueError("Gradient can only be evaluated when Y is None.")
        Xs = self._scaled(X)
        Ys = Xs if Y is None else self._scaled(np.atleast_2d(Y))
        # squared scaled distance per group, (n, m, n_groups)
        n_g = len(self.length_scale)
        per_group = np.zeros((Xs.shape[0], Ys.shape[0], n_g))
        for g in range(n_g):
            cols = groups == g
            if cols.any():
                a, b = Xs[:, cols], Ys[:, cols]
                per_group[:, :, g] = np.maximum(
                    (a * a).sum(1)[:, None] + (b * b).sum(1)[None, :] - 2.0 * a @ b.T, 0.0)
        K = np.exp(-0.5 * per_group.sum(-1))
        if Y is None:
            np.fill_diagonal(K, 1.0)
        if not eval_gradient:
            return K
        if self.hyperparameter_length_scale.fixed:
            return K, np.empty((X.shape[0], X.shape[0], 0))
        # d K / d log(l_g) = K * D_g / l_g^2, and per_group already holds D_g / l_g^2
        return K, K[:, :, None] * per_group

    def __repr__(self):
        return "TiedRBF(sigma_d={:.3g}, sigma_v={:.3g}, sigma_a={:.3g})".format(*np.asarray(self.length_scale, float))
