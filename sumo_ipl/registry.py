"""Registries: what can be built by name (``--planner NAME``, ``--human NAME``), one table per kind.

A :class:`Registry` maps a name to an :class:`Entry` -- a factory, a line saying what it is, and its
traits (e.g. a planner that *explores*), from a set of traits its kind declares -- and may hold
families of numbered names (:class:`Family`: ``heuristic-K`` is the entry ``heuristic`` with
``k = K``), parsed here and nowhere else. It refuses a name given twice or a trait its kind does
not declare (:class:`~sumo_ipl.errors.RegistryError`); a name it does not know, or parameters the
factory does not take, are an :class:`~sumo_ipl.errors.InputError` that names the choices.

The tables are :mod:`sumo_ipl.planners.registry` and :mod:`sumo_ipl.humans.registry`.
"""

from __future__ import annotations

import inspect
import re
from dataclasses import dataclass
from typing import Callable, Generic, Iterable, Iterator, Mapping, TypeVar

from .errors import InputError, RegistryError

T = TypeVar("T")


@dataclass(frozen=True)
class Entry(Generic[T]):
    """One name of a registry: what it builds (``factory``, called with keyword parameters), what it
    is in one line (``about``), and its traits (names its registry declares)."""

    name: str
    factory: Callable[..., T]
    about: str = ""
    traits: frozenset[str] = frozenset()

    def __post_init__(self):
        object.__setattr__(self, "traits", frozenset(self.traits))

    def __call__(self, **params) -> T:
        """A new one, ``factory(**params)``, unchecked (:meth:`Registry.make` checks the parameters)."""
        return self.factory(**params)

    def has(self, trait: str) -> bool:
        """Does this entry have ``trait``?"""
        return trait in self.traits


@dataclass(frozen=True)
class Family:
    """Numbered names ``<base>-<N>``: the entry ``base`` built with ``param = N`` (``N / divisor`` when a
    divisor is given: ``table-60`` is ``table`` with ``correlation = 0.6``), N a whole number in ``lo..hi``
    written without leading zeros. ``letter`` and ``unit`` say what N is in messages (``heuristic-K``, "K
    must be in 0..20 decisions"). What a numbered name makes carries that name (``make_planner("heuristic-3")
    .name``), so an episode, its trace and its summary say which it was."""

    base: str
    param: str
    lo: int
    hi: int
    letter: str = "N"
    unit: str = ""
    divisor: int | None = None

    @property
    def spelling(self) -> str:
        """How the family is written in a list of choices: ``heuristic-K (K in 0..20)``."""
        return f"{self.base}-{self.letter} ({self.letter} in {self.lo}..{self.hi})"

    def parse(self, name: str) -> dict[str, int | float] | None:
        """The parameters ``name`` sets (``{"k": 2}`` for ``heuristic-2``); None if it is not of this family;
        an InputError if it is, with a number out of range or not written plainly."""
        m = re.fullmatch(rf"{re.escape(self.base)}-(\d+)", name)
        if m is None:
            return None
        n = int(m.group(1))
        if m.group(1) != str(n):
            raise InputError(f"{name}: write {self.letter} without leading zeros ({self.base}-{n})")
        if not self.lo <= n <= self.hi:
            raise InputError(f"{name}: {self.letter} must be in {self.lo}..{self.hi} {self.unit}".rstrip())
        return {self.param: n if self.divisor is None else n / self.divisor}


