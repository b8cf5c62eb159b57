"""Compiled dispatch from a controller ``kind`` to its kernel, at compile time.

The simulator's loop calls :func:`controller_step` with ``kind`` a compile-time
literal (``numba.literally``), so the loop's specialisation for a scenario holds
that one controller's kernel and compiles nothing else (issue 9, cold start: a
loop that branched over every kind compiled all of them).  The kernels are read
from :data:`quadmanip.control.registry.CONTROLLER_KINDS`; nothing here names a
controller.
"""

from __future__ import annotations

from numba import literally, types
from numba.extending import overload

__all__ = ["controller_step"]


def controller_step(kind, controller, t, meas, ref, cmd):  # pragma: no cover - compiled only
    """One sample of controller ``kind`` (a literal int), ``controller`` the bundle
    ``(cparams, cstate, p_nom)``: writes ``cmd`` (C_SIZE,), updates ``cstate``.
    Callable only from compiled code; from Python use the controller's ``step``."""
    raise NotImplementedError("controller_step is compiled-only; use Controller.step")


@overload(controller_step, prefer_literal=True)
def _controller_step(kind, controller, t, meas, ref, cmd):
    if not isinstance(kind, types.IntegerLiteral):
        # first typing pass of a caller that asked for literally(kind): compile nothing
        def force(kind, controller, t, meas, ref, cmd):
            literally(kind)
        return force
    from .registry import CONTROLLER_KINDS

    kernel = CONTROLLER_KINDS[kind.literal_value].kernel

    def impl(kind, controller, t, meas, ref, cmd):
        cparams, cstate, p_nom = controller
        kernel(cparams, cstate, p_nom, t, meas, ref, cmd)
    return impl
