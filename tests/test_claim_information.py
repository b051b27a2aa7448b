"""eval/claim_information.py's split of a stream's decisions: the head (the human a claim reaches first) and
its followers."""

import importlib.util
from pathlib import Path

import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parent.parent
_spec = importlib.util.spec_from_file_location("claim_information", ROOT / "eval" / "claim_information.py")
ci = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(ci)


def _rows(d_h, human, decision=0, episode=0):
    return {"scenario": "s", "episode": episode, "human": human, "decision": decision, "d_H_m": d_h}


def test_the_head_is_the_human_nearest_its_point_not_yet_past_it():
    d = pd.DataFrame([_rows(-3.0, "human"), _rows(8.0, "human2"), _rows(20.0, "human3"),  # the first has passed
                      _rows(30.0, "human", 1), _rows(12.0, "human2", 1),  # another decision: the order changed
                      _rows(25.0, "human", 0, 1)])  # another run: alone, so its head
    assert ci.heads(d).tolist() == [True, True, False, False, True, True]


def test_the_kinds_count_only_the_rows_asked_for():
    n = 12
    d = pd.DataFrame({"scenario": "s", "episode": 0, "human": np.repeat(["human", "human2"], n // 2),
                      "intention": np.repeat(["aggressive", "conservative"], n // 2),
                      "decision": np.tile(np.arange(n // 2), 2), "d_H_m": 30.0, "d_R_m": 30.0,
                      "a_R_mps2": np.tile([1.0, 0.0, 0.0, 0.0, 0.0, 0.0], 2), "a_H_mps2": 0.0,
                      "action_R": "accelerate"})
    everyone = ci.kinds(d)
    first = ci.kinds(d, rows=(d["human"] == "human").to_numpy())
    assert everyone["right after a claim"][1] == 2 and first["right after a claim"][1] == 1
    assert sum(n for _, n in first.values()) < sum(n for _, n in everyone.values())
