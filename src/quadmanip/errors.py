"""Exceptions shared by all stages.

Every error a user can cause derives from :class:`QuadmanipError`; the CLI turns
it into a one-line message and a non-zero exit code.
"""

from __future__ import annotations


class QuadmanipError(Exception):
    """Base class of the errors the CLI reports as one line."""


class InputError(QuadmanipError, ValueError):
    """Bad user input (file, option, array): the message names the field, value and rule."""


class QuadmanipWarning(UserWarning):
    """Input that is used but looks unintended (a table the run ignores, a unit converted).

    The CLI prints each as one ``warning:`` line on stderr.
    """


class Interrupted(QuadmanipError):
    """The run was stopped by a signal (SIGINT: exit 130, SIGTERM: exit 143)."""

    def __init__(self, signum: int) -> None:
        import signal

        self.signum = signum
        self.exit_code = 128 + signum
        super().__init__(f"interrupted by {signal.Signals(signum).name}")


#: Exit codes of the CLI (docs/faults.md).
EXIT_OK = 0
EXIT_BAD_INPUT = 2
EXIT_DIVERGED = 3
EXIT_FAILSAFE = 4
EXIT_SIGINT = 130
EXIT_SIGTERM = 143
