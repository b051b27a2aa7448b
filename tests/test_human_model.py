"""GP, tables and the learned drivers: tiny models trained here, the shipped ones in models/, real SUMO."""

import json
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from sumo_ipl import cli
from sumo_ipl import cosim
from sumo_ipl.world import scenario
from sumo_ipl.intention.bins import Bins
from sumo_ipl.humans import make_human
from sumo_ipl.demos import schema
from sumo_ipl.demos.cells import query_grid
from sumo_ipl.demos.collect import collect_scenario
from sumo_ipl.intention.gp import load_gp
from sumo_ipl.intention.tables import load_policy, load_safe
from sumo_ipl.demos.train import TrainConfig, safe_table, split_episodes, train
from sumo_ipl.planners import make_planner
from sumo_ipl.world.state import LANE_SWITCH_ACTIONS, SPEED_ACTIONS

ROOT = Path(__file__).resolve().parent.parent
NET = ROOT / "networks" / "intersection.net.xml"


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    """Tiny intersection models: 2 participants x 2 runs, 60 rows per GP fit, k in {0, 2}."""
    sc = scenario.load(NET)
    df, meta = collect_scenario(sc, n_participants=2, runs=2, seed=5)
    out = tmp_path_factory.mktemp("models")
    mse = train({"intersection": schema.validate(df)}, {"intersection": SPEED_ACTIONS}, out,
                TrainConfig(ks=(0, 2), n_fit=60, seed=1), data_meta={"intersection": meta})
    return out, df, mse


def test_table_entries_equal_the_gp_at_the_documented_cell_points(tiny):
    out, _, _ = tiny
    table = load_policy(out / "intersection.policy.npz")
    models, meta = load_gp(out / "intersection.gp.npz")  # rebuilt with optimizer=None from the file
    grid = query_grid(table.bins, table.meta["cell_points"])
    assert grid.shape == (3**8, 8)
    assert np.array_equal(table.bins.cell(*grid[:, :4].T, grid[:, 4:]), np.arange(3**8))  # each point in its cell
    for i, intention in enumerate(table.intentions):
        mean, std = models[intention].predict(grid)
        assert np.allclose(table.mean_mps2[i], mean, atol=1e-9) and np.allclose(table.std_mps2[i], std, atol=1e-9)
    assert table.meta["kernel"]["aggressive"].keys() == {"amplitude", "sigma_d", "sigma_v", "sigma_a", "noise"}
    assert table.meta["data_sha256"] == meta["data_sha256"] and table.meta["sumo_ipl_version"]


def test_cell_points_of_closed_bins_are_midpoints(tiny):
    points = load_policy(tiny[0] / "intersection.policy.npz").meta["cell_points"]
    assert points["d_H_m"][:2] == [2.5, 12.5] and points["v_R_mps"][:2] == [0.5, 3.0]
    assert points["a_R_mps2"][1] == 0.0 and points["d_R_m"][2] >= 20.0 and points["a_H_mps2"][0] < -0.2


def test_fig3_rows_and_split_by_interaction(tiny):
    _, df, mse = tiny
    assert set(mse["k"]) == {0, 2} and (mse[["train_mse", "test_mse"]] >= 0).all().all()
    train_eps, test_eps = split_episodes(df["episode"].to_numpy(), 0.2, np.random.default_rng(0))
    assert not train_eps & test_eps and train_eps | test_eps == set(df["episode"])


def test_training_is_reproducible_byte_for_byte(tiny, tmp_path):
    out, df, _ = tiny
    train({"intersection": schema.validate(df)}, {"intersection": SPEED_ACTIONS}, tmp_path,
          TrainConfig(ks=(0, 2), n_fit=60, seed=1), data_meta={"intersection": {"synthetic": True}})
    for name in ("intersection.policy.npz", "intersection.safe.npz", "intersection.gp.npz"):
        assert (tmp_path / name).read_bytes() == (out / name).read_bytes()


