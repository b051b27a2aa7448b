"""Demonstration files: collecting in real SUMO, the public schema, and refusing bad files clearly."""

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from sumo_ipl import cli
from sumo_ipl.world import scenario
from sumo_ipl.errors import InputError
from sumo_ipl.demos import schema
from sumo_ipl.demos.collect import collect_scenario

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def demos():
    sc = scenario.load(ROOT / "networks" / "intersection.net.xml")
    return collect_scenario(sc, n_participants=2, runs=2, seed=3)


def test_collect_records_every_decision_in_the_schema(demos):
    df, meta = demos
    assert list(df.columns[: len(schema.COLUMNS)]) == list(schema.COLUMNS)
    assert df["episode"].nunique() == 2 * 2 * 2  # participants x runs x intentions
    assert set(df["intention"]) == {"aggressive", "conservative"}
    assert meta["synthetic"] is True and "Synthetic" in meta["how_made"]
    schema.validate(df)  # consecutive decisions, finite values, known actions


def test_accelerations_are_what_the_next_history_entry_holds(demos):
    """a_X at decision t = (v_X(t+1) - v_X(t)) / period: the pair cosim puts into h at t+1."""
    df, _ = demos
    ep = df[df["episode"] == 0]
    dv = np.diff(ep["v_H_mps"].to_numpy()) / 0.5
    assert np.allclose(ep["a_H_mps2"].to_numpy()[:-1], dv, atol=1e-9)


def test_same_seed_same_file_byte_for_byte(demos, tmp_path):
    df, meta = demos
    sc = scenario.load(ROOT / "networks" / "intersection.net.xml")
    df2, meta2 = collect_scenario(sc, n_participants=2, runs=2, seed=3)
    a, b = schema.write(df, tmp_path / "a.parquet", meta), schema.write(df2, tmp_path / "b.parquet", meta2)
    assert a.read_bytes() == b.read_bytes()
    back, m = schema.read(a)
    assert m["synthetic"] is True and len(back) == len(df)


def test_history_is_zero_padded_from_previous_rows(demos):
    df, _ = demos
    h = schema.with_history(df, 2)
    ep = h[h["episode"] == 1].reset_index(drop=True)
    assert ep.loc[0, ["a_R_lag2", "a_H_lag2", "a_R_lag1", "a_H_lag1"]].tolist() == [0.0] * 4
    assert ep.loc[2, "a_H_lag2"] == ep.loc[0, "a_H_mps2"] and ep.loc[2, "a_R_lag1"] == ep.loc[1, "a_R_mps2"]


def test_a_switch_in_front_of_the_human_is_a_claim_in_the_history():
    """In lane-switch the robot's history entry of a switch is the claim it is while the human is behind the
    ego (d_H > d_R), else what it realised (RobotAction.history_mps2), as the co-simulation records it."""
    from sumo_ipl.world.state import SWITCH_CLAIM_MPS2

    rows = [("keep", 30.0, 20.0), ("switch_left", 29.0, 18.0), ("switch_left", 10.0, 16.0), ("keep", 8.0, 14.0)]
    df = pd.DataFrame({"scenario": "lane_switch", "episode": 0, "participant": "p0", "intention": "aggressive",
                       "decision": range(4), "t_s": [0.5 * i for i in range(4)],
                       "d_H_m": [r[1] for r in rows], "d_R_m": [r[2] for r in rows], "v_H_mps": 4.0,
                       "v_R_mps": 4.0, "a_R_mps2": 0.0, "a_H_mps2": 0.5, "action_R": [r[0] for r in rows]})
    h = schema.with_history(schema.validate(df), 1)
    assert h["a_R_lag1"].tolist() == [0.0, 0.0, SWITCH_CLAIM_MPS2, 0.0]  # the second switch: the human ahead
    assert h["a_H_lag1"].tolist() == [0.0, 0.5, 0.5, 0.5] and (h["a_R_mps2"] == 0.0).all()  # realised, kept


