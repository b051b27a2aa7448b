"""What several commands share: argument types with one-line messages, and the options declared once.

The types (:func:`number` and its instances, :func:`names`) turn a bad value into argparse's
one-line usage error. Each ``add_*`` function adds one option that several commands take, with
the same name, type, default and metavar everywhere; its help says what it means for that command.
"""

from __future__ import annotations

import argparse
import math
from typing import Callable

#: the scenarios shipped in networks/ and routes/, what ``--scenarios`` names by default
SHIPPED_SCENARIOS = ("intersection", "lane_merge", "lane_switch")


def number(kind: type, what: str, lo: float, hi: float, shown: str) -> Callable[[str], int | float]:
    """An argparse type: a ``kind`` (int or float) in [lo, hi], with a one-line message otherwise."""
    def parse(text: str):
        try:
            val = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"{what} {text!r} is not {'an integer' if kind is int else 'a number'}") from None
        if not (math.isfinite(val) and lo <= val <= hi):
            raise argparse.ArgumentTypeError(f"{what} {val} is out of range {shown}")
        return val
    return parse


positive_int = number(int, "value", 1, 100_000, "1..100000")
count = number(int, "count", 1, 1000, "1..1000")
workers = number(int, "workers", 1, 512, "1..512")
history_length = number(int, "history length", 0, 8, "0..8")
beta = number(float, "beta", 0.0, math.inf, "0.. (a finite number >= 0)")
seed = number(int, "seed", 0, 2**31 - 1, "0..2**31-1")
warmup = number(float, "warm-up", 0.0, 86_400.0, "0..86400 s")


def names(text: str) -> list[str]:
    """An argparse type: comma-separated names (``a,b``), at least one."""
    found = [s for s in (t.strip() for t in text.split(",")) if s]
    if not found:
        raise argparse.ArgumentTypeError(f"{text!r} names nothing; give comma-separated names")
    return found


def intentions(text: str) -> str | tuple[str, ...]:
    """An argparse type: ``aggressive``, ``conservative`` or ``random`` for every human, or one per human,
    comma-separated (``aggressive,conservative``; the episode checks that there is one per human)."""
    from ..world.state import INTENTIONS

    found = tuple(t.strip() for t in text.split(","))
    bad = [t for t in found if t not in (*INTENTIONS, "random")]
    if bad:
        raise argparse.ArgumentTypeError(f"unknown intention {bad[0]!r}; use aggressive, conservative or random, "
                                         "or one per human, comma-separated")
    return found[0] if len(found) == 1 else found


def add_seed(parser: argparse.ArgumentParser, what: str) -> None:
    """``--seed N`` (default 0); ``what`` says what it seeds, e.g. "seed of the 80/20 split"."""
    parser.add_argument("--seed", type=seed, default=0, help=f"{what} (default: 0)")


def add_overwrite(parser: argparse.ArgumentParser, what: str) -> None:
    """``--overwrite``: replace existing output files; ``what`` says which, and what happens without it."""
    parser.add_argument("--overwrite", action="store_true", help=what)


def add_scenarios(parser: argparse.ArgumentParser, lead: str = "scenarios", note: str = "") -> None:
    """``--scenarios SCENARIO ...`` (default: the three shipped), looked up in ``--networks`` (add it
    too, :func:`add_networks`); ``lead`` and ``note`` fit the help to the command."""
    parser.add_argument("--scenarios", nargs="+", default=list(SHIPPED_SCENARIOS), metavar="SCENARIO",
                        help=f"{lead}: names in --networks, networks or scenario files (NAME.scenario.toml) "
                             f"(default: the three shipped{note})")


def add_networks(parser: argparse.ArgumentParser) -> None:
    """``--networks DIR``: the folder whose ``NAME.net.xml`` a scenario name of ``--scenarios`` means."""
    parser.add_argument("--networks", default="networks", help="folder of the scenarios' .net.xml (default: networks)")
