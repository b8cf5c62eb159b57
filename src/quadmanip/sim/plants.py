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

The ground (``[sim] ground``, :func:`ground_floor`): a level pad under the vehicle,
a feature of the ``"arm"`` plant (one loop: the same kernels, with the pad's height
in the kind's constants).  The vehicle stands on landing legs reaching as deep as
the hanging arm's tip at the scenario's start (the arm hangs between them and never
touches), so the pad stops the body's origin at ``Z_floor = ground + leg depth``.
Contact is inelastic and holds the vehicle: a step that ends below ``Z_floor`` is
put back on it with no downward, horizontal or angular velocity and level (the
legs stand it up; no bounce, no sliding), and :func:`arm_accel` reports the pad's
reaction (no acceleration of the base while the net force pushes it into the pad),
so the accelerometer reads ``+g`` on the pad.  Thrust above the weight lifts it off
the next step.  ``Z_floor = -inf``: no ground (the rigs' pivot carries them).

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
from ..state import IPHI, IPSI, ITHETA, IZ, NQ, NX, UTAU1, XV

__all__ = ["PLANT_KINDS", "PlantKind", "ground_floor", "plant_accel", "plant_advance",
           "plant_id", "rig_advance"]

#: Constants of a plant kind (``pc``): the pivot's free axis (0 roll, 1 pitch, 2 yaw),
#: its inertia about that axis [kg m^2] and viscous damping [N m s/rad]; the arm
#: plant's floor, the lowest Z of the body's origin on the pad [m] (-inf: no ground).
PLANT_CONSTANTS = chain("plant constants", [("axis", 1), ("inertia", 1), ("damping", 1),
                                            ("z_floor", 1)])
PC_AXIS = PLANT_CONSTANTS.offset("axis")
PC_INERTIA = PLANT_CONSTANTS.offset("inertia")
PC_DAMPING = PLANT_CONSTANTS.offset("damping")
PC_Z_FLOOR = PLANT_CONSTANTS.offset("z_floor")
PC_SIZE = PLANT_CONSTANTS.size


@njit(cache=True, error_model="numpy", _nrt=False, inline="always")
def _on_pad(pc, x):
    return x[IZ] <= pc[PC_Z_FLOOR]


@njit(cache=True, error_model="numpy", _nrt=False, inline="always")
def arm_accel(p, pc, x, u, mp, obar, xdot):
    """``xdot`` (NX,) of the arm plant under the held input ``u`` and payload ``mp``;
    on the pad with the net force into it, the pad's reaction holds the base."""
    state_derivative(p, x, u, mp, obar, xdot)
    if _on_pad(pc, x) and xdot[XV + IZ] <= 0.0:
        for i in range(IPSI + 1):
            xdot[i] = 0.0
            xdot[XV + i] = 0.0


@njit(cache=True, error_model="numpy", _nrt=False, inline="always")
def arm_advance(p, pc, x, u, mp, obar, h, xn):
    """One RK4 step of ``h`` [s] from ``x`` into ``xn``, then the pad's contact."""
    rk4_step(p, x, u, mp, obar, h, xn)
    if xn[IZ] < pc[PC_Z_FLOOR]:
        # inelastic contact: back on the pad, standing level and still (module docstring)
        xn[IZ] = pc[PC_Z_FLOOR]
        for i in range(IPSI + 1):
            xn[XV + i] = 0.0
        xn[IPHI] = 0.0
        xn[ITHETA] = 0.0


def ground_floor(params, x0: np.ndarray, ground: float | str | None,
                 clearance: float) -> float:
    """``Z_floor`` [m] of the pad: ``ground`` its height in {I} (None: the hanging arm's
    tip at ``x0`` minus ``clearance``; ``"none"``: no ground, -inf) plus the legs' depth,
    the arm tip's depth below the body's origin at ``x0`` (the module docstring)."""
    from ..kinematics import ee_pose

    if ground == "none":
        return -math.inf
    z_tip = float(ee_pose(params, x0[:NQ])[2])
    depth = float(x0[IZ]) - z_tip
    height = z_tip - clearance if ground is None else float(ground)
    return height + depth


@njit(cache=True, error_model="numpy", _nrt=False)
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


@njit(cache=True, error_model="numpy", _nrt=False, inline="always")
def pivot_accel(p, pc, x, u, mp, obar, xdot):
    """``xdot`` of the pivot: only the free axis's rate changes (the rest stays 0)."""
    axis = int(pc[PC_AXIS])
    ia = IPHI + axis
    xdot[XV + ia] = (u[UTAU1 + axis] - pc[PC_DAMPING] * x[XV + ia]) / pc[PC_INERTIA]


@njit(cache=True, error_model="numpy", _nrt=False, inline="always")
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


def plant_constants(axis: int = 0, inertia: float = 1.0, damping: float = 0.0,
                    z_floor: float = -math.inf) -> np.ndarray:
    """The ``pc`` vector (PC_SIZE,)."""
    pc = np.zeros(PC_SIZE)
    pc[PC_AXIS], pc[PC_INERTIA], pc[PC_DAMPING] = axis, inertia, damping
    pc[PC_Z_FLOOR] = z_floor
    return pc


def plant_accel(kind, plant, u, mp, obar, xdot):  # pragma: no cover - compiled only
    """``xdot`` of plant ``kind`` (literal) at its state under ``u``."""
    raise NotImplementedError


def plant_advance(kind, plant, u, mp, obar, h, xn):  # pragma: no cover - compiled only
    """One integration step of plant ``kind`` (literal) into ``xn``."""
    raise NotImplementedError


@overload(plant_accel, prefer_literal=True, inline="always")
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


@overload(plant_advance, prefer_literal=True, inline="always")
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
