"""Writing output files safely: validate the path before any work, write atomically.

Every file sumo-ipl writes goes through :func:`atomic_file`: it is written to a temporary file
beside its destination and renamed over it only when complete, so a failure leaves nothing
half-written on disk.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path
from typing import Callable, Iterator

from .errors import InputError


def check_output(path: str | Path, suffixes: tuple[str, ...], what: str) -> Path:
    """``path`` if it ends in one of ``suffixes`` and its folder exists; else a one-line InputError."""
    path = Path(path)
    if path.suffix.lower() not in suffixes:
        raise InputError(f"{what} {str(path)!r} must end in {' or '.join(suffixes)}")
    if not path.parent.resolve().is_dir():
        raise InputError(f"folder {str(path.parent)!r} for the {what} does not exist; create it first")
    return path


@contextlib.contextmanager
def atomic_file(path: str | Path) -> Iterator[Path]:
    """A temporary path next to ``path`` to write to; it becomes ``path`` only if the block succeeds.

    The file gets the permissions a plain ``open`` would give (``mkstemp`` makes it owner-only).
    """
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=path.suffix, dir=path.parent)
    os.close(fd)
    try:
        yield Path(tmp)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def atomic_write(path: str | Path, write: Callable[[Path], object]) -> Path:
    """Call ``write(tmp)`` and move the result to ``path`` atomically."""
    with atomic_file(path) as tmp:
        write(tmp)
    return Path(path)
