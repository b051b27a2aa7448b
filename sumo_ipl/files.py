"""Paths checked before any work, and files written atomically.

:func:`check_output` and :func:`check_output_dir` validate where a result will go (an existing,
writable folder; not a directory where a file is meant; a name — and our hidden temporary name —
within the system's limits and encodable), :func:`check_input` that a file can be read. Every
file sumo-ipl writes goes through :func:`atomic_file`: it is written to a temporary file beside
its destination and renamed over it only when complete, so a failure leaves nothing half-written.
"""

from __future__ import annotations

import contextlib
import errno
import os
import stat
import tempfile
import tomllib
from pathlib import Path
from typing import Callable, Iterator

from .errors import InputError, OutputError

_TMP_RANDOM = 8  # characters tempfile.mkstemp adds to a name


def _tmp_prefix(path: Path) -> str:
    return f".{path.name}."


def _encoded(path: Path, what: str) -> bytes:
    if "\0" in str(path):
        raise InputError(f"the {what} name {str(path)!r} holds a NUL character, which no file name can; fix it")
    try:
        str(path).encode("utf-8")  # (pyarrow and SUMO take UTF-8 names only)
        return os.fsencode(path)
    except UnicodeEncodeError:
        raise InputError(f"the {what} name {str(path)!r} cannot be encoded for this file system; "
                         "use plain characters") from None


def _stat(path: Path, what: str) -> os.stat_result | None:
    """``os.stat(path)``, None if it does not exist, a one-line InputError if it cannot be looked at."""
    _encoded(path, what)
    try:
        return os.stat(path)
    except FileNotFoundError:
        return None
    except NotADirectoryError:
        raise InputError(f"the {what} {str(path)!r} lies under a file, not a folder; fix the path") from None
    except PermissionError:
        raise InputError(f"the {what} {str(path)!r} cannot be reached (permission denied on a folder on "
                         "its way); fix the permissions or choose another path") from None
    except OSError as exc:
        raise InputError(f"the {what} {str(path)!r} cannot be looked at ({exc.strerror}); fix the path") from None


def _writable_folder(folder: Path, what: str, for_path: Path) -> None:
    st = _stat(folder, f"folder of the {what}")
    if st is None:
        raise InputError(f"folder {str(folder)!r} for the {what} does not exist; create it first")
    if not stat.S_ISDIR(st.st_mode):
        raise InputError(f"the {what} {str(for_path)!r} lies under {str(folder)!r}, which is a file, not a folder; "
                         "fix the path")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise InputError(f"folder {str(folder)!r} for the {what} is not writable; fix its permissions or "
                         "choose another folder")


def _name_fits(path: Path, what: str, extra: int) -> None:
    """The name (plus ``extra`` bytes of our temporary name) within the file system's limits."""
    folder = path.parent if str(path.parent) else Path(".")
    try:
        name_max = os.pathconf(folder, "PC_NAME_MAX")
        path_max = os.pathconf(folder, "PC_PATH_MAX")
    except (OSError, ValueError):
        name_max, path_max = 255, 4096
    name = len(os.fsencode(path.name)) + extra
    full = len(os.fsencode(path.resolve())) + extra
    if name > name_max or full >= path_max:
        raise InputError(f"the {what} name {str(path)[:60]!r}... is too long for this file system "
                         f"(with sumo-ipl's temporary name {name} of {name_max} bytes); choose a shorter name")


def check_output(path: str | Path, suffixes: tuple[str, ...], what: str) -> Path:
    """``path`` if a file can be written there atomically; else a one-line InputError.

    It must end in one of ``suffixes``, lie in an existing writable folder, not be a directory,
    and its name and our temporary name must fit the file system.
    """
    path = Path(path)
    _encoded(path, what)
    if path.suffix.lower() not in suffixes:
        raise InputError(f"{what} {str(path)!r} must end in {' or '.join(suffixes)}")
    _writable_folder(path.parent, what, path)
    st = _stat(path, what)
    if st is not None and stat.S_ISDIR(st.st_mode):
        raise InputError(f"the {what} {str(path)!r} is a folder; give a file name")
    _name_fits(path, what, extra=len(_tmp_prefix(path)) - len(path.name) + _TMP_RANDOM + len(path.suffix))
    return path


