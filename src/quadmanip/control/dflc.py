"""Direct fuzzy logic control, DFLC (thesis Section sec:DFLC, Figure DFLC).

Eight PD-like Mamdani controllers ``FLC_i`` (i = x, y, z, phi, theta, psi, theta1,
theta2), each ``u_i = K_u * F(K_e e, K_c c)`` with ``F`` the 3x3 rule base of Table
"rule base FLC" (:func:`quadmanip.control.fuzzy.dflc_kernel`; e saturates to
[-1, 1], c to [-3, 3]; exact centre of gravity by default):

* ``FLC_x``, ``FLC_y`` act on the body-frame errors (Eqs. x_error_body-yd_error_body)
  ``x~ = X~ cos psi + Y~ sin psi``, ``y~ = X~ sin psi - Y~ cos psi`` and give
  ``theta_d = FLC_x`` and ``phi_d = FLC_y`` (a positive pitch accelerates along +x
  body, a positive roll along -y body);
* ``T = Offset + FLC_z``; ``tau_1 = FLC_phi(phi_d - phi)``, ``tau_2 = FLC_theta``,
  ``tau_3 = FLC_psi``; ``T_m1 = FLC_theta1``, ``T_m2 = FLC_theta2``.

Error rates ``c`` come from the measured rates (reference rate minus measured rate),
not from differencing the error, so a step in the reference gives no derivative
kick; ``phi_d_dot``, ``theta_d_dot`` use a filtered difference as in
:mod:`quadmanip.control.fbl`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Annotated, Any

import numpy as np
from numba import njit
from pydantic import BaseModel, ConfigDict, Field, model_validator

from ..kinematics._kernels import euler_rates
from ..params import SystemParams
from ..signals import (
    C_PHI_D,
    C_THETA_D,
    M_Q,
    M_V,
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
from .authority import actuator_authority
from .base import CompiledController
from .fuzzy import COA, COG, MAX_ACTIVE, WORK_SIZE, dflc_kernel

__all__ = ["DFLC_GAIN_SETS", "DFLCController", "DFLCGains", "apply_gain_set", "dflc_step",
           "dflc_output_universe", "xy_attitude_targets"]

_LOOPS = ("x", "y", "z", "phi", "theta", "psi", "theta1", "theta2")
L_X, L_Y, L_Z, L_PHI, L_THETA, L_PSI, L_TH1, L_TH2 = range(8)
# cparams layout
DF_KE = 0  # + loop
DF_KC = 8
DF_KU = 16
DF_OFFSET = 24
DF_METHOD = 25
DF_DT = 26
DF_TAU_DIFF = 27
DF_TILT_MAX = 28
DF_NPARAM = 29
# cstate layout
DS_PHI_D_PREV = 0
DS_THETA_D_PREV = 1
DS_PHI_D_DOT = 2
DS_THETA_D_DOT = 3
DS_STARTED = 4
DF_NSTATE = 5

#: ``(K_e > 0, K_c >= 0, K_u > 0)`` of one loop, or ``(K_e, K_c)`` with ``K_u`` the
#: loop's output universe from the actuator authority (:func:`dflc_output_universe`).
Triple = (tuple[Annotated[float, Field(gt=0)], Annotated[float, Field(ge=0)],
                Annotated[float, Field(gt=0)]]
          | tuple[Annotated[float, Field(gt=0)], Annotated[float, Field(ge=0)]])


def apply_gain_set(data: Any, sets: Mapping[str, Mapping[str, object]]) -> Any:
    """Expand ``set = "<name>"`` in a gains mapping: the named set's entries, then the
    entries given beside it (they override); other input unchanged."""
    if not isinstance(data, Mapping) or "set" not in data:
        return data
    name = data["set"]
    if name not in sets:
        raise ValueError(f"set = {name!r}: allowed values are {', '.join(sets)}")
    return {**sets[name], **{k: v for k, v in data.items() if k != "set"}}


def surface_max(method: int = COG) -> float:
    """The largest output of the 3x3 surface ``F`` (``F(1, 3)``: 2/3 with COG, the
    centroid of the outer set alone)."""
    act_i = np.empty(MAX_ACTIVE, dtype=np.int64)
    act_j = np.empty(MAX_ACTIVE, dtype=np.int64)
    return float(dflc_kernel(1.0, 3.0, method, act_i, act_j, np.empty(MAX_ACTIVE),
                             np.empty(WORK_SIZE)))


def dflc_output_universe(params: SystemParams, loop: str, offset: float,
                         method: int = COG) -> float:
    """Half-width ``K_u`` of DFLC loop ``loop``'s output universe (``docs/fuzzy.md``):
    for x, y (they give an attitude) the largest tilt at which the thrust ceiling still
    carries the vehicle with the rated payload, ``acos((m + m_r) g / (4 F_max))`` (the
    attitude is then clipped to ``tilt_max``, which ``K_u`` times the surface's maximum
    already exceeds); for the loops that drive an actuator, the bound divided by the
    surface's maximum (:func:`surface_max`, 2/3 with COG), so that a saturated loop asks
    for exactly the bound: the thrust above the offset up to the ceiling for z
    (``4 F_max - offset``), the actuator authority otherwise."""
    au = actuator_authority(params)
    if loop in ("x", "y"):
        w = (params.total_mass + au.rated_payload) * params.environment.g
        return math.acos(min(1.0, w / au.thrust_max)) if w < au.thrust_max else 1e-6
    if loop == "z":
        return max(au.thrust_max - offset, 1e-6) / surface_max(method)
    return au.output_universe(loop) / surface_max(method)


class DFLCGains(BaseModel):
    """Scaling gains ``(K_e, K_c[, K_u])`` of each loop and the thrust offset.

    Defaults: pairs ``(K_e, K_c)``, so that every output universe ``K_u`` follows from
    the actuator authority (:func:`dflc_output_universe`).  The input gains are the best
    trial of ``quadmanip tune --controller dflc --missions 20 --held-out 20 --seed 0
    --trials 30`` (training missions 0/0-19, held-out 0/20-39; rounded to 4 significant
    digits), started from the previous thesis-mission tuning rescaled by ``sqrt(K_u,old
    / K_u,new)`` with joint 1's ``K_c`` raised fourfold (``docs/results.md``, "Tuned
    gains"; yaw kept: its factor is not searched).  :data:`THESIS_DFLC_GAINS` holds the
    thesis's Table "DFLC parameters" (``DFLCGains(set="thesis")``).  Near the origin the
    3x3 min-max COG surface is quadratic (``F(e, 0) ~ e^2 / 2``), so the input gains map
    typical errors well into the universe.
    """

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)

    x: Triple = Field((14.35, 25.06), description="K_e [1/m], K_c [s/m][, K_u [rad]]")
    y: Triple = Field((14.35, 25.06), description="K_e [1/m], K_c [s/m][, K_u [rad]]")
    z: Triple = Field((14.43, 4.976), description="K_e [1/m], K_c [s/m][, K_u [N]]")
    phi: Triple = Field((18.07, 31.35), description="K_e [1/rad], K_c [s/rad][, K_u [N m]]")
    theta: Triple = Field((18.07, 31.35),
                          description="K_e [1/rad], K_c [s/rad][, K_u [N m]]")
    psi: Triple = Field((3.18, 0.795), description="K_e [1/rad], K_c [s/rad][, K_u [N m]]")
    theta1: Triple = Field((27.69, 0.5445),
                           description="K_e [1/rad], K_c [s/rad][, K_u [N m]]")
    theta2: Triple = Field((86.83, 3.674),
                           description="K_e [1/rad], K_c [s/rad][, K_u [N m]]")
    offset: float | None = Field(None, ge=0, description="thrust offset [N]; None: the nominal "
                                 "weight (m + m0 + m1 + m2) g of the controller's model")
    method: str = Field("cog", pattern="^(cog|coa)$", description="defuzzification")
    tau_diff: float = Field(0.02, gt=0, description="filter time constant of phi_d_dot [s]")
    tilt_max: float = Field(0.6, gt=0, le=1.5, description="limit of phi_d, theta_d [rad]")

    @model_validator(mode="before")
    @classmethod
    def _named_set(cls, data: Any) -> Any:
        return apply_gain_set(data, DFLC_GAIN_SETS)

    def to_array(self, dt: float, params: SystemParams) -> np.ndarray:
        """The kernel's ``cparams`` vector (DF_NPARAM,)."""
        c = np.zeros(DF_NPARAM)
        c[DF_OFFSET] = (self.offset if self.offset is not None
                        else params.total_mass * params.environment.g)
        c[DF_METHOD] = COG if self.method == "cog" else COA
        for i, loop in enumerate(_LOOPS):
            g = getattr(self, loop)
            c[DF_KE + i], c[DF_KC + i] = g[0], g[1]
            c[DF_KU + i] = g[2] if len(g) == 3 else dflc_output_universe(
                params, loop, c[DF_OFFSET], int(c[DF_METHOD]))
        c[DF_DT], c[DF_TAU_DIFF], c[DF_TILT_MAX] = dt, self.tau_diff, self.tilt_max
        return c


