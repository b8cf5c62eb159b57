"""The ``quadmanip`` command line.

Every subcommand is a thin layer over a library function.  Errors a user can
cause (:class:`quadmanip.errors.QuadmanipError`, bad files, bad options) end the
command with a one-line reason and a non-zero exit code, never a traceback; set
``QUADMANIP_DEBUG=1`` to see the traceback of an internal error.

Exit codes (``docs/faults.md``): 0 ok, 2 bad input (or a full disk), 3 diverged /
lost, 4 failsafe in flight, 130 interrupted by SIGINT (Ctrl-C), 143 by SIGTERM.
An interrupted command exits without the interpreter's teardown (``os._exit``):
a Ctrl-C that lands inside numba's first compilation otherwise could crash
there (about 8 in 30 tries before issue 16).  Warnings
(:class:`~quadmanip.errors.QuadmanipWarning`) are printed as one ``warning:`` line.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import warnings
from typing import Any


def _quiet_interrupt_hook(kind: type[BaseException], value: BaseException, tb: object) -> None:
    """A Ctrl-C while the command is still importing: one line, no traceback, exit
    128 + signal (also when the signal surfaced as another error, e.g. a compilation
    cut short inside a C callback)."""
    from ..errors import received_signal

    got = received_signal()
    if issubclass(kind, KeyboardInterrupt) or got is not None:
        signum = got if got is not None else int(signal.SIGINT)
        sys.stderr.write(f"interrupted ({signal.Signals(signum).name})\n")
        sys.stderr.flush()
        os._exit(128 + signum)
    sys.__excepthook__(kind, value, tb)  # type: ignore[arg-type]


def _unraisable(unraisable: Any) -> None:
    """After a signal, stay silent about exceptions Python cannot raise (a
    KeyboardInterrupt inside a ctypes callback of the compiler); else the default."""
    from ..errors import received_signal

    if received_signal() is None:
        sys.__unraisablehook__(unraisable)


if os.path.basename(sys.argv[0]) in ("quadmanip", "quadmanip.exe"):  # the console script only
    from ..errors import install_signal_handlers as _install_early

    sys.excepthook = _quiet_interrupt_hook
    sys.unraisablehook = _unraisable
    _install_early()  # before the heavy imports below (numba may compile during them)

import typer  # noqa: E402 - after the interrupt hook
from rich.console import Console  # noqa: E402 - after the interrupt hook
from rich.markup import escape  # noqa: E402 - after the interrupt hook

from ..atomic import install_signal_handlers, received_signal  # noqa: E402 - after the interrupt hook
from ..errors import Interrupted, QuadmanipError  # noqa: E402 - after the interrupt hook
from .params import app as params_app  # noqa: E402 - after the interrupt hook
from .simulate import compare_cmd, simulate_cmd  # noqa: E402 - after the interrupt hook

app = typer.Typer(
    name="quadmanip",
    help="Aerial manipulation toolkit: simulate, control, estimate and identify a quadrotor "
    "with a 2-DOF arm.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)
app.add_typer(params_app, name="params")
app.command("simulate")(simulate_cmd)
app.command("compare")(compare_cmd)
# --- subcommand registrations (one line each; keep this block) ---
from .estimate import app as estimate_app  # noqa: E402

app.add_typer(estimate_app, name="estimate")
from .identify import app as identify_app  # noqa: E402

app.add_typer(identify_app, name="identify")
from .size import app as size_app  # noqa: E402

app.add_typer(size_app, name="size")
from .export import export_log_cmd, export_model_cmd  # noqa: E402

app.command("export-model")(export_model_cmd)
app.command("export-log")(export_log_cmd)
from .viz import animate_cmd, view_cmd  # noqa: E402

app.command("animate")(animate_cmd)
app.command("view")(view_cmd)
from .sweep import sweep_cmd  # noqa: E402

app.command("sweep")(sweep_cmd)
from .devices import devices_cmd  # noqa: E402

app.command("devices")(devices_cmd)
from .tune import envelope_cmd, tune_cmd  # noqa: E402

app.command("tune")(tune_cmd)
app.command("envelope")(envelope_cmd)
from .hil import fly_cmd, hil_cmd  # noqa: E402

app.command("fly")(fly_cmd)
app.command("hil")(hil_cmd)
from .ground import ground_cmd  # noqa: E402

app.command("ground")(ground_cmd)
# --- end of subcommand registrations ---

err_console = Console(stderr=True, soft_wrap=True)  # one-line errors stay one line


def _show_warning(message: Warning | str, category: type[Warning], filename: str,
                  lineno: int, file: object = None, line: str | None = None) -> None:
    err_console.print(f"[yellow]warning:[/] {escape(str(message))}", highlight=False)


def _interrupt_code(exc: BaseException) -> int | None:
    """128 + signal number if ``exc`` (or what it wraps) is an interruption, or if any
    error follows a signal the handlers recorded (an interruption swallowed by a C
    callback surfaces as an unrelated library error)."""
    got = received_signal()
    if got is not None:
        return 128 + got
    seen = 0
    while exc is not None and seen < 20:
        if isinstance(exc, Interrupted):
            return exc.exit_code
        if isinstance(exc, KeyboardInterrupt):
            return 128 + signal.SIGINT
        exc = exc.__cause__ or exc.__context__  # type: ignore[assignment]
        seen += 1
    return None


def _run(argv: list[str] | None) -> int:
    try:
        rc = app(args=argv, standalone_mode=False)
    except SystemExit as exc:  # typer/click exit paths
        code = exc.code if isinstance(exc.code, int) else 0
        return code
    except typer.Abort:  # click turns a Ctrl-C at a prompt into Abort
        err_console.print("interrupted")
        return 130
    except typer.TyperException as exc:  # usage errors: the parser's own short message
        show = getattr(exc, "show", None)
        if callable(show):
            show()
        else:
            err_console.print(f"[bold red]error:[/] {escape(str(exc))}", highlight=False)
        return int(getattr(exc, "exit_code", 2))
    except (KeyboardInterrupt, Interrupted) as exc:
        code = _interrupt_code(exc) or 130
        err_console.print(f"interrupted ({signal.Signals(code - 128).name}, exit {code})")
        return code
    except QuadmanipError as exc:
        err_console.print(f"[bold red]error:[/] {escape(str(exc))}", highlight=False)
        return 2
    except (OSError, ValueError, RecursionError, MemoryError) as exc:
        code = _interrupt_code(exc)
        if code is not None:  # an interruption wrapped by a library (numba, h5py)
            err_console.print(f"interrupted ({signal.Signals(code - 128).name}, exit {code})")
            return code
        if os.environ.get("QUADMANIP_DEBUG"):
            raise
        if isinstance(exc, MemoryError):
            err_console.print("[bold red]error:[/] out of memory (shorten the run or raise "
                              "[sim] log decimation)", highlight=False)
        elif isinstance(exc, RecursionError):
            err_console.print("[bold red]error:[/] input nested too deeply", highlight=False)
        else:
            err_console.print(f"[bold red]error:[/] {escape(str(exc))}", highlight=False)
        return 2
    except Exception as exc:  # noqa: BLE001 - the CLI never shows a bare traceback
        code = _interrupt_code(exc)
        if code is not None:
            err_console.print(f"interrupted ({signal.Signals(code - 128).name}, exit {code})")
            return code
        if os.environ.get("QUADMANIP_DEBUG"):
            raise
        err_console.print(
            f"[bold red]internal error:[/] {type(exc).__name__}: {escape(str(exc))} "
            "(set QUADMANIP_DEBUG=1 for the traceback)",
            highlight=False,
        )
        return 1
    return rc if isinstance(rc, int) else 0


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``quadmanip`` script; returns the exit code."""
    old_show = warnings.showwarning
    warnings.showwarning = _show_warning
    try:
        return _run(argv)
    finally:
        warnings.showwarning = old_show


def _script() -> None:
    install_signal_handlers()
    sys.unraisablehook = _unraisable
    code = main()
    if code in (130, 143):
        # skip the interpreter's teardown: a compilation cut short by the signal may have
        # left numba/LLVM state that crashes at exit; the outputs are already settled
        with contextlib.suppress(Exception):
            sys.stdout.flush()
            sys.stderr.flush()
        os._exit(code)
    sys.exit(code)