def test_p_g_equals_the_closed_form_on_a_hand_made_data_set():
    bins = Bins()
    rows = pd.DataFrame({"d_H_m": [30.0, 30.0, 30.0, 2.0], "d_R_m": [30.0, 30.0, 30.0, 2.0],
                         "v_H_mps": [6.0, 6.0, 6.0, 0.5], "v_R_mps": [2.0, 2.0, 2.0, 0.5],
                         "action_R": ["accelerate", "accelerate", "keep", "switch_left"]})
    table = safe_table(rows, bins, LANE_SWITCH_ACTIONS, {})
    far = bins.state_cell(30.0, 30.0, 6.0, 2.0)
    near = bins.state_cell(2.0, 2.0, 0.5, 0.5)
    p = table.p_safe
    assert p[far, 0] == pytest.approx((0.05 + 2) / (0.05 + 5 + 2))  # (alpha + n) / (alpha + beta + n)
    assert p[far, 1] == pytest.approx((0.05 + 1) / (0.05 + 5 + 1))
    assert p[near, 3] == pytest.approx(1.05 / 6.05)
    untouched = np.ones_like(p, bool)
    untouched[far, :2] = untouched[near, 3] = False
    assert np.allclose(p[untouched], 0.05 / 5.05)
    with pytest.raises(Exception, match="switch_left"):
        safe_table(rows, bins, SPEED_ACTIONS, {"scenario": "intersection"})


def test_shipped_models_load_and_have_the_scenarios_actions():
    for name, n_actions in (("intersection", 3), ("lane_merge", 3), ("lane_switch", 5)):
        policy = load_policy(ROOT / "models" / f"{name}.policy.npz")
        safe = load_safe(ROOT / "models" / f"{name}.safe.npz")
        assert policy.mean_mps2.shape == (2, 3**8) and policy.meta["scenario"] == name
        assert safe.counts.shape == (81, n_actions) and safe.counts.sum() == safe.meta["n_pairs"]


SHIPPED = ["intersection", "lane_merge", "lane_switch", "intersection_platoon", "lane_merge_dense"]


def _shipped(name):
    """A shipped task: the paper's three by their names, the streams by their scenario files."""
    spec = name if name in ("intersection", "lane_merge", "lane_switch") else ROOT / "routes" / f"{name}.scenario.toml"
    return scenario.resolve(spec, networks_dir=ROOT / "networks")


@pytest.mark.parametrize("scenario_name", SHIPPED)
def test_shipped_models_pass_the_checks_written_before_training(scenario_name):
    """docs/human_model.md, "Checks": (a) after a probe the conservative human brakes where the aggressive
    one does not, (b) a probe tells the intentions apart far more than waiting, (d) the expert's p_G of
    the probe is lower in the unsafe setting's cells than in the safe one's -- in the streams too, with
    their participants drawn from published driver data ("The streams ship with both")."""
    from sumo_ipl.demos.premises import check_scenario

    r = check_scenario(_shipped(scenario_name), ROOT / "models")
    assert r.sign_ok, r
    assert r.information_ok, r
    assert r.guidance_ok, r  # in lane-switch the probe is the switch (docs/human_model.md, "Checks")


@pytest.mark.parametrize("scenario_name", SHIPPED)
def test_shipped_demonstrations_were_made_with_their_scenarios_population(scenario_name):
    """The streams' scenario files draw their participants from published critical gaps and reaction times,
    the paper's three tasks keep the role-play population: each shipped demonstration file says it was
    made with its own scenario's (a scenario edited without re-collecting its data fails here)."""
    import pyarrow.parquet as pq

    sc = _shipped(scenario_name)
    meta = json.loads(pq.read_schema(ROOT / "data" / f"{scenario_name}.demos.parquet").metadata[
        b"sumo_ipl.demonstrations"])
    assert meta["scenario"] == scenario_name
    assert sc.reaction.describe() in meta["how_made"] and sc.critical_gaps.describe() in meta["how_made"]
    stream = scenario_name in ("intersection_platoon", "lane_merge_dense")
    assert sc.reaction.calibrated == sc.critical_gaps.calibrated == stream


