"""Fuzzy model reference learning control, FMRLC (thesis Section "Adaptive Fuzzy Logic
Control", after Layne and Passino).

Six adaptive loops replace ``FLC_z``, ``FLC_phi``, ``FLC_theta``, ``FLC_psi``,
``FLC_theta1``, ``FLC_theta2`` of the DFLC; ``FLC_x`` and ``FLC_y`` stay (they give
``theta_d``, ``phi_d``; :func:`quadmanip.control.dflc.xy_attitude_targets`).  Each
adaptive loop, for output ``y`` and reference ``r``:

1. **fuzzy controller**: ``u = g_u F(g_e e, g_c c)``, ``e = r - y``, ``c = r_dot -
   y_dot``; 11 triangular sets per input on [-1, 1]; 11x11 rules whose output sets
   are symmetric triangles of base 0.4 centred at ``b_ij``, learned from a prior (no
   thrust offset: the learned centres carry the weight); the thesis starts every
   centre at 0, the project's defaults start Z's at the nominal hover thrust and
   phi/theta's at the fuzzy inverse model's table (``docs/fuzzy.md``: never-learned
   rules at 0 lost held-out missions);
2. **reference model** ``y_m / r = 1 / (tau s + 1)`` (Eq. ref_model), discretised
   exactly at the sample period; ``y_e = y_m - y`` (Eq. ref_error) and its rate
   ``y_c = dy_m/dt - y_dot = (r - y_m) / tau - y_dot`` from the model's own
   derivative and the measured rate (decision: a difference quotient of ``y_e``
   amplifies measurement noise by 1/dt, which made learning on estimated states a
   random walk);
3. **fuzzy inverse model**: ``p = g_p FIM(g_ye y_e, g_yc y_c)`` with the 11x11 table
   of Table "rulebasefuzzyinverse" (the plants' input gains are all positive: more
   thrust or torque raises the output, so the table is used with its sign);
4. **knowledge-base modifier**: the centres of the rules active at the previous
   sample (Eq. learn_mech_mu, degree above ``mu_min``) move by ``p`` (Eq.
   learn_mech_bm);
5. **auto-tuning** (Eq. auto_tune): every ``T_a`` seconds ``g_e = 1 / max|e|`` and
   ``g_c = 1 / max|c|`` over the last window, capped at ``g_e_max``, ``g_c_max``;
   learning runs every sample, so it is faster than the tuning, as the thesis
   requires.

Pitfalls handled (documented decisions):

* the output gain ``g_u`` of each loop is its output universe, the actuator's
  authority (:mod:`quadmanip.control.authority`, ``docs/fuzzy.md``), unless given;
  centres are bounded to ``[-centre_bound, centre_bound]`` of it (default the whole
  universe) and, when ``g_u`` is given above the authority, to the authority: with a
  plant that does not respond they would drift without bound;
* the auto-tuned ``g_e``, ``g_c`` stay below the ceilings a rated-payload pick allows
  (``auto_tune_ceilings``): higher, a calm hold focuses the rule base so tightly that
  the pick lands on never-learned rules;
* learning is frozen, per loop, in the direction of a saturation seen at the
  previous sample: when the command the loop gave could not be produced (rotors:
  the nominal Omega^2 allocation of the controller's own model gives a different
  thrust or torque; joints: beyond the servo limit), a learning step that would push
  further into the saturation is skipped, one that leads out of it is kept (freezing
  both ways deadlocks the loop at a saturated start: zero thrust learned from zero);
* no derivative kick at the first sample: ``y_m`` starts at ``y``, ``y_c`` at 0, and
  ``c`` uses measured rates.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import njit
from pydantic import BaseModel, ConfigDict, Field, model_validator

from ..allocation._kernels import ROTOR_OMEGA, allocate
from ..params import SystemParams
from ..params.layout import P_TAU1_MAX, P_TAU2_MAX
from ..signals import C_PHI_D, C_THETA_D, REF_POS, REF_VEL, RV_PSI, RV_TH1, RV_TH2, RV_Z
from ..state import IPHI, IPSI, ITH1, ITH2, ITHETA, IZ, UJ1, UJ2, UT, UTAU1, UTAU2, UTAU3
from .authority import actuator_authority, auto_tune_ceilings
from .base import CompiledController
from .dflc import (
    DF_NPARAM,
    DFLC_DCM_GAINS,
    DFLCGains,
    apply_gain_set,
    attitude_rate_targets,
    step_prologue,
    xy_attitude_targets,
)
from .fuzzy import (
    COA,
    COG,
    FIM_CENTRES,
    FMRLC_HALF_WIDTH,
    FMRLC_N_SETS,
    MAX_ACTIVE,
    infer2_centres_kernel,
)

__all__ = ["FMRLC_GAIN_SETS", "FMRLCController", "FMRLCGains", "FMRLCLoop", "fmrlc_step"]

_LOOPS = ("z", "phi", "theta", "psi", "theta1", "theta2")
A_Z, A_PHI, A_THETA, A_PSI, A_TH1, A_TH2 = range(6)
N_LOOPS = 6
NC = FMRLC_N_SETS * FMRLC_N_SETS

# per-loop cparams (stride FP_STRIDE)
FP_GE0 = 0
FP_GC0 = 1
FP_GU = 2
FP_GYE = 3
FP_GYC = 4
FP_GP = 5
FP_TAU = 6
FP_TA = 7
FP_GE_MAX = 8
FP_GC_MAX = 9
FP_BOUND = 10
FP_C0 = 11  # prior of every rule's centre (fraction of g_u): the value before learning
FP_PRIOR = 12  # slope k of the PD prior: centre_ij += k clip(E_i + C_j, -1, 1)
FP_STRIDE = 13
# global cparams
FG_METHOD = 0
FG_DT = 1
FG_LEARN = 2
FG_BOUND = 3
FG_TAU_DIFF = 4
FG_MU_MIN = 5
FG_LOOPS = 8
FG_DFLC = FG_LOOPS + N_LOOPS * FP_STRIDE
FG_EINV = FG_DFLC + DF_NPARAM
FM_NPARAM = FG_EINV + 16

# per-loop cstate (stride FL_STRIDE)
FL_CENTRES = 0
FL_YM = NC
FL_YE_PREV = NC + 1
FL_NPREV = NC + 2
FL_PREV_I = NC + 3  # MAX_ACTIVE entries
FL_PREV_J = FL_PREV_I + MAX_ACTIVE
FL_GE = FL_PREV_J + MAX_ACTIVE
FL_GC = FL_GE + 1
FL_BLK_E = FL_GC + 1
FL_BLK_C = FL_BLK_E + 1
FL_BLK_T = FL_BLK_C + 1
FL_STRIDE = FL_BLK_T + 1
# global cstate
FS_PHI_D_PREV = 0
FS_PHI_D_DOT = 2
FS_STARTED = 4
FS_SATDIR = 5  # + loop: sign of (commanded - produced) at the previous sample, 0 if none
FS_LOOPS = FS_SATDIR + N_LOOPS
FM_NSTATE = FS_LOOPS + N_LOOPS * FL_STRIDE


class FMRLCLoop(BaseModel):
    """Gains of one adaptive loop (Table "FMRLC Parameters" names)."""

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)

    g_e: float = Field(gt=0, description="initial error gain g_e-initial")
    g_c: float = Field(gt=0, description="initial error-rate gain g_c-initial")
    g_u: float | None = Field(None, gt=0, description="output gain (N or N m); None: the "
                              "loop's output universe from the actuator authority "
                              "(quadmanip.control.authority)")
    g_ye: float = Field(gt=0, description="inverse-model error gain")
    g_yc: float = Field(gt=0, description="inverse-model error-rate gain")
    g_p: float = Field(ge=0, description="inverse-model output gain (learning rate)")
    tau: float = Field(gt=0, description="reference-model time constant tau_c [s]")
    T_a: float = Field(ge=0, description="auto-tuning window [s] (0: no auto-tuning)")
    g_e_max: float = Field(gt=0, description="cap of the auto-tuned g_e (never above the "
                           "rated-payload ceiling when FMRLCGains.bounded is true)")
    g_c_max: float = Field(gt=0, description="cap of the auto-tuned g_c (idem)")
    prior: float = Field(0.0, ge=0, le=1, description="slope k of the rule base before "
                         "learning, as a fraction of g_u: centre_ij = k clip(E_i + C_j, -1, "
                         "1) (0: the thesis's empty rule base)")


def _loop(g_e: float, g_c: float, g_u: float | None, g_ye: float, g_yc: float, g_p: float,
          tau: float, T_a: float, ge_max: float, gc_max: float,
          prior: float = 0.0) -> FMRLCLoop:
    return FMRLCLoop(g_e=g_e, g_c=g_c, g_u=g_u, g_ye=g_ye, g_yc=g_yc, g_p=g_p, tau=tau,
                     T_a=T_a, g_e_max=ge_max, g_c_max=gc_max, prior=prior)


#: Table "FMRLC Parameters" of the thesis, per loop (caps not given there: 10x initial).
THESIS_FMRLC_LOOPS: dict[str, FMRLCLoop] = {
    "z": _loop(1 / 5, 1 / 10, 16.5, 1 / 60, 1 / 15, 3.0, 0.03, 0.1, 2.0, 1.0),
    "phi": _loop(2, 1, 0.93, 1 / 0.1, 1 / 0.1, 0.0029, 0.01, 0.05, 20.0, 10.0),
    "theta": _loop(2, 1, 0.93, 1 / 0.1, 1 / 0.1, 0.0029, 0.01, 0.05, 20.0, 10.0),
    "psi": _loop(1 / 3, 1 / 30, 0.19, 1 / 0.1, 1 / 0.1, 0.0019, 0.01, 0.05, 10 / 3, 1 / 3),
    "theta1": _loop(1 / 60, 1 / 1000, 0.63, 1 / 2, 1 / 2, 0.0063, 0.1, 0.1, 1 / 6, 1 / 100),
    "theta2": _loop(1 / 60, 1 / 1000, 0.32, 1 / 1.5, 1 / 1.5, 9.6e-4, 0.1, 0.1, 1 / 6, 1 / 100),
}


#: The project's defaults: output gains ``g_u = None`` (the output universes from the
#: actuator authority, :mod:`quadmanip.control.authority`); the other gains are the best
#: trial of ``quadmanip tune --controller fmrlc --missions 20 --held-out 20 --seed 0
#: --trials 30`` (training missions 0/0-19, held-out 0/20-39; rounded to 4 significant
#: digits; objective, figures and the search space in ``docs/results.md``, "Tuned gains").
#: The joint caps 40 / 1 sit above the rated-payload ceilings, which then apply.
PROJECT_FMRLC_LOOPS: dict[str, FMRLCLoop] = {
    "z": _loop(0.2, 0.1, None, 0.02908, 0.02908, 1.127, 0.03, 0.1, 2.0, 1.0),
    "phi": _loop(4.945, 1.925, None, 17.52, 5.396, 0.03895, 0.01, 0.05, 4.945, 1.925,
                 prior=1.0),
    "theta": _loop(4.945, 1.925, None, 17.52, 5.396, 0.03895, 0.01, 0.05, 4.945, 1.925,
                   prior=1.0),
    "psi": _loop(1 / 3, 1 / 30, None, 1 / 0.1, 1 / 0.1, 0.00114, 0.01, 0.05, 10 / 3, 1 / 3),
    "theta1": _loop(11.92, 0.2916, None, 20.0, 4.0, 0.05217, 0.1, 0.1, 40.0, 1.0),
    "theta2": _loop(11.92, 0.2916, None, 20.0, 4.0, 0.05217, 0.1, 0.1, 40.0, 1.0),
}
#: The FMRLC's X/Y loops (the DFLC's ``FLC_x``, ``FLC_y``), from the same tuning.
PROJECT_FMRLC_XY: tuple[float, float] = (13.38, 27.01)

#: Named gain sets (``[gains] set = "..."``; keys given beside it override it):
#: ``"project"`` (the defaults), ``"thesis"`` (Table "FMRLC Parameters" as printed,
#: its output gains and unbounded auto-tuning) and ``"dcm"`` (on estimates: chosen by
#: a scenario with ``estimator = "dcm"``).
FMRLC_GAIN_SETS: dict[str, dict[str, object]] = {
    "project": {},
    "thesis": {**THESIS_FMRLC_LOOPS, "bounded": False, "hover_prior": False},
    "dcm": {"xy": DFLC_DCM_GAINS},
}


class FMRLCGains(BaseModel):
    """All FMRLC gains: six adaptive loops, the kept DFLC X/Y loops, options.

    Defaults: :data:`PROJECT_FMRLC_LOOPS`; :data:`THESIS_FMRLC_LOOPS` holds Table
    "FMRLC Parameters" (``FMRLCGains(set="thesis")``).  With ``bounded`` (default)
    each loop's learned centres stay within its actuator's authority (``centre_bound``
    times the universe, at most the authority when ``g_u`` is given above it) and the
    auto-tuned input gains stay below the rated-payload ceilings of
    :func:`quadmanip.control.authority.auto_tune_ceilings` (``docs/fuzzy.md``).
    """

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)

    z: FMRLCLoop = PROJECT_FMRLC_LOOPS["z"]
    phi: FMRLCLoop = PROJECT_FMRLC_LOOPS["phi"]
    theta: FMRLCLoop = PROJECT_FMRLC_LOOPS["theta"]
    psi: FMRLCLoop = PROJECT_FMRLC_LOOPS["psi"]
    theta1: FMRLCLoop = PROJECT_FMRLC_LOOPS["theta1"]
    theta2: FMRLCLoop = PROJECT_FMRLC_LOOPS["theta2"]
    xy: DFLCGains = Field(default_factory=lambda: DFLCGains(x=PROJECT_FMRLC_XY,
                                                            y=PROJECT_FMRLC_XY),
                          description="DFLC gains; only x, y, tau_diff, tilt_max are used")
    method: str = Field("cog", pattern="^(cog|coa)$", description="defuzzification")
    learn: bool = Field(True, description="learning on (False: a fixed fuzzy controller)")
    centre_bound: float = Field(1.0, gt=0, description="bound of the learned centres, as a "
                                "fraction of the output universe")
    mu_min: float = Field(1e-9, ge=0, description="degree above which a rule is active")
    hover_prior: bool = Field(True, description="the Z loop's rules start at the nominal "
                              "hover thrust (False: at zero thrust, the thesis's empty "
                              "rule base)")
    bounded: bool = Field(True, description="centres within the actuator authority and "
                          "auto-tuned input gains below the rated-payload ceilings")

    @model_validator(mode="before")
    @classmethod
    def _named_set(cls, data: Any) -> Any:
        return apply_gain_set(data, FMRLC_GAIN_SETS)

    def to_array(self, dt: float, params: SystemParams, Einv: np.ndarray) -> np.ndarray:
        """The kernel's ``cparams`` vector (FM_NPARAM,)."""
        auth = actuator_authority(params)
        c = np.zeros(FM_NPARAM)
        c[FG_METHOD] = COG if self.method == "cog" else COA
        c[FG_DT] = dt
        c[FG_LEARN] = 1.0 if self.learn else 0.0
        c[FG_BOUND] = self.centre_bound
        c[FG_TAU_DIFF] = self.xy.tau_diff
        c[FG_MU_MIN] = self.mu_min
        for i, name in enumerate(_LOOPS):
            lp: FMRLCLoop = getattr(self, name)
            b = FG_LOOPS + i * FP_STRIDE
            universe = auth.output_universe(name)
            g_u = lp.g_u if lp.g_u is not None else universe
            ge_max, gc_max, bound = lp.g_e_max, lp.g_c_max, self.centre_bound
            if self.bounded:
                ge_ceil, gc_ceil = auto_tune_ceilings(params, name, lp.T_a, auth)
                ge_max, gc_max = min(ge_max, ge_ceil), min(gc_max, gc_ceil)
                bound = min(bound, universe / g_u)
            c[b + FP_GE0], c[b + FP_GC0], c[b + FP_GU] = lp.g_e, lp.g_c, g_u
            c[b + FP_GYE], c[b + FP_GYC], c[b + FP_GP] = lp.g_ye, lp.g_yc, lp.g_p
            c[b + FP_TAU], c[b + FP_TA] = lp.tau, lp.T_a
            c[b + FP_GE_MAX], c[b + FP_GC_MAX] = ge_max, gc_max
            c[b + FP_BOUND] = bound
            c[b + FP_PRIOR] = lp.prior
            if name == "z" and self.hover_prior:
                c[b + FP_C0] = min(bound, params.total_mass * params.environment.g / g_u)
        c[FG_DFLC:FG_DFLC + DF_NPARAM] = self.xy.to_array(dt, params)
        c[FG_EINV:FG_EINV + 16] = Einv.ravel()
        return c


