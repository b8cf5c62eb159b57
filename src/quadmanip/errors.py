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


_RECEIVED: list[int] = []  #: signals received since install_signal_handlers()


def received_signal() -> int | None:
    """The first SIGINT/SIGTERM received since :func:`install_signal_handlers`, or None.

    A signal that lands inside a C callback (numba/LLVM's object-cache notification
    during a compilation) raises where Python can only print "Exception ignored", and
    the compiler then fails with an unrelated error (``RuntimeError: no compiled
    object yet``, seen in 1 of 3 Ctrl-C tests): the CLI asks this to report such a
    failure as the interruption it is.  Kept here (standard library only) so the
    console script installs the handlers before its heavy imports."""
    return _RECEIVED[0] if _RECEIVED else None


def install_signal_handlers() -> None:
    """SIGTERM raises :class:`Interrupted` (exit 143), SIGINT ``KeyboardInterrupt``
    (exit 130), both recorded for :func:`received_signal`.  Main thread only."""
    import contextlib
    import signal

    def _terminate(signum: int, frame: object) -> None:
        _RECEIVED.append(signum)
        raise Interrupted(signum)

    def _interrupt(signum: int, frame: object) -> None:
        _RECEIVED.append(signum)
        raise KeyboardInterrupt

    with contextlib.suppress(ValueError):  # not the main thread: leave the defaults
        signal.signal(signal.SIGTERM, _terminate)
        signal.signal(signal.SIGINT, _interrupt)