@pytest.mark.parametrize("human", ["table", "gp"])
def test_learned_humans_drive_in_sumo_reproducibly(human):
    sc = scenario.load(NET)
    eps = [cosim.run_episode(sc, make_planner("heuristic"), make_human(human), intention="conservative", seed=4)
           for _ in range(2)]
    a, b = (e.trace.drop(columns=["plan_time_s"]) for e in eps)  # wall-clock time differs by nature
    assert a.equals(b) and a["a_H_mps2"].notna().iloc[:-1].all()


def _checkout(tmp_path: Path) -> Path:
    for d in ("networks", "routes"):
        shutil.copytree(ROOT / d, tmp_path / d, ignore=shutil.ignore_patterns("*.py"))
    shutil.copytree(ROOT / "models", tmp_path / "models")
    return tmp_path / "networks" / "intersection.net.xml"


def _run(net, capsys, human="table"):
    code = cli.main(["run", str(net), "--human", human])
    return code, capsys.readouterr().err


def _edit_meta(path, **changes):
    meta = json.loads(path.read_text())
    meta.update(changes)
    path.write_text(json.dumps(meta))


@pytest.mark.parametrize("damage, message", [
    (lambda m: (m / "intersection.policy.npz").write_bytes((m / "intersection.policy.npz").read_bytes()[:1000]),
     "does not match the checksum"),
    (lambda m: (m / "intersection.policy.json").write_text("{not json"), "not valid JSON"),
    (lambda m: [shutil.copy(m / f"lane_merge.policy.{e}", m / f"intersection.policy.{e}") for e in ("npz", "json")],
     "trained for scenario 'lane_merge'"),
    (lambda m: (m / "intersection.policy.npz").unlink(), "then `sumo-ipl train --scenarios intersection --out "),
    (lambda m: (m / "intersection.policy.json").write_text("[1, 2]"), "holds a JSON list, not an object"),
    (lambda m: (m / "intersection.policy.json").write_text('"policy"'), "holds a JSON str, not an object"),
    (lambda m: _edit_meta(m / "intersection.policy.json", a_H_range_mps2={"aggressive": [1.0]}),
     "'a_H_range_mps2.aggressive' list should have at least 2 items"),
    (lambda m: _edit_meta(m / "intersection.policy.json", bins={"distance_m": "far"}), "'bins.distance_m'"),
    (lambda m: _edit_meta(m / "intersection.safe.json", alpha=-1.0), "'alpha' should be greater than 0"),
    (lambda m: _edit_meta(m / "intersection.safe.json", surprise=1), "'surprise' is not a known key"),
])
def test_bad_model_file_gives_exit_4_and_one_line(tmp_path, capsys, damage, message):
    """A damaged, missing or foreign model file is a model failure (exit status 4), in one line."""
    net = _checkout(tmp_path)
    assert _run(net, capsys)[0] == 0
    damage(tmp_path / "models")
    code, err = _run(net, capsys)
    assert code == 4 and err.count("\n") == 1 and message in err and "Traceback" not in err


def test_corrupt_gp_file_gives_exit_4(tmp_path, capsys):
    net = _checkout(tmp_path)
    meta = tmp_path / "models" / "intersection.gp.json"
    from sumo_ipl.intention.tables import FORMAT_VERSION

    meta.write_text(meta.read_text().replace(f'"format_version": {FORMAT_VERSION}', '"format_version": 99'))
    code, err = _run(net, capsys, "gp")
    assert code == 4 and "format version 99" in err  # a model failure