class Registry(Mapping[str, Entry[T]]):
    """The names of one kind of thing (``kind``: "planner", "human driver"), each an :class:`Entry`.

    Iterating gives the names in the order they were registered; ``name in registry`` and
    ``registry[name]`` see registered names only (not a family's numbered names: use :meth:`knows`,
    :meth:`resolve`). ``traits`` declares the traits an entry may have, each with what it means.
    """

    def __init__(self, kind: str, traits: Mapping[str, str], entries: Iterable[Entry[T]] = (),
                 families: Iterable[Family] = ()):
        self.kind, self.traits, self.families = kind, dict(traits), tuple(families)
        self._entries: dict[str, Entry[T]] = {}
        for entry in entries:
            self.register(entry)

    def __getitem__(self, name: str) -> Entry[T]:
        return self._entries[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self._entries)

    def __len__(self) -> int:
        return len(self._entries)

    def __repr__(self) -> str:
        return f"Registry({self.kind!r}, {list(self._entries)})"

    def register(self, entry: Entry[T]) -> None:
        """Add ``entry``; a RegistryError if its name is taken (or is a family's) or a trait is undeclared."""
        if entry.name in self._entries:
            raise RegistryError(f"{self.kind} {entry.name!r} is registered already; give yours another name")
        try:
            numbered = any(f.parse(entry.name) is not None for f in self.families)
        except InputError:
            numbered = True
        if numbered:
            raise RegistryError(f"{self.kind} name {entry.name!r} is a numbered name of "
                                f"{' or '.join(f.spelling for f in self.families)}; give yours another name")
        unknown = sorted(entry.traits - self.traits.keys())
        if unknown:
            raise RegistryError(f"{self.kind} {entry.name!r}: unknown trait(s) {unknown}; a {self.kind} may "
                                f"have {', '.join(sorted(self.traits)) or 'no traits'}")
        self._entries[entry.name] = entry

    def unregister(self, name: str) -> Entry[T]:
        """Remove ``name`` (registered at run time, e.g. by a test) and return its entry."""
        if name not in self._entries:
            raise InputError(f"no {self.kind} {name!r} is registered")
        return self._entries.pop(name)

    def choices(self) -> str:
        """The names one may give, for messages and help: ``go, ipl, ... (or heuristic-K (K in 0..20))``."""
        names = ", ".join(sorted(self._entries))
        return names + "".join(f" (or {f.spelling})" for f in self.families)

    def resolve(self, name: str) -> tuple[Entry[T], dict[str, int | float]]:
        """The entry ``name`` stands for and the parameters the name sets (``heuristic-2``:
        ``heuristic``, ``{"k": 2}``); an InputError naming the choices if it stands for none."""
        if name in self._entries:
            return self._entries[name], {}
        for family in self.families:
            fixed = family.parse(name)
            if fixed is not None and family.base in self._entries:
                return self._entries[family.base], fixed
        raise InputError(f"unknown {self.kind} {name!r}; choose one of {self.choices()}")

    def knows(self, name: str) -> bool:
        """Does ``name`` stand for an entry (a registered name, or a family's numbered name in range)?"""
        try:
            self.resolve(name)
        except InputError:
            return False
        return True

    def has(self, name: str, trait: str) -> bool:
        """Does the entry ``name`` stands for have ``trait``? (An InputError for an unknown name.)"""
        if trait not in self.traits:
            raise RegistryError(f"a {self.kind} has no trait {trait!r}; it has {', '.join(sorted(self.traits))}")
        return self.resolve(name)[0].has(trait)

    def having(self, trait: str) -> tuple[str, ...]:
        """The registered names that have ``trait``, in registration order."""
        return tuple(n for n in self._entries if self.has(n, trait))

    def make(self, name: str, /, **params) -> T:
        """A new one by name, with keyword parameters for its factory; an InputError for an unknown name
        or for parameters the factory does not take (or that the name sets itself)."""
        entry, fixed = self.resolve(name)
        both = sorted(fixed.keys() & params.keys())
        if both:
            raise InputError(f"{self.kind} {name!r} sets {', '.join(both)} itself; "
                             f"drop {', '.join(both)} or give {entry.name!r}")
        params = {**fixed, **params}
        try:
            inspect.signature(entry.factory).bind(**params)
        except TypeError as exc:
            raise InputError(f"{self.kind} {name!r} does not take parameters {sorted(params)} ({exc})") from None
        except ValueError:  # no signature to read (a builtin): the call itself will say
            pass
        made = entry.factory(**params)
        if fixed:  # a numbered name: the thing made says which (heuristic-3, table-0), not only its kind
            try:
                made.name = name
            except AttributeError:  # (one that cannot take it keeps its own)
                pass
        return made
