"""DCM complementary attitude filter (Premerlani & Bizard; ArduPilot ``AP_AHRS_DCM``).

Thesis Chapter 3, "IMU Sensor Fusion": the direction cosine matrix is propagated
with the gyroscope, and two complementary (PI) loops remove its drift: roll and
pitch from the accelerometer's gravity direction, yaw from the magnetometer's
horizontal component.  The thesis gives no equations or gains (its flowchart
figure is missing); the algorithm follows W. Premerlani and P. Bizard,
"Direction Cosine Matrix IMU: Theory" (2009), as implemented in ArduPilot's
``AP_AHRS_DCM`` (``matrix_update``, ``normalize``, ``drift_correction``), with
these project decisions (documented in ``docs/estimation.md``):

* **Exact integration.**  ``R <- R exp([omega dt]x)`` (Rodrigues) instead of
  Premerlani's first-order ``R <- R (I + [omega dt]x)``: the first-order step has
  an error ~ (omega dt)^2/2 per step that renormalisation only partly removes,
  which at fast rotation roughly doubles the attitude error.
* **Renormalisation** (Premerlani Eqs. 18-21) is kept; with the exact map it only
  removes floating-point drift.
* **Errors.**  Roll/pitch: ``e_rp = a_b/|a_b| x z_b`` with ``z_b = R_ib^T e_z`` the
  estimated "up" in body axes (Premerlani Eq. 27 for a z-up frame).  Yaw: the
  magnetometer is rotated into {I}, its horizontal part compared with magnetic
  north (+y of the East-North-Up frame); the heading error angle
  ``atan2(m_x, m_y)`` (not its sine, so the loop also pulls back from 180 deg) acts
  about the inertial z axis only, ``e_yaw = angle * R_ib^T e_z``; the magnetometer
  therefore never tilts roll/pitch ("horizontal component").
* **Magnetic disturbance gate** (project addition): a magnetometer sample whose
  norm differs from a slow running mean by more than ``mag_norm_tolerance``
  (10 %) is ignored, so a nearby magnet or motor current does not drag the
  heading; the mean keeps adapting, so a lasting change is accepted after a few
  ``mag_reference_tau``.
* **Accelerometer weighting** (Premerlani Eq. 29): ``w = clip(1 - k |1 - |a|/g|, 0, 1)``:
  the gravity reference is trusted less while the vehicle accelerates.  Premerlani
  uses ``k = 2`` (ignored at |a| <= g/2 or >= 1.5 g); the default here is ``k = 1``,
  because on BROAD's fast-rotation trial ``k = 2`` discards too many samples.
* **PI correction**: ``omega = gyro + omega_I + omega_P``,
  ``omega_P = Kp_rp w e_rp + Kp_yaw e_yaw``,
  ``d omega_I/dt = Ki_rp w e_rp + Ki_yaw e_yaw``, clamped per axis at
  ``omega_i_limit``; the integrator is frozen above ``spin_rate_limit``
  (ArduPilot's ``SPIN_RATE_LIMIT``), where errors are dominated by the dynamics.

These are the ``thesis`` preset.  The ``robust`` preset (the default, issue 12;
:func:`_robust_update`) keeps the structure and changes what the loops are fed: the
specific force low-passed in the estimated inertial frame as the gravity reference
(no normalisation, no weighting), a rest detector with a fast bias estimate at rest
and a slow, bounded one in motion, and the magnetometer for heading only with
norm/dip disturbance rejection (after VQF, Laidig & Seel 2023).

State and gains are flat float64 arrays with the named offsets below, so the
simulator's compiled loop can call :func:`dcm_update` directly;
:func:`dcm_filter_step` is the one checked call per sample behind
:class:`~quadmanip.estimation.attitude.AttitudeFilter`.
"""

from __future__ import annotations

import functools
import math
from typing import Any, Literal

import numpy as np
from numba import njit
from pydantic import BaseModel, ConfigDict, ValidationError, model_validator

from .._fields import Real
from .._fields import unit_field as _g
from .._validate import validation_message
from ..errors import InputError
from ..rotations import so3_exp_coefficients, zyx_entries

# --------------------------------------------------------------------------- state layout
S_R = 0  #: R_ib, 9 entries row-major (body -> inertial ENU)
S_OMEGA_I = 9  #: integrator omega_I (3) [rad/s]; equals minus the estimated gyro bias
S_OMEGA_P = 12  #: last proportional correction omega_P (3) [rad/s]
S_OMEGA_B = 15  #: bias-corrected body rate gyro + omega_I (3) [rad/s] (for the controller)
S_ERR_RP = 18  #: last roll/pitch error vector (3), body axes [rad]
S_ERR_YAW = 21  #: last yaw error vector (3), body axes [rad]
S_ACC_W = 24  #: last accelerometer weight in [0, 1]
S_GYRO_LAST = 25  #: last finite gyro sample (3) [rad/s] (held over NaN dropouts)
S_INIT = 28  #: 1.0 once aligned
S_TIME = 29  #: integrated time since alignment [s]
S_MAG_REF = 30  #: reference magnetic field norm (slow running mean of |m|; 0 = unset)
S_MAG_W = 31  #: last magnetometer weight (1 used, 0 gated out; robust: gain fraction)
# robust preset only (see :func:`_robust_update`)
S_FLP = 32  #: low-passed specific force in the estimated inertial frame (3) [m/s^2]
S_REST_T = 35  #: time the rest conditions have held [s]
S_GYRO_LP = 36  #: low-passed gyro for rest detection (3) [rad/s]
S_ACC_LP = 39  #: low-passed accelerometer for rest detection (3) [m/s^2]
S_REST_MEAN = 42  #: running mean of the gyro over the current rest window (3) [rad/s]
S_BIAS_ANCHOR = 45  #: omega_I at the end of the last rest (3) [rad/s] (motion bound's centre)
S_REST = 48  #: 1.0 while rest is detected
S_MAG_DIP_REF = 49  #: reference dip angle [rad]
S_MAG_NORM_LP = 50  #: low-passed |m|
S_MAG_DIP_LP = 51  #: low-passed dip angle [rad]
S_MAG_UNDIST_T = 52  #: time the field has matched the reference [s]
S_MAG_DIST = 53  #: 1.0 while a magnetic disturbance is detected
S_MAG_REJECT_T = 54  #: time the magnetometer has been rejected (decays when undisturbed) [s]
S_MAG_CAND_NORM = 55  #: candidate new field norm
S_MAG_CAND_DIP = 56  #: candidate new field dip [rad]
S_MAG_CAND_T = 57  #: time the candidate field has been stable while rotating [s]
S_REST_DEV_G = 58  #: low-passed squared deviation of the gyro from its low-pass [rad^2/s^2]
S_REST_DEV_A = 59  #: low-passed squared deviation of the accelerometer [m^2/s^4]
S_REST_SEEN = 60  #: 1.0 once a rest has given a bias estimate (the motion bound applies)
NS = 61  #: length of the DCM state vector

