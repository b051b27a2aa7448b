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


def _row(d_h, human, decision=0, episode=0):
    return {"scenario": "s", "episode": episode, "human": human, "decision": decision, "t_s": 0.5 * decision,
            "d_H_m": d_h}


def test_the_head_is_the_human_nearest_its_point_not_yet_past_it():
    d = pd.DataFrame([_row(-3.0, "human"), _row(8.0, "human2"), _row(20.0, "human3"),  # the first has passed
                      _row(30.0, "human", 1), _row(12.0, "human2", 1),  # another moment: the order changed
                      _row(25.0, "human", 0, 1)])  # another run: alone, so its head
    head, follower = ci.roles(d)
    assert head.tolist() == [False, True, False, False, True, True]
    assert follower.tolist() == [False, False, True, True, False, False]  # a human past its point is neither


def test_a_claim_counts_for_the_role_its_answer_is_given_in():
    """A claim while the human was the head, answered once it follows: the answer is a follower's, and the
    claim before it is still in its history (the rows are selected after the history is read)."""
    n = 6
    d = pd.DataFrame({"scenario": "s", "episode": 0, "human": "human", "intention": "conservative",
                      "decision": np.arange(n), "t_s": 0.5 * np.arange(n), "d_H_m": 30.0, "d_R_m": 30.0,
                      "a_R_mps2": [0.0, 0.0, 1.0, 0.0, 0.0, 0.0], "a_H_mps2": 0.0, "action_R": "accelerate"})
    head = (d["decision"] < 3).to_numpy()  # the head until decision 2 (another human overtook it, say)
    assert ci.kinds(d, rows=~head)["right after a claim"][1] == 1  # decision 3 answers decision 2's claim
    assert ci.kinds(d, rows=head)["right after a claim"][1] == 0
    assert ci.kinds(d)["right after a claim"][1] == 1