def check_output_in(folder: str | Path, name: str, suffixes: tuple[str, ...], what: str) -> Path:
    """``folder / name`` if it is a file name in ``folder`` (no folder part, not absolute, not a
    symbolic link, which a write would replace or follow out of it) and :func:`check_output` accepts
    it (or, when ``folder`` does not exist yet, :func:`check_output_dir` accepts the folder); else a
    one-line InputError."""
    folder, path = Path(folder), Path(folder) / name
    if Path(name).name != name or name in ("", ".", "..") or os.path.isabs(name) or "\0" in name:
        raise InputError(f"the {what} name {name!r} is not a plain file name: it would be written outside "
                         f"{str(folder)!r}; rename it (letters, digits, '.', '_', '-')")
    if path.is_symlink():
        raise InputError(f"the {what} {str(path)!r} is a symbolic link (to {os.readlink(path)!r}); remove it "
                         "or choose another folder")
    if not folder.exists():
        check_output_dir(folder, f"folder of the {what}")
        return path
    return check_output(path, suffixes, what)


def check_output_dir(path: str | Path, what: str) -> Path:
    """``path`` if it is, or can be created as, a writable folder; else a one-line InputError."""
    path = Path(path)
    _encoded(path, what)
    st = _stat(path, what)
    if st is not None:
        if not stat.S_ISDIR(st.st_mode):
            raise InputError(f"the {what} {str(path)!r} is a file, not a folder; give a folder")
        if not os.access(path, os.W_OK | os.X_OK):
            raise InputError(f"the {what} {str(path)!r} is not writable; fix its permissions or choose another")
        return path
    ancestor = path.absolute().parent
    while _stat(ancestor, what) is None:
        ancestor = ancestor.parent
    _writable_folder(ancestor, what, path)
    for part in path.absolute().relative_to(ancestor).parts:
        _name_fits(ancestor / part, what, extra=0)
    return path


def check_input(path: str | Path, what: str) -> Path:
    """``path`` if it is a readable file; else a one-line InputError naming the problem."""
    if not str(path).strip():  # (before Path(), which makes "" the current folder)
        raise InputError(f"the {what} name is empty; give its path")
    path = Path(path)
    _encoded(path, what)
    st = _stat(path, what)
    if st is None:
        raise InputError(f"{what} {str(path)!r} not found; check the path")
    if stat.S_ISDIR(st.st_mode):
        raise InputError(f"{what} {str(path)!r} is a folder, not a file; give the file")
    try:
        with open(path, "rb"):
            pass
    except OSError as exc:
        raise InputError(f"{what} {str(path)!r} cannot be read ({exc.strerror or errno.errorcode.get(exc.errno)}); "
                         "fix its permissions") from None
    return path


def read_toml(path: Path, what: str) -> dict:
    """A TOML file's document; a missing, unreadable or malformed file is a one-line InputError."""
    check_input(path, what)
    try:
        return tomllib.loads(path.read_bytes().decode("utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise InputError(f"{what} {str(path)!r} is not valid TOML ({reason}); fix its syntax (UTF-8 text)") from None


def write_failed(path: str | Path, exc: OSError, then: str = "run it again") -> OutputError:
    """The one-line error of a write that failed (a full disk, a folder made read-only, ...)."""
    why = exc.strerror or str(exc) or type(exc).__name__
    if isinstance(exc, IsADirectoryError) or Path(path).is_dir():
        return OutputError(f"cannot write {str(path)!r}: it is a folder; move it away, then {then}")
    return OutputError(f"cannot write {str(path)!r} ({why}); free space on its disk or fix its folder's "
                       f"permissions, then {then}")


@contextlib.contextmanager
def atomic_file(path: str | Path) -> Iterator[Path]:
    """A temporary path next to ``path`` to write to; it becomes ``path`` only if the block succeeds.

    The file gets the permissions a plain ``open`` would give (``mkstemp`` makes it owner-only). A
    write that fails on the file system (``OSError``: disk full, permission lost) is an OutputError.
    """
    path = Path(path)
    try:
        fd, tmp = tempfile.mkstemp(prefix=_tmp_prefix(path), suffix=path.suffix, dir=path.parent)
    except OSError as exc:
        raise write_failed(path, exc) from None
    os.close(fd)
    try:
        yield Path(tmp)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    except OSError as exc:
        Path(tmp).unlink(missing_ok=True)
        raise write_failed(path, exc) from None
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def atomic_write(path: str | Path, write: Callable[[Path], object]) -> Path:
    """Call ``write(tmp)`` and move the result to ``path`` atomically."""
    with atomic_file(path) as tmp:
        write(tmp)
    return Path(path)


def atomic_text(path: str | Path, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    return atomic_write(path, lambda tmp: Path(tmp).write_text(text, encoding="utf-8"))