# --------------------------------------------------------------------------- gains layout
G_KP_RP = 0  #: proportional gain, accelerometer (roll/pitch) [rad/s per rad]
G_KI_RP = 1  #: integral gain, accelerometer [rad/s^2 per rad]
G_KP_YAW = 2  #: proportional gain, magnetometer (yaw) [rad/s per rad]
G_KI_YAW = 3  #: integral gain, magnetometer [rad/s^2 per rad]
G_GRAVITY = 4  #: gravity magnitude the accelerometer norm is compared with [m/s^2]
G_ACC_SLOPE = 5  #: slope k of the accelerometer weight w = 1 - k |1 - |a|/g| [-]
G_I_LIMIT = 6  #: clamp of each omega_I component [rad/s]
G_SPIN_LIMIT = 7  #: integrator frozen above this |gyro| [rad/s]
G_MAG_MIN_H = 8  #: yaw correction skipped when |m_horizontal| < this * |m| [-]
G_FIRST_ORDER = 9  #: 1.0: Premerlani's first-order update (comparison only); 0.0: exact map
G_MAG_TOL = 10  #: magnetometer gated out when | |m|/ref - 1 | exceeds this [-]
G_MAG_REF_TAU = 11  #: time constant of the reference norm's running mean [s]
G_ROBUST = 12  #: 1.0: the robust preset's kernel (:func:`_robust_update`); 0.0: thesis
G_TAU_ACC = 13  #: low-pass time constant of the inertial specific force [s]
G_REST_GYR = 14  #: rest threshold on the gyro (LP magnitude and deviation) [rad/s]
G_REST_ACC = 15  #: rest threshold on the accelerometer's deviation from its LP [m/s^2]
G_REST_MIN_T = 16  #: rest declared after the conditions held this long [s]
G_REST_TAU = 17  #: low-pass time constant of the rest detector [s]
G_REST_BIAS_TAU = 18  #: longest averaging window of the rest bias estimate [s]
G_BIAS_MOTION = 19  #: per-axis bound of the bias change learned in motion [rad/s]
G_MAG_DIP_TOL = 20  #: magnetometer rejected when its dip differs by more than this [rad]
G_MAG_REJECT_T = 21  #: longest rejection at full effect (heading on gyro only) [s]
G_MAG_REJECT_FACTOR = 22  #: yaw gain divided by this after the rejection time [-]
G_MAG_NEW_T = 23  #: a new stable field is accepted after this long while rotating [s]
G_MAG_NEW_GYR = 24  #: rotation rate above which the new-field timer counts [rad/s]
G_MAG_CUR_TAU = 25  #: low-pass time constant of the field's norm and dip [s]
G_MAG_UNDIST_T = 26  #: the field must match this long before it counts as undisturbed [s]
G_REST_RATE = 27  #: after the first rest: rest needs |gyro_lp - bias estimate| below this [rad/s]
NG = 28  #: length of the gains vector




#: The robust preset's tuned gains (``tools/tune_attitude.py``; ``docs/estimation.md``).
ROBUST_TUNED: dict[str, float] = {"kp_rp": 0.46, "ki_rp": 1e-4, "kp_yaw": 0.067, "tau_acc": 3.0,
                                  "bias_motion_limit": math.radians(0.022)}

#: Gains of each preset that differ from the field defaults (which are the robust
#: preset's).  ``thesis``: the DCM as first built for the thesis (Premerlani & Bizard with
#: |a| weighting, gravity from the raw accelerometer, heading into the bias integrator),
#: hand-tuned on BROAD trials 02 and 07.  ``robust``: chosen by ``tools/tune_attitude.py``
#: (``docs/estimation.md``, "Tuning").
PRESETS: dict[str, dict[str, Any]] = {
    "thesis": {"kp_rp": 0.1, "ki_rp": 0.005, "kp_yaw": 0.2, "ki_yaw": 0.003,
               "acc_weight_slope": 1.0, "mag_reference_tau": 120.0},
    "robust": {},
}
PRESET_NAMES: tuple[str, ...] = tuple(PRESETS)
DEFAULT_PRESET = "robust"