def test_training_on_a_user_csv_in_the_schema(tiny, tmp_path, capsys):
    _, df, _ = tiny
    path = tmp_path / "recorded.csv"
    df[list(schema.COLUMNS)].to_csv(path, index=False)  # what a user with real data would write
    code = cli.main(["train", "--data", str(path), "--models", str(tmp_path / "models"), "--eval", str(tmp_path),
                     "--networks", str(ROOT / "networks"), "--n-fit", "40", "--ks", "2"])
    out, err = capsys.readouterr()
    assert code == 0, err
    meta = load_policy(tmp_path / "models" / "intersection.policy.npz").meta
    assert meta["synthetic"] is False
    assert f"intersection: the table driver's AR(1) correlation {meta['correlation']['rho']:.2f} per decision" in out
    gp_rho = load_gp(tmp_path / "models" / "intersection.gp.npz")[1]["correlation"]["rho"]
    assert f"the GP driver's {gp_rho:.2f}\n" in out
    assert (tmp_path / "fig3_mse.csv").is_file() and (tmp_path / "fig3_mse.png").is_file()


def test_table_human_does_what_the_planner_predicts_with_the_tables_class_probabilities():
    """The table human draws a class with the table's probabilities for its intention and cell and applies
    what the class means at its speed bin (the planner's own model, issue 17); aleatoric: N(mean, noise)."""
    from sumo_ipl.humans.learned import TableHuman, noise_std
    from sumo_ipl.world.state import Observation

    sc = scenario.load(NET)
    obs = Observation(0.5, 12.0, 12.0, 3.0, 3.0, (), 0, 0, False, False, 1)
    h = TableHuman(correlation=0.0)
    h.reset(sc, "conservative", np.random.default_rng(0))
    t, bins = h.table, h.table.bins
    p = t.probs[h.i, int(bins.cell(12.0, 12.0, 3.0, 3.0, bins.padded_history(())))]
    a = np.array([h.act(obs) for _ in range(6000)])
    values = t.class_accel(12.0, 3.0)
    assert set(np.unique(a)) <= set(values)
    freq = np.array([(a == v).mean() for v in values])
    assert np.abs(freq - p).max() < 0.03, (freq, p)
    h = TableHuman(noise="aleatoric")
    h.reset(sc, "conservative", np.random.default_rng(0))
    b = np.array([h.act(obs) for _ in range(4000)])
    assert np.std(b) == pytest.approx(noise_std(h.meta, "conservative"), rel=0.1)


def test_table_human_streaks_last_with_the_correlation_but_keep_the_tables_probabilities():
    """AR(1) under the class draw: with correlation 0.8 successive decisions repeat their class more often
    than with 0, and each decision still has the table's class distribution."""
    from sumo_ipl.humans.learned import TableHuman
    from sumo_ipl.world.state import Observation

    sc = scenario.load(NET)
    obs = Observation(0.5, 40.0, 25.0, 5.0, 3.0, (), 0, 0, False, False, 1)
    same = {}
    for rho in (0.0, 0.8):
        h = TableHuman(correlation=rho)
        h.reset(sc, "aggressive", np.random.default_rng(1))
        t, bins = h.table, h.table.bins
        p = t.probs[h.i, int(bins.cell(40.0, 25.0, 5.0, 3.0, bins.padded_history(())))]
        a = np.array([h.act(obs) for _ in range(6000)])
        values = t.class_accel(40.0, 5.0)
        assert np.abs(np.array([(a == v).mean() for v in values]) - p).max() < 0.04
        same[rho] = float(np.mean(a[1:] == a[:-1]))
    assert same[0.8] > same[0.0] + 0.1, same


