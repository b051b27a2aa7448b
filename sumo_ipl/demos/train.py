"""Training (section 4.2-4.3): GP per intention and scenario, the k sweep of Fig. 3, and the tables.

For every scenario and intention: split the interactions (episodes) 80/20 with a seeded generator
(by episode, never by row, so no interaction is in both sets), draw a fixed-size subsample of the
training rows (GP fitting costs O(n^3): ``n_fit`` rows keep every fit to seconds on 2 cores), fit
a :class:`~sumo_ipl.intention.gp.HumanGP` for each k in ``ks`` and measure train MSE (on the fitted
rows) and test MSE (on every row of the test interactions). The k = bins.history_len GP is the
human model: it is tabulated at every cell's query point (:mod:`sumo_ipl.demos.cells`) into the
policy table, and saved itself (``.gp.npz``) for ``--human gp``. The expert's (x, a_R) of every
interaction, both intentions, give the safe-probability table.
"""

from __future__ import annotations

import hashlib
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field, replace
from importlib.metadata import version
from pathlib import Path

import numpy as np
import pandas as pd

from ..intention.bins import Bins
from ..errors import InputError
from ..world.state import INTENTIONS, RobotAction
from . import cells, schema
from .persistence import fit_correlation, fit_gp_correlation
from ..intention.gp import HumanGP, save_gp
from ..intention.tables import ROLES, PolicyTable, SafeTable, class_probs, is_past, model_paths, save_policy, save_safe

#: Floor of the past table's std [m/s^2] (the GP's noise floor, gp.py).
PAST_STD_FLOOR_MPS2 = 0.5


@dataclass(frozen=True)
class TrainConfig:
    """What training does; every field lands in the models' metadata."""

    ks: tuple[int, ...] = (0, 1, 2, 3, 4)  # history lengths of the Fig. 3 sweep
    n_fit: int = 800  # training rows per GP fit (a seeded subsample of the training interactions)
    test_fraction: float = 0.2
    seed: int = 0
    bins: Bins = field(default_factory=Bins)
    #: The weight [demonstrations] of the GP's class probabilities as the Dirichlet prior of each cell's
    #: class probabilities (:func:`policy_table`): a prior worth three demonstrations.
    prior_counts: float = 3.0

    def to_dict(self) -> dict:
        return {"ks": list(self.ks), "n_fit": self.n_fit, "test_fraction": self.test_fraction, "seed": self.seed,
                "prior_counts": self.prior_counts}


def data_hash(df: pd.DataFrame) -> str:
    """sha256 of the schema columns of validated ``df`` (with the optional ones training reads) as canonical
    CSV (what the models were trained on)."""
    cols = [*schema.COLUMNS, *schema.OPTIONAL]
    return hashlib.sha256(df[cols].to_csv(index=False, float_format="%.9g").encode()).hexdigest()


def split_episodes(episodes: np.ndarray, test_fraction: float, rng: np.random.Generator) -> tuple[set, set]:
    """(train, test) sets of episode ids; at least one of each when there are two or more episodes."""
    eps = np.array(sorted(set(episodes.tolist())))
    if len(eps) < 2:
        raise InputError(f"only {len(eps)} interaction(s) for one intention; at least 2 are needed for an 80/20 split")
    perm = rng.permutation(eps)
    n_test = min(max(1, int(round(test_fraction * len(eps)))), len(eps) - 1)
    return set(perm[n_test:].tolist()), set(perm[:n_test].tolist())


def design(df: pd.DataFrame, k: int) -> tuple[np.ndarray, np.ndarray]:
    """GP input g = (x_t, h_t^k) and target a_H[t] of every row (eq. of section 4.2, zero-padded)."""
    d = schema.with_history(df, k)
    cols = list(schema.STATE_COLUMNS) + schema.history_columns(k)
    return d[cols].to_numpy(float), d["a_H_mps2"].to_numpy(float)


