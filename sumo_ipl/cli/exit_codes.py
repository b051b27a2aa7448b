"""The exit statuses of ``sumo-ipl``: which failure each one means.

:func:`exit_code` maps the package's exceptions (:mod:`sumo_ipl.errors`) to a status.
"""

from __future__ import annotations

from ..errors import SumoIplError

OK = 0
CHECK_FAILED = 1  # a check that ran and failed (``checks``: a premise or the adequacy gate)
USAGE = 2  # a bad command line (argparse), or any error of ours
INTERRUPTED = 130  # Ctrl-C or SIGTERM (128 + SIGINT, as a shell reports it)


def exit_code(exc: SumoIplError) -> int:
    """The exit status of a command that ended with ``exc``."""
    return USAGE
