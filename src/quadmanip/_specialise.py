"""Calling a compiled function specialised on literal arguments without re-dispatch.

The loop takes its stage kinds as compile-time literals (``numba.literally``), so a
run compiles only its own kinds.  Calling such a function from Python with plain ints
makes numba's dispatcher retry a compilation with non-literal types on *every* call
before it settles on the literal one: measured 30 ms per call for a trivial function,
seconds for the loop (its whole body is typed again).  :func:`specialised` compiles
(or loads from the cache) the literal signature once and returns its entry point,
which costs ~0.2 us per call.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from numba import typeof, types

__all__ = ["specialised"]

_ENTRY: dict[tuple[Any, ...], Callable[..., Any]] = {}


def specialised(dispatcher: Any, literals: tuple[int, ...], *args: Any) -> Callable[..., Any]:
    """The entry point of ``dispatcher`` for leading literal ints ``literals`` and the
    types of ``args`` (call it as ``fn(*literals, *args)``)."""
    sig = tuple(types.literal(v) for v in literals) + tuple(typeof(a) for a in args)
    key = (id(dispatcher),) + sig
    fn = _ENTRY.get(key)
    if fn is None:
        dispatcher.compile(sig)
        fn = dispatcher.overloads[sig].entry_point
        _ENTRY[key] = fn
    return fn
