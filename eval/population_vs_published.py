"""The synthetic participants beside published driver data (issue 17, item 5): what the population's
reaction times, critical lags and yielding look like next to the figures drivers show in the literature.

Run from the checkout: ``.venv/bin/python eval/population_vs_published.py`` (a few seconds; no SUMO) ->
prints the table, writes eval/population_vs_published.csv and eval/population_vs_published.png.

What is sampled (sumo_ipl/humans/participants.py; 100,000 people drawn with seed 0 at the shipped scenarios'
human speed limit, 8.33 m/s):

- **Reaction time to a claim**: the participant perceives the robot as it was ``reaction_decisions``
  decisions ago (0 or 1) and the robot's acceleration shows in the realised history one decision period
  (0.5 s) after it started, so a claim is first answered 0.5 or 1.0 s after it began; beside it the
  population a scenario's ``[participants]`` section gives (``CALIBRATED``: Johansson & Rumar's
  lognormal, answered at the nearest decision, 0.5-2.0 s; another 100,000 people from the same stream).
- **Critical lag at the conflict point**, per role: the time between the human's front reaching the
  colliding point and the robot's reaching it that the participant needs to go first when the robot
  claims, at its desired speed: critical gap + claim response + (length + clearing margin) / desired speed
  (the participants' rule measures the lag to the human's rear 2 m past the point).
- **Critical gap, unclaimed**, both roles pooled (each person in both, as in the demonstrations): the lag
  (the human's rear 2 m past the point to the robot's front reaching it) the participant needs to go first
  when the robot does not claim, for the shipped population (2 - 5 b s) and for the one a ``[participants]``
  section with ``critical_gap_mean_s`` / ``critical_gap_sd_s`` gives (``GAPS``: Bham's lognormal; the
  same 100,000 people, whose gaps follow from their temperament).
- **Yielding to a claim**, per role, from the shipped demonstrations (data/<scenario>.demos.parquet): of
  the interactions where the robot accelerated at its first decision, the share in which the robot
  reached the colliding point first (the human gave way); for the single-human crossing and merge (the
  role-play population) and for the two streams (the published one) apart.

Published figures (each read in a source during issue 17's work; see docs/human_model.md for the list): HCM
7th ed. (TRB 2022) Exhibits 20-17 / 20-18 (base critical / follow-up headways, two-way stop control,
passenger cars, two-lane major road), transcribed in crosstraffic/transportations-library
src/hcm/twsc/twsc.rs; Johansson & Rumar (1971), Olson & Sivak (1986), Fambro et al. (1998), Green (2000) for
perception-brake times; Daamen, Loot & Hoogendoorn (2010) for the smallest gap accepted at a freeway merge;
Bham (2008) for the critical gaps of drivers changing lanes on a freeway (NGSIM I-80, congested: maximum
likelihood, lognormal), read in a transcription of the report's section 5.2.2; the MLM critical gap of cars
in Sustainability 14(23):15888 (2022); the one field rate of yielding we found, at second hand: 41 % of
priority drivers gave way to a driver waiting to enter from a side road in Portouli et al.'s field
observations at unsignalized urban intersections, as Nicolaou & Marcon (KTH course report II2202, 2020)
report it (which of Portouli et al.'s papers the figure is from, that passage does not say). The shipped
population's comparison is not a calibration: the
participants' lag rule is for a moving driver, and HCM's headways are for a driver starting from a stop sign
(they include its start-up).
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from sumo_ipl.humans import participants as P
from sumo_ipl.world.population import CriticalGaps, ReactionTimes

ROOT = Path(__file__).resolve().parent.parent
N, SEED, V_MAX_MPS, CAR_LENGTH_M = 100_000, 0, 8.33, 5.0
PERIOD_S = 0.5
#: The population a scenario's ``[participants]`` section can ask for (docs/scenarios.md): Johansson &
#: Rumar's median and 75th percentile, at most Fambro et al.'s 95th percentile.
CALIBRATED = ReactionTimes(median_s=0.9, p75_s=1.2, max_s=2.0)
#: The critical gaps it can ask for: Bham's (2008) lognormal of moving drivers' critical gaps.
GAPS = CriticalGaps(mean_s=1.0, sd_s=0.24)
#: (quantity, source, statistic, value [s]); a "share" row of ours is a fraction
PUBLISHED = [
    ("reaction time", "Johansson & Rumar 1971 (surprise-corrected brake reaction)", "median", 0.9),
    ("reaction time", "Johansson & Rumar 1971", "75th percentile", 1.2),
    ("reaction time", "Olson & Sivak 1986 (unexpected object)", "mean", 1.1),
    ("reaction time", "Olson & Sivak 1986", "95th percentile", 1.6),
    ("reaction time", "Fambro et al. 1998 (unexpected object)", "95th percentile", 2.0),
    ("reaction time", "Green 2000 (fully expected signal)", "typical", 0.73),
    ("reaction time", "Green 2000 (unexpected, common signal)", "typical", 1.25),
    ("reaction time", "Green 2000 (surprise)", "typical", 1.5),
    ("critical gap", "HCM 7th ed. Exh. 20-17: left turn from major", "base t_c", 4.1),
    ("critical gap", "HCM 7th ed. Exh. 20-17: right turn from minor", "base t_c", 6.2),
    ("critical gap", "HCM 7th ed. Exh. 20-17: through on minor", "base t_c", 6.5),
    ("critical gap", "HCM 7th ed. Exh. 20-17: left turn from minor", "base t_c", 7.1),
    ("critical gap", "Daamen et al. 2010: smallest gap accepted at a freeway merge", "minimum", 0.75),
    ("critical gap", "Bham 2008: mandatory lane change, congested (lognormal, MLE; 0.96-1.04 by manoeuvre)",
     "mean", 1.0),
    ("critical gap", "Bham 2008: the same (0.21-0.29 by manoeuvre)", "standard deviation", 0.24),
    ("critical gap", "Sustainability 14(23):15888, 2022: MLM, cars, from a stop", "mean", 7.04),
    ("critical gap", "Sustainability 14(23):15888, 2022: the same", "standard deviation", 2.13),
    ("follow-up headway", "HCM 7th ed. Exh. 20-18: left turn from major", "base t_f", 2.2),
    ("follow-up headway", "HCM 7th ed. Exh. 20-18: right turn from minor", "base t_f", 3.3),
    ("follow-up headway", "HCM 7th ed. Exh. 20-18: through on minor", "base t_f", 4.0),
    ("follow-up headway", "HCM 7th ed. Exh. 20-18: left turn from minor", "base t_f", 3.5),
    ("yielding", "Portouli et al., as reported by Nicolaou & Marcon 2020: priority drivers giving way to a "
     "driver waiting on a side road (field, unsignalized urban intersections)", "share", 0.41),
]


def sample(rng: np.random.Generator) -> pd.DataFrame:
    people = P.draw(N, rng, V_MAX_MPS)
    calibrated = P.draw(N, rng, V_MAX_MPS, CALIBRATED, PERIOD_S)
    rows = []
    for p, c in zip(people, calibrated):
        g = dataclasses.replace(p, gaps=GAPS)  # the same person, with the published critical gaps
        clear_s = (CAR_LENGTH_M + P.CLEAR_MARGIN_M) / p.desired_speed_mps
        row = {"reaction_s": PERIOD_S * (1 + p.reaction_decisions),
               "reaction_s_calibrated": PERIOD_S * (1 + c.reaction_decisions)}
        for role in P.BOLDNESS_RANGE:
            row[f"critical_lag_s_{role}"] = p.critical_gap_s(role) + p.claim_response_s(role) + clear_s
            row[f"gap_s_{role}"] = p.critical_gap_s(role)
            row[f"gap_s_{role}_calibrated"] = g.critical_gap_s(role)
        rows.append(row)
    return pd.DataFrame(rows)


#: The crossing and merging tasks whose demonstrations give the yielding shares: the single-human ones
#: (role-play population) and the streams (published critical gaps and reaction times).
YIELD_TASKS = {"single-human crossing and merge": ("intersection", "lane_merge"),
               "streams": ("intersection_platoon", "lane_merge_dense")}


def yielding(scenarios) -> dict[str, tuple[float, int]]:
    """Share of claimed interactions (robot accelerating at decision 0) the robot reached first, and their
    number, per role, over the shipped demonstrations of ``scenarios``: the first human of a stream only,
    the one a claim at decision 0 is made to (a follower is still far behind its leader then)."""
    frames = [pd.read_parquet(ROOT / "data" / f"{s}.demos.parquet") for s in scenarios]
    d = pd.concat(frames)
    d = d[d["human"] == "human"] if "human" in d.columns else d
    out = {}
    for role, g in d.groupby("intention"):
        firsts = []
        for _, ep in g.groupby(["scenario", "episode"]):
            ep = ep.sort_values("decision")
            if ep["action_R"].iloc[0] != "accelerate":
                continue
            t_r = ep.loc[ep["d_R_m"] <= 0, "t_s"].min()
            t_h = ep.loc[ep["d_H_m"] <= 0, "t_s"].min()
            if np.isnan(t_r) and np.isnan(t_h):
                continue
            firsts.append(bool(np.nan_to_num(t_r, nan=np.inf) < np.nan_to_num(t_h, nan=np.inf)))
        out[role] = (float(np.mean(firsts)), len(firsts))
    return out


def main() -> None:
    argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter).parse_args()
    s = sample(np.random.default_rng(SEED))
    rt = s["reaction_s"]
    ours = [("reaction time", "participants (all): 0.5 s", "share", float((rt == 0.5).mean())),
            ("reaction time", "participants (all): 1.0 s", "share", float((rt == 1.0).mean())),
            ("reaction time", "participants (all)", "mean", float(rt.mean()))]
    rc = s["reaction_s_calibrated"]
    ours += [("reaction time", f"participants with [participants] {CALIBRATED.median_s:g} / {CALIBRATED.p75_s:g} / "
              f"{CALIBRATED.max_s:g} s: {t:.1f} s", "share", float((rc == t).mean())) for t in (0.5, 1.0, 1.5, 2.0)]
    ours.append(("reaction time", "participants with [participants] (Johansson & Rumar)", "mean", float(rc.mean())))
    for role in P.BOLDNESS_RANGE:
        x = s[f"critical_lag_s_{role}"]
        ours += [("critical gap", f"participants, {role}, claimed", stat, float(f(x)))
                 for stat, f in (("5th percentile", lambda v: np.quantile(v, 0.05)), ("median", np.median),
                                 ("95th percentile", lambda v: np.quantile(v, 0.95)))]
    for label, suffix in (("shipped 2 - 5b", ""),
                          (f"with [participants] {GAPS.mean_s:g} / {GAPS.sd_s:g} s", "_calibrated")):
        both = pd.concat([s[f"gap_s_{role}{suffix}"] for role in P.BOLDNESS_RANGE])
        ours += [("critical gap", f"participants, {label}, unclaimed, both roles", "mean", float(both.mean())),
                 ("critical gap", f"participants, {label}, unclaimed, both roles", "standard deviation",
                  float(both.std()))]
        ours += [("critical gap", f"participants, {label}, unclaimed, {role}", "median",
                  float(s[f"gap_s_{role}{suffix}"].median())) for role in P.BOLDNESS_RANGE]
    ours.append(("follow-up headway", "participants", "not modelled (each human decides on its own lag)", np.nan))
    for tasks, scenarios in YIELD_TASKS.items():
        for role, (share, n) in yielding(scenarios).items():
            ours.append(("yielding", f"participants, {tasks}, {role} ({n} claimed demonstrations)",
                         "share the robot passed first", share))
    table = pd.DataFrame(ours + PUBLISHED, columns=["quantity", "source", "statistic", "value"])
    table["ours"] = [True] * len(ours) + [False] * len(PUBLISHED)
    table.to_csv(ROOT / "eval" / "population_vs_published.csv", index=False, float_format="%.3f")
    with pd.option_context("display.width", 200, "display.max_colwidth", 70):
        print(table.drop(columns="ours").to_string(index=False, float_format="%.2f"))

    fig, (ax1, ax2, ax3) = plt.subplots(1, 3, figsize=(15, 3.6))
    ax1.hist([s["reaction_s"], s["reaction_s_calibrated"]], bins=np.arange(0.25, 2.3, 0.5), density=True,
             color=["tab:blue", "tab:orange"], alpha=0.7,
             label=["participants (shipped)", "with [participants] (Johansson & Rumar)"])
    ax1.legend(fontsize=7)
    for _, src, stat, v in PUBLISHED[:8]:
        ax1.axvline(v, color="k", lw=0.8, ls="--" if "percentile" in stat else "-")
    ax1.set(xlabel="reaction time to a claim [s]", ylabel="density",
            title="reaction time (lines: published medians/means solid, percentiles dashed)")
    ax1.title.set_fontsize(8)
    bins = np.arange(-3, 8.1, 0.2)
    for role, c in (("aggressive", "tab:red"), ("conservative", "tab:green")):
        ax2.hist(s[f"critical_lag_s_{role}"], bins=bins, density=True, alpha=0.5, color=c, label=role)
    for _, src, stat, v in PUBLISHED[8:13]:
        ax2.axvline(v, color="k", lw=0.8)
    ax2.set(xlabel="critical lag at the conflict point, claimed [s]", ylabel="density",
            title="critical gap (lines: HCM base t_c 4.1/6.2/6.5/7.1 s; Daamen 2010 merge minimum 0.75 s)")
    ax2.title.set_fontsize(8)
    ax2.legend(fontsize=8)
    bins = np.arange(-3, 2.51, 0.1)
    for role, c in (("aggressive", "tab:red"), ("conservative", "tab:green")):
        ax3.hist(s[f"gap_s_{role}"], bins=bins, density=True, alpha=0.25, color=c, label=f"{role}, shipped")
        ax3.hist(s[f"gap_s_{role}_calibrated"], bins=bins, density=True, histtype="step", lw=1.5, color=c,
                 label=f"{role}, [participants] Bham")
    pooled = pd.concat([s[f"gap_s_{role}_calibrated"] for role in P.BOLDNESS_RANGE])
    ax3.hist(pooled, bins=bins, density=True, histtype="step", lw=1.5, color="tab:blue",
             label="both, [participants] Bham")
    x = np.linspace(0.05, 2.5, 300)
    pdf = np.exp(-(np.log(x) - GAPS.mu) ** 2 / (2 * GAPS.sigma ** 2)) / (x * GAPS.sigma * np.sqrt(2 * np.pi))
    ax3.plot(x, pdf, "k--", lw=1, label="Bham 2008 lognormal (1.00, 0.24 s)")
    ax3.set(xlabel="critical gap, unclaimed [s]", ylabel="density",
            title="critical gap, robot not claiming (each role a density of its own)")
    ax3.title.set_fontsize(8)
    ax3.legend(fontsize=6)
    fig.tight_layout()
    fig.savefig(ROOT / "eval" / "population_vs_published.png", dpi=120)


if __name__ == "__main__":
    main()
