"""Checking a file's contents against its schema (pydantic v2), with a one-line message.

Every schema is strict (``1.7`` is not an int, ``"no"`` is not a bool, ``true`` is not a number),
refuses unknown keys and checks ranges; :func:`parse` turns the first violation into one line that
names the file, the key and the fix.
"""

from __future__ import annotations

import re
from typing import Annotated, Any, TypeVar

from pydantic import AfterValidator, BaseModel, ConfigDict, ValidationError

from .errors import InputError, SumoIplError

M = TypeVar("M", bound=BaseModel)

#: A name that becomes a file name as it is (models/<name>.*, <out>/<name>.demos.parquet, a study's folder):
#: no folder part, no ``..``, nothing the file system or a shell treats specially.
NAME = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.-]{0,63}")
NAME_RULE = "letters, digits, '.', '_' or '-', at most 64, not starting with '.' or '-'"


class Strict(BaseModel):
    """Base of every file schema: strict types, unknown keys refused, frozen."""

    model_config = ConfigDict(strict=True, extra="forbid", frozen=True)


def _short(value: Any, limit: int = 60) -> str:
    text = repr(value)
    text = text.encode("unicode_escape", "backslashreplace").decode("ascii")  # one line, printable
    return text if len(text) <= limit else text[: limit - 3] + "..."


def check_name(name: str, what: str, fix: str = "rename it") -> str:
    """``name`` if it is a :data:`NAME`; else a one-line InputError naming ``what``, the rule and ``fix``."""
    if not isinstance(name, str) or not NAME.fullmatch(name):
        raise InputError(f"{what} {_short(name)} is not a name ({NAME_RULE}); {fix}")
    return name


def _name(value: str) -> str:
    if not NAME.fullmatch(value):
        raise ValueError(f"{_short(value)} is not a name ({NAME_RULE})")
    return value


#: A schema field holding a :data:`NAME`.
Name = Annotated[str, AfterValidator(_name)]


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
