"""The human drivers by name, in one table: ``--human NAME``, a study's ``humans``, :func:`make_human`.

Each name is a factory with a line saying what it is and its traits. A driver of your own is added with
:func:`register_human` (a name already taken is refused).
"""

from __future__ import annotations

from typing import Callable, Iterable

from ..registry import Entry, Family, Registry
from .base import HumanDriver
from .learned import GPHuman, TableHuman
from .participants import ParticipantHuman
from .simple import ConstantSpeedHuman
from .sumo_driver import SumoHuman

#: Every registered human driver: iterating gives the names, ``name in HUMANS`` asks for a registered one,
#: ``HUMANS.knows(name)`` for any name :func:`make_human` takes (``table-0`` too).
HUMANS: Registry[HumanDriver] = Registry(
    "human driver",
    traits={"needs_models": "reads the scenario's learned models (from its models folder, or models_dir=...)"},
    entries=[
        Entry("sumo", SumoHuman, "SUMO's own driver models, the intention's vType"),
        Entry("constant", ConstantSpeedHuman, "keeps its initial speed whatever happens"),
        Entry("table", TableHuman, "drives by the learned policy table, as the planner models it",
              {"needs_models"}),
        Entry("gp", GPHuman, "drives by the learned GP at the exact input", {"needs_models"}),
        Entry("participant", ParticipantHuman, "a synthetic participant (gap acceptance), a new one "
              "drawn from the population every episode"),
    ],
    # table-R: the table human with the AR(1) correlation of its class draws R / 100 per decision instead of
    # the one training fitted (table), for asking what that choice does to a result (docs/human_model.md)
    families=[Family("table", "correlation", 0, 99, letter="R", unit="(correlation R/100)", divisor=100)],
)


def register_human(name: str, factory: Callable[..., HumanDriver], about: str = "",
                   traits: Iterable[str] = ()) -> None:
    """Make a human driver of your own available by name (``--human NAME``; in-process studies see it);
    a RegistryError if the name is taken or a trait is not one of ``HUMANS.traits``."""
    HUMANS.register(Entry(name, factory, about, frozenset(traits)))


def make_human(name: str, /, **params) -> HumanDriver:
    """A new human driver by name, with keyword parameters for its constructor (e.g. ``models_dir``,
    ``noise``); an InputError for an unknown name or parameter."""
    return HUMANS.make(name, **params)