def test_check_c_pairs_the_three_controls_on_the_same_runs(capsys):
    """Check (c) by episodes: myopic, oracle-myopic and prior-myopic on the same runs; VPI and the
    worth of updating are differences of the paired means, the oracle's split by intention is the
    stake, and only a safe setting has the 1.5 s target (printed and in the exit status)."""
    from sumo_ipl.study.value import VPI_TARGET_S, value_of_information

    sc = scenario.load(NET)
    res = value_of_information(sc, ROOT / "models", "participant", runs=4, settings=("safe", "unsafe"))
    assert [r.setting for r in res] == ["safe", "unsafe"]
    for r in res:
        assert 0 < r.pairs <= 4 and 0.0 <= r.first_decision_share <= 1.0
        assert r.vpi_s == pytest.approx(r.myopic_s - r.oracle_s)  # both over the VPI's pairs
        if r.pairs == r.runs:  # every episode reached the goal: the updating pairs are the same runs
            assert r.updating_s == pytest.approx(r.prior_s - r.myopic_s)
        assert min(r.oracle_aggressive_s, r.oracle_conservative_s) <= r.oracle_s <= \
            max(r.oracle_aggressive_s, r.oracle_conservative_s)
    assert res[1].vpi_ok and res[0].vpi_ok == (res[0].vpi_s >= VPI_TARGET_S)
    for r in res:  # the gate's stake and share from the costs of all runs (a failure = the time limit)
        assert r.stake_s == pytest.approx(r.cost_s["yield"] - r.cost_s["oracle-rule"])
        assert 0 <= r.stake_half_s < np.inf  # its 95 % t-interval over the 4 paired runs
        assert set(r.cost_s) == set(r.collisions) == {"myopic", "oracle-myopic", "prior-myopic", "yield", "oracle-rule"}
        assert all(0 < c <= sc.time_limit_s for c in r.cost_s.values())
        assert r.gate == "pass" or r.gate.startswith(("FAIL: ", "not testable: "))
    again = value_of_information(sc, ROOT / "models", "participant", runs=4, settings=("safe",))
    assert again[0] == res[0]  # seeded: the same runs give the same figures

    code = cli.main(["checks", "--scenarios", "intersection", "--value", "2"])
    out = capsys.readouterr().out
    rows = {tuple(line.split()[:3]): line for line in out.splitlines()}
    assert f"VPI >= {VPI_TARGET_S} s" in out and ("intersection", "unsafe", "participant") in rows
    gate_rows = [line for line in out.splitlines() if line.startswith("intersection") and "stake" not in line
                 and line.count("|") == 5]
    assert len(gate_rows) == 2  # safe and unsafe
    # (a), (b), (d) pass on the shipped models: the exit status is the gate's
    assert code == (1 if any("| FAIL:" in line for line in gate_rows) else 0)


def test_the_gate_says_pass_fail_or_not_testable_by_its_written_rule():
    """The gate of docs/human_model.md on made-up figures: a stake under 1 s is not testable, oracle-myopic
    must realise 80 % of a larger one, and it may never collide more often than yield (never when safe)."""
    from sumo_ipl.study.value import ValueResult

    def cell(setting, yield_s, rule_s, oracle_s, col_oracle=0, col_yield=0):
        cost = {"myopic": oracle_s, "oracle-myopic": oracle_s, "prior-myopic": oracle_s, "yield": yield_s,
                "oracle-rule": rule_s}
        cols = dict.fromkeys(cost, 0) | {"oracle-myopic": col_oracle, "yield": col_yield}
        return ValueResult("x", setting, "participant", 10, 10, *([0.0] * 9), 0.0, cost, cols)

    assert cell("safe", 10.0, 9.5, 9.5).gate.startswith("not testable") and cell("safe", 10.0, 9.5, 9.5).ok
    assert cell("safe", 10.0, 5.0, 6.0).gate == "pass"  # 4 of 5 s: 80 %
    assert cell("safe", 10.0, 5.0, 6.5).gate.startswith("FAIL") and not cell("safe", 10.0, 5.0, 6.5).ok
    assert cell("safe", 10.0, 5.0, 5.0, col_oracle=1).gate.startswith("FAIL: oracle-myopic collides")
    assert cell("unsafe", 10.0, 5.0, 5.0, col_oracle=1, col_yield=1).gate == "pass"
    assert cell("unsafe", 10.0, 5.0, 5.0, col_oracle=2, col_yield=1).gate.startswith("FAIL")


