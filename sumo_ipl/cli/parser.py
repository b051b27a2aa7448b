"""The ``sumo-ipl`` argument parser: one-line usage errors, the exit statuses in ``--help``, and each
command group's subcommands in the order ``--help`` lists them."""

from __future__ import annotations

import argparse

from . import demos, export, run, scenario, study
from .exit_codes import EPILOG, USAGE

#: the modules that add subcommands, in the order ``--help`` lists them
COMMAND_GROUPS = (run, scenario, demos, study, export)


class Parser(argparse.ArgumentParser):
    """argparse, but a usage error is one line (and exit status 2), like every other bad input."""

    def error(self, message: str):  # noqa: D102
        self.exit(USAGE, f"{self.prog}: error: {message}; see --help\n")

    def _get_values(self, action, arg_strings):
        # Python 3.11's argparse turns `--seed --` into an empty list instead of a usage error
        if action.nargs is None and action.option_strings and arg_strings == ["--"]:
            self.error(f"argument {'/'.join(action.option_strings)}: expected one argument")
        return super()._get_values(action, arg_strings)


class _EpilogAsWritten(argparse.HelpFormatter):
    """The description wrapped to the terminal as usual, a text of several lines (the epilog) as written."""

    def _fill_text(self, text: str, width: int, indent: str) -> str:
        if "\n" not in text:
            return super()._fill_text(text, width, indent)
        return "".join(indent + line for line in text.splitlines(keepends=True))


def build_parser() -> argparse.ArgumentParser:
    """The whole command line: ``sumo-ipl COMMAND ...``, each command's ``func`` set to run it."""
    parser = Parser(prog="sumo-ipl", formatter_class=_EpilogAsWritten, epilog=EPILOG, description=(
        "SUMO co-simulation of intention-aware driving: an ego car planned by intention POMDP-lite "
        "with guided exploration (Chen, Hsu, Lee, WAFR 2018) meets a human driver whose intention "
        "(aggressive or conservative) it cannot see."))
    sub = parser.add_subparsers(dest="command", required=True, parser_class=Parser)
    for group in COMMAND_GROUPS:
        group.add_commands(sub)
    return parser