#: The thesis's Table "DFLC parameters" (``DFLCGains(**THESIS_DFLC_GAINS)``).
THESIS_DFLC_GAINS: dict[str, object] = {
    "x": (0.007, 0.05, 5.0), "y": (0.007, 0.05, 5.0), "z": (1.0, 0.3, 16.5),
    "psi": (1.0, 0.5, 0.2), "phi": (0.5, 0.5, 9.0), "theta": (0.5, 0.5, 10.0),
    "theta1": (2.0, 0.05, 4.0), "theta2": (5.0, 0.3, 0.3), "offset": 7.85,
}

#: Named gain sets (``[gains] set = "..."``; keys given beside it override it).
#: ``"dcm"``: for flying on estimates (selected by a scenario with ``estimator = "dcm"``):
#: the X/Y loops saturate at 0.8 m and 0.4 m/s of error instead of 10 cm and 0.1 m/s
#: (a GPS-grade estimate is 0.7-1 m RMS; the true-state gains run bang-bang on it).
DFLC_DCM_GAINS: dict[str, object] = {"x": (1.25, 2.5), "y": (1.25, 2.5)}
DFLC_GAIN_SETS: dict[str, dict[str, object]] = {
    "project": {}, "thesis": THESIS_DFLC_GAINS, "dcm": DFLC_DCM_GAINS}