class DcmGains(BaseModel):
    """Gains of the DCM complementary filter (frozen, validated).

    ``preset`` picks the kernel and the defaults of the gains not given:
    ``"robust"`` (default; :func:`_robust_update`) or ``"thesis"`` (the original
    Premerlani & Bizard loop, :data:`PRESETS`).  Gains given explicitly override
    the preset's.  The robust defaults were chosen by ``tools/tune_attitude.py``
    over the shared BROAD trials and simulated MultiWii sensors (objective and
    held-out results in ``docs/estimation.md``).  ArduPilot's defaults for
    comparison: ``AHRS_RP_P = AHRS_YAW_P = 0.2``, ``Ki = 0.0087``, ``Ki_yaw = 0.01``.
    """

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)

    preset: Literal["thesis", "robust"] = _g(
        DEFAULT_PRESET, unit="-", source="issue 12; docs/estimation.md",
        description="filter variant: 'robust' (low-passed inertial gravity reference, rest "
                    "bias, magnetometer disturbance rejection) or 'thesis' (the original DCM)")
    kp_rp: Real = _g(ROBUST_TUNED["kp_rp"], unit="rad/s per rad", ge=0, le=100,
                      source="tools/tune_attitude.py (thesis: 0.1, hand-tuned on BROAD 02, 07)",
                      description="proportional gain of the accelerometer (roll/pitch) loop")
    ki_rp: Real = _g(ROBUST_TUNED["ki_rp"], unit="rad/s^2 per rad", ge=0, le=100,
                      source="tools/tune_attitude.py (thesis: 0.005)",
                      description="integral gain of the accelerometer loop (gyro bias; robust: "
                                  "in motion only, bounded by bias_motion_limit)")
    kp_yaw: Real = _g(ROBUST_TUNED["kp_yaw"], unit="rad/s per rad", ge=0, le=100,
                       source="tools/tune_attitude.py (thesis: 0.2)",
                       description="proportional gain of the magnetometer (yaw) loop")
    ki_yaw: Real = _g(0.0, unit="rad/s^2 per rad", ge=0, le=100,
                       source="robust: 0, a heading error must not become bias (thesis: 0.003)",
                       description="integral gain of the magnetometer loop (z gyro bias)")
    gravity: Real = _g(9.80665, unit="m/s^2", gt=0, le=100, source="standard gravity (CGPM 1901)",
                        description="reference norm of the accelerometer at rest")
    acc_weight_slope: Real = _g(0.0, unit="-", ge=0, le=100,
                                 source="robust: 0, weighting drops the high-g half of a "
                                        "reversal and tilts the reference (issue 12); thesis: 1 "
                                        "(Premerlani & Bizard 2009, Eq. 29 use 2)",
                                 description="slope of the accelerometer weight versus |1 - |a|/g|")
    omega_i_limit: Real = _g(math.radians(10.0), unit="rad/s", gt=0, le=10,
                              source="assumed (covers ITG3205 residual bias after calibration)",
                              description="per-axis clamp of the integral (bias) term")
    spin_rate_limit: Real = _g(math.radians(500.0), unit="rad/s", gt=0, le=100,
                                source="assumed (ArduPilot SPIN_RATE_LIMIT is 20 deg/s)",
                                description="integrator frozen while |gyro| exceeds this")
    mag_min_horizontal: Real = _g(0.05, unit="-", ge=0, lt=1, source="assumed",
                                   description="skip yaw correction if |m_h|/|m| is below this")
    mag_norm_tolerance: Real = _g(0.1, unit="-", gt=0, le=1e6,
                                   source="VQF magNormTh; BROAD's undisturbed trials stay within "
                                          "~9 % (99th percentile)",
                                   description="reject magnetometer samples whose norm differs "
                                               "from the reference by more than this fraction")
    mag_reference_tau: Real = _g(20.0, unit="s", gt=0, le=1e6,
                                  source="VQF magRefTau (thesis: 120, assumed)",
                                  description="time constant of the reference norm (and dip) "
                                              "while the field is undisturbed")
    first_order: bool = _g(False, unit="-", source="Premerlani & Bizard 2009, Eq. 17",
                           description="integrate with the first-order update R (I + [w dt]x) "
                                       "instead of the exact exponential map (comparison only)")
    # ---- robust preset only
    tau_acc: Real = _g(ROBUST_TUNED["tau_acc"], unit="s", gt=0, le=1000,
                        source="tools/tune_attitude.py (VQF tauAcc = 3 s)",
                        description="low-pass time constant of the specific force in the "
                                    "estimated inertial frame (the gravity reference)")
    rest_gyro_threshold: Real = _g(math.radians(2.0), unit="rad/s", gt=0, le=10,
                                    source="VQF restThGyr (2 deg/s)",
                                    description="rest: low-passed gyro and its deviation below "
                                                "this")
    rest_acc_threshold: Real = _g(0.5, unit="m/s^2", gt=0, le=100,
                                   source="VQF restThAcc",
                                   description="rest: accelerometer deviation from its low-pass "
                                               "below this")
    rest_min_time: Real = _g(1.5, unit="s", ge=0, le=1000, source="VQF restMinT",
                              description="rest declared after the conditions held this long")
    rest_filter_tau: Real = _g(0.5, unit="s", gt=0, le=100, source="VQF restFilterTau",
                                description="low-pass time constant of the rest detector")
    rest_bias_tau: Real = _g(10.0, unit="s", gt=0, le=1e4,
                              source="assumed: a 10 s mean has 0.007 deg/s noise at the "
                                     "ITG3205's 0.03 deg/s/rtHz",
                              description="at rest the bias is the gyro's mean since the rest "
                                          "window opened, at most this long (then exponential)")
    bias_motion_limit: Real = _g(ROBUST_TUNED["bias_motion_limit"], unit="rad/s", ge=0, le=10,
                                  source="tools/tune_attitude.py",
                                  description="in motion the bias may move at most this far "
                                              "(per axis) from its value at the last rest")
    mag_dip_tolerance: Real = _g(math.radians(10.0), unit="rad", gt=0, le=math.pi,
                                  source="VQF magDipTh (10 deg)",
                                  description="reject magnetometer samples whose dip differs "
                                              "from the reference by more than this")
    mag_reject_time: Real = _g(60.0, unit="s", ge=0, le=1e6, source="VQF magMaxRejectionTime",
                                description="longest rejection during which heading is "
                                            "gyro-only; then the magnetometer is used at reduced "
                                            "gain (recovery)")
    mag_reject_factor: Real = _g(2.0, unit="-", ge=1, le=1e6,
                                  source="VQF magRejectionFactor",
                                  description="yaw gain divisor once rejected longer than "
                                              "mag_reject_time; the rejection timer decays this "
                                              "many times faster than it grows")
    mag_new_time: Real = _g(20.0, unit="s", ge=0, le=1e6, source="VQF magNewTime",
                             description="a changed field that stays stable this long (while "
                                         "rotating) becomes the new reference")
    mag_new_min_gyro: Real = _g(math.radians(20.0), unit="rad/s", ge=0, le=100,
                                 source="VQF magNewMinGyr (20 deg/s)",
                                 description="the new-field timer counts only while rotating "
                                             "faster than this")
    mag_current_tau: Real = _g(0.05, unit="s", gt=0, le=100, source="VQF magCurrentTau",
                                description="low-pass time constant of the field norm and dip")
    rest_rate_limit: Real = _g(math.radians(0.45), unit="rad/s", gt=0, le=10,
                                source="docs/estimation.md, 'Rest in flight': 4x the 99.9th "
                                       "percentile of the statistic at rest on the tuning set",
                                description="once a rest has given a bias estimate, a later rest "
                                            "also needs the bias-corrected low-passed rate "
                                            "|gyro_lp + omega_I| below this (a slow rotation, "
                                            "e.g. a controller holding a biased estimate, is "
                                            "not taken for rest)")
    mag_undisturbed_time: Real = _g(0.5, unit="s", ge=0, le=1e6,
                                     source="VQF magMinUndisturbedTime",
                                     description="the field must match the reference this long "
                                                 "before the magnetometer is used again")

    @model_validator(mode="before")
    @classmethod
    def _preset_defaults(cls, data: Any) -> Any:
        """Fill the gains not given from the chosen preset's table."""
        if isinstance(data, dict):
            preset = data.get("preset", DEFAULT_PRESET)
            if isinstance(preset, str) and preset in PRESETS:
                return {**PRESETS[preset], **data}
        return data

    def to_array(self) -> np.ndarray:
        """The flat gains vector (layout ``G_*``) the kernels read."""
        g = np.empty(NG)
        g[G_KP_RP] = self.kp_rp
        g[G_KI_RP] = self.ki_rp
        g[G_KP_YAW] = self.kp_yaw
        g[G_KI_YAW] = self.ki_yaw
        g[G_GRAVITY] = self.gravity
        g[G_ACC_SLOPE] = self.acc_weight_slope
        g[G_I_LIMIT] = self.omega_i_limit
        g[G_SPIN_LIMIT] = self.spin_rate_limit
        g[G_MAG_MIN_H] = self.mag_min_horizontal
        g[G_FIRST_ORDER] = 1.0 if self.first_order else 0.0
        g[G_MAG_TOL] = self.mag_norm_tolerance
        g[G_MAG_REF_TAU] = self.mag_reference_tau
        g[G_ROBUST] = 1.0 if self.preset == "robust" else 0.0
        g[G_TAU_ACC] = self.tau_acc
        g[G_REST_GYR] = self.rest_gyro_threshold
        g[G_REST_ACC] = self.rest_acc_threshold
        g[G_REST_MIN_T] = self.rest_min_time
        g[G_REST_TAU] = self.rest_filter_tau
        g[G_REST_BIAS_TAU] = self.rest_bias_tau
        g[G_BIAS_MOTION] = self.bias_motion_limit
        g[G_MAG_DIP_TOL] = self.mag_dip_tolerance
        g[G_MAG_REJECT_T] = self.mag_reject_time
        g[G_MAG_REJECT_FACTOR] = self.mag_reject_factor
        g[G_MAG_NEW_T] = self.mag_new_time
        g[G_MAG_NEW_GYR] = self.mag_new_min_gyro
        g[G_MAG_CUR_TAU] = self.mag_current_tau
        g[G_MAG_UNDIST_T] = self.mag_undisturbed_time
        g[G_REST_RATE] = self.rest_rate_limit
        return g


def make_gains(**gains: Any) -> DcmGains:
    """Build :class:`DcmGains`, turning validation errors into one-line :class:`InputError`."""
    try:
        return DcmGains(**gains)
    except ValidationError as exc:
        raise InputError(validation_message(exc, prefix="gains.")) from None


def new_state() -> np.ndarray:
    """A zeroed, not yet aligned DCM state vector (``NS`` float64)."""
    s = np.zeros(NS)
    s[S_R + 0] = s[S_R + 4] = s[S_R + 8] = 1.0
    return s


