"""The exit statuses of ``sumo-ipl``: which failure each one means, and the table ``--help`` prints.

:func:`exit_code` maps the package's exceptions (:mod:`sumo_ipl.errors`) to a status, so that a
script can tell a mistake in its own command line from a failure of SUMO, of a model or of the disk.
"""

from __future__ import annotations

from ..errors import InputError, ModelError, OutputError, SimulationError, SumoIplError

OK = 0
CHECK_FAILED = 1  # a check that ran and failed (``checks``: a premise or the adequacy gate)
USAGE = 2  # a bad command line (argparse), or an InputError: a file, id or value given is wrong
SIMULATION = 3  # SimulationError: SUMO refused or failed an operation
MODEL = 4  # ModelError: a model file is missing, corrupt or of another version
OUTPUT = 5  # OutputError: a file could not be written
INTERRUPTED = 130  # Ctrl-C or SIGTERM (128 + SIGINT, as a shell reports it)

_BY_ERROR: tuple[tuple[type[SumoIplError], int], ...] = (
    (InputError, USAGE), (SimulationError, SIMULATION), (ModelError, MODEL), (OutputError, OUTPUT))

EPILOG = f"""\
exit status:
  {OK:<4} success
  {CHECK_FAILED:<4} a check ran and failed (`checks`: a premise or the adequacy gate)
  {USAGE:<4} usage or input error: a bad option, or a file, id or value that is
       missing, malformed or out of range
  {SIMULATION:<4} simulation failure: SUMO refused or failed to start, insert or step
  {MODEL:<4} model failure: a model file is missing, corrupt or of another version
  {OUTPUT:<4} output failure: a file could not be written (disk full, folder made
       read-only); nothing is left half-written
  {INTERRUPTED:<4} interrupted (Ctrl-C or SIGTERM); finished files are complete
"""


def exit_code(exc: SumoIplError) -> int:
    """The exit status of a command that ended with ``exc`` (an error of no listed kind: usage)."""
    return next((code for kind, code in _BY_ERROR if isinstance(exc, kind)), USAGE)
