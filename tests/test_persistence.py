"""The table driver's AR(1) correlation, fitted by maximum held-out sequence likelihood (sumo_ipl.demos.persistence)."""

import json
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from sumo_ipl.demos.persistence import RHOS, ar1_loglik, fit_correlation, fit_gp_correlation, sequence_loglik
from sumo_ipl.demos.train import TrainConfig, fit_tasks
from sumo_ipl.errors import ModelError
from sumo_ipl.humans import make_human
from sumo_ipl.humans.learned import TableHuman, gp_for, policy_for
from sumo_ipl.intention.tables import load_policy
from sumo_ipl.world import scenario
from sumo_ipl.world.state import Observation

ROOT = Path(__file__).resolve().parent.parent
NET = ROOT / "networks" / "intersection.net.xml"


def test_at_rho_0_the_sequence_likelihood_is_the_product_of_the_rows_probabilities():
    rng = np.random.default_rng(0)
    probs = rng.dirichlet(np.ones(3), size=60)
    classes = rng.integers(0, 3, size=60)
    episodes = np.repeat(np.arange(6), 10)
    ll = sequence_loglik(probs, classes, episodes, rhos=(0.0, 0.5))
    assert ll[0] == pytest.approx(np.mean(np.log(probs[np.arange(60), classes])), abs=1e-9)
    assert ll[1] != pytest.approx(ll[0], abs=1e-3)


@pytest.mark.sumo
@pytest.mark.parametrize("rho", [0.0, 0.4, 0.8])
def test_the_fit_recovers_the_correlation_the_table_driver_drew_with(rho):
    """The table driver itself (its cell held fixed, so p is known) draws 300 interactions of 20 decisions
    with a given correlation; the maximum-likelihood rho is within 0.1 of it."""
    sc = scenario.load(NET)
    obs = Observation(0.5, 40.0, 25.0, 5.0, 3.0, (), 0, 0, False, False, 1)
    h = TableHuman(correlation=rho)
    rng = np.random.default_rng(3)
    classes = []
    for _ in range(300):
        h.reset(sc, "aggressive", rng)
        a = [h.act(obs) for _ in range(20)]
        classes += list(h.table.bins.accel_bin(np.asarray(a)))
    t, bins = h.table, h.table.bins
    p = t.probs[h.i, int(bins.cell(40.0, 25.0, 5.0, 3.0, bins.padded_history(())))]
    ll = sequence_loglik(np.tile(p, (len(classes), 1)), np.asarray(classes), np.repeat(np.arange(300), 20))
    assert abs(RHOS[int(np.argmax(ll))] - rho) <= 0.1 + 1e-9, dict(zip(RHOS, ll.round(4)))


@pytest.mark.parametrize("rho", [0.0, 0.4, 0.8])
def test_the_gp_drivers_fit_recovers_the_correlation_of_its_residuals_whatever_their_scale(rho):
    """Residuals drawn as a stationary AR(1) with a spread of 0.7 (the GP's std overstates the demonstrated
    spread so): the fit is rho, not a larger one that shrinks the conditional variance."""
    rng = np.random.default_rng(5)
    r = []
    for _ in range(200):  # 200 interactions of 20 decisions, z_0 ~ N(0, 1)
        z = [rng.normal()]
        for _ in range(19):
            z.append(rho * z[-1] + np.sqrt(1 - rho * rho) * rng.normal())
        r += z
    ll = ar1_loglik(0.7 * np.asarray(r), np.repeat(np.arange(200), 20))
    assert abs(RHOS[int(np.argmax(ll))] - rho) <= 0.05 + 1e-9, dict(zip(RHOS, ll.round(4)))


def test_the_ar1_likelihood_is_the_multivariate_normals_at_its_fitted_scale():
    from scipy.stats import multivariate_normal

    rng = np.random.default_rng(2)
    lengths = (5, 3, 7)
    r = rng.normal(size=sum(lengths)) * 0.6
    episodes = np.repeat(np.arange(3), lengths)
    for rho in (0.0, 0.3, 0.8):
        prev = np.r_[0.0, r[:-1]]
        first = np.r_[True, episodes[1:] != episodes[:-1]]
        w = np.where(first, 1.0, 1 - rho * rho)
        s2 = np.mean((r - np.where(first, 0.0, rho * prev)) ** 2 / w)
        want = sum(multivariate_normal(np.zeros(n), s2 * rho ** np.abs(np.subtract.outer(np.arange(n), np.arange(n))))
                   .logpdf(r[episodes == i]) for i, n in enumerate(lengths)) / len(r)
        assert ar1_loglik(r, episodes, rhos=(rho,))[0] == pytest.approx(want, abs=1e-9)


SHIPPED = ("intersection", "lane_merge", "lane_switch", "routes/intersection_platoon.scenario.toml",
           "routes/lane_merge_dense.scenario.toml")