@njit(cache=True, error_model="numpy", _nrt=False)
def _flc(cp, loop, e, c, method, act_i, act_j, act_mu, work):
    """``K_u F(K_e e, K_c c)`` of DFLC loop ``loop``."""
    return cp[DF_KU + loop] * dflc_kernel(cp[DF_KE + loop] * e, cp[DF_KC + loop] * c, method,
                                          act_i, act_j, act_mu, work)


@njit(cache=True, error_model="numpy", _nrt=False)
def xy_attitude_targets(cp, meas, ref, method, act_i, act_j, act_mu, work):
    """``(phi_d, theta_d)`` from ``FLC_y`` and ``FLC_x`` on the body-frame X/Y errors.

    Eqs. (x_error_body)-(yd_error_body); clipped to ``+-tilt_max``.  ``cp`` is a DFLC
    ``cparams`` vector (the FMRLC keeps these two loops, thesis Section
    "Adaptive Fuzzy Logic Control").
    """
    q = meas[M_Q:M_Q + 8]
    v = meas[M_V:M_V + 8]
    psi = q[IPSI]
    cpsi, spsi = math.cos(psi), math.sin(psi)
    ex = ref[REF_POS + RV_X] - q[IX]
    ey = ref[REF_POS + RV_Y] - q[IY]
    exd = ref[REF_VEL + RV_X] - v[IX]
    eyd = ref[REF_VEL + RV_Y] - v[IY]
    xb = ex * cpsi + ey * spsi
    xbd = exd * cpsi + eyd * spsi
    yb = ex * spsi - ey * cpsi
    ybd = exd * spsi - eyd * cpsi
    tilt = cp[DF_TILT_MAX]
    theta_d = _flc(cp, L_X, xb, xbd, method, act_i, act_j, act_mu, work)
    phi_d = _flc(cp, L_Y, yb, ybd, method, act_i, act_j, act_mu, work)
    theta_d = -tilt if theta_d < -tilt else (tilt if theta_d > tilt else theta_d)
    phi_d = -tilt if phi_d < -tilt else (tilt if phi_d > tilt else phi_d)
    return phi_d, theta_d


