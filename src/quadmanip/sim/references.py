"""Reference kinds of the simulation loop: what the reference stage writes at ``t``.

``"plan"``
    The mission's piecewise quintic (:mod:`quadmanip.trajectory`), bundle
    ``(breaks, coeffs)``: positions, velocities and accelerations of ``X, Y, Z, psi,
    theta1, theta2``; the attitude blocks stay zero.
``"steps"``
    A rig's setpoint steps, bundle ``(t_steps, att_steps)``: the last step at or
    before ``t`` (within ``1e-9`` control periods) gives the desired attitude
    ``REF_ATT`` (rates and accelerations zero).

Reached through :func:`reference_at` by the kind's position in
:data:`REFERENCE_KINDS` (a compile-time literal of the loop).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from numba import literally, njit, types
from numba.extending import overload

from ..signals import NRA, REF_ATT
from ..trajectory import evaluate_piecewise

__all__ = ["REFERENCE_KINDS", "reference_at", "reference_id"]


@njit(cache=True, error_model="numpy", _nrt=False, inline="always")
def plan_at(bundle, t, Tc, ref):
    """The piecewise quintic at ``t`` into ``ref``."""
    breaks, coeffs = bundle
    evaluate_piecewise(breaks, coeffs, t, ref)


@njit(cache=True, error_model="numpy", _nrt=False, inline="always")
def steps_at(bundle, t, Tc, ref):
    """The setpoint step in force at ``t`` into ``ref[REF_ATT:]``."""
    sp_t, sp_att = bundle
    n = sp_t.shape[0]
    j = 0
    while j + 1 < n and sp_t[j + 1] <= t + 1e-9 * Tc:
        j += 1
    for i in range(NRA):
        ref[REF_ATT + i] = sp_att[j, i]


@dataclass(frozen=True)
class ReferenceKind:
    """A reference kind: its name and kernel ``(bundle, t, Tc, ref)``."""

    name: str
    kernel: Any


#: Every reference kind, in id order (append only).
REFERENCE_KINDS: tuple[ReferenceKind, ...] = (
    ReferenceKind("plan", plan_at),
    ReferenceKind("steps", steps_at),
)


def reference_id(name: str) -> int:
    """The id of reference kind ``name``."""
    return [k.name for k in REFERENCE_KINDS].index(name)


def reference_at(kind, bundle, t, Tc, ref):  # pragma: no cover - compiled only
    """The reference of kind ``kind`` (literal) at ``t`` into ``ref``."""
    raise NotImplementedError


@overload(reference_at, prefer_literal=True, inline="always")
def _reference_at(kind, bundle, t, Tc, ref):
    if not isinstance(kind, types.IntegerLiteral):
        def force(kind, bundle, t, Tc, ref):
            literally(kind)
        return force
    fn = REFERENCE_KINDS[kind.literal_value].kernel

    def impl(kind, bundle, t, Tc, ref):
        fn(bundle, t, Tc, ref)
    return impl