@njit(cache=True, error_model="numpy", _nrt=False)
def _adaptive_loop(cp, cs, loop, r, r_dot, y, y_dot, learn, method, act_i, act_j, act_mu,
                   work):
    """One adaptive loop; returns the actuator command ``u``."""
    dt = cp[FG_DT]
    b = FG_LOOPS + loop * FP_STRIDE
    s = FS_LOOPS + loop * FL_STRIDE
    started = cs[FS_STARTED] != 0.0
    if not started:
        cs[s + FL_YM] = y
        cs[s + FL_YE_PREV] = 0.0
        cs[s + FL_NPREV] = 0.0
        cs[s + FL_GE] = cp[b + FP_GE0]
        cs[s + FL_GC] = cp[b + FP_GC0]
        cs[s + FL_BLK_E] = 0.0
        cs[s + FL_BLK_C] = 0.0
        cs[s + FL_BLK_T] = 0.0
        k_pd = cp[b + FP_PRIOR]
        bnd = cp[b + FP_BOUND]
        for i in range(FMRLC_N_SETS):
            for j in range(FMRLC_N_SETS):
                ec = FIM_CENTRES[i, j]  # clip(E_i + C_j, -1, 1), the inverse model's table
                v = cp[b + FP_C0] + k_pd * ec
                cs[s + FL_CENTRES + i * FMRLC_N_SETS + j] = -bnd if v < -bnd else (
                    bnd if v > bnd else v)
    # reference model, exact discretisation of 1 / (tau s + 1)
    a = 1.0 - math.exp(-dt / cp[b + FP_TAU])
    cs[s + FL_YM] += a * (r - cs[s + FL_YM])
    ye = cs[s + FL_YM] - y
    yc = (r - cs[s + FL_YM]) / cp[b + FP_TAU] - y_dot if started else 0.0
    cs[s + FL_YE_PREV] = ye
    centres = cs[s + FL_CENTRES:s + FL_CENTRES + NC].reshape((FMRLC_N_SETS, FMRLC_N_SETS))
    bound = cp[b + FP_BOUND]
    # learning: fuzzy inverse model, then shift the rules active at the previous sample
    n_prev = int(cs[s + FL_NPREV])
    if learn and n_prev > 0 and cp[b + FP_GP] > 0.0:
        p, _ = infer2_centres_kernel(cp[b + FP_GYE] * ye, -1.0, 1.0, cp[b + FP_GYC] * yc,
                                     -1.0, 1.0, FIM_CENTRES, FMRLC_HALF_WIDTH, method,
                                     -1.0, 1.0, act_i, act_j, act_mu, work)
        dp = cp[b + FP_GP] * p
        if dp * cs[FS_SATDIR + loop] > 0.0:
            dp = 0.0  # would push further into the saturation seen last sample
        for r_ in range(n_prev):
            i = int(cs[s + FL_PREV_I + r_])
            j = int(cs[s + FL_PREV_J + r_])
            v = centres[i, j] + dp
            centres[i, j] = -bound if v < -bound else (bound if v > bound else v)
    # auto-tuning of g_e, g_c over windows of T_a seconds
    e = r - y
    c = r_dot - y_dot
    if cp[b + FP_TA] > 0.0:
        if abs(e) > cs[s + FL_BLK_E]:
            cs[s + FL_BLK_E] = abs(e)
        if abs(c) > cs[s + FL_BLK_C]:
            cs[s + FL_BLK_C] = abs(c)
        cs[s + FL_BLK_T] += dt
        if cs[s + FL_BLK_T] >= cp[b + FP_TA] - 1e-12:
            me, mc = cs[s + FL_BLK_E], cs[s + FL_BLK_C]
            ge_max, gc_max = cp[b + FP_GE_MAX], cp[b + FP_GC_MAX]
            cs[s + FL_GE] = ge_max if me * ge_max <= 1.0 else 1.0 / me
            cs[s + FL_GC] = gc_max if mc * gc_max <= 1.0 else 1.0 / mc
            cs[s + FL_BLK_E] = 0.0
            cs[s + FL_BLK_C] = 0.0
            cs[s + FL_BLK_T] = 0.0
    # fuzzy controller; remember its active rules for the next sample's modifier
    u, n = infer2_centres_kernel(cs[s + FL_GE] * e, -1.0, 1.0, cs[s + FL_GC] * c, -1.0, 1.0,
                                 centres, FMRLC_HALF_WIDTH, method, -1.0, 1.0, act_i, act_j,
                                 act_mu, work)
    k = 0
    mu_min = cp[FG_MU_MIN]
    for r_ in range(n):
        if act_mu[r_] > mu_min:
            cs[s + FL_PREV_I + k] = act_i[r_]
            cs[s + FL_PREV_J + k] = act_j[r_]
            k += 1
    cs[s + FL_NPREV] = k
    return cp[b + FP_GU] * u