@njit(cache=True, error_model="numpy", _nrt=False)
def attitude_rate_targets(cs, i_prev, i_dot, phi_d, theta_d, dt, tau, started):
    """Filtered derivatives of ``phi_d``, ``theta_d`` kept in ``cs`` at ``i_prev``
    (two entries) and ``i_dot`` (two entries); no kick on the first sample."""
    if not started:
        cs[i_prev] = phi_d
        cs[i_prev + 1] = theta_d
        cs[i_dot] = 0.0
        cs[i_dot + 1] = 0.0
    alpha = dt / (tau + dt)
    cs[i_dot] += alpha * ((phi_d - cs[i_prev]) / dt - cs[i_dot])
    cs[i_dot + 1] += alpha * ((theta_d - cs[i_prev + 1]) / dt - cs[i_dot + 1])
    cs[i_prev] = phi_d
    cs[i_prev + 1] = theta_d


@njit(cache=True, error_model="numpy", _nrt=True)
def step_prologue(meas):
    """Scratch of the fuzzy kernels, ``q``, ``v`` views and the Euler rates, shared by the
    DFLC and FMRLC steps."""
    act_i = np.empty(MAX_ACTIVE, dtype=np.int64)
    act_j = np.empty(MAX_ACTIVE, dtype=np.int64)
    act_mu = np.empty(MAX_ACTIVE)
    work = np.empty(WORK_SIZE)
    q = meas[M_Q:M_Q + 8]
    v = meas[M_V:M_V + 8]
    eta_dot = np.empty(3)
    euler_rates(q[IPHI], q[ITHETA], v[IPHI:IPSI + 1], eta_dot)
    return act_i, act_j, act_mu, work, q, v, eta_dot


@njit(cache=True, error_model="numpy", _nrt=True)
def dflc_step(cp, cs, p, t, meas, ref, cmd):
    """One sample of the DFLC (see the module docstring)."""
    method = int(cp[DF_METHOD])
    act_i, act_j, act_mu, work, q, v, eta_dot = step_prologue(meas)
    phi_d, theta_d = xy_attitude_targets(cp, meas, ref, method, act_i, act_j, act_mu, work)
    attitude_rate_targets(cs, DS_PHI_D_PREV, DS_PHI_D_DOT, phi_d, theta_d, cp[DF_DT],
                          cp[DF_TAU_DIFF], cs[DS_STARTED] != 0.0)
    cs[DS_STARTED] = 1.0
    ez = ref[REF_POS + RV_Z] - q[IZ]
    ezd = ref[REF_VEL + RV_Z] - v[IZ]
    cmd[UT] = cp[DF_OFFSET] + _flc(cp, L_Z, ez, ezd, method, act_i, act_j, act_mu, work)
    cmd[UTAU1] = _flc(cp, L_PHI, phi_d - q[IPHI], cs[DS_PHI_D_DOT] - eta_dot[0], method,
                  act_i, act_j, act_mu, work)
    cmd[UTAU2] = _flc(cp, L_THETA, theta_d - q[ITHETA], cs[DS_PHI_D_DOT + 1] - eta_dot[1], method,
                  act_i, act_j, act_mu, work)
    cmd[UTAU3] = _flc(cp, L_PSI, ref[REF_POS + RV_PSI] - q[IPSI],
                      ref[REF_VEL + RV_PSI] - eta_dot[2], method, act_i, act_j, act_mu, work)
    cmd[UJ1] = _flc(cp, L_TH1, ref[REF_POS + RV_TH1] - q[ITH1], ref[REF_VEL + RV_TH1] - v[ITH1],
                  method, act_i, act_j, act_mu, work)
    cmd[UJ2] = _flc(cp, L_TH2, ref[REF_POS + RV_TH2] - q[ITH2], ref[REF_VEL + RV_TH2] - v[ITH2],
                  method, act_i, act_j, act_mu, work)
    cmd[C_PHI_D] = phi_d
    cmd[C_THETA_D] = theta_d


class DFLCController(CompiledController):
    """Direct fuzzy logic controller of Section sec:DFLC (see the module docstring).

    Parameters
    ----------
    params : SystemParams
        Nominal model (used only for the default thrust offset).
    dt : float
        Sample period [s].
    gains : DFLCGains, optional
    """

    name = "dflc"
    kernel = staticmethod(dflc_step)
    gains_type = DFLCGains

    def __init__(self, params: SystemParams, dt: float = 1.8e-3,
                 gains: DFLCGains | None = None) -> None:
        super().__init__(params, dt)
        self.gains = gains if gains is not None else DFLCGains()
        self.cparams = self.gains.to_array(self.dt, params)
        self.cstate = np.zeros(DF_NSTATE)

    def reset(self) -> None:
        """Forget the phi_d / theta_d differentiator."""
        self.cstate[:] = 0.0