# --------------------------------------------------------------------------- kernels
@njit(cache=True, error_model="numpy", _nrt=False)
def dcm_align(state: np.ndarray, accel_b: np.ndarray, mag_b: np.ndarray, use_mag: bool) -> bool:
    """Initial attitude from one accelerometer (+ magnetometer) sample; returns success.

    Rows of ``R_ib`` are the inertial axes in body coordinates: up = a/|a|,
    east = north_h x up, north = up x east.  Without a usable magnetometer the
    heading is set to psi = 0 (body x towards east).
    """
    ax = accel_b[0]
    ay = accel_b[1]
    az = accel_b[2]
    an = math.sqrt(ax * ax + ay * ay + az * az)
    if not (an > 0.0) or not math.isfinite(an):
        return False
    ux = ax / an
    uy = ay / an
    uz = az / an
    done = False
    if use_mag:
        mx = mag_b[0]
        my = mag_b[1]
        mz = mag_b[2]
        if math.isfinite(mx) and math.isfinite(my) and math.isfinite(mz):
            # east = m x up (north_h x up = m x up since the vertical part drops out)
            ex = my * uz - mz * uy
            ey = mz * ux - mx * uz
            ez = mx * uy - my * ux
            en = math.sqrt(ex * ex + ey * ey + ez * ez)
            mn = math.sqrt(mx * mx + my * my + mz * mz)
            if en > 1e-6 * mn and en > 0.0:
                ex /= en
                ey /= en
                ez /= en
                nx = uy * ez - uz * ey
                ny = uz * ex - ux * ez
                nz = ux * ey - uy * ex
                state[S_R + 0] = ex
                state[S_R + 1] = ey
                state[S_R + 2] = ez
                state[S_R + 3] = nx
                state[S_R + 4] = ny
                state[S_R + 5] = nz
                done = True
    if not done:
        phi = math.atan2(ay, az)
        theta = math.atan2(-ax, math.sqrt(ay * ay + az * az))
        # R_ib with psi = 0: its first two rows
        e = zyx_entries(phi, theta, 0.0)
        for i in range(6):
            state[S_R + i] = e[i]
    state[S_R + 6] = ux
    state[S_R + 7] = uy
    state[S_R + 8] = uz
    for k in range(3):
        state[S_OMEGA_I + k] = 0.0
        state[S_OMEGA_P + k] = 0.0
        state[S_GYRO_LAST + k] = 0.0
    state[S_INIT] = 1.0
    state[S_TIME] = 0.0
    state[S_MAG_REF] = 0.0
    # robust preset: the low-passed inertial specific force starts at the aligned one,
    # the rest detector empty, the field references at this sample's norm and dip
    state[S_FLP + 0] = 0.0
    state[S_FLP + 1] = 0.0
    state[S_FLP + 2] = an
    for k in range(3):
        state[S_GYRO_LP + k] = 0.0
        state[S_ACC_LP + k] = accel_b[k]
        state[S_REST_MEAN + k] = 0.0
        state[S_BIAS_ANCHOR + k] = 0.0
    state[S_REST_T] = 0.0
    state[S_REST] = 0.0
    state[S_REST_DEV_G] = 0.0
    state[S_REST_DEV_A] = 0.0
    state[S_REST_SEEN] = 0.0
    state[S_MAG_DIST] = 0.0
    state[S_MAG_UNDIST_T] = 0.0
    state[S_MAG_REJECT_T] = 0.0
    state[S_MAG_CAND_T] = 0.0
    if done:
        mn = math.sqrt(mag_b[0] ** 2 + mag_b[1] ** 2 + mag_b[2] ** 2)
        # dip: angle of the field below the horizontal (up = row 2 of R_ib in body axes)
        dip = -math.asin(max(-1.0, min(1.0, (ux * mag_b[0] + uy * mag_b[1] + uz * mag_b[2])
                                       / mn)))
        state[S_MAG_REF] = mn
        state[S_MAG_DIP_REF] = dip
        state[S_MAG_NORM_LP] = mn
        state[S_MAG_DIP_LP] = dip
        state[S_MAG_CAND_NORM] = mn
        state[S_MAG_CAND_DIP] = dip
    return True


@njit(cache=True, error_model="numpy", _nrt=False)
def _r_entries(state: np.ndarray) -> tuple[float, float, float, float, float, float, float,
                                            float, float]:
    """The nine entries of ``R_ib``, row-major."""
    return (state[S_R + 0], state[S_R + 1], state[S_R + 2], state[S_R + 3], state[S_R + 4],
            state[S_R + 5], state[S_R + 6], state[S_R + 7], state[S_R + 8])


@njit(cache=True, error_model="numpy", _nrt=False)
def _held_gyro(state: np.ndarray, gyro_b: np.ndarray) -> tuple[float, float, float]:
    """The gyro sample; a non-finite one (a dropout) is replaced by the last finite one."""
    gx = gyro_b[0]
    gy = gyro_b[1]
    gz = gyro_b[2]
    if not (math.isfinite(gx) and math.isfinite(gy) and math.isfinite(gz)):
        return state[S_GYRO_LAST + 0], state[S_GYRO_LAST + 1], state[S_GYRO_LAST + 2]
    state[S_GYRO_LAST + 0] = gx
    state[S_GYRO_LAST + 1] = gy
    state[S_GYRO_LAST + 2] = gz
    return gx, gy, gz


@njit(cache=True, error_model="numpy", _nrt=False)
def _apply_correction(state: np.ndarray, gains: np.ndarray, gx: float, gy: float, gz: float,
                      px: float, py: float, pz: float, dt: float) -> None:
    """Both presets' last stage: ``omega_B = gyro + omega_I`` (the integrator already
    updated), ``R <- R exp([(omega_B + omega_P) dt]x)``, record omega_P, omega_B, time."""
    obx = gx + state[S_OMEGA_I + 0]
    oby = gy + state[S_OMEGA_I + 1]
    obz = gz + state[S_OMEGA_I + 2]
    _rotate_body(state, (obx + px) * dt, (oby + py) * dt, (obz + pz) * dt,
                 gains[G_FIRST_ORDER] != 0.0)
    state[S_OMEGA_P + 0] = px
    state[S_OMEGA_P + 1] = py
    state[S_OMEGA_P + 2] = pz
    state[S_OMEGA_B + 0] = obx
    state[S_OMEGA_B + 1] = oby
    state[S_OMEGA_B + 2] = obz
    state[S_TIME] += dt


@njit(cache=True, error_model="numpy", _nrt=False)
def _record_errors(state: np.ndarray, erx: float, ery: float, erz: float, eyx: float,
                   eyy: float, eyz: float, w: float) -> None:
    """Record the roll/pitch and yaw error vectors (body axes) and the accelerometer weight."""
    state[S_ERR_RP + 0] = erx
    state[S_ERR_RP + 1] = ery
    state[S_ERR_RP + 2] = erz
    state[S_ERR_YAW + 0] = eyx
    state[S_ERR_YAW + 1] = eyy
    state[S_ERR_YAW + 2] = eyz
    state[S_ACC_W] = w


@njit(cache=True, error_model="numpy", _nrt=False)
def _renormalize(state: np.ndarray) -> None:
    """Premerlani & Bizard Eqs. 18-21: orthogonalise rows 0, 1, rebuild row 2, rescale."""
    r0x = state[S_R + 0]
    r0y = state[S_R + 1]
    r0z = state[S_R + 2]
    r1x = state[S_R + 3]
    r1y = state[S_R + 4]
    r1z = state[S_R + 5]
    err = r0x * r1x + r0y * r1y + r0z * r1z
    t0x = r0x - 0.5 * err * r1x
    t0y = r0y - 0.5 * err * r1y
    t0z = r0z - 0.5 * err * r1z
    t1x = r1x - 0.5 * err * r0x
    t1y = r1y - 0.5 * err * r0y
    t1z = r1z - 0.5 * err * r0z
    t2x = t0y * t1z - t0z * t1y
    t2y = t0z * t1x - t0x * t1z
    t2z = t0x * t1y - t0y * t1x
    # Taylor rescaling 0.5 (3 - |t|^2) is exact to second order near |t| = 1; the
    # square root is used when the rows are far from unit length.
    n0 = t0x * t0x + t0y * t0y + t0z * t0z
    n1 = t1x * t1x + t1y * t1y + t1z * t1z
    n2 = t2x * t2x + t2y * t2y + t2z * t2z
    s0 = 0.5 * (3.0 - n0) if abs(n0 - 1.0) < 1e-3 else 1.0 / math.sqrt(n0)
    s1 = 0.5 * (3.0 - n1) if abs(n1 - 1.0) < 1e-3 else 1.0 / math.sqrt(n1)
    s2 = 0.5 * (3.0 - n2) if abs(n2 - 1.0) < 1e-3 else 1.0 / math.sqrt(n2)
    state[S_R + 0] = t0x * s0
    state[S_R + 1] = t0y * s0
    state[S_R + 2] = t0z * s0
    state[S_R + 3] = t1x * s1
    state[S_R + 4] = t1y * s1
    state[S_R + 5] = t1z * s1
    state[S_R + 6] = t2x * s2
    state[S_R + 7] = t2y * s2
    state[S_R + 8] = t2z * s2