@njit(cache=True, error_model="numpy", _nrt=True)
def fmrlc_step(cp, cs, p, t, meas, ref, cmd):
    """One sample of the FMRLC (see the module docstring)."""
    method = int(cp[FG_METHOD])
    act_i, act_j, act_mu, work, q, v, eta_dot = step_prologue(meas)
    cpd = cp[FG_DFLC:FG_DFLC + DF_NPARAM]
    phi_d, theta_d = xy_attitude_targets(cpd, meas, ref, method, act_i, act_j, act_mu, work)
    started = cs[FS_STARTED] != 0.0
    attitude_rate_targets(cs, FS_PHI_D_PREV, FS_PHI_D_DOT, phi_d, theta_d, cp[FG_DT],
                          cp[FG_TAU_DIFF], started)
    learn = cp[FG_LEARN] != 0.0
    rot_ok = learn
    cmd[UT] = _adaptive_loop(cp, cs, A_Z, ref[REF_POS + RV_Z], ref[REF_VEL + RV_Z], q[IZ], v[IZ],
                            rot_ok, method, act_i, act_j, act_mu, work)
    cmd[UTAU1] = _adaptive_loop(cp, cs, A_PHI, phi_d, cs[FS_PHI_D_DOT], q[IPHI], eta_dot[0], rot_ok,
                            method, act_i, act_j, act_mu, work)
    cmd[UTAU2] = _adaptive_loop(cp, cs, A_THETA, theta_d, cs[FS_PHI_D_DOT + 1], q[ITHETA],
                                eta_dot[1], rot_ok, method, act_i, act_j, act_mu, work)
    cmd[UTAU3] = _adaptive_loop(cp, cs, A_PSI, ref[REF_POS + RV_PSI], ref[REF_VEL + RV_PSI],
                                q[IPSI], eta_dot[2], rot_ok, method, act_i, act_j, act_mu, work)
    cmd[UJ1] = _adaptive_loop(cp, cs, A_TH1, ref[REF_POS + RV_TH1], ref[REF_VEL + RV_TH1], q[ITH1],
                            v[ITH1], learn, method, act_i, act_j, act_mu, work)
    cmd[UJ2] = _adaptive_loop(cp, cs, A_TH2, ref[REF_POS + RV_TH2], ref[REF_VEL + RV_TH2], q[ITH2],
                            v[ITH2], learn, method, act_i, act_j, act_mu, work)
    cs[FS_STARTED] = 1.0
    # saturation of this command (nominal model), to freeze learning at the next sample
    Einv = cp[FG_EINV:FG_EINV + 16].reshape((4, 4))
    pwm = np.empty(4)
    produced = np.empty(4)
    unused = np.zeros(4)  # the PWM-mixer offset, not used by the Omega^2 allocation
    allocate(p, ROTOR_OMEGA, Einv, Einv, unused, cmd[UT:UTAU3 + 1], pwm, produced)
    for i in range(4):
        d = cmd[i] - produced[i]
        cs[FS_SATDIR + i] = 0.0 if abs(d) <= 1e-9 * (1.0 + abs(cmd[i])) else (
            1.0 if d > 0 else -1.0)
    for i, lim in ((4, p[P_TAU1_MAX]), (5, p[P_TAU2_MAX])):
        cs[FS_SATDIR + i] = 0.0 if abs(cmd[i]) <= lim else (1.0 if cmd[i] > 0 else -1.0)
    cmd[C_PHI_D] = phi_d
    cmd[C_THETA_D] = theta_d


