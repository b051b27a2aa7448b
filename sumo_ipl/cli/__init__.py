"""The ``sumo-ipl`` command line: :func:`main`, the only place that turns the package's exceptions into
exit statuses (:mod:`.exit_codes` says which status means what).

The commands, one module per group: :mod:`.run` (one episode, with its rerun/sumo-gui views),
:mod:`.scenario` (a scenario for any network), :mod:`.demos` (collect, train, checks), :mod:`.study`
(eval), :mod:`.export` (export, plot). :mod:`.options` holds the argument types and the options several
commands share, :mod:`.parser` assembles them into one parser.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
from typing import Sequence

from ..errors import SumoIplError
from . import exit_codes
from .parser import build_parser

__all__ = ["build_parser", "main"]


def _terminate(signum, frame):
    """SIGTERM ends a command like Ctrl-C: one line, no traceback, records intact."""
    signal.signal(signal.SIGTERM, signal.SIG_IGN)  # once: a second TERM must not interrupt the cleanup
    raise KeyboardInterrupt


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``sumo-ipl`` console script: run the command, return its exit status."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help (0) or a usage error (2): already printed
        return int(exc.code or 0)
    on_main_thread = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, _terminate) if on_main_thread else None
    try:
        return args.func(args)
    except SumoIplError as exc:
        print(f"sumo-ipl: error: {exc}", file=sys.stderr)
        return exit_codes.exit_code(exc)
    except KeyboardInterrupt:  # Ctrl-C, or SIGTERM (_terminate): what is written stays whole
        print("sumo-ipl: interrupted; finished files are complete (a study resumes with --resume)", file=sys.stderr)
        return exit_codes.INTERRUPTED
    except BrokenPipeError:  # the output was piped into e.g. `head`, which stopped reading: not an error
        sys.stdout = open(os.devnull, "w")  # (so that Python's exit flush does not raise again)
        return exit_codes.OK
    finally:
        if on_main_thread:
            signal.signal(signal.SIGTERM, previous)


if __name__ == "__main__":
    sys.exit(main())