@njit(cache=True, error_model="numpy", _nrt=False)
def _rotate_body(state: np.ndarray, wx: float, wy: float, wz: float, first_order: bool) -> None:
    """``R <- R exp([w]x)`` (Rodrigues), ``w`` the body-axes rotation vector [rad] of the step;
    first order: ``R (I + [w]x)``.  Renormalises (Premerlani & Bizard Eqs. 18-21)."""
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = _r_entries(state)
    th2 = wx * wx + wy * wy + wz * wz
    if first_order:
        a = 1.0
        b = 0.0
    else:
        a, b = so3_exp_coefficients(th2)
    e00 = 1.0 + b * (wx * wx - th2)
    e01 = -a * wz + b * wx * wy
    e02 = a * wy + b * wx * wz
    e10 = a * wz + b * wx * wy
    e11 = 1.0 + b * (wy * wy - th2)
    e12 = -a * wx + b * wy * wz
    e20 = -a * wy + b * wx * wz
    e21 = a * wx + b * wy * wz
    e22 = 1.0 + b * (wz * wz - th2)
    state[S_R + 0] = r00 * e00 + r01 * e10 + r02 * e20
    state[S_R + 1] = r00 * e01 + r01 * e11 + r02 * e21
    state[S_R + 2] = r00 * e02 + r01 * e12 + r02 * e22
    state[S_R + 3] = r10 * e00 + r11 * e10 + r12 * e20
    state[S_R + 4] = r10 * e01 + r11 * e11 + r12 * e21
    state[S_R + 5] = r10 * e02 + r11 * e12 + r12 * e22
    state[S_R + 6] = r20 * e00 + r21 * e10 + r22 * e20
    state[S_R + 7] = r20 * e01 + r21 * e11 + r22 * e21
    state[S_R + 8] = r20 * e02 + r21 * e12 + r22 * e22
    _renormalize(state)


