"""Plant kinds of the simulation loop: what the dynamics stage integrates.

``"arm"``
    The quadrotor with its 2-link arm (the thesis's missions): the exact forward
    dynamics of :mod:`quadmanip.dynamics`, one RK4 step (four evaluations) per
    integration step, the rotors' gyroscopic torque inside each stage.
``"pivot"``
    A test rig (thesis Chapter 3, "Testing and Results"; ``docs/rigs.md``): the
    quadrotor alone (arm absent) on a pivot through its centre of mass that leaves
    one rotation free -- about body x (roll rig), body y (pitch rig) or inertial z
    (yaw rig: bearing).  With the other two angles locked at 0 the free angle's
    rate is the body rate about the same axis, and Euler's equations about a
    principal axis through the CoM reduce exactly to ``I_axis omega_dot = tau_axis
    - c omega`` (the product-of-inertia and gyroscopic terms act about the locked
    axes, where the pivot takes them; gravity and thrust act through the pivot).
    The torque is held over each step (zero-order hold), so each step is exact.

Every kind has two kernels with one signature, reached through
:func:`plant_accel` and :func:`plant_advance` by the kind's position in
:data:`PLANT_KINDS` (a compile-time literal of the loop: a run compiles only its
own plant).  The bundle ``plant = (p, pc, x)``: parameter vector, the kind's
constants ``pc`` (``PC_*``; the pivot's axis, inertia and damping) and the state.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numba import literally, njit, types
from numba.extending import overload

from ..dynamics._kernels import rk4_step, state_derivative
from ..signals import chain
from ..state import IPHI, NX, UTAU1, XV

__all__ = ["PLANT_KINDS", "PlantKind", "plant_accel", "plant_advance", "plant_id",
           "rig_advance"]

#: Constants of a plant kind (``pc``): the pivot's free axis (0 roll, 1 pitch, 2 yaw),
#: its inertia about that axis [kg m^2] and viscous damping [N m s/rad].
PLANT_CONSTANTS = chain("plant constants", [("axis", 1), ("inertia", 1), ("damping", 1)])
PC_AXIS = PLANT_CONSTANTS.offset("axis")
PC_INERTIA = PLANT_CONSTANTS.offset("inertia")
PC_DAMPING = PLANT_CONSTANTS.offset("damping")
PC_SIZE = PLANT_CONSTANTS.size


@njit(cache=True)
def arm_accel(p, pc, x, u, mp, obar, xdot):
    """``xdot`` (NX,) of the arm plant under the held input ``u`` and payload ``mp``."""
    state_derivative(p, x, u, mp, obar, xdot)


@njit(cache=True)
def arm_advance(p, pc, x, u, mp, obar, h, xn):
    """One RK4 step of ``h`` [s] from ``x`` into ``xn``."""
    rk4_step(p, x, u, mp, obar, h, xn)


@njit(cache=True)
def rig_advance(x, axis, inertia, damping, tau, h):
    """Advance the free angle ``x[IPHI + axis]`` and its rate by ``h`` [s] under a
    constant torque ``tau`` (exact solution of ``I w' = tau - c w``), in place."""
    ia = IPHI + axis
    w = x[XV + ia]
    if damping > 0.0:
        k = damping / inertia
        w_inf = tau / damping
        e = math.exp(-k * h)
        x[ia] += w_inf * h + (w - w_inf) * (1.0 - e) / k
        x[XV + ia] = w_inf + (w - w_inf) * e
    else:
        a = tau / inertia
        x[ia] += w * h + 0.5 * a * h * h
        x[XV + ia] = w + a * h


@njit(cache=True)
def pivot_accel(p, pc, x, u, mp, obar, xdot):
    """``xdot`` of the pivot: only the free axis's rate changes (the rest stays 0)."""
    axis = int(pc[PC_AXIS])
    ia = IPHI + axis
    xdot[XV + ia] = (u[UTAU1 + axis] - pc[PC_DAMPING] * x[XV + ia]) / pc[PC_INERTIA]


@njit(cache=True)
def pivot_advance(p, pc, x, u, mp, obar, h, xn):
    """The exact step of ``h`` [s] of the free axis from ``x`` into ``xn``."""
    for i in range(NX):
        xn[i] = x[i]
    axis = int(pc[PC_AXIS])
    rig_advance(xn, axis, pc[PC_INERTIA], pc[PC_DAMPING], u[UTAU1 + axis], h)


@dataclass(frozen=True)
class PlantKind:
    """A plant kind: its name, its two kernels, and whether it has the arm."""

    name: str
    accel: Any
    advance: Any
    has_arm: bool


#: Every plant kind, in id order (append only).
PLANT_KINDS: tuple[PlantKind, ...] = (
    PlantKind("arm", arm_accel, arm_advance, True),
    PlantKind("pivot", pivot_accel, pivot_advance, False),
)


def plant_id(name: str) -> int:
    """The id of plant kind ``name``."""
    return [k.name for k in PLANT_KINDS].index(name)


def plant_constants(axis: int = 0, inertia: float = 1.0, damping: float = 0.0) -> np.ndarray:
    """The ``pc`` vector (PC_SIZE,)."""
    pc = np.zeros(PC_SIZE)
    pc[PC_AXIS], pc[PC_INERTIA], pc[PC_DAMPING] = axis, inertia, damping
    return pc


def plant_accel(kind, plant, u, mp, obar, xdot):  # pragma: no cover - compiled only
    """``xdot`` of plant ``kind`` (literal) at its state under ``u``."""
    raise NotImplementedError


def plant_advance(kind, plant, u, mp, obar, h, xn):  # pragma: no cover - compiled only
    """One integration step of plant ``kind`` (literal) into ``xn``."""
    raise NotImplementedError


@overload(plant_accel, prefer_literal=True)
def _plant_accel(kind, plant, u, mp, obar, xdot):
    if not isinstance(kind, types.IntegerLiteral):
        def force(kind, plant, u, mp, obar, xdot):
            literally(kind)
        return force
    fn = PLANT_KINDS[kind.literal_value].accel

    def impl(kind, plant, u, mp, obar, xdot):
        p, pc, x = plant
        fn(p, pc, x, u, mp, obar, xdot)
    return impl


@overload(plant_advance, prefer_literal=True)
def _plant_advance(kind, plant, u, mp, obar, h, xn):
    if not isinstance(kind, types.IntegerLiteral):
        def force(kind, plant, u, mp, obar, h, xn):
            literally(kind)
        return force
    fn = PLANT_KINDS[kind.literal_value].advance

    def impl(kind, plant, u, mp, obar, h, xn):
        p, pc, x = plant
        fn(p, pc, x, u, mp, obar, h, xn)
    return impl
