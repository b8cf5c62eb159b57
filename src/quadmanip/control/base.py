"""The controller interface, written once (every controller conforms; a test checks all).

A controller is sampled at its period ``dt``: ``step(t, measurement, reference)``
returns a :class:`Command` (total thrust, body torques, joint torques).  The
command then goes through :mod:`quadmanip.allocation` (PWM per rotor, saturated)
and the servo torque limits.

For speed the simulator runs controllers inside its compiled loop: every
controller is a numba kernel ``step(cparams, cstate, p_nom, t, meas, ref, cmd)`` on
flat arrays, reached through :func:`quadmanip.control.dispatch.controller_step` by
its ``kind`` (its position in :data:`quadmanip.control.registry.CONTROLLER_KINDS`,
a compile-time constant of the loop, so a run compiles only its own controller).
The Python ``step`` calls the same kernel (one implementation).

Flat layouts
------------
All three are declared in :mod:`quadmanip.signals`.

``meas`` (M_SIZE,)
    ``[q (8), v (8), rotor speeds Omega_1..4 (4)]`` — state estimate in the layout
    of :mod:`quadmanip.state` and the rotor speeds at the last command (for the
    gyroscopic terms of Eqs. FBL_Ta1-FBL_Ta2).
``ref`` (REF_SIZE,)
    Positions, velocities, accelerations of ``X, Y, Z, psi, theta1, theta2``, then
    desired ``phi, theta, psi`` with rates and accelerations (the rigs).
``cmd`` (C_SIZE,)
    ``[T, tau1, tau2, tau3, tau_j1, tau_j2, phi_d, theta_d]``: the command (layout
    ``quadmanip.state.U*``) and the desired roll and pitch the controller derived
    (logged as ``phi_d``, ``theta_d``).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import Any, ClassVar, Protocol, runtime_checkable

import numpy as np

from .._validate import scalar, vector
from ..params import SystemParams
from ..params.layout import params_array
from ..signals import (
    C_PHI_D,
    C_SIZE,
    C_THETA_D,
    M_OMEGA,
    M_Q,
    M_SIZE,
    M_V,
    NRA,
    NRV,
    REF_ACC,
    REF_ATT,
    REF_ATT_ACC,
    REF_ATT_VEL,
    REF_POS,
    REF_SIZE,
    REF_VEL,
)
from ..state import NQ, NV, UJ1, UJ2, UT, UTAU1, UTAU3

__all__ = [
    "C_PHI_D",
    "C_SIZE",
    "C_THETA_D",
    "M_OMEGA",
    "M_Q",
    "M_SIZE",
    "M_V",
    "Command",
    "CompiledController",
    "Controller",
    "Measurement",
    "Reference",
]


@dataclass(frozen=True)
class Measurement:
    """What the controller knows of the state (true or estimated).

    Attributes
    ----------
    q, v : numpy.ndarray (8,)
        Configuration and velocities (layout of :mod:`quadmanip.state`).
    omega_rotors : numpy.ndarray (4,)
        Rotor speeds [rad/s] at the last command.
    """

    q: np.ndarray
    v: np.ndarray
    omega_rotors: np.ndarray = field(default_factory=lambda: np.zeros(4))

    def as_array(self) -> np.ndarray:
        """The flat ``meas`` vector (M_SIZE,)."""
        out = np.empty(M_SIZE)
        out[M_Q:M_Q + NQ] = vector("measurement.q", self.q, NQ)
        out[M_V:M_V + NV] = vector("measurement.v", self.v, NV)
        out[M_OMEGA:M_OMEGA + 4] = vector("measurement.omega_rotors", self.omega_rotors, 4)
        return out


def _zeros3() -> np.ndarray:
    return np.zeros(NRA)


@dataclass(frozen=True)
class Reference:
    """Desired ``X, Y, Z, psi, theta1, theta2`` with first and second derivatives, and
    (the rigs' attitude controller) desired ``phi, theta, psi`` with their derivatives.

    Layout: :data:`quadmanip.signals.REFERENCE`.
    """

    pos: np.ndarray
    vel: np.ndarray
    acc: np.ndarray
    att: np.ndarray = field(default_factory=_zeros3)
    att_vel: np.ndarray = field(default_factory=_zeros3)
    att_acc: np.ndarray = field(default_factory=_zeros3)

    @classmethod
    def from_array(cls, ref: Any) -> Reference:
        """From the flat reference vector (REF_SIZE,)."""
        r = vector("reference", ref, REF_SIZE)
        return cls(r[REF_POS:REF_POS + NRV].copy(), r[REF_VEL:REF_VEL + NRV].copy(),
                   r[REF_ACC:REF_ACC + NRV].copy(), r[REF_ATT:REF_ATT + NRA].copy(),
                   r[REF_ATT_VEL:REF_ATT_VEL + NRA].copy(),
                   r[REF_ATT_ACC:REF_ATT_ACC + NRA].copy())

    def as_array(self) -> np.ndarray:
        """The flat ``ref`` vector (REF_SIZE,)."""
        out = np.empty(REF_SIZE)
        out[REF_POS:REF_POS + NRV] = vector("reference.pos", self.pos, NRV)
        out[REF_VEL:REF_VEL + NRV] = vector("reference.vel", self.vel, NRV)
        out[REF_ACC:REF_ACC + NRV] = vector("reference.acc", self.acc, NRV)
        out[REF_ATT:REF_ATT + NRA] = vector("reference.att", self.att, NRA)
        out[REF_ATT_VEL:REF_ATT_VEL + NRA] = vector("reference.att_vel", self.att_vel, NRA)
        out[REF_ATT_ACC:REF_ATT_ACC + NRA] = vector("reference.att_acc", self.att_acc, NRA)
        return out


@dataclass(frozen=True)
class Command:
    """Controller output: thrust [N], body torques [N m], joint torques [N m].

    ``phi_d`` and ``theta_d`` are the desired roll and pitch the controller derived
    (diagnostic; logged).
    """

    thrust: float
    body_torque: np.ndarray
    joint_torque: np.ndarray
    phi_d: float = 0.0
    theta_d: float = 0.0

    @classmethod
    def from_array(cls, cmd: np.ndarray) -> Command:
        """From the flat ``cmd`` vector (C_SIZE,)."""
        return cls(float(cmd[UT]), cmd[UTAU1:UTAU3 + 1].copy(), cmd[UJ1:UJ2 + 1].copy(),
                   float(cmd[C_PHI_D]), float(cmd[C_THETA_D]))

    def as_array(self) -> np.ndarray:
        """The flat ``cmd`` vector (C_SIZE,)."""
        out = np.empty(C_SIZE)
        out[UT] = self.thrust
        out[UTAU1:UTAU3 + 1] = self.body_torque
        out[UJ1:UJ2 + 1] = self.joint_torque
        out[C_PHI_D] = self.phi_d
        out[C_THETA_D] = self.theta_d
        return out


@runtime_checkable
class Controller(Protocol):
    """Interface of the control stage."""

    name: str
    dt: float

    def reset(self) -> None:
        """Forget the memory (integrators, learned rules) and start afresh."""
        ...

    def step(self, t: float, measurement: Measurement, reference: Reference) -> Command:
        """One control sample at time ``t`` [s]."""
        ...


class CompiledController(ABC):
    """Base of the built-in controllers: Python API over one compiled kernel.

    A controller kind is one module with a subclass that sets ``name`` (the scenario's
    ``controller = ...``), ``kernel`` (its numba step, ``staticmethod``-wrapped),
    ``gains_type`` (its pydantic gains record) and ``plant`` (the plant kind it
    flies), fills ``cparams`` (gains, fixed) and ``cstate`` (memory) in ``__init__``
    and implements :meth:`reset`; plus one entry in
    :data:`quadmanip.control.registry.CONTROLLER_KINDS` (its position there is
    its ``kind``, the loop's compile-time id).  ``CONTRIBUTING.md`` shows one.

    Attributes
    ----------
    params : SystemParams
        The nominal model the controller uses (it does not know the payload).
    """

    name: ClassVar[str] = "base"
    #: The numba kernel ``step(cparams, cstate, p_nom, t, meas, ref, cmd)``.
    kernel: ClassVar[Any] = None
    #: The gains record (pydantic model) the constructor accepts.
    gains_type: ClassVar[Any] = None
    #: The plant kind it flies (:data:`quadmanip.sim.plants.PLANT_KINDS`).
    plant: ClassVar[str] = "arm"

    def __init__(self, params: SystemParams, dt: float) -> None:
        self.params = params
        self.dt = scalar("dt", dt, lo=0.0, lo_open=True)
        self.p_nom = params_array(params)
        self.cparams = np.zeros(0)
        self.cstate = np.zeros(0)

    @property
    def kind(self) -> int:
        """The loop's compile-time id: the position in the registry."""
        from .registry import kind_of

        return kind_of(type(self))

    @abstractmethod
    def reset(self) -> None:
        """Re-initialise the controller memory."""

    def step(self, t: float, measurement: Measurement, reference: Reference) -> Command:
        """One control sample: the same compiled kernel the simulator calls."""
        cmd = np.empty(C_SIZE)
        type(self).kernel(self.cparams, self.cstate, self.p_nom, float(t),
                          measurement.as_array(), reference.as_array(), cmd)
        return Command.from_array(cmd)
