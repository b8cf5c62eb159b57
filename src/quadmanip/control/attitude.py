"""Attitude feedback-linearization PID of the thesis's test rigs (Chapter 3, "Testing and
Results", Eqs. FBL_Ta1-FBL_uep, Table PIDparquad).

The thesis stabilises roll, pitch and yaw on two test rigs with

* ``tau_a1 = I_x u_phi - theta_dot psi_dot (I_y - I_z) + I_r theta_dot Omega_bar`` (FBL_Ta1),
* ``tau_a2 = I_y u_theta - phi_dot psi_dot (I_z - I_x) - I_r phi_dot Omega_bar`` (FBL_Ta2),
* ``tau_a3 = I_z u_psi - phi_dot theta_dot (I_x - I_y)`` (FBL_Ta3),
* ``u_eta = eta_dd_d + K_p e + K_d e_dot + K_i int e`` for ``eta`` in phi, theta, psi
  (FBL_uph, FBL_uth, FBL_uep), ``e = eta_d - eta``,

executed every 1.8 ms on the Arduino Mega.  The Euler rates are computed from the
(estimated) body rates, ``eta_dot = W(phi, theta) omega_b``; ``Omega_bar`` from the
rotor speeds at the last command.  The collective thrust is not part of the
attitude law: on the rigs it is held at ``thrust`` (the rig decides it).

Gains are given per loop as ``(Kp, Kd, Ki)`` -- the order of
:class:`quadmanip.control.fbl.FBLGains`, not the row order of Table PIDparquad
(Kp, Ki, Kd).  :data:`THESIS_PIDPARQUAD` holds the table as printed; the defaults of
:class:`AttitudeGains` are those values where they work in this plant, and the
tuned replacements where they do not (see ``docs/rigs.md``):

* roll (100, 1, 10) and pitch (85, 1, 10): as printed; both loops are stable
  (``s^3 + Kd s^2 + Kp s + Ki``, Routh: ``Kd Kp > Ki``) but lightly damped,
  ``zeta = Kd / (2 sqrt(Kp)) ~ 0.05``;
* yaw as printed, ``Kp = 0.01, Ki = 250, Kd = 260``, is **unstable** for this law
  (Routh: ``Kd Kp = 2.6 < Ki = 250``; the simulated rig diverges); the default
  swaps the printed ``Kp`` and ``Ki`` (``Kp = 250, Kd = 260, Ki = 0.01``), the
  reading under which the table is a stable, well damped design (see
  ``docs/rigs.md`` for the runs behind this choice).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from pydantic import BaseModel, ConfigDict, Field

from ..kinematics._kernels import euler_rates
from ..params import SystemParams
from ..signals import (
    C_PHI_D,
    C_SIZE,
    C_THETA_D,
    M_OMEGA,
    M_Q,
    M_V,
    NRA,
    RA_PHI,
    RA_THETA,
    REF_ATT,
    REF_ATT_ACC,
    REF_ATT_VEL,
)
from ..state import IPHI, UJ1, UJ2, UT, UTAU1
from .base import CompiledController
from .fbl_law import euler_torques

__all__ = [
    "AT_NPARAM",
    "AT_NSTATE",
    "THESIS_PIDPARQUAD",
    "AttitudeController",
    "AttitudeGains",
    "attitude_fbl_step",
]

#: Table PIDparquad as printed, per loop ``(Kp, Kd, Ki)``.
THESIS_PIDPARQUAD: dict[str, tuple[float, float, float]] = {
    "phi": (100.0, 1.0, 10.0),
    "theta": (85.0, 1.0, 10.0),
    "psi": (0.01, 260.0, 250.0),
}

# cparams layout (+ axis: phi, theta, psi)
AT_KP = 0
AT_KD = AT_KP + NRA
AT_KI = AT_KD + NRA
AT_ACTIVE = AT_KI + NRA  #: + axis: 1.0 if that loop acts (a rig frees one axis), else 0.0
AT_I_MAX = AT_ACTIVE + NRA
AT_THRUST = AT_I_MAX + 1
AT_DT = AT_THRUST + 1
AT_NPARAM = AT_DT + 1
# cstate layout
AS_INT = 0  # + axis: integral of the error [rad s]
AT_NSTATE = NRA


class AttitudeGains(BaseModel):
    """Gains of the rigs' attitude FBL PID, each loop ``(Kp, Kd, Ki)`` (note the order).

    Defaults: Table PIDparquad for roll and pitch; yaw with the printed Kp and Ki
    swapped (the printed yaw gains are unstable: module docstring).
    """

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)

    phi: tuple[float, float, float] = Field((100.0, 1.0, 10.0),
                                            description="(Kp, Kd, Ki), Table PIDparquad")
    theta: tuple[float, float, float] = Field((85.0, 1.0, 10.0),
                                              description="(Kp, Kd, Ki), Table PIDparquad")
    psi: tuple[float, float, float] = Field(
        (250.0, 260.0, 0.01),
        description="(Kp, Kd, Ki): Table PIDparquad's yaw with Kp and Ki swapped")
    integral_limit: float = Field(1.0, gt=0, description="clamp of each integral [rad s]")

    def to_array(self, dt: float, thrust: float,
                 active: tuple[bool, bool, bool] = (True, True, True)) -> np.ndarray:
        """The kernel's ``cparams`` (AT_NPARAM,) for sample time ``dt`` [s], the held
        collective ``thrust`` [N] and the loops that act (``active``, per axis)."""
        c = np.zeros(AT_NPARAM)
        for i, name in enumerate(("phi", "theta", "psi")):
            kp, kd, ki = getattr(self, name)
            c[AT_KP + i], c[AT_KD + i], c[AT_KI + i] = kp, kd, ki
            c[AT_ACTIVE + i] = 1.0 if active[i] else 0.0
        c[AT_I_MAX] = self.integral_limit
        c[AT_THRUST] = thrust
        c[AT_DT] = dt
        return c


@njit(cache=True, error_model="numpy", _nrt=True)
def attitude_fbl_step(cp, cs, p, t, meas, ref, cmd):
    """One sample of Eqs. FBL_Ta1-FBL_uep: writes ``cmd`` (C_SIZE,).

    ``meas``, ``ref``, ``cmd`` in the layouts of :mod:`quadmanip.signals`; the desired
    angles, rates and accelerations are the reference's attitude blocks
    (``REF_ATT*``).  The thrust is the held ``AT_THRUST``, the joint torques zero, the
    torque of a loop that does not act (``AT_ACTIVE``) zero; ``phi_d``, ``theta_d``
    echo the reference.
    """
    dt = cp[AT_DT]
    q = meas[M_Q:M_Q + 8]
    v = meas[M_V:M_V + 8]
    om = meas[M_OMEGA:M_OMEGA + 4]
    obar = om[0] - om[1] + om[2] - om[3]
    eta_dot = np.empty(3)
    euler_rates(q[3], q[4], v[3:6], eta_dot)
    u = np.empty(3)
    lim = cp[AT_I_MAX]
    for i in range(3):
        e = ref[REF_ATT + i] - q[IPHI + i]
        ed = ref[REF_ATT_VEL + i] - eta_dot[i]
        u[i] = (ref[REF_ATT_ACC + i] + cp[AT_KP + i] * e + cp[AT_KD + i] * ed
                + cp[AT_KI + i] * cs[AS_INT + i])
        ii = cs[AS_INT + i] + e * dt
        cs[AS_INT + i] = -lim if ii < -lim else (lim if ii > lim else ii)
    tau = euler_torques(p, eta_dot, obar, u[0], u[1], u[2])
    cmd[UT] = cp[AT_THRUST]
    finite = math.isfinite(tau[0] + tau[1] + tau[2])
    for i in range(3):
        cmd[UTAU1 + i] = tau[i] if cp[AT_ACTIVE + i] != 0.0 else 0.0
    cmd[UJ1] = 0.0
    cmd[UJ2] = 0.0
    cmd[C_PHI_D] = ref[REF_ATT + RA_PHI]
    cmd[C_THETA_D] = ref[REF_ATT + RA_THETA]
    if not finite:
        for i in range(C_SIZE):
            cmd[i] = math.nan


class AttitudeController(CompiledController):
    """The rigs' attitude FBL PID (module docstring) as a controller kind.

    Parameters
    ----------
    params : SystemParams
        Nominal model (its inertias).
    dt : float
        Sample period [s].
    gains : AttitudeGains, optional
    thrust : float, optional
        Held collective thrust [N] (default: the body's weight).
    active : (bool, bool, bool)
        Which loops act (a rig frees one axis; the thesis tests one loop per rig).
    """

    name = "attitude"
    kernel = staticmethod(attitude_fbl_step)
    gains_type = AttitudeGains
    plant = "pivot"

    def __init__(self, params: SystemParams, dt: float = 1.8e-3,
                 gains: AttitudeGains | None = None, thrust: float | None = None,
                 active: tuple[bool, bool, bool] = (True, True, True)) -> None:
        super().__init__(params, dt)
        self.gains = gains if gains is not None else AttitudeGains()
        th = thrust if thrust is not None else params.body.m * params.environment.g
        self.cparams = self.gains.to_array(self.dt, th, active)
        self.cstate = np.zeros(AT_NSTATE)

    def reset(self) -> None:
        """Zero the integrals."""
        self.cstate[:] = 0.0