def _fit(task: dict) -> dict:
    m = HumanGP(task["k"], random_state=task["seed"]).fit(task["X"], task["y"])
    train_mse = float(np.mean((m.predict(task["X"])[0] - task["y"]) ** 2))
    test_mse = float(np.mean((m.predict(task["X_test"])[0] - task["y_test"]) ** 2))
    return {**{k: task[k] for k in ("scenario", "intention", "k")}, "model": m, "train_mse": train_mse,
            "test_mse": test_mse, "n_fit": int(len(task["y"])), "n_test": int(len(task["y_test"]))}


def split(df: pd.DataFrame, scenario: str, config: TrainConfig
          ) -> dict[str, tuple[pd.DataFrame, np.ndarray, np.ndarray, np.random.Generator]]:
    """The one split of ``sumo-ipl train`` (:func:`sumo_ipl.demos.prediction.held_out` reads it too), per
    intention: its rows, which of them are of a training interaction (the 80/20 split by episode, seeded per
    intention), which are the human's own answers on the approach (what the GP learns and is tested on; rows
    with a car past the point go to the past table), and the intention's generator after the split."""
    out = {}
    for i_int, intention in enumerate(INTENTIONS):
        rows = df[df["intention"] == intention]
        if rows.empty:
            raise InputError(f"no {intention} interactions for scenario {scenario}; record both intentions")
        rng = np.random.default_rng(np.random.SeedSequence([config.seed, i_int]))
        train_eps, _ = split_episodes(rows["episode"].to_numpy(), config.test_fraction, rng)
        approach = ~is_past(rows["d_H_m"].to_numpy(float), rows["d_R_m"].to_numpy(float)) & schema.answers(rows)
        out[intention] = rows, rows["episode"].isin(train_eps).to_numpy(), approach, rng
    return out


def fit_tasks(df: pd.DataFrame, scenario: str, config: TrainConfig) -> tuple[list[dict], dict, dict]:
    """The GP fits of one scenario (each intention x each k), the rows they train on and the held-out
    interactions (whole: on the approach and past the point), per intention (:func:`split`)."""
    tasks, train_rows, test_rows = [], {}, {}
    for intention, (rows, is_train, approach, rng) in split(df, scenario, config).items():
        is_test = ~is_train & approach
        pick = np.flatnonzero(is_train & approach)
        if len(pick) > config.n_fit:
            pick = np.sort(rng.choice(pick, size=config.n_fit, replace=False))
        train_rows[intention] = rows.iloc[np.flatnonzero(is_train)]  # the approach and past the point
        test_rows[intention] = rows.iloc[np.flatnonzero(~is_train)]
        for k in config.ks:
            X, y = design(rows, k)
            tasks.append({"scenario": scenario, "intention": intention, "k": k, "X": X[pick], "y": y[pick],
                          "X_test": X[is_test], "y_test": y[is_test], "seed": config.seed})
    return tasks, train_rows, test_rows


def _a_h_range(rows: pd.DataFrame) -> list[float]:
    """[min, max] of the human's own a_H [m/s^2] (its answers, :func:`schema.answers`)."""
    a = rows.loc[schema.answers(rows), "a_H_mps2"]
    return [float(a.min()), float(a.max())]