def test_check_c_reads_the_learned_human_from_the_models_folder_given(tmp_path, capsys):
    """--value-human table with --models elsewhere: the human's tables come from --models too (a network
    folder without models beside it must not matter), and --value 1 is refused in one line."""
    for d in ("networks", "routes"):
        shutil.copytree(ROOT / d, tmp_path / d, ignore=shutil.ignore_patterns("*.py"))
    shutil.copytree(ROOT / "models", tmp_path / "elsewhere")
    argv = ["checks", "--scenarios", "intersection", "--networks", str(tmp_path / "networks"),
            "--models", str(tmp_path / "elsewhere"), "--value-human", "table"]
    assert cli.main([*argv, "--value", "2"]) in (0, 1)
    assert any(line.split()[:3] == ["intersection", "safe", "table"] for line in capsys.readouterr().out.splitlines())
    assert cli.main([*argv, "--value", "1"]) == 2
    err = capsys.readouterr().err
    assert "at least 2 runs" in err and err.count("\n") == 1


def test_cell_class_probabilities_are_the_dirichlet_posterior_with_the_gp_as_prior(tiny):
    """Each cell's class probabilities: (n_c + a p_GP,c) / (n + a), with p_GP the GP's Gaussian over the
    classes at the cell's point, a = TrainConfig.prior_counts and n the cell's training rows' classes."""
    from sumo_ipl.demos.prediction import held_out
    from sumo_ipl.intention.tables import class_probs
    from sumo_ipl.demos.train import class_counts

    out, df, _ = tiny
    config = TrainConfig(ks=(0, 2), n_fit=60, seed=1)
    table = load_policy(out / "intersection.policy.npz")
    models, _ = load_gp(out / "intersection.gp.npz")
    grid = query_grid(table.bins, table.meta["cell_points"])
    n = class_counts({i: tr for i, (tr, _) in held_out(schema.validate(df), "intersection", config).items()}, table.bins)
    assert n.sum() > 0
    for i, intention in enumerate(table.intentions):
        prior = class_probs(*models[intention].predict(grid), table.bins)
        expect = (n[i] + config.prior_counts * prior) / (n[i].sum(-1, keepdims=True) + config.prior_counts)
        assert np.allclose(table.probs[i], expect, atol=1e-12)
    assert table.meta["train"]["prior_counts"] == config.prior_counts


@pytest.mark.parametrize("name", ["intersection", "lane_merge", "lane_switch"])
def test_held_out_log_loss_of_the_shipped_table_lies_between_its_references(name):
    """docs/human_model.md, "Prediction": on the held-out interactions the participants' own distribution
    (the floor) predicts their action classes best, and the shipped table, told the intention, beats
    both a model that ignores the state (the class frequencies) and the same table with the intention
    unknown (what knowing the intention is worth to the model)."""
    from sumo_ipl.demos.prediction import log_loss

    r = log_loss(pd.read_parquet(ROOT / "data" / f"{name}.demos.parquet"), ROOT / "models", name)
    r = r[r["subset"] == "all"]
    assert (r["n"] > 100).all()
    assert (r["floor"] < r["table"]).all() and (r["table"] < r["marginal"]).all()
    assert r["table"].mean() < r["blind"].mean()


def test_the_past_table_is_taught_by_humans_past_the_point_only():
    """issue 17: the rows where the robot has passed but the human, before the point, still brakes to
    yield do not teach the past table (taught by them, a slow table human past the merge point went on
    braking and stopped for good); a speed bin no passed human drove in is the least-squares line of the
    passed humans' a_H on v_H at the bin's speed."""
    from sumo_ipl.demos.train import past_table

    bins = Bins()
    rng = np.random.default_rng(0)
    v = rng.uniform(6, 8.3, 400)
    passed = pd.DataFrame({"d_H_m": -rng.uniform(1, 40, 400), "d_R_m": rng.uniform(5, 30, 400),
                           "v_H_mps": v, "a_H_mps2": 1.2 - 0.15 * v + rng.normal(0, 0.1, 400)})
    yielding = pd.DataFrame({"d_H_m": rng.uniform(10, 20, 50), "d_R_m": -rng.uniform(0, 4, 50),
                             "v_H_mps": rng.uniform(0, 4.5, 50), "a_H_mps2": rng.normal(-1.0, 0.2, 50)})
    mean, std = past_table(pd.concat([passed, yielding]), bins)
    assert mean[2] == pytest.approx(passed["a_H_mps2"].mean())
    c1, c0 = np.polyfit(passed["v_H_mps"], passed["a_H_mps2"], 1)
    assert mean[:2] == pytest.approx([c0 + c1 * 0.5, c0 + c1 * 3.0])  # at the bins' midpoints, 0.5 and 3 m/s
    assert mean[0] > mean[1] > 0.4  # speeding up, not braking as the yielding rows would have it
    assert np.all(std >= 0.5)  # (the GP's noise floor)


