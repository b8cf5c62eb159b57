"""Feedback-linearization PID controller (thesis Section FBL_Tech, Eqs. FBLquadmanp_*).

Loops (all with the nominal model: the controller does not know the payload):

* outer X/Y: ``Xdd_c = Xdd_d + Kp_xy e_X + Kd_xy e_X_dot`` (and Y).  Decision
  (thesis-notes): as written the thesis never feeds the X/Y position error back;
  this outer loop does, before the nonholonomic constraints;
* Z: ``u_z = Zdd_d + Kp e + Kd e_dot + Ki int e``,
  ``T = (m u_z + m g - F_mqz^I) / (cos phi cos theta)`` (Eq. FBLquadmanp_T);
* phi_d, theta_d from the nonholonomic constraints (Eqs. sin_ph, tan_th) with the
  division by m the thesis omits (thesis-notes):
  ``a = (Xdd_c - F_x/m, Ydd_c - F_y/m, u_z + g - F_z/m)``,
  ``sin phi_d = (a_x sin psi - a_y cos psi) / |a|``,
  ``tan theta_d = (a_x cos psi + a_y sin psi) / a_z``;
* phi, theta, psi: Eqs. FBLquadmanp_Ta1-Ta3 with the rotor gyroscopic term and the
  arm's moment ``M_mq``; ``phi_d_dot``, ``theta_d_dot`` come from a filtered
  difference (the thesis obtains phi_d, theta_d "numerically"); their second
  derivatives are taken as 0;
* theta1, theta2: ``T_m = M_arm u_theta - N_arm`` (Eqs. FBLquadmanp_Tm1-Tm2) with the
  full 2x2 joint-space coupling of :func:`quadmanip.dynamics.arm_joint_terms`.

The interaction wrench ``F_mq``, ``M_mq`` is evaluated from the nominal model at
the commanded accelerations (translational first, for T, phi_d and theta_d; then
with the commanded angular accelerations for the torques), so the law is the
model's exact inverse dynamics under the thesis's small-angle ``J_v = I``.
"""

from __future__ import annotations

import math
from typing import Annotated

import numpy as np
from numba import njit
from pydantic import BaseModel, ConfigDict, Field

from ..dynamics._kernels import arm_terms_kernel, joint_terms_from_terms, wrench_from_terms
from ..kinematics._kernels import euler_rates
from ..params import SystemParams
from ..params.layout import P_G, P_M
from ..rotations import zyx_entries
from ..signals import (
    C_PHI_D,
    C_THETA_D,
    M_OMEGA,
    M_Q,
    M_V,
    REF_ACC,
    REF_POS,
    REF_VEL,
    RV_PSI,
    RV_TH1,
    RV_TH2,
    RV_X,
    RV_Y,
    RV_Z,
)
from ..state import IPHI, IPSI, ITH1, ITH2, ITHETA, IX, IY, IZ, UJ1, UJ2, UT, UTAU1, UTAU2, UTAU3
from .base import CompiledController
from .fbl_law import euler_torques

__all__ = ["FBLController", "FBLGains", "fbl_step"]

# loops with PID gains, in cparams order
_LOOPS = ("z", "phi", "theta", "psi", "theta1", "theta2")
# cparams layout
FB_KP = 0  # + loop index
FB_KD = 6
FB_KI = 12
FB_KP_XY = 18
FB_KD_XY = 19
FB_I_MAX = 20
FB_TILT_MAX = 21
FB_TAU_DIFF = 22
FB_DT = 23
FB_NPARAM = 24
# cstate layout
FS_INT = 0  # + loop index: integrals of the errors
FS_PHI_D_PREV = 6
FS_THETA_D_PREV = 7
FS_PHI_D_DOT = 8
FS_THETA_D_DOT = 9
FS_STARTED = 10
# scratch of one step (written before read every sample; kept in the state so a step
# allocates nothing: seven small np.empty per sample cost ~0.15 us, 7 % of a sample)
FS_ETA_DOT = FS_STARTED + 1  # (3,) Euler rates
FS_VD = FS_ETA_DOT + 3  # (8,) commanded accelerations
FS_W = FS_VD + 8  # (6,) arm wrench
FS_M_ARM = FS_W + 6  # (4,) 2x2 joint-space inertia
FS_N_ARM = FS_M_ARM + 4  # (2,) joint bias
FB_NSTATE = FS_N_ARM + 2

