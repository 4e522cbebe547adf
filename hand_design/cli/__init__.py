"""Command-line interface: ``hand-design <command> ...``.

:mod:`hand_design.cli.commands` declares the parsers; each command family's module, imported when its command
runs, holds the handlers.

Every :class:`~hand_design.exceptions.HandDesignError` becomes a one-line message on stderr and exit status 2.
"""

from __future__ import annotations

import argparse
import logging
import sys
import warnings
from collections.abc import Sequence
from typing import Any, NoReturn

from .._runs import run_temporary
from ..exceptions import HandDesignError
from .commands import REGISTERS
from .options import EXIT_USAGE, PROG, error_line

__all__ = ["EXIT_USAGE", "PROG", "WARNINGS_LOGGER", "build_parser", "main"]


class _Parser(argparse.ArgumentParser):
    """An argument parser whose usage errors are one line (and exit status 2), like every other error."""

    def error(self, message: str) -> NoReturn:
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message} (see {self.prog} --help)\n")

    def _parse_optional(self, arg_string: str) -> Any:
        # ``--pad-normal FRAME -flexion``: the value, not an option
        return None if arg_string == "-flexion" else super()._parse_optional(arg_string)  # type: ignore[misc]


def build_parser() -> argparse.ArgumentParser:
    """Return the argument parser of ``hand-design``."""
    parser = _Parser(prog=PROG, description="Kinematic design of multi-fingered robot hands from potential dexterity.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for register in REGISTERS:
        register(sub)
    return parser


#: The logger Python warnings go to during a command, at debug level (it has no handler: they are dropped).
WARNINGS_LOGGER = "hand_design.warnings"
logging.getLogger(WARNINGS_LOGGER).propagate = False


def _log_warning(
    message: Warning | str, category: type[Warning], filename: str, lineno: int, file: Any = None, line: Any = None
) -> None:
    logging.getLogger(WARNINGS_LOGGER).debug("%s:%d: %s: %s", filename, lineno, category.__name__, message)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI and return its exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        with run_temporary(), warnings.catch_warnings():  # TMPDIR removed on every exit; warnings to the debug log
            warnings.showwarning = _log_warning
            return int(args.func(args) or 0)
    except HandDesignError as exc:
        print(error_line(exc), file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return 130