@njit(cache=True, error_model="numpy", _nrt=False)
def _robust_update(
    state: np.ndarray,
    gains: np.ndarray,
    gyro_b: np.ndarray,
    accel_b: np.ndarray,
    mag_b: np.ndarray,
    use_mag: bool,
    dt: float,
    fx_i: float,
    fy_i: float,
    fz_i: float,
) -> None:
    """The robust preset's step (called by :func:`dcm_update_ref`; state already aligned).

    Same structure as the thesis's DCM (rotation-matrix state, exact update, PI
    correction); what changes is what the PI loops are fed (each decision and the
    measurement behind it in ``docs/estimation.md``; the rest detector and the
    magnetometer's rejection follow VQF, D. Laidig and T. Seel, "VQF: Highly accurate
    IMU orientation estimation with bias estimation and magnetic disturbance
    rejection", Information Fusion 91, 2023):

    1. *Gravity reference*: the specific force rotated into the estimated inertial
       frame, ``f_I = R_ib a_b`` (minus the known acceleration ``f_ref - g e_z``), is
       low-passed with ``tau_acc``; over a few seconds the vehicle's acceleration
       averages out and ``f_lp`` points along the estimate's "up".  No per-sample
       normalisation, no |a| weighting.  The correction rotation is also applied to
       ``f_lp`` (its samples were taken in the frame that is being corrected), which
       makes the loop a cascade of two first-order lags (poles ``-1/tau_acc`` and
       ``-kp_rp``) instead of a lightly damped second-order one.
    2. *Error*: ``e_I = angle(f_lp, e_z) * (f_lp x e_z)/|f_lp x e_z|`` (horizontal),
       in body axes ``e_rp = R_ib^T e_I``; ``omega_P = kp_rp e_rp + kp_yaw e_yaw``.
    3. *Bias*: at rest (VQF's detector: low-passed gyro and the low-passed squared
       deviation from it below ``rest_gyro_threshold``, the accelerometer's below
       ``rest_acc_threshold``, for ``rest_min_time``) the bias is the gyro's mean over
       the rest window (fast);
       in motion the integrator ``omega_I += ki_rp e_rp dt`` (accelerometer only) may
       move at most ``bias_motion_limit`` per axis from the last rest value, so it
       cannot absorb a lasting tilt (before the first rest only ``omega_i_limit``
       bounds it), and the heading error never enters it (unless ``ki_yaw`` is set).
    4. *Heading*: the magnetometer's horizontal part in the estimated frame gives a
       rotation about inertial z only.  A sample whose (low-passed) norm or dip
       leaves the reference by ``mag_norm_tolerance`` / ``mag_dip_tolerance`` is
       rejected (heading on the gyro alone) for at most ``mag_reject_time``, then
       used at ``kp_yaw / mag_reject_factor``; a new field stable for
       ``mag_new_time`` while rotating becomes the reference.
    """
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = _r_entries(state)

    # ---- gyro (NaN dropouts: hold the last sample)
    gx, gy, gz = _held_gyro(state, gyro_b)
    ax = accel_b[0]
    ay = accel_b[1]
    az = accel_b[2]
    acc_ok = math.isfinite(ax) and math.isfinite(ay) and math.isfinite(az)

    # ---- rest detection and the rest bias (VQF Sec. 3.3)
    if dt > 0.0:
        kr = dt / (gains[G_REST_TAU] + dt)
        state[S_GYRO_LP + 0] += kr * (gx - state[S_GYRO_LP + 0])
        state[S_GYRO_LP + 1] += kr * (gy - state[S_GYRO_LP + 1])
        state[S_GYRO_LP + 2] += kr * (gz - state[S_GYRO_LP + 2])
        if acc_ok:
            state[S_ACC_LP + 0] += kr * (ax - state[S_ACC_LP + 0])
            state[S_ACC_LP + 1] += kr * (ay - state[S_ACC_LP + 1])
            state[S_ACC_LP + 2] += kr * (az - state[S_ACC_LP + 2])
        lx = state[S_GYRO_LP + 0]
        ly = state[S_GYRO_LP + 1]
        lz = state[S_GYRO_LP + 2]
        thg = gains[G_REST_GYR]
        tha = gains[G_REST_ACC]
        # VQF compares each sample's squared deviation with the threshold; at the
        # ITG3205's 0.5 deg/s per-sample noise (556 Hz) a 3-axis deviation passes 2 deg/s
        # every ~2 s and rest was never declared: the deviation is low-passed too
        state[S_REST_DEV_G] += kr * ((gx - lx) ** 2 + (gy - ly) ** 2 + (gz - lz) ** 2
                                     - state[S_REST_DEV_G])
        if acc_ok:
            state[S_REST_DEV_A] += kr * ((ax - state[S_ACC_LP + 0]) ** 2
                                         + (ay - state[S_ACC_LP + 1]) ** 2
                                         + (az - state[S_ACC_LP + 2]) ** 2 - state[S_REST_DEV_A])
        dg = state[S_REST_DEV_G]
        da = state[S_REST_DEV_A]
        # once a rest has given a bias estimate, a later rest must also agree with it: a
        # rotation slower than rest_gyro_threshold (a rig creeping, a controller holding an
        # estimate that drifts with a bias error) is otherwise averaged into the "bias",
        # and the error then sustains itself (docs/estimation.md, "Rest in flight")
        still = True
        if state[S_REST_SEEN] != 0.0:
            cx = lx + state[S_OMEGA_I + 0]
            cy = ly + state[S_OMEGA_I + 1]
            cz = lz + state[S_OMEGA_I + 2]
            still = cx * cx + cy * cy + cz * cz < gains[G_REST_RATE] ** 2
        if (acc_ok and still and dg < thg * thg and da < tha * tha and abs(lx) < thg
                and abs(ly) < thg and abs(lz) < thg):
            state[S_REST_T] += dt
            km = dt / state[S_REST_T]
            kmin = dt / gains[G_REST_BIAS_TAU]
            if km < kmin:
                km = kmin
            state[S_REST_MEAN + 0] += km * (gx - state[S_REST_MEAN + 0])
            state[S_REST_MEAN + 1] += km * (gy - state[S_REST_MEAN + 1])
            state[S_REST_MEAN + 2] += km * (gz - state[S_REST_MEAN + 2])
        else:
            state[S_REST_T] = 0.0
    rest = state[S_REST_T] >= gains[G_REST_MIN_T] and state[S_REST_T] > 0.0
    state[S_REST] = 1.0 if rest else 0.0
    if rest:
        state[S_REST_SEEN] = 1.0
        lim = gains[G_I_LIMIT]
        for k in range(3):
            v = -state[S_REST_MEAN + k]
            v = min(max(v, -lim), lim)
            state[S_OMEGA_I + k] = v
            state[S_BIAS_ANCHOR + k] = v

    # ---- gravity reference: specific force low-passed in the estimated inertial frame
    erx = 0.0
    ery = 0.0
    fl0 = state[S_FLP + 0]
    fl1 = state[S_FLP + 1]
    fl2 = state[S_FLP + 2]
    if acc_ok and dt > 0.0:
        fix = r00 * ax + r01 * ay + r02 * az - fx_i
        fiy = r10 * ax + r11 * ay + r12 * az - fy_i
        fiz = r20 * ax + r21 * ay + r22 * az - (fz_i - gains[G_GRAVITY])
        ka = dt / (gains[G_TAU_ACC] + dt)
        fl0 += ka * (fix - fl0)
        fl1 += ka * (fiy - fl1)
        fl2 += ka * (fiz - fl2)
    hn = math.sqrt(fl0 * fl0 + fl1 * fl1)
    if hn > 0.0:
        # rotation taking f_lp onto +z: axis (f x e_z)/|.| = (fl1, -fl0, 0)/hn, angle atan2
        ang = math.atan2(hn, fl2)
        erx = ang * fl1 / hn
        ery = -ang * fl0 / hn
    # body axes: e_rp = R^T e_I
    ebx = r00 * erx + r10 * ery
    eby = r01 * erx + r11 * ery
    ebz = r02 * erx + r12 * ery

    # ---- heading from the magnetometer, with disturbance rejection
    ky = 0.0
    yaw_ang = 0.0
    state[S_MAG_W] = 0.0
    if use_mag:
        mx = mag_b[0]
        my = mag_b[1]
        mz = mag_b[2]
        mn = math.sqrt(mx * mx + my * my + mz * mz)
        if math.isfinite(mn) and mn > 0.0:
            mix = r00 * mx + r01 * my + r02 * mz
            miy = r10 * mx + r11 * my + r12 * mz
            miz = r20 * mx + r21 * my + r22 * mz
            dip = -math.asin(max(-1.0, min(1.0, miz / mn)))
            if state[S_MAG_REF] <= 0.0:  # aligned without a magnetometer: adopt this field
                state[S_MAG_REF] = mn
                state[S_MAG_DIP_REF] = dip
                state[S_MAG_NORM_LP] = mn
                state[S_MAG_DIP_LP] = dip
                state[S_MAG_CAND_NORM] = mn
                state[S_MAG_CAND_DIP] = dip
            kc = dt / (gains[G_MAG_CUR_TAU] + dt)
            state[S_MAG_NORM_LP] += kc * (mn - state[S_MAG_NORM_LP])
            state[S_MAG_DIP_LP] += kc * (dip - state[S_MAG_DIP_LP])
            nlp = state[S_MAG_NORM_LP]
            dlp = state[S_MAG_DIP_LP]
            kref = dt / gains[G_MAG_REF_TAU]
            if kref > 1.0:
                kref = 1.0
            ntol = gains[G_MAG_TOL]
            dtol = gains[G_MAG_DIP_TOL]
            ref = state[S_MAG_REF]
            if abs(nlp - ref) < ntol * ref and abs(dlp - state[S_MAG_DIP_REF]) < dtol:
                state[S_MAG_UNDIST_T] += dt
                if state[S_MAG_UNDIST_T] >= gains[G_MAG_UNDIST_T]:
                    state[S_MAG_DIST] = 0.0
                    state[S_MAG_REF] += kref * (nlp - ref)
                    state[S_MAG_DIP_REF] += kref * (dlp - state[S_MAG_DIP_REF])
            else:
                state[S_MAG_UNDIST_T] = 0.0
                state[S_MAG_DIST] = 1.0
            # a new field: stable for mag_new_time while rotating -> the new reference
            cn = state[S_MAG_CAND_NORM]
            if abs(nlp - cn) < ntol * cn and abs(dlp - state[S_MAG_CAND_DIP]) < dtol:
                gl2 = (state[S_GYRO_LP + 0] ** 2 + state[S_GYRO_LP + 1] ** 2
                       + state[S_GYRO_LP + 2] ** 2)
                if gl2 >= gains[G_MAG_NEW_GYR] ** 2:
                    state[S_MAG_CAND_T] += dt
                state[S_MAG_CAND_NORM] += kref * (nlp - cn)
                state[S_MAG_CAND_DIP] += kref * (dlp - state[S_MAG_CAND_DIP])
                if state[S_MAG_DIST] != 0.0 and state[S_MAG_CAND_T] >= gains[G_MAG_NEW_T]:
                    state[S_MAG_REF] = state[S_MAG_CAND_NORM]
                    state[S_MAG_DIP_REF] = state[S_MAG_CAND_DIP]
                    state[S_MAG_DIST] = 0.0
                    state[S_MAG_UNDIST_T] = gains[G_MAG_UNDIST_T]
            else:
                state[S_MAG_CAND_T] = 0.0
                state[S_MAG_CAND_NORM] = nlp
                state[S_MAG_CAND_DIP] = dlp
            ky = gains[G_KP_YAW]
            if state[S_MAG_DIST] != 0.0:
                if state[S_MAG_REJECT_T] <= gains[G_MAG_REJECT_T]:
                    state[S_MAG_REJECT_T] += dt
                    ky = 0.0
                else:
                    ky /= gains[G_MAG_REJECT_FACTOR]
            else:
                state[S_MAG_REJECT_T] = max(
                    state[S_MAG_REJECT_T] - gains[G_MAG_REJECT_FACTOR] * dt, 0.0)
            h = math.sqrt(mix * mix + miy * miy)
            if h > gains[G_MAG_MIN_H] * mn and ky > 0.0:
                yaw_ang = math.atan2(mix, miy)
            else:
                ky = 0.0
            state[S_MAG_W] = ky / gains[G_KP_YAW] if gains[G_KP_YAW] > 0.0 else 0.0
    eyx = yaw_ang * r20
    eyy = yaw_ang * r21
    eyz = yaw_ang * r22

    # ---- PI correction
    kp = gains[G_KP_RP]
    px = kp * ebx + ky * eyx
    py = kp * eby + ky * eyy
    pz = kp * ebz + ky * eyz
    if not rest and dt > 0.0:
        spin2 = gx * gx + gy * gy + gz * gz
        if spin2 < gains[G_SPIN_LIMIT] ** 2:
            ki = gains[G_KI_RP] * dt
            kiy = gains[G_KI_YAW] * dt
            lim = gains[G_I_LIMIT]
            # before any rest (a start in flight) only omega_i_limit bounds the integrator
            bm = gains[G_BIAS_MOTION] if state[S_REST_SEEN] != 0.0 else 2.0 * lim
            for k in range(3):
                e = ki * (ebx if k == 0 else (eby if k == 1 else ebz))
                e += kiy * (eyx if k == 0 else (eyy if k == 1 else eyz))
                v = state[S_OMEGA_I + k] + e
                c = state[S_BIAS_ANCHOR + k]
                v = min(max(v, c - bm), c + bm)
                state[S_OMEGA_I + k] = min(max(v, -lim), lim)

    # ---- the correction also rotates f_lp (it was measured in the corrected frame):
    # inertial rotation vector c = (kp e_I + ky yaw_ang e_z) dt, f <- exp([c]x) f (1st order,
    # c is ~1e-4 rad per step; its norm is kept)
    cx = kp * erx * dt
    cy = kp * ery * dt
    cz = ky * yaw_ang * dt
    n0 = math.sqrt(fl0 * fl0 + fl1 * fl1 + fl2 * fl2)
    g0 = fl0 + (cy * fl2 - cz * fl1)
    g1 = fl1 + (cz * fl0 - cx * fl2)
    g2 = fl2 + (cx * fl1 - cy * fl0)
    n1 = math.sqrt(g0 * g0 + g1 * g1 + g2 * g2)
    sc = n0 / n1 if n1 > 0.0 else 1.0
    state[S_FLP + 0] = g0 * sc
    state[S_FLP + 1] = g1 * sc
    state[S_FLP + 2] = g2 * sc

    _apply_correction(state, gains, gx, gy, gz, px, py, pz, dt)
    _record_errors(state, ebx, eby, ebz, eyx, eyy, eyz, 1.0)