@pytest.mark.sumo
@pytest.mark.parametrize("spec", SHIPPED)
def test_the_shipped_tables_hold_the_fit_of_their_own_demonstrations_and_the_driver_uses_it(spec):
    """The committed policy table's correlation is what the fit gives on the held-out interactions of the
    committed demonstrations (train's split), and ``table`` drives with it, ``table-R`` with R / 100."""
    sc = scenario.resolve(spec)
    table = policy_for(sc)
    demos = pd.read_parquet(ROOT / "data" / f"{sc.model_name}.demos.parquet")
    _, _, held_out = fit_tasks(demos, sc.model_name, TrainConfig(ks=(2,)))
    gps, gp_meta = gp_for(sc)
    for fit, stored in ((fit_correlation(table, held_out), table.meta["correlation"]),
                        (fit_gp_correlation(gps, table, held_out, gp_meta["k"]), gp_meta["correlation"])):
        # (to the stored rounding: another machine's BLAS may sum in another order)
        assert {**fit, "loglik_per_decision": None} == {**stored, "loglik_per_decision": None}
        assert fit["loglik_per_decision"] == pytest.approx(stored["loglik_per_decision"], abs=2e-6)
    rng = np.random.default_rng(0)
    for name, rho in (("table", table.meta["correlation"]["rho"]), ("table-30", 0.3),
                      ("gp", gp_meta["correlation"]["rho"])):
        h = make_human(name)
        h.reset(sc, "conservative", rng)
        assert h.rho == rho


@pytest.mark.sumo
def test_a_table_without_a_fit_draws_independently_and_a_bad_fit_is_refused(tmp_path):
    for f in ("intersection.policy.npz", "intersection.policy.json"):
        shutil.copy(ROOT / "models" / f, tmp_path / f)
    side = tmp_path / "intersection.policy.json"
    meta = json.loads(side.read_text())
    meta.pop("correlation")
    side.write_text(json.dumps(meta))
    h = TableHuman(models_dir=tmp_path)
    h.reset(scenario.load(NET), "aggressive", np.random.default_rng(0))
    assert h.rho == 0.0
    fit = json.loads((ROOT / "models" / side.name).read_text())["correlation"]
    for bad in ({"rho": 1.5}, {"rho": -0.1}, {"rho": "0.7"}, {"rho": 0.33},
                {"loglik_per_decision": fit["loglik_per_decision"][:-1]}):
        side.write_text(json.dumps({**meta, "correlation": {**fit, **bad}}))
        with pytest.raises(ModelError, match="correlation"):
            load_policy(tmp_path / "intersection.policy.npz")


def test_an_impossible_class_costs_the_floor_once_and_the_rest_of_its_interaction_is_still_counted():
    probs = np.array([[0.5, 0.25, 0.25], [0.0, 0.5, 0.5], [0.5, 0.25, 0.25], [0.25, 0.5, 0.25]])
    classes = np.array([0, 0, 1, 1])
    want = np.mean(np.log([0.5, 1e-6, 0.25, 0.5]))
    for rho in (0.0, 0.6):  # (any rho: the impossible class leaves the latent's prediction as it was)
        ll = sequence_loglik(probs, classes, np.zeros(4), rhos=(rho,))[0]
        assert ll >= want - 1.0 and ll < want + 1.0, (rho, ll, want)
    assert sequence_loglik(probs, classes, np.zeros(4), rhos=(0.0,))[0] == pytest.approx(want, abs=1e-9)


@pytest.mark.sumo
def test_the_fit_sorts_each_interaction_and_keeps_the_intentions_interactions_apart():
    """Rows shuffled, and both intentions' interactions numbered alike: the same fit as from the data in
    order and numbered apart (the driver's history is rebuilt per interaction in decision order)."""
    sc = scenario.load(NET)
    table = policy_for(sc)
    demos = pd.read_parquet(ROOT / "data" / "intersection.demos.parquet")
    _, _, held_out = fit_tasks(demos, sc.model_name, TrainConfig(ks=(2,)))
    want = fit_correlation(table, held_out)
    mixed = {}
    for intention, rows in held_out.items():
        ids = {e: i for i, e in enumerate(sorted(rows["episode"].unique()))}  # 0, 1, ... in each intention
        mixed[intention] = rows.assign(episode=rows["episode"].map(ids)).sample(frac=1.0, random_state=1)
    assert fit_correlation(table, mixed) == want


@pytest.mark.sumo
def test_a_row_held_back_by_the_car_ahead_is_no_draw_and_splits_its_interaction():
    """One row in the middle of every held-out interaction marked ``held`` (the car ahead, not the driver,
    set its a_H): the fit counts one decision fewer per interaction, and the interaction as two sequences
    (one, where the row was its first or its only)."""
    sc = scenario.load(NET)
    table = policy_for(sc)
    demos = pd.read_parquet(ROOT / "data" / "intersection.demos.parquet")
    _, _, held_out = fit_tasks(demos, sc.model_name, TrainConfig(ks=(2,)))
    base, marked, more = fit_correlation(table, held_out), {}, 0
    for intention, rows in held_out.items():
        length = rows.groupby("episode")["decision"].transform("size")
        marked[intention] = rows.assign(held=rows["decision"] == (length - 1) // 2)
        per = length.groupby(rows["episode"]).first()
        more += int((per >= 3).sum() - (per == 1).sum())
    fit = fit_correlation(table, marked)
    assert fit["n_decisions"] == base["n_decisions"] - sum(r["episode"].nunique() for r in held_out.values())
    assert fit["n_interactions"] == base["n_interactions"] + more
