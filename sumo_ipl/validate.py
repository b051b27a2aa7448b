"""Checking a file's contents against its schema (pydantic v2), with a one-line message.

Every schema is strict (``1.7`` is not an int, ``"no"`` is not a bool, ``true`` is not a number),
refuses unknown keys and checks ranges; :func:`parse` turns the first violation into one line that
names the file, the key and the fix.
"""

from __future__ import annotations

import re
from typing import Any, TypeVar

from pydantic import BaseModel, ConfigDict, ValidationError

from .errors import InputError, SumoIplError

M = TypeVar("M", bound=BaseModel)


class Strict(BaseModel):
    """Base of every file schema: strict types, unknown keys refused, frozen."""

    model_config = ConfigDict(strict=True, extra="forbid", frozen=True)


def _short(value: Any, limit: int = 60) -> str:
    text = repr(value)
    text = text.encode("unicode_escape", "backslashreplace").decode("ascii")  # one line, printable
    return text if len(text) <= limit else text[: limit - 3] + "..."


def describe(exc: ValidationError) -> str:
    """The first violation in ``exc`` as one line: the key (quoted), what is wrong, what was given."""
    first = exc.errors(include_url=False)[0]
    key = ".".join(str(p) for p in first["loc"])
    msg = first["msg"].replace("\n", " ").removeprefix("Value error, ").removeprefix("Input ")
    msg = re.sub(r"a valid dictionary or instance of \w+", "a table", msg)
    msg = msg[0].lower() + msg[1:]
    if first["type"] == "extra_forbidden":
        msg = "is not a known key"
    elif first["type"] == "missing":
        msg = "is missing"
    got = "" if first["type"] in ("missing", "extra_forbidden", "value_error") else f" (got {_short(first['input'])})"
    return f"{_short(key, 80)} {msg}{got}" if key else f"{msg}{got}"


def parse(model: type[M], data: Any, where: str, fix: str, error: type[SumoIplError] = InputError) -> M:
    """``data`` as a ``model``; else an ``error`` naming ``where``, the key and ``fix`` in one line."""
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        raise error(f"{where}: {describe(exc)}; {fix}") from None
