"""The ``quadmanip`` command line.

Every subcommand is a thin layer over a library function.  Errors a user can
cause (:class:`quadmanip.errors.QuadmanipError`, bad files, bad options) end the
command with a one-line reason and a non-zero exit code, never a traceback; set
``QUADMANIP_DEBUG=1`` to see the traceback of an internal error.
"""

from __future__ import annotations

import os
import sys

import typer
from rich.console import Console
from rich.markup import escape

from ..errors import QuadmanipError
from .params import app as params_app
from .simulate import compare_cmd, simulate_cmd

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
from .tune import envelope_cmd, tune_cmd  # noqa: E402

app.command("tune")(tune_cmd)
app.command("envelope")(envelope_cmd)
# --- end of subcommand registrations ---

err_console = Console(stderr=True, soft_wrap=True)  # one-line errors stay one line


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``quadmanip`` script; returns the exit code."""
    try:
        rc = app(args=argv, standalone_mode=False)
    except SystemExit as exc:  # typer/click exit paths
        code = exc.code if isinstance(exc.code, int) else 0
        return code
    except typer.Abort:
        err_console.print("aborted")
        return 1
    except typer.TyperException as exc:  # usage errors: the parser's own short message
        show = getattr(exc, "show", None)
        if callable(show):
            show()
        else:
            err_console.print(f"[bold red]error:[/] {escape(str(exc))}", highlight=False)
        return int(getattr(exc, "exit_code", 2))
    except QuadmanipError as exc:
        err_console.print(f"[bold red]error:[/] {escape(str(exc))}", highlight=False)
        return 2
    except (OSError, ValueError) as exc:
        if os.environ.get("QUADMANIP_DEBUG"):
            raise
        err_console.print(f"[bold red]error:[/] {escape(str(exc))}", highlight=False)
        return 2
    except KeyboardInterrupt:
        err_console.print("interrupted")
        return 130
    except Exception as exc:  # noqa: BLE001 - the CLI never shows a bare traceback
        if os.environ.get("QUADMANIP_DEBUG"):
            raise
        err_console.print(
            f"[bold red]internal error:[/] {type(exc).__name__}: {escape(str(exc))} "
            "(set QUADMANIP_DEBUG=1 for the traceback)",
            highlight=False,
        )
        return 1
    return rc if isinstance(rc, int) else 0


def _script() -> None:
    sys.exit(main())