def past_table(df: pd.DataFrame, bins: Bins) -> tuple[np.ndarray, np.ndarray]:
    """Mean and std of a_H [m/s^2] per human speed bin once the human is past the point (its front
    beyond it: it drives on, the interaction over), both intentions pooled, over the rows of the training
    interactions.

    A speed bin with fewer than 5 such rows is extrapolated: the least-squares line a_H = c0 + c1 v_H of
    all the passed humans' rows at the bin's representative speed (:func:`cells.bin_points`), with the
    line's residual std. The demonstrated humans never drove slowly past the point (they pass at 5.9-8.3
    m/s in the shipped data, and the slower they are, the harder they speed up: +0.55 m/s^2 below 6.5 m/s,
    -0.08 above 8.1 in the lane merge), so a slow bin has no rows, and a slow human past the point is
    predicted to speed up as the line says, not to stop.

    The past table also predicts a human the robot has passed while it is still before the point, but
    those rows (the last decision or two of an interaction the robot won, the human still braking to
    yield) do not teach it. Taught by them, a slow human past the point went on braking (P(decelerate)
    0.85 below 1 m/s in the lane merge), so a table human that slowed there stopped for good and held up
    every car behind it (issue 17)."""
    past = df[(df["d_H_m"].to_numpy(float) < 0) & schema.answers(df)]
    a, v_mps = past["a_H_mps2"].to_numpy(float), past["v_H_mps"].to_numpy(float)
    v = bins.speed_bin(v_mps)
    counts = np.bincount(v, minlength=bins.n_speed) if len(v) else np.zeros(bins.n_speed, int)
    if len(a) < 5 or np.ptp(v_mps) == 0:  # (too few passed humans for a line: the widest prior)
        return np.zeros(bins.n_speed), np.ones(bins.n_speed)
    c1, c0 = np.polyfit(v_mps, a, 1)
    line_std = float(np.std(a - (c0 + c1 * v_mps)))
    at = cells.bin_points(v_mps, bins.speed_mps, lower_open=False)
    mean = np.array([a[v == i].mean() if counts[i] >= 5 else c0 + c1 * at[i] for i in range(bins.n_speed)])
    std = np.array([a[v == i].std() if counts[i] >= 5 else line_std for i in range(bins.n_speed)])
    return mean, np.maximum(std, PAST_STD_FLOOR_MPS2)


def class_accel(df: pd.DataFrame, bins: Bins) -> np.ndarray:
    """What each acceleration class means [m/s^2], by the human's role (:data:`~sumo_ipl.intention.tables.ROLES`:
    it leads or follows a car, ``schema.follows``) and its distance and speed bins: the mean a_H of the rows (of
    the training interactions, on the approach, the human's own answers, both intentions pooled) in that
    class, role and bins (:mod:`sumo_ipl.intention.tables`). A (role, bins, class) with fewer than 5 rows takes
    the mean of both roles at those bins; a (bins, class) with fewer than 5 rows, the class's mean at that
    speed bin over all distances, then over everything; a class with none, its bin's representative point
    (:func:`cells.bin_points`). Shape (n_roles, n_distance, n_speed, n_accel)."""
    rows = df[~is_past(df["d_H_m"].to_numpy(float), df["d_R_m"].to_numpy(float)) & schema.answers(df)]
    a = rows["a_H_mps2"].to_numpy(float)
    d, v = bins.distance_bin(rows["d_H_m"].to_numpy(float)), bins.speed_bin(rows["v_H_mps"].to_numpy(float))
    c, role = bins.accel_bin(a), schema.follows(rows).astype(np.int64)
    fallback = cells.bin_points(np.array([]), bins.accel_mps2, lower_open=True)

    def mean(pick: np.ndarray, otherwise: float) -> float:
        return float(a[pick].mean()) if pick.sum() >= 5 else otherwise

    out = np.empty((len(ROLES), bins.n_distance, bins.n_speed, bins.n_accel))
    for j in range(bins.n_accel):
        pooled = mean(c == j, float(fallback[j]))
        for i in range(bins.n_speed):
            at_speed = mean((c == j) & (v == i), pooled)
            for k in range(bins.n_distance):
                both = mean((c == j) & (v == i) & (d == k), at_speed)
                for r in range(len(ROLES)):
                    out[r, k, i, j] = mean((c == j) & (v == i) & (d == k) & (role == r), both)
    return out