_L_Z, _L_PHI, _L_THETA, _L_PSI, _L_TH1, _L_TH2 = range(6)


#: A non-negative gain.
Gain = Annotated[float, Field(ge=0)]
PID = tuple[Gain, Gain, Gain]


class FBLGains(BaseModel):
    """Gains of the feedback-linearization PID, each loop ``(Kp, Kd, Ki)``.

    Defaults: Table "FBL parameters" of the thesis (sample time not stated there;
    thesis-notes: tune for the project's own).  The outer X/Y gains and the limits
    are the project's decision.
    """

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)

    z: PID = Field((16.0, 8.0, 0.01), description="Table FBL parameters")
    phi: PID = Field((100.0, 8.0, 10.0), description="Table FBL parameters")
    theta: PID = Field((100.0, 8.0, 10.0),
                                              description="Table FBL parameters")
    psi: PID = Field((16.0, 8.0, 0.01), description="Table FBL parameters")
    theta1: PID = Field((16.0, 8.0, 0.01),
                                               description="Table FBL parameters")
    theta2: PID = Field((16.0, 8.0, 0.01),
                                               description="Table FBL parameters")
    kp_xy: float = Field(2.0, ge=0, description="outer X/Y loop, 1/s^2 (project decision)")
    kd_xy: float = Field(2.8, ge=0, description="outer X/Y loop, 1/s (project decision)")
    integral_limit: float = Field(10.0, gt=0, description="anti-windup clamp of each integral")
    tilt_max: float = Field(0.6, gt=0, le=1.5, description="limit of phi_d, theta_d [rad]")
    tau_diff: float = Field(0.02, gt=0, description="filter time constant of phi_d_dot [s]")

    def to_array(self, dt: float) -> np.ndarray:
        """The kernel's ``cparams`` vector (FB_NPARAM,)."""
        c = np.zeros(FB_NPARAM)
        for i, loop in enumerate(_LOOPS):
            kp, kd, ki = getattr(self, loop)
            c[FB_KP + i], c[FB_KD + i], c[FB_KI + i] = kp, kd, ki
        c[FB_KP_XY], c[FB_KD_XY] = self.kp_xy, self.kd_xy
        c[FB_I_MAX], c[FB_TILT_MAX], c[FB_TAU_DIFF], c[FB_DT] = (
            self.integral_limit, self.tilt_max, self.tau_diff, dt)
        return c


@njit(cache=True, error_model="numpy", _nrt=False, inline="always")
def _clamp(x, lo, hi):
    return lo if x < lo else (hi if x > hi else x)


