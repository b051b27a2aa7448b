"""Synthetic demonstrations: participants (gap-acceptance drivers) meet the careful expert in SUMO; D_H and D_G.

For every scenario, ``participants`` x ``runs`` x 2 intentions episodes (the paper's design was 10 x 8
x 2 = 160 interactions per task, section 4.1; ours defaults to 40 participants, 640 runs, because the
policy table's class probabilities count each cell's demonstrations). Runs alternate between the scenario's "safe" and
"unsafe" initial-state ranges. In a stream every human of a run is a copy of the run's person, each with
its own random stream, and each is an interaction of its own. Each decision row of an episode's trace
becomes one demonstration row per human (:mod:`sumo_ipl.demos.schema`): x_t, and a_R_t, a_H_t = the
realised mean accelerations over the decision period that starts at t -- exactly the pair the
co-simulation puts into the history at the next decision, so a learned human sees at run time what it
was trained on.
"""

from __future__ import annotations

import zlib
from collections import Counter
from importlib.metadata import version

import numpy as np
import pandas as pd

from .. import cosim
from ..world.scenario import Scenario
from ..world.sumo import Sumo
from ..world.state import INTENTIONS, human_column, human_role
from ..humans import participants as parts
from .expert import ExpertPlanner

SCENARIOS = ("intersection", "lane_merge", "lane_switch")


def episode_rows(ep: cosim.Episode, scenario: Scenario, human: int = 0) -> pd.DataFrame:
    """The demonstration rows of one human (0: the first) in one episode: every decision with at least one
    step after it, while that human is on the network; ``held`` where the car ahead of it held it back in
    the period (trace column ``<role>_held`` on any of its steps).

    The accelerations are (v(t + period) - v(t)) / period; where the episode ended inside the last
    period (the goal reached, a collision), over what remains of it (at least one SUMO step);
    ``leader_gap_m`` is the gap to the car ahead it followed at the decision (inf: none). A human
    that has passed its conflict may leave the network while the ego still waits for others of a stream;
    its trace row then rests where it left, so the rows end at its last step on the network.
    """
    role = human_role(human)
    tr = ep.trace.set_index("step")
    left = tr[f"{role}_left"].to_numpy(bool)
    if left.any():
        tr = tr.loc[:tr.index[left][0] - 1]
    spd, last = scenario.steps_per_decision, int(tr.index.max())
    steps = [s for s in tr.index if s % spd == 0 and s < last]
    ends = [min(s + spd, last) for s in steps]
    now, nxt = tr.loc[steps], tr.loc[ends]
    period = (np.asarray(ends) - np.asarray(steps)) * scenario.step_length_s
    held = np.r_[0, np.cumsum(tr[f"{role}_held"].to_numpy(bool))]  # (rows are steps 0, 1, ...)
    v_h = f"{role}_speed_mps"
    return pd.DataFrame({
        "decision": np.arange(len(steps), dtype=np.int64),
        "t_s": now["time_s"].to_numpy(float),
        "d_H_m": now[human_column("d_H_m", human)].to_numpy(float),
        "d_R_m": now[human_column("d_R_m", human)].to_numpy(float),
        "v_H_mps": now[v_h].to_numpy(float), "v_R_mps": now["ego_speed_mps"].to_numpy(float),
        "a_R_mps2": (nxt["ego_speed_mps"].to_numpy(float) - now["ego_speed_mps"].to_numpy(float)) / period,
        "a_H_mps2": (nxt[v_h].to_numpy(float) - now[v_h].to_numpy(float)) / period,
        "action_R": now["action_R"].to_numpy(str),
        "human": role, "held": held[ends] > held[steps],
        "leader_gap_m": now[f"{role}_leader_gap_m"].to_numpy(float),
    })


def collect_scenario(scenario: Scenario, n_participants: int = 40, runs: int = 8, seed: int = 0,
                     progress=None) -> tuple[pd.DataFrame, dict]:
    """Run the demonstrations of one scenario; return the rows and their provenance metadata."""
    # the shipped scenarios keep their stream index; any other scenario's comes from its name
    stream = SCENARIOS.index(scenario.name) if scenario.name in SCENARIOS else 3 + zlib.crc32(scenario.name.encode())
    rng = np.random.default_rng(np.random.SeedSequence([seed, stream]))
    people = parts.draw_for(n_participants, rng, scenario)
    frames, sim, episode, outcomes = [], Sumo(), 0, Counter()
    for p in people:
        for intention in INTENTIONS:
            human = parts.ParticipantHuman(p)
            for run in range(runs):
                ep_seed = int(rng.integers(2**31))
                setting = "safe" if run % 2 == 0 else "unsafe"
                with cosim.EpisodeStepper(scenario, ExpertPlanner(), human, sim=sim) as stepper:
                    stepper.reset(ep_seed, setting=setting, intention=intention)
                    ep = stepper.run()
                # every human of the run (each a copy of the person, with its own random stream) is an interaction
                for i, driver in enumerate(stepper.drivers):
                    rows = episode_rows(ep, scenario, i)
                    # what the person meant to do at each decision, and its execution noise: the participant's
                    # own distribution of a_H (the floor of every model's log-loss, sumo_ipl.demos.prediction)
                    rows["a_H_intended_mps2"] = np.asarray(driver.intended_mps2[:len(rows)], dtype=float)
                    rows["a_H_noise_mps2"] = p.accel_noise_mps2
                    rows.insert(0, "scenario", scenario.name)
                    rows.insert(1, "episode", episode)
                    rows.insert(2, "participant", p.id)
                    rows.insert(3, "intention", ep.intentions[i])
                    rows["setting"], rows["outcome"], rows["seed"] = setting, ep.outcome, ep_seed
                    frames.append(rows)
                outcomes[ep.outcome] += 1
                episode += 1
                if progress is not None:
                    progress.update(1)
    df = pd.concat(frames, ignore_index=True)
    meta = {
        "synthetic": True,
        "how_made": ("Synthetic, not recorded from people: the human car was driven in SUMO by a gap-acceptance "
                     "participant model (sumo_ipl.humans.participants: temperament u ~ U(0,1), boldness "
                     "0.45+0.55u aggressive / 0.55u conservative, "
                     f"{scenario.critical_gaps.describe()}, claim response "
                     f"2(0.5-b) s when the robot accelerates, {scenario.reaction.describe()}, noisy perception, "
                     "IDM free driving, execution noise); the robot car was driven by "
                     "sumo_ipl.demos.expert.ExpertPlanner (careful rules, randomised probing, margin and "
                     "hesitation); runs alternate safe/unsafe settings."),
        "scenario": scenario.name, "participants": n_participants, "runs_per_intention": runs,
        "episodes": episode, "seed": seed, "sumo_ipl_version": version("sumo-ipl"), "sumo": "libsumo " + version("libsumo"),
        "participant_params": {p.id: p.params() for p in people},
        "interactions": int(df.groupby(["episode", "human"]).ngroups),
        "outcomes": dict(sorted(outcomes.items())),
    }
    return df, meta