def class_counts(rows: dict[str, pd.DataFrame], bins: Bins) -> np.ndarray:
    """n(theta, cell, class): how often each intention's training rows on the approach chose each class
    in each policy-table cell, (n_intentions, n_cells, n_accel)."""
    out = np.zeros((len(INTENTIONS), bins.n_cells, bins.n_accel))
    for i, intention in enumerate(INTENTIONS):
        d = schema.with_history(rows[intention], bins.history_len)
        d = d[~is_past(d["d_H_m"].to_numpy(float), d["d_R_m"].to_numpy(float)) & schema.answers(d)]
        cell = bins.cell(*(d[c].to_numpy(float) for c in schema.STATE_COLUMNS),
                         d[schema.history_columns(bins.history_len)].to_numpy(float))
        np.add.at(out[i], (cell, bins.accel_bin(d["a_H_mps2"].to_numpy(float))), 1.0)
    return out


def policy_table(models: dict[str, HumanGP], bins: Bins, points: dict, meta: dict,
                 past: tuple[np.ndarray, np.ndarray], class_accel_mps2: np.ndarray, counts: np.ndarray,
                 prior_counts: float) -> PolicyTable:
    """Tabulate the GPs at every cell's query point: mean and std of a_H (section 4.2); ``past`` is the
    (mean, std) per speed bin once a car is past the point, ``class_accel_mps2`` what each class means
    (:func:`class_accel`).

    The class probabilities are each cell's Dirichlet posterior: the GP's Gaussian over the classes as
    the prior, worth ``prior_counts`` demonstrations, updated by the cell's observed classes ``counts``
    (:func:`class_counts`): (n_c + a p_GP,c) / (n + a). The GP alone is unimodal, but a participant's
    answer to a claim is either to yield or to hold; where the cell has demonstrations, their
    frequencies say so, and where it has none the GP's smooth prediction stands (held-out log-loss
    before and after: docs/human_model.md, "Prediction")."""
    grid = cells.query_grid(bins, points)
    mean, std = zip(*(models[i].predict(grid) for i in INTENTIONS))
    mean, std = np.stack(mean), np.stack(std)
    probs = (counts + prior_counts * class_probs(mean, std, bins)) / (counts.sum(-1, keepdims=True) + prior_counts)
    return PolicyTable(bins, INTENTIONS, mean, std, probs, past[0], past[1],
                       class_probs(past[0], past[1], bins), meta, class_accel_mps2=class_accel_mps2)


def safe_table(df: pd.DataFrame, bins: Bins, actions: tuple[RobotAction, ...], meta: dict) -> SafeTable:
    """n(x, a_R) over state cells and the scenario's actions from D_G; p_G is the Beta posterior (section 4.3)."""
    names = tuple(a.value for a in actions)
    other = sorted(set(df["action_R"]) - set(names))
    if other:
        raise InputError(f"demonstrations of {meta.get('scenario')} use robot action(s) {other}, which this "
                         f"scenario does not have ({', '.join(names)}); fix the action_R column")
    state = bins.state_cell(*(df[c].to_numpy(float) for c in schema.STATE_COLUMNS))
    act = np.array([names.index(a) for a in df["action_R"]], dtype=int)
    counts = np.zeros((bins.n_states, len(names)))
    np.add.at(counts, (state, act), 1.0)
    return SafeTable(bins, names, counts, meta=meta)