@njit(cache=True, error_model="numpy", _nrt=False)
def dcm_update(
    state: np.ndarray,
    gains: np.ndarray,
    gyro_b: np.ndarray,
    accel_b: np.ndarray,
    mag_b: np.ndarray,
    use_mag: bool,
    dt: float,
) -> None:
    """One filter step: drift correction, exact gyro integration, renormalisation.

    Parameters
    ----------
    state : (NS,) float64, updated in place (layout ``S_*``); aligned on first call.
    gains : (NG,) float64 (layout ``G_*``), e.g. ``DcmGains().to_array()``.
    gyro_b : (3,) angular rate [rad/s], body axes; non-finite -> last sample held.
    accel_b : (3,) specific force [m/s^2] (+g up at rest); non-finite -> no correction.
    mag_b : (3,) magnetic field, any unit; used when ``use_mag`` and finite.
    dt : time step [s] since the previous sample (0 for the first one).

    The accelerometer is compared with gravity alone (the specific force of a
    vehicle that does not accelerate); :func:`dcm_update_ref` takes another
    reference.
    """
    dcm_update_ref(state, gains, gyro_b, accel_b, mag_b, use_mag, dt, 0.0, 0.0,
                   gains[G_GRAVITY])


@njit(cache=True, error_model="numpy", _nrt=False)
def dcm_update_ref(
    state: np.ndarray,
    gains: np.ndarray,
    gyro_b: np.ndarray,
    accel_b: np.ndarray,
    mag_b: np.ndarray,
    use_mag: bool,
    dt: float,
    fx_i: float,
    fy_i: float,
    fz_i: float,
) -> None:
    """:func:`dcm_update` with the accelerometer compared with an expected specific force.

    ``(fx_i, fy_i, fz_i)`` [m/s^2] is the specific force the accelerometer should
    read, in the inertial frame: ``a_I - g_I`` for a vehicle accelerating at
    ``a_I`` (``(0, 0, g)`` when it does not, as :func:`dcm_update` assumes).  The
    roll/pitch error becomes ``e_rp = a_b/|a_b| x R_ib^T f_I/|f_I|`` and the weight
    compares ``|a_b|`` with ``|f_I|`` (Premerlani & Bizard's centripetal / GPS
    acceleration compensation; ArduPilot ``AP_AHRS_DCM::drift_correction`` uses
    the GPS velocity's derivative for ``a_I``).
    """
    if state[S_INIT] == 0.0:
        if not dcm_align(state, accel_b, mag_b, use_mag):
            return
    if gains[G_ROBUST] != 0.0:
        _robust_update(state, gains, gyro_b, accel_b, mag_b, use_mag, dt, fx_i, fy_i, fz_i)
        return
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = _r_entries(state)

    # ---- roll/pitch error from the accelerometer (Premerlani Eq. 27, z up)
    ax = accel_b[0]
    ay = accel_b[1]
    az = accel_b[2]
    an = math.sqrt(ax * ax + ay * ay + az * az)
    erx = 0.0
    ery = 0.0
    erz = 0.0
    w = 0.0
    fn = math.sqrt(fx_i * fx_i + fy_i * fy_i + fz_i * fz_i)
    if an > 0.0 and math.isfinite(an) and fn > 0.0:
        w = 1.0 - gains[G_ACC_SLOPE] * abs(1.0 - an / fn)
        if w < 0.0:
            w = 0.0
        elif w > 1.0:
            w = 1.0
        ux = ax / an
        uy = ay / an
        uz = az / an
        # expected direction in body axes, R_ib^T f_I / |f_I| (row 2 of R_ib for gravity)
        sx = (r00 * fx_i + r10 * fy_i + r20 * fz_i) / fn
        sy = (r01 * fx_i + r11 * fy_i + r21 * fz_i) / fn
        sz = (r02 * fx_i + r12 * fy_i + r22 * fz_i) / fn
        # measured x expected
        erx = uy * sz - uz * sy
        ery = uz * sx - ux * sz
        erz = ux * sy - uy * sx

    # ---- yaw error from the magnetometer's horizontal component
    eyx = 0.0
    eyy = 0.0
    eyz = 0.0
    state[S_MAG_W] = 0.0
    if use_mag:
        mx = mag_b[0]
        my = mag_b[1]
        mz = mag_b[2]
        if math.isfinite(mx) and math.isfinite(my) and math.isfinite(mz):
            mix = r00 * mx + r01 * my + r02 * mz
            miy = r10 * mx + r11 * my + r12 * mz
            h = math.sqrt(mix * mix + miy * miy)
            mn = math.sqrt(mx * mx + my * my + mz * mz)
            # magnetic disturbance gate: norm far from its slow running mean
            ref = state[S_MAG_REF]
            if ref <= 0.0:
                ref = mn
            gate = abs(mn / ref - 1.0) <= gains[G_MAG_TOL] if ref > 0.0 else False
            k = dt / gains[G_MAG_REF_TAU]
            state[S_MAG_REF] = ref + (k if k < 1.0 else 1.0) * (mn - ref)
            state[S_MAG_W] = 1.0 if gate else 0.0
            if gate and h > gains[G_MAG_MIN_H] * mn and h > 0.0:
                # heading error about inertial z: measured north (mix, miy) vs (0, 1)
                ang = math.atan2(mix, miy)
                eyx = ang * r20
                eyy = ang * r21
                eyz = ang * r22

    # ---- gyro (NaN dropouts: hold the last sample)
    gx, gy, gz = _held_gyro(state, gyro_b)

    # ---- PI drift correction
    kp = gains[G_KP_RP] * w
    ky = gains[G_KP_YAW]
    px = kp * erx + ky * eyx
    py = kp * ery + ky * eyy
    pz = kp * erz + ky * eyz
    spin = math.sqrt(gx * gx + gy * gy + gz * gz)
    lim = gains[G_I_LIMIT]
    if spin < gains[G_SPIN_LIMIT] and dt > 0.0:
        ki = gains[G_KI_RP] * w * dt
        kiy = gains[G_KI_YAW] * dt
        ix = state[S_OMEGA_I + 0] + ki * erx + kiy * eyx
        iy = state[S_OMEGA_I + 1] + ki * ery + kiy * eyy
        iz = state[S_OMEGA_I + 2] + ki * erz + kiy * eyz
        state[S_OMEGA_I + 0] = min(max(ix, -lim), lim)
        state[S_OMEGA_I + 1] = min(max(iy, -lim), lim)
        state[S_OMEGA_I + 2] = min(max(iz, -lim), lim)
    _apply_correction(state, gains, gx, gy, gz, px, py, pz, dt)
    _record_errors(state, erx, ery, erz, eyx, eyy, eyz, w)