@pytest.mark.parametrize("breakage, message", [
    (lambda d: d.drop(columns=["v_H_mps"]), "lacks column.*v_H_mps"),
    (lambda d: d.assign(a_H_mps2=d["a_H_mps2"].where(d.index != 3)), "a_H_mps2 has 1 empty, NaN"),
    (lambda d: d.assign(v_R_mps=d["v_R_mps"] * 3.6 + 50), "v_R_mps .* outside the possible range.*km/h"),
    (lambda d: d.assign(intention="sleepy"), "unknown value.*sleepy"),
    (lambda d: d.assign(action_R="honk"), "action_R has unknown"),
    (lambda d: d.drop(index=2), "not 0, 1, 2"),
    (lambda d: d.assign(t_s="soon"), "t_s has .* non-numeric"),
])
def test_bad_demonstrations_are_refused_with_the_fix(demos, breakage, message):
    df, _ = demos
    with pytest.raises(InputError, match=message):
        schema.validate(breakage(df.copy()))


def test_cli_train_refuses_a_bad_file_with_one_line(demos, tmp_path, capsys):
    df, _ = demos
    path = tmp_path / "mine.csv"
    df.drop(columns=["d_R_m"]).to_csv(path, index=False)
    code = cli.main(["train", "--data", str(path), "--scenarios", "intersection", "--models", str(tmp_path / "m"),
                     "--eval", str(tmp_path), "--networks", str(ROOT / "networks")])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "lacks column(s) d_R_m" in err
    assert not (tmp_path / "m").exists()


def test_truncated_parquet_is_refused(demos, tmp_path):
    df, meta = demos
    path = schema.write(df, tmp_path / "d.parquet", meta)
    path.write_bytes(path.read_bytes()[:500])
    with pytest.raises(InputError, match="could not be read"):
        schema.read(path)


def test_a_stream_is_recorded_like_any_scenario():
    """Demonstrations in a stream (the platoon) come from the same command: the careful expert waits for
    every human it has not passed, so it never collides with one. Every human of a run is an interaction
    of its own, from its own trace columns (a follower starts further back), and its rows end where it
    left the network while the ego still waited for the others (before, its resting row gave a_H of
    -16 m/s^2 and the file was refused); the periods in which its leader held it back are flagged."""
    sc = scenario.load(None, scenario_file=ROOT / "routes" / "intersection_platoon.scenario.toml")
    df, meta = collect_scenario(sc, n_participants=3, runs=4, seed=0)
    df = schema.validate(df)
    runs, roles = 3 * 4 * 2, ["human", "human2", "human3", "human4", "human5"]
    assert meta["outcomes"] == {"goal": runs} and meta["episodes"] == runs
    assert df.groupby(["episode", "human"]).ngroups == meta["interactions"] == runs * len(roles)
    first = df[df["decision"] == 0].pivot(index="episode", columns="human", values="d_H_m")[roles]
    assert (first.diff(axis=1).iloc[:, 1:] > 0).all().all()  # each human starts behind the one before
    assert df["a_H_mps2"].abs().max() < 5.0
    assert df["held"].any() and not df.loc[df["human"] == "human", "held"].any()


def test_rows_held_back_by_the_car_ahead_are_history_but_not_targets(demos):
    """A ``held`` row (its a_H the car ahead's doing) still enters the next row's history, but is no
    target of the human's model: the table's class counts leave it out; files without the column (or
    ``human``) get the defaults, and a column that is not True / False is refused."""
    from sumo_ipl.demos.train import class_counts
    from sumo_ipl.intention.bins import Bins

    df = schema.validate(demos[0].drop(columns=["held", "human"]))
    assert not df["held"].any() and (df["human"] == "human").all()
    from sumo_ipl.intention.tables import is_past

    bins, rows = Bins(), {i: df[df["intention"] == i] for i in ("aggressive", "conservative")}
    held = {i: r.assign(held=r["decision"] == 1) for i, r in rows.items()}
    # what the held rows add, each in its own cell (its history from the rows before it): exactly the difference
    gone = np.zeros((2, bins.n_cells, bins.n_accel))
    for j, r in enumerate(rows.values()):
        h = schema.with_history(r, bins.history_len)
        h = h[(h["decision"] == 1) & ~is_past(h["d_H_m"], h["d_R_m"])]
        cell = bins.cell(*(h[c].to_numpy(float) for c in schema.STATE_COLUMNS),
                         h[schema.history_columns(bins.history_len)].to_numpy(float))
        np.add.at(gone[j], (cell, bins.accel_bin(h["a_H_mps2"].to_numpy(float))), 1.0)
    assert gone.sum() > 0
    np.testing.assert_array_equal(class_counts(rows, bins) - class_counts(held, bins), gone)
    with pytest.raises(InputError, match="held must be True or False"):
        schema.validate(df.assign(held="maybe"))
