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

State and gains are flat float64 arrays with the named offsets below, so the
simulator's compiled loop can call :func:`dcm_update` directly.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import njit
from pydantic import BaseModel, ConfigDict, ValidationError

from .._fields import Real
from .._fields import unit_field as _g
from .._validate import validation_message
from ..errors import InputError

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
S_MAG_W = 31  #: last magnetometer weight (1 used, 0 gated out)
NS = 32  #: length of the DCM state vector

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
NG = 12  #: length of the gains vector




class DcmGains(BaseModel):
    """Gains of the DCM complementary filter (frozen, validated).

    Defaults were chosen on the two BROAD trials shipped with the project
    (``benchmarks/bench_estimation.py`` prints the table); they are a
    compromise between trial 02 (slow) and 07 (fast rotation), not a per-trial
    optimum.  ArduPilot's defaults for comparison: ``AHRS_RP_P = AHRS_YAW_P = 0.2``,
    ``Ki = 0.0087``, ``Ki_yaw = 0.01`` (its errors are scaled differently).
    """

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)

    kp_rp: Real = _g(0.1, unit="rad/s per rad", ge=0, le=100,
                      source="tuned on BROAD trials 02, 07 (bench_estimation.py)",
                      description="proportional gain of the accelerometer (roll/pitch) loop")
    ki_rp: Real = _g(0.005, unit="rad/s^2 per rad", ge=0, le=100,
                      source="tuned on BROAD trials 02, 07",
                      description="integral gain of the accelerometer loop (gyro bias)")
    kp_yaw: Real = _g(0.2, unit="rad/s per rad", ge=0, le=100,
                       source="tuned on BROAD trials 02, 07",
                       description="proportional gain of the magnetometer (yaw) loop")
    ki_yaw: Real = _g(0.003, unit="rad/s^2 per rad", ge=0, le=100,
                       source="tuned on BROAD trials 02, 07",
                       description="integral gain of the magnetometer loop (z gyro bias)")
    gravity: Real = _g(9.80665, unit="m/s^2", gt=0, le=100, source="standard gravity (CGPM 1901)",
                        description="reference norm of the accelerometer at rest")
    acc_weight_slope: Real = _g(1.0, unit="-", ge=0, le=100,
                                 source="Premerlani & Bizard 2009, Eq. 29 use 2; 1 tuned on BROAD",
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
                                   source="assumed; BROAD's undisturbed trials stay within ~9 % "
                                          "(99th percentile)",
                                   description="ignore magnetometer samples whose norm differs "
                                               "from the running reference by more than this")
    mag_reference_tau: Real = _g(120.0, unit="s", gt=0, le=1e6, source="assumed",
                                  description="time constant of the reference norm (a lasting "
                                              "change of field is accepted after a few of them)")
    first_order: bool = _g(False, unit="-", source="Premerlani & Bizard 2009, Eq. 17",
                           description="integrate with the first-order update R (I + [w dt]x) "
                                       "instead of the exact exponential map (comparison only)")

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
@njit(cache=True)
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
        cf = math.cos(phi)
        sf = math.sin(phi)
        ct = math.cos(theta)
        st = math.sin(theta)
        # R_ib with psi = 0: rows (ct, st sf, st cf), (0, cf, -sf)
        state[S_R + 0] = ct
        state[S_R + 1] = st * sf
        state[S_R + 2] = st * cf
        state[S_R + 3] = 0.0
        state[S_R + 4] = cf
        state[S_R + 5] = -sf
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
    if done:
        state[S_MAG_REF] = math.sqrt(mag_b[0] ** 2 + mag_b[1] ** 2 + mag_b[2] ** 2)
    return True


@njit(cache=True)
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


@njit(cache=True)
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


@njit(cache=True)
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
    r00 = state[S_R + 0]
    r01 = state[S_R + 1]
    r02 = state[S_R + 2]
    r10 = state[S_R + 3]
    r11 = state[S_R + 4]
    r12 = state[S_R + 5]
    r20 = state[S_R + 6]
    r21 = state[S_R + 7]
    r22 = state[S_R + 8]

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
    gx = gyro_b[0]
    gy = gyro_b[1]
    gz = gyro_b[2]
    if not (math.isfinite(gx) and math.isfinite(gy) and math.isfinite(gz)):
        gx = state[S_GYRO_LAST + 0]
        gy = state[S_GYRO_LAST + 1]
        gz = state[S_GYRO_LAST + 2]
    else:
        state[S_GYRO_LAST + 0] = gx
        state[S_GYRO_LAST + 1] = gy
        state[S_GYRO_LAST + 2] = gz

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
    obx = gx + state[S_OMEGA_I + 0]
    oby = gy + state[S_OMEGA_I + 1]
    obz = gz + state[S_OMEGA_I + 2]
    wx = (obx + px) * dt
    wy = (oby + py) * dt
    wz = (obz + pz) * dt

    # ---- exact integration R <- R exp([w]x) (Rodrigues); first order: a = 1, b = 0
    th2 = wx * wx + wy * wy + wz * wz
    if gains[G_FIRST_ORDER] != 0.0:
        a = 1.0
        b = 0.0
    elif th2 < 1e-8:
        a = 1.0 - th2 / 6.0 + th2 * th2 / 120.0
        b = 0.5 - th2 / 24.0 + th2 * th2 / 720.0
    else:
        th = math.sqrt(th2)
        a = math.sin(th) / th
        b = (1.0 - math.cos(th)) / th2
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

    state[S_OMEGA_P + 0] = px
    state[S_OMEGA_P + 1] = py
    state[S_OMEGA_P + 2] = pz
    state[S_OMEGA_B + 0] = obx
    state[S_OMEGA_B + 1] = oby
    state[S_OMEGA_B + 2] = obz
    state[S_ERR_RP + 0] = erx
    state[S_ERR_RP + 1] = ery
    state[S_ERR_RP + 2] = erz
    state[S_ERR_YAW + 0] = eyx
    state[S_ERR_YAW + 1] = eyy
    state[S_ERR_YAW + 2] = eyz
    state[S_ACC_W] = w
    state[S_TIME] += dt


@njit(cache=True)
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


@njit(cache=True)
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