@njit(cache=True, error_model="numpy", _nrt=False)
def dcm_quaternion(state: np.ndarray, out: np.ndarray) -> None:
    """Quaternion (w, x, y, z), w >= 0, of the state's ``R_ib`` (Shepperd's method)."""
    r00 = state[S_R + 0]
    r11 = state[S_R + 4]
    r22 = state[S_R + 8]
    tr = r00 + r11 + r22
    if tr > 0.0:
        s = 2.0 * math.sqrt(1.0 + tr)
        w = 0.25 * s
        x = (state[S_R + 7] - state[S_R + 5]) / s
        y = (state[S_R + 2] - state[S_R + 6]) / s
        z = (state[S_R + 3] - state[S_R + 1]) / s
    elif r00 > r11 and r00 > r22:
        s = 2.0 * math.sqrt(1.0 + r00 - r11 - r22)
        w = (state[S_R + 7] - state[S_R + 5]) / s
        x = 0.25 * s
        y = (state[S_R + 1] + state[S_R + 3]) / s
        z = (state[S_R + 2] + state[S_R + 6]) / s
    elif r11 > r22:
        s = 2.0 * math.sqrt(1.0 + r11 - r00 - r22)
        w = (state[S_R + 2] - state[S_R + 6]) / s
        x = (state[S_R + 1] + state[S_R + 3]) / s
        y = 0.25 * s
        z = (state[S_R + 5] + state[S_R + 7]) / s
    else:
        s = 2.0 * math.sqrt(1.0 + r22 - r00 - r11)
        w = (state[S_R + 3] - state[S_R + 1]) / s
        x = (state[S_R + 2] + state[S_R + 6]) / s
        y = (state[S_R + 5] + state[S_R + 7]) / s
        z = 0.25 * s
    if w < 0.0:
        w = -w
        x = -x
        y = -y
        z = -z
    n = math.sqrt(w * w + x * x + y * y + z * z)
    out[0] = w / n
    out[1] = x / n
    out[2] = y / n
    out[3] = z / n


@njit(cache=True, error_model="numpy", _nrt=False)
def dcm_run(
    state: np.ndarray,
    gains: np.ndarray,
    dt: np.ndarray,
    gyro_b: np.ndarray,
    accel_b: np.ndarray,
    mag_b: np.ndarray,
    use_mag: np.ndarray,
    q_out: np.ndarray,
    omega_out: np.ndarray,
) -> None:
    """Run :func:`dcm_update` over a recording in one compiled loop.

    ``dt`` (N,), ``gyro_b``/``accel_b``/``mag_b`` (N, 3), ``use_mag`` (N,) bool;
    writes ``q_out`` (N, 4) and the bias-corrected rate ``omega_out`` (N, 3).
    """
    n = dt.shape[0]
    for k in range(n):
        dcm_update(state, gains, gyro_b[k], accel_b[k], mag_b[k], use_mag[k], dt[k])
        dcm_quaternion(state, q_out[k])
        for j in range(3):
            omega_out[k, j] = state[S_OMEGA_B + j]


# --------------------------------------------------------------------------- one checked step
W_STATE = 0  #: work vector of :func:`dcm_filter_step`: the state (NS)
W_GAINS = NS  #: then the gains (NG)
W_Q = NS + NG  #: then the quaternion written after the step (4)
NW = W_Q + 4  #: length of the work vector

#: codes returned by :func:`dcm_filter_step` (0: done)
STEP_OK = 0
STEP_BAD_GYRO = 1  #: gyro not of length 3 or infinite
STEP_BAD_ACCEL = 2  #: accel not of length 3 or infinite
STEP_BAD_MAG = 3  #: mag not of length 3 or infinite
STEP_BAD_DT = 4  #: dt negative or not finite


#: the one signature of :func:`dcm_filter_step` (see :func:`filter_step_kernel`)
STEP_SIGNATURE = "int64(float64[::1], float64[::1], float64[::1], float64[::1], float64)"


# compiled at the first filter, not at import (issue 9: cold start)
@njit(cache=True, error_model="numpy", _nrt=False)
def dcm_filter_step(work: np.ndarray, gyro_b: np.ndarray, accel_b: np.ndarray,
                    mag_b: np.ndarray, dt: float) -> int:
    """Check one sample, run :func:`dcm_update`, write the quaternion: one compiled call.

    ``work`` holds the state, the gains and the output quaternion (layout ``W_*``).
    The checks happen here rather than in numpy before the call because the
    call's dispatch is the per-sample cost that matters from Python (measured:
    numpy checks and a second call for the quaternion took 2.5-3.4 us per sample;
    ``benchmarks/bench_estimation.py``).  No magnetometer is an all-NaN ``mag_b``
    (a dropout, exactly as ``use_mag=False``: no flag argument, whose typing by the
    dispatcher cost ~0.04 us per call).  NaN entries are allowed (dropouts, handled
    by the kernel); infinities are not.  Returns a ``STEP_*`` code; on an error
    nothing is updated.
    """
    if gyro_b.shape[0] != 3:
        return STEP_BAD_GYRO
    if accel_b.shape[0] != 3:
        return STEP_BAD_ACCEL
    if mag_b.shape[0] != 3:
        return STEP_BAD_MAG
    for k in range(3):
        if math.isinf(gyro_b[k]):
            return STEP_BAD_GYRO
        if math.isinf(accel_b[k]):
            return STEP_BAD_ACCEL
        if math.isinf(mag_b[k]):
            return STEP_BAD_MAG
    if not (dt >= 0.0 and math.isfinite(dt)):
        return STEP_BAD_DT
    state = work[W_STATE:W_STATE + NS]
    dcm_update(state, work[W_GAINS:W_GAINS + NG], gyro_b, accel_b, mag_b, True, dt)
    dcm_quaternion(state, work[W_Q:W_Q + 4])
    return STEP_OK


@functools.cache
def filter_step_kernel() -> Any:
    """:func:`dcm_filter_step` compiled (or loaded from the cache) for
    :data:`STEP_SIGNATURE` only, its further compilation disabled: an argument of any
    other type (a list, float32, a strided view) then raises ``TypeError`` at the call,
    which :class:`~quadmanip.estimation.attitude.AttitudeFilter` answers by converting,
    instead of compiling a new specialisation of the whole filter mid-run.  Called by
    the first filter built, not at import (cold start, issue 9)."""
    dcm_filter_step.compile(STEP_SIGNATURE)
    dcm_filter_step.disable_compile()
    return dcm_filter_step