def test_a_slow_table_human_past_the_point_is_not_predicted_to_stay_stopped():
    """On the shipped models, the past table at every speed gives accelerating at least the chance of
    braking (the demonstrated humans drive on past the point), so a stopped table human moves off."""
    for name in ("intersection", "lane_merge", "lane_switch"):
        table = load_policy(ROOT / "models" / f"{name}.policy.npz")
        assert np.all(table.past_probs[:, 2] >= table.past_probs[:, 0]), (name, table.past_probs)


def test_what_a_class_means_is_measured_per_distance_and_speed_bin_with_fallbacks():
    """class_accel: the mean a_H of a class's rows in each (distance, speed) bin; a bin with fewer than 5
    rows falls back to its speed bin's mean over all distances, then to the class's over everything, and a
    held row (its leader's doing) is not counted."""
    from sumo_ipl.demos.train import class_accel

    def rows(d_h, a, n, held=False):
        return pd.DataFrame({"d_H_m": d_h, "d_R_m": 30.0, "v_H_mps": 3.0, "a_H_mps2": [a] * n, "held": held})

    df = pd.concat([rows(10.0, -1.5, 6), rows(40.0, -0.4, 6), rows(40.0, -9.0, 20, held=True),
                    rows(40.0, 0.0, 5), rows(40.0, 1.0, 5)], ignore_index=True)
    bins = Bins()
    out = class_accel(df, bins)
    assert out.shape == (2, 3, 3, 3)
    assert np.array_equal(out[1], out[0])  # (no row follows a car: both roles alike, as with one human)
    out = out[0]
    mid, far, near, speed = 1, 2, 0, int(bins.speed_bin(3.0))
    assert out[mid, speed, 0] == pytest.approx(-1.5) and out[far, speed, 0] == pytest.approx(-0.4)
    assert out[near, speed, 0] == pytest.approx(-0.95)  # (no rows near: the speed bin's, all distances)
    assert out[far, 2, 0] == pytest.approx(-0.95)  # (no rows at that speed: the class's over everything)
    assert out[mid, speed, 2] == pytest.approx(1.0)  # (none in that bin: the speed bin's, all distances)


def test_what_a_class_means_is_learned_per_role_falling_back_to_both_roles():
    """class_accel by role: a human that follows a car ahead (finite leader_gap_m) and one that leads have their
    own means where each has 5 rows; a role with fewer takes both roles' mean at those bins."""
    from sumo_ipl.demos.train import class_accel

    def rows(d_h, a, n, gap):
        return pd.DataFrame({"d_H_m": d_h, "d_R_m": 30.0, "v_H_mps": 3.0, "a_H_mps2": [a] * n, "held": False,
                             "leader_gap_m": gap})

    df = pd.concat([rows(10.0, -1.5, 6, np.inf), rows(10.0, -0.5, 6, 12.0), rows(40.0, -0.6, 6, np.inf),
                    rows(40.0, -0.3, 3, 20.0)], ignore_index=True)
    bins = Bins()
    out = class_accel(df, bins)
    mid, far, speed = 1, 2, int(bins.speed_bin(3.0))
    assert out[0, mid, speed, 0] == pytest.approx(-1.5) and out[1, mid, speed, 0] == pytest.approx(-0.5)
    assert out[0, far, speed, 0] == pytest.approx(-0.6)
    assert out[1, far, speed, 0] == pytest.approx((3 * -0.3 + 6 * -0.6) / 9)  # (3 rows: both roles')
