"""What the console commands (stack-run, stack-sweep) share: one-line argument errors and the exit-code frame.

A user error (bad command line, bad input file) is one line on stderr and exit 2; a traceback only with
``--debug``; an interrupt is exit 130.
"""

from __future__ import annotations

import argparse
import sys
import traceback
from typing import Callable

EXIT_INPUT, EXIT_INTERRUPTED = 2, 130


class ArgumentError(Exception):
    """A bad command line, reported like a bad input file (exit 2)."""


class Parser(argparse.ArgumentParser):
    """An argument parser that raises :class:`ArgumentError` instead of exiting with argparse's own code."""

    def error(self, message):
        raise ArgumentError(f"{self.prog}: {message} (see --help)")


def run_command(argv: list[str] | None, body: Callable[[], int],
                input_errors: tuple[type[BaseException], ...], describe_type: tuple[type[BaseException], ...] = ()) -> int:
    """``body()``'s exit code; the ``input_errors`` (and :class:`ArgumentError`) as one line and exit 2.

    Errors in ``describe_type`` are input errors whose message needs their type to make sense (an OSError's
    text alone does not say what failed).
    """
    debug = "--debug" in (argv if argv is not None else sys.argv[1:])
    try:
        return body()
    except (ArgumentError, *input_errors, *describe_type) as e:
        if debug:
            traceback.print_exc()
        text = f"{type(e).__name__}: {e}" if isinstance(e, describe_type) and describe_type else str(e)
        print(f"error: {text}", file=sys.stderr)
        return EXIT_INPUT
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