def train(data: dict[str, pd.DataFrame], actions: dict[str, tuple[RobotAction, ...]], models_dir: Path,
          config: TrainConfig = TrainConfig(), workers: int = 1, progress=None,
          data_meta: dict | None = None) -> pd.DataFrame:
    """Train every scenario of ``data`` (validated demonstrations), write models/, return the Fig. 3 rows."""
    k_model = config.bins.history_len
    ks = tuple(sorted(set(config.ks) | {k_model}))
    config = TrainConfig(ks, config.n_fit, config.test_fraction, config.seed, config.bins, config.prior_counts)
    tasks, train_rows, test_rows = [], {}, {}
    for sc, df in data.items():
        t, train_rows[sc], test_rows[sc] = fit_tasks(df, sc, config)
        tasks += t
    if progress is not None:
        progress.reset(total=len(tasks))
    results = []
    if workers > 1:
        with ProcessPoolExecutor(workers) as pool:
            for r in pool.map(_fit, tasks):
                results.append(r)
                if progress is not None:
                    progress.update(1)
    else:
        for task in tasks:
            results.append(_fit(task))
            if progress is not None:
                progress.update(1)

    models_dir.mkdir(parents=True, exist_ok=True)
    for sc, df in data.items():
        models = {r["intention"]: r["model"] for r in results if r["scenario"] == sc and r["k"] == k_model}
        rows = pd.concat([train_rows[sc][i] for i in INTENTIONS])
        points = cells.cell_points(config.bins, rows[~is_past(rows["d_H_m"].to_numpy(float),
                                                              rows["d_R_m"].to_numpy(float))])
        common = {"scenario": sc, "data_sha256": data_hash(df), "sumo_ipl_version": version("sumo-ipl"),
                  "n_interactions": int(df.groupby(schema.interaction_keys(df)).ngroups), "n_rows": int(len(df)),
                  "train": config.to_dict(), "synthetic": bool((data_meta or {}).get(sc, {}).get("synthetic", False))}
        policy_meta = {**common, "k": k_model, "cell_points": points,
                       "kernel": {i: models[i].params_ for i in INTENTIONS},
                       "y_mean_mps2": {i: models[i].y_mean_ for i in INTENTIONS},
                       "a_H_range_mps2": {i: _a_h_range(train_rows[sc][i]) for i in INTENTIONS},
                       "gp_file": f"{sc}.gp.npz"}
        policy_path, safe_path = model_paths(models_dir, sc)
        policy = policy_table(models, config.bins, points, policy_meta, past_table(rows, config.bins),
                              class_accel(rows, config.bins), class_counts(train_rows[sc], config.bins),
                              config.prior_counts)
        # each learned driver's persistence beyond its model's memory, learned from the held-out interactions
        policy = replace(policy, meta={**policy.meta, "correlation": fit_correlation(policy, test_rows[sc])})
        save_gp(models, models_dir / f"{sc}.gp.npz",
                {**common, "bins": config.bins.to_dict(), "cell_points": points,
                 "a_H_range_mps2": policy_meta["a_H_range_mps2"],
                 "correlation": fit_gp_correlation(models, policy, test_rows[sc], k_model)})
        save_policy(policy, policy_path)
        save_safe(safe_table(df, config.bins, actions[sc], {**common, "n_pairs": int(len(df))}), safe_path)
    return pd.DataFrame([{k: r[k] for k in ("scenario", "intention", "k", "train_mse", "test_mse", "n_fit", "n_test")}
                         for r in results]).sort_values(["scenario", "intention", "k"]).reset_index(drop=True)


def plot_fig3(mse: pd.DataFrame, path: Path) -> None:
    """Train and test MSE against k, one panel per scenario and intention (the paper's Fig. 3)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    scen = list(dict.fromkeys(mse["scenario"]))
    fig, axes = plt.subplots(len(scen), len(INTENTIONS), figsize=(7, 2.4 * len(scen)), squeeze=False, sharex=True)
    for r, sc in enumerate(scen):
        for c, intention in enumerate(INTENTIONS):
            ax = axes[r][c]
            d = mse[(mse["scenario"] == sc) & (mse["intention"] == intention)]
            ax.plot(d["k"], d["train_mse"], "o-", label="train")
            ax.plot(d["k"], d["test_mse"], "s-", label="test")
            ax.set_title(f"{sc}, {intention}", fontsize=9)
            ax.set_ylabel("MSE [(m/s$^2$)$^2$]", fontsize=8)
            ax.set_ylim(bottom=0)
            if r == len(scen) - 1:
                ax.set_xlabel("history length k")
    axes[0][0].legend(fontsize=8)
    fig.suptitle("GP prediction error of a_H against k (synthetic SUMO demonstrations)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110, metadata={"Software": None})
    plt.close(fig)