class FMRLCController(CompiledController):
    """FMRLC of Section "Adaptive Fuzzy Logic Control" (see the module docstring).

    Parameters
    ----------
    params : SystemParams
        Nominal model (used only to detect actuator saturation).
    dt : float
        Sample period [s].
    gains : FMRLCGains, optional
    """

    name = "fmrlc"
    kernel = staticmethod(fmrlc_step)
    gains_type = FMRLCGains

    def __init__(self, params: SystemParams, dt: float = 1.8e-3,
                 gains: FMRLCGains | None = None) -> None:
        from ..allocation import OmegaMixer

        super().__init__(params, dt)
        self.gains = gains if gains is not None else FMRLCGains()
        self.cparams = self.gains.to_array(self.dt, params, OmegaMixer(params).G)
        self.cstate = np.zeros(FM_NSTATE)

    def reset(self) -> None:
        """Forget everything learned: centres back to zero, gains to their initial values."""
        self.cstate[:] = 0.0

    def centres(self, loop: str) -> np.ndarray:
        """The learned output centres (11, 11) of adaptive loop ``loop`` (a copy)."""
        i = _LOOPS.index(loop)
        s = FS_LOOPS + i * FL_STRIDE
        return self.cstate[s + FL_CENTRES:s + FL_CENTRES + NC].reshape(
            (FMRLC_N_SETS, FMRLC_N_SETS)).copy()
