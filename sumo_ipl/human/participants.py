"""Synthetic participants: SUMO drivers whose vType parameters encode an intention, one set per person.

The paper recorded 10 people, each driving 8 times aggressively and 8 times conservatively (section
4.1). We have no people, so a "participant" is a temperament u ~ U(0, 1) drawn from a seeded
generator, and the boldness with which they play each role is

    aggressive:   b = 0.4 + 0.6 u   (in [0.4, 1.0])
    conservative: b = 0.6 u         (in [0.0, 0.6])

so a bold person's "conservative" overlaps a timid person's "aggressive" (as people's notions of
the two do). The boldness sets SUMO's own driver-model parameters (:func:`vtype_params`); each
participant also gets a personal driving imperfection ``sigma`` in [0.1, 0.4] (Krauss dawdling,
drawn from SUMO's RNG, which ``--seed`` fixes). SUMO then drives the human car with that vType: it
yields at the junction and when merging, or not, by its own junction model.

The vTypes are written into a copy of the scenario's route file (SUMO's own format, so SUMO
certainly honours every attribute) that :func:`routes_with_participants` returns.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from ..scenario import Scenario
from ..world import INTENTIONS
from .sumo_driver import SumoHuman

BOLDNESS_RANGE = {"aggressive": (0.4, 1.0), "conservative": (0.0, 0.6)}
SIGMA_RANGE = (0.1, 0.4)


@dataclass(frozen=True)
class Participant:
    """One synthetic person: an id, a temperament in [0, 1] and a driving imperfection."""

    id: str
    temperament: float
    sigma: float

    def boldness(self, intention: str) -> float:
        lo, hi = BOLDNESS_RANGE[intention]
        return lo + (hi - lo) * self.temperament

    def vtype_id(self, intention: str) -> str:
        return f"{self.id}_{intention}"


def draw(n: int, rng: np.random.Generator) -> list[Participant]:
    """``n`` participants, ids p01, p02, ..."""
    return [Participant(f"p{i + 1:02d}", round(float(rng.uniform()), 4), round(float(rng.uniform(*SIGMA_RANGE)), 4))
            for i in range(n)]


def vtype_params(boldness: float, sigma: float) -> dict[str, str]:
    """SUMO vType attributes for a driver of this boldness (0 = most careful, 1 = boldest)."""
    b = float(boldness)
    params = {
        "accel": 1.5 + 1.1 * b,            # [m/s^2] how hard they speed up
        "tau": 1.5 - 0.9 * b,              # [s] desired time headway
        "minGap": 2.5 - 1.5 * b,           # [m]
        "jmTimegapMinor": 3.0 - 2.5 * b,   # [s] gap they accept in front of a priority car
        "impatience": b,                   # willingness to force priority vehicles to brake
        "jmIgnoreFoeProb": max(0.0, 2.0 * b - 1.0),  # chance to ignore a foe at the junction
        "jmIgnoreFoeSpeed": 20.0,          # [m/s] ... if the foe is slower than this
        "lcCooperative": 1.0 - b,
        "lcAssertive": 1.0 + 4.0 * b,
        "sigma": sigma,
    }
    return {k: f"{v:.4f}" for k, v in params.items()}


def routes_with_participants(scenario: Scenario, participants: list[Participant], folder: Path) -> Scenario:
    """A copy of ``scenario`` whose route file also defines every participant's two vTypes."""
    tree = ET.parse(scenario.routes_path)
    root = tree.getroot()
    base = {t.get("id"): t for t in root.iter("vType")}
    first_route = next(i for i, el in enumerate(root) if el.tag in ("route", "vehicle"))
    new = []
    for p in participants:
        for intention in INTENTIONS:
            el = ET.Element("vType", dict(base[scenario.human_sumo_vtypes[intention]].attrib))
            el.set("id", p.vtype_id(intention))
            for k, v in vtype_params(p.boldness(intention), p.sigma).items():
                el.set(k, v)
            new.append(el)
    for i, el in enumerate(new):
        root.insert(first_route + i, el)
    path = Path(folder) / f"{scenario.name}.participants.rou.xml"
    tree.write(path, encoding="utf-8", xml_declaration=True)
    return replace(scenario, routes_path=path)


class ParticipantHuman(SumoHuman):
    """SUMO drives the human car with one participant's vType for the intention."""

    name = "participant"

    def __init__(self, participant: Participant):
        self.participant = participant

    def vtype(self, scenario: Scenario, intention: str) -> str:
        return self.participant.vtype_id(intention)