@njit(cache=True, error_model="numpy", _nrt=False)
def fbl_step(cp, cs, p, t, meas, ref, cmd):
    """One sample of the feedback-linearization PID (see the module docstring)."""
    dt = cp[FB_DT]
    q = meas[M_Q:M_Q + 8]
    v = meas[M_V:M_V + 8]
    om = meas[M_OMEGA:M_OMEGA + 4]
    obar = om[0] - om[1] + om[2] - om[3]
    eta_dot = cs[FS_ETA_DOT:FS_ETA_DOT + 3]
    euler_rates(q[IPHI], q[ITHETA], v[IPHI:IPSI + 1], eta_dot)
    phi, theta, psi = q[IPHI], q[ITHETA], q[IPSI]
    m = p[P_M]
    g = p[P_G]
    # errors of the reference variables
    ex = ref[REF_POS + RV_X] - q[IX]
    ey = ref[REF_POS + RV_Y] - q[IY]
    ez = ref[REF_POS + RV_Z] - q[IZ]
    epsi = ref[REF_POS + RV_PSI] - psi
    e1 = ref[REF_POS + RV_TH1] - q[ITH1]
    e2 = ref[REF_POS + RV_TH2] - q[ITH2]
    exd = ref[REF_VEL + RV_X] - v[IX]
    eyd = ref[REF_VEL + RV_Y] - v[IY]
    ezd = ref[REF_VEL + RV_Z] - v[IZ]
    epsid = ref[REF_VEL + RV_PSI] - eta_dot[2]
    e1d = ref[REF_VEL + RV_TH1] - v[ITH1]
    e2d = ref[REF_VEL + RV_TH2] - v[ITH2]
    xdd_c = ref[REF_ACC + RV_X] + cp[FB_KP_XY] * ex + cp[FB_KD_XY] * exd
    ydd_c = ref[REF_ACC + RV_Y] + cp[FB_KP_XY] * ey + cp[FB_KD_XY] * eyd
    u_z = (ref[REF_ACC + RV_Z] + cp[FB_KP + _L_Z] * ez + cp[FB_KD + _L_Z] * ezd
           + cp[FB_KI + _L_Z] * cs[FS_INT + _L_Z])
    u_psi = (ref[REF_ACC + RV_PSI] + cp[FB_KP + _L_PSI] * epsi + cp[FB_KD + _L_PSI] * epsid
             + cp[FB_KI + _L_PSI] * cs[FS_INT + _L_PSI])
    u_1 = (ref[REF_ACC + RV_TH1] + cp[FB_KP + _L_TH1] * e1 + cp[FB_KD + _L_TH1] * e1d
           + cp[FB_KI + _L_TH1] * cs[FS_INT + _L_TH1])
    u_2 = (ref[REF_ACC + RV_TH2] + cp[FB_KP + _L_TH2] * e2 + cp[FB_KD + _L_TH2] * e2d
           + cp[FB_KI + _L_TH2] * cs[FS_INT + _L_TH2])
    # arm wrench at the commanded translational and joint accelerations (nominal model)
    vd = cs[FS_VD:FS_VD + 8]
    vd[0] = xdd_c
    vd[1] = ydd_c
    vd[2] = u_z
    vd[3] = 0.0
    vd[4] = 0.0
    vd[5] = 0.0
    vd[6] = u_1
    vd[7] = u_2
    w = cs[FS_W:FS_W + 6]
    # the nominal arm's terms at this state, once for the three uses below (they do not
    # depend on the accelerations): 2.2 -> 1.0 us per FBL sample (bench_mission)
    terms = arm_terms_kernel(p, q, v, 0.0)
    wrench_from_terms(terms, v, vd, w)
    # R_IB as nine scalars (inlined: the compiler shares its cos/sin of phi, theta, psi
    # with the ones below; an array here cost a reshape call per sample)
    R = zyx_entries(phi, theta, psi)
    f_i0 = R[0] * w[0] + R[1] * w[1] + R[2] * w[2]
    f_i1 = R[3] * w[0] + R[4] * w[1] + R[5] * w[2]
    f_i2 = R[6] * w[0] + R[7] * w[1] + R[8] * w[2]
    # nonholonomic constraints (Eqs. sin_ph, tan_th), with the division by m
    ax = xdd_c - f_i0 / m
    ay = ydd_c - f_i1 / m
    az = u_z + g - f_i2 / m
    na = math.sqrt(ax * ax + ay * ay + az * az)
    cpsi, spsi = math.cos(psi), math.sin(psi)
    tilt = cp[FB_TILT_MAX]
    phi_d = math.asin(_clamp((ax * spsi - ay * cpsi) / na, -1.0, 1.0)) if na > 0 else 0.0
    theta_d = math.atan2(ax * cpsi + ay * spsi, az)
    phi_d = _clamp(phi_d, -tilt, tilt)
    theta_d = _clamp(theta_d, -tilt, tilt)
    # thrust (Eq. FBLquadmanp_T).  Decision: the tilt division is floored at
    # cos(tilt_max)^2 (beyond it the law would ask for unbounded thrust) and the thrust
    # is never negative (rotors cannot pull).
    ctilt = math.cos(phi) * math.cos(theta)
    cmin = math.cos(tilt) * math.cos(tilt)
    thrust = (m * u_z + m * g - f_i2) / (ctilt if ctilt > cmin else cmin)
    if thrust < 0.0:
        thrust = 0.0
    # filtered derivative of phi_d, theta_d; no kick on the first sample
    if cs[FS_STARTED] == 0.0:
        cs[FS_PHI_D_PREV] = phi_d
        cs[FS_THETA_D_PREV] = theta_d
        cs[FS_PHI_D_DOT] = 0.0
        cs[FS_THETA_D_DOT] = 0.0
        cs[FS_STARTED] = 1.0
    alpha = dt / (cp[FB_TAU_DIFF] + dt)
    cs[FS_PHI_D_DOT] += alpha * ((phi_d - cs[FS_PHI_D_PREV]) / dt - cs[FS_PHI_D_DOT])
    cs[FS_THETA_D_DOT] += alpha * ((theta_d - cs[FS_THETA_D_PREV]) / dt - cs[FS_THETA_D_DOT])
    cs[FS_PHI_D_PREV] = phi_d
    cs[FS_THETA_D_PREV] = theta_d
    ephi = phi_d - phi
    eth = theta_d - theta
    u_phi = (cp[FB_KP + _L_PHI] * ephi + cp[FB_KD + _L_PHI] * (cs[FS_PHI_D_DOT] - eta_dot[0])
             + cp[FB_KI + _L_PHI] * cs[FS_INT + _L_PHI])
    u_th = (cp[FB_KP + _L_THETA] * eth + cp[FB_KD + _L_THETA] * (cs[FS_THETA_D_DOT] - eta_dot[1])
            + cp[FB_KI + _L_THETA] * cs[FS_INT + _L_THETA])
    # arm moment at the full commanded accelerations
    vd[3] = u_phi
    vd[4] = u_th
    vd[5] = u_psi
    wrench_from_terms(terms, v, vd, w)
    t1, t2, t3 = euler_torques(p, eta_dot, obar, u_phi, u_th, u_psi)
    tau1 = t1 - w[3]
    tau2 = t2 - w[4]
    tau3 = t3 - w[5]
    # joints (Eqs. FBLquadmanp_Tm1-Tm2) with the 2x2 coupling
    M_arm = cs[FS_M_ARM:FS_M_ARM + 4].reshape((2, 2))
    N_arm = cs[FS_N_ARM:FS_N_ARM + 2]
    joint_terms_from_terms(terms, v, vd[:6], M_arm, N_arm)
    tj1 = M_arm[0, 0] * u_1 + M_arm[0, 1] * u_2 - N_arm[0]
    tj2 = M_arm[1, 0] * u_1 + M_arm[1, 1] * u_2 - N_arm[1]
    # integrals, clamped (anti-windup)
    lim = cp[FB_I_MAX]
    errs = (ez, ephi, eth, epsi, e1, e2)
    for i in range(6):
        cs[FS_INT + i] = _clamp(cs[FS_INT + i] + errs[i] * dt, -lim, lim)
    cmd[UT] = thrust
    cmd[UTAU1] = tau1
    cmd[UTAU2] = tau2
    cmd[UTAU3] = tau3
    cmd[UJ1] = tj1
    cmd[UJ2] = tj2
    cmd[C_PHI_D] = phi_d
    cmd[C_THETA_D] = theta_d


class FBLController(CompiledController):
    """Feedback-linearization PID of Section FBL_Tech (see the module docstring).

    Parameters
    ----------
    params : SystemParams
        Nominal model (no payload knowledge).
    dt : float
        Sample period [s] (the thesis's on-board loop: 1.8 ms).
    gains : FBLGains, optional
        Default: Table "FBL parameters".
    """

    name = "fbl"
    kernel = staticmethod(fbl_step)
    gains_type = FBLGains

    def __init__(self, params: SystemParams, dt: float = 1.8e-3,
                 gains: FBLGains | None = None) -> None:
        super().__init__(params, dt)
        self.gains = gains if gains is not None else FBLGains()
        self.cparams = self.gains.to_array(self.dt)
        self.cstate = np.zeros(FB_NSTATE)

    def reset(self) -> None:
        """Zero the integrals and the phi_d / theta_d differentiator."""
        self.cstate[:] = 0.0
