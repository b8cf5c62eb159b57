"""X, Y from GPS: a Kalman filter per axis, and the GPS-aided attitude reference.

Part of the full estimator (:func:`quadmanip.estimation.navigation.nav_imu`, which
calls :func:`hor_aid_reference` before the attitude step and :func:`hor_step` after it);
the decisions are in ``docs/estimation.md`` ("X, Y: Kalman filter with GPS velocity",
"GPS-aided attitude").  Per axis the state is ``(x, v, b)`` -- position, velocity and
the bias ``b`` of the inertial acceleration ``a_I`` (mostly ``g`` times the attitude's
tilt error, plus the accelerometer's bias) -- predicted with ``a_I - b`` at the IMU
rate; on each GPS fix the covariance is propagated over the time since the previous
fix (white acceleration noise, bias random walk) and the fix's position and, when the
receiver reports it, its (Doppler) velocity are applied as scalar updates.  The fix
describes the vehicle ``latency`` ago: it is compared with the estimate extrapolated
back, ``x - v lat + (a_I - b) lat^2 / 2`` and ``v - (a_I - b) lat`` (decision: no
delayed-state buffer).  Innovations beyond ``gate`` standard deviations are rejected.

State ``hs`` (``NH`` entries, ``H_*``/``KF_*`` offsets) and gains ``hg`` (``NHG``,
``HG_*``) are flat float64 arrays: the nav state and gains hold them as one block.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from pydantic import BaseModel, ConfigDict

from .._fields import Real
from .._fields import unit_field as _g

# --------------------------------------------------------------------------- horizontal filter
# per axis (X, then Y) a block of KF_N entries: state (position, velocity, acceleration
# bias) and its covariance (3 x 3, row-major)
KF_POS = 0  #: position [m]
KF_VEL = 1  #: velocity [m/s]
KF_BIAS = 2  #: bias of the inertial acceleration [m/s^2]
KF_P = 3  #: covariance (9)
KF_REJECT = 12  #: consecutive position fixes rejected by the gate
KF_VREJECT = 13  #: consecutive velocity fixes rejected by the gate
KF_N = 14
H_AXIS = 0  #: + axis * KF_N: the X block, then the Y block
H_AGE = 2 * KF_N  #: time since the last fix [s]
H_VAGE = H_AGE + 1  #: time since the last velocity fix accepted on both axes [s]
H_INIT = H_VAGE + 1  #: 1.0 after the first fix
H_ACC = H_INIT + 1  #: last inertial acceleration a_I (2: x, y) [m/s^2], bias not removed
H_OUT = H_ACC + 2  #: output (smoothed) estimate: X, Xd, Y, Yd (4)
#: what the last GPS fix did, a bit mask of the updates applied (FIX_* bits)
H_FIX_APPLIED = H_OUT + 4
NH = H_FIX_APPLIED + 1

#: :data:`H_FIX_APPLIED` bits: position X, position Y, velocity X, velocity Y applied
FIX_POS_X, FIX_POS_Y, FIX_VEL_X, FIX_VEL_Y = 1, 2, 4, 8

HG_SIGMA_P = 0  #: GPS position std per axis [m]
HG_SIGMA_V = 1  #: GPS velocity std per axis [m/s]
HG_ACC_NOISE = 2  #: white acceleration noise density [m/s^2/sqrt(Hz)]
HG_BIAS_WALK = 3  #: acceleration bias random walk [m/s^2/sqrt(s)]
HG_BIAS0 = 4  #: initial bias std [m/s^2]
HG_LATENCY = 5  #: GPS latency compensated [s]
HG_GATE = 6  #: innovation gate [standard deviations]
HG_AID = 7  #: 1.0: GPS-aided attitude reference
HG_AID_TIMEOUT = 8  #: velocity fixes older than this do not aid the attitude [s]
HG_ACC_NOISE_UNAIDED = 9  #: white acceleration noise without fresh velocity [m/s^2/sqrt(Hz)]
HG_AID_MAX = 10  #: the aiding acceleration bias is clamped to this norm [m/s^2]
HG_OUT_TAU = 11  #: time constant of the output estimate's pull towards the filter [s]
NHG = 12


class HorizontalGains(BaseModel):
    """X/Y Kalman filter (GPS position and velocity) and GPS-aided attitude, validated.

    The noise figures are the filter's model, not the simulated sensors' truth
    (they default to the SKM53's datasheet-derived values of
    :class:`~quadmanip.sensors.GpsSpec`); ``accel_noise`` and ``bias_walk`` were
    chosen on the thesis mission flown on estimates (``docs/estimation.md``).
    """

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)

    position_sigma: Real = _g(2.55, unit="m", gt=0, le=1000,
                               source="= GpsSpec: 3 m CEP / 1.1774",
                               description="GPS position std per axis (filter model)")
    velocity_sigma: Real = _g(0.1, unit="m/s", gt=0, le=100,
                               source="= GpsSpec.velocity_sigma (assumed)",
                               description="GPS velocity std per axis (filter model)")
    accel_noise: Real = _g(0.05, unit="m/s^2/sqrt(Hz)", gt=0, le=100,
                            source="chosen on the thesis mission on estimates",
                            description="white noise of the predicting acceleration a_I")
    accel_noise_unaided: Real = _g(
        0.3, unit="m/s^2/sqrt(Hz)", gt=0, le=100,
        source="chosen on tests/estimation's synthetic flight (GPS position only)",
        description="white noise of a_I while no GPS velocity is fresh: the gravity-only "
                    "attitude then tilts by the vehicle's acceleration / g")
    bias_walk: Real = _g(0.01, unit="m/s^2/sqrt(s)", gt=0, le=100,
                          source="chosen on the thesis mission on estimates",
                          description="random walk of the acceleration bias (tilt error)")
    bias0_sigma: Real = _g(0.3, unit="m/s^2", gt=0, le=100,
                            source="assumed (~2 deg of tilt error)",
                            description="initial std of the acceleration bias")
    latency: Real = _g(0.2, unit="s", ge=0, le=10, source="= GpsSpec.latency default",
                        description="GPS latency compensated by back-extrapolation")
    gate: Real = _g(6.0, unit="-", gt=0, le=1e6, source="assumed",
                     description="innovations beyond this many standard deviations are "
                                 "rejected")
    aid_attitude: bool = _g(True, unit="-", source="ArduPilot AP_AHRS_DCM (GPS acceleration)",
                            description="compare the accelerometer with the expected specific "
                                        "force (a_I - b + g) while GPS velocity is fresh")
    aid_timeout: Real = _g(2.5, unit="s", gt=0, le=100, source="assumed (2.5 fix periods)",
                            description="when the last velocity fix accepted is older than "
                                        "this, the attitude is not aided")
    aid_max: Real = _g(1.0, unit="m/s^2", gt=0, le=100, source="assumed (~6 deg of tilt)",
                        description="clamp of the acceleration bias the attitude aiding uses")
    output_tau: Real = _g(0.5, unit="s", ge=0, le=100,
                           source="as PX4 EKF2's output predictor; chosen on the thesis "
                                  "mission (DFLC, FMRLC on estimates)",
                           description="the X/Y estimate handed out is predicted like the "
                                       "filter and pulled towards it with this time constant, "
                                       "so the 1 Hz corrections do not step it (0: the "
                                       "filter's state itself)")

    def to_array(self) -> np.ndarray:
        g = np.empty(NHG)
        g[HG_SIGMA_P] = self.position_sigma
        g[HG_SIGMA_V] = self.velocity_sigma
        g[HG_ACC_NOISE] = self.accel_noise
        g[HG_BIAS_WALK] = self.bias_walk
        g[HG_BIAS0] = self.bias0_sigma
        g[HG_LATENCY] = self.latency
        g[HG_GATE] = self.gate
        g[HG_AID] = 1.0 if self.aid_attitude else 0.0
        g[HG_AID_TIMEOUT] = self.aid_timeout
        g[HG_ACC_NOISE_UNAIDED] = self.accel_noise_unaided
        g[HG_AID_MAX] = self.aid_max
        g[HG_OUT_TAU] = self.output_tau
        return g


@njit(cache=True, error_model="numpy", _nrt=False)
def kf_predict(ns, base, T, qa, qb):
    """``P <- F P F^T + Q`` over ``T`` [s] for the state (x, v, b) with ``x'' = a - b``:
    ``F = [[1, T, -T^2/2], [0, 1, -T], [0, 0, 1]]``, ``Q`` from the white acceleration
    (PSD ``qa``) and the bias random walk (PSD ``qb``).  Written out in scalars (numba
    compiles array literals slowly, and this sits in the simulator's loop)."""
    o = base + KF_P
    p00, p01, p02 = ns[o], ns[o + 1], ns[o + 2]
    p11, p12, p22 = ns[o + 4], ns[o + 5], ns[o + 8]
    h = -0.5 * T * T
    # rows 0, 1 of F P (row 2 is P's), then the upper triangle of (F P) F^T + Q
    a00 = p00 + T * p01 + h * p02
    a01 = p01 + T * p11 + h * p12
    a02 = p02 + T * p12 + h * p22
    a11 = p11 - T * p12
    a12 = p12 - T * p22
    T2 = T * T
    T3 = T2 * T
    n00 = a00 + T * a01 + h * a02 + qa * T3 / 3.0 + qb * T2 * T3 / 20.0
    n01 = a01 - T * a02 + qa * T2 / 2.0 + qb * T2 * T2 / 8.0
    n02 = a02 - qb * T3 / 6.0
    n11 = a11 - T * a12 + qa * T + qb * T3 / 3.0
    n12 = a12 - qb * T2 / 2.0
    n22 = p22 + qb * T
    ns[o], ns[o + 1], ns[o + 2] = n00, n01, n02
    ns[o + 3], ns[o + 4], ns[o + 5] = n01, n11, n12
    ns[o + 6], ns[o + 7], ns[o + 8] = n02, n12, n22


@njit(cache=True, error_model="numpy", _nrt=False)
def kf_update(ns, base, h0, h1, h2, innov, r, gate):
    """Scalar measurement ``z = H x + n``, ``var(n) = r``, innovation ``innov``; skipped
    beyond ``gate`` standard deviations.  Returns True if applied.

    Gate lock-out guard: after 3 consecutive rejections of the same kind of fix
    (position, ``h0 != 0``; velocity, ``h0 == 0``) the filter is taken to be
    overconfident: the variance of what the fix measures (position or velocity)
    is raised by ``innov^2``, the bias variance by ``(innov / 1 s)^2``, and the
    fix applied.
    """
    P = ns[base + KF_P:base + KF_P + 9]
    ph0 = P[0] * h0 + P[1] * h1 + P[2] * h2
    ph1 = P[3] * h0 + P[4] * h1 + P[5] * h2
    ph2 = P[6] * h0 + P[7] * h1 + P[8] * h2
    S = h0 * ph0 + h1 * ph1 + h2 * ph2 + r
    if not (S > 0.0):
        return False
    cnt = base + (KF_REJECT if h0 != 0.0 else KF_VREJECT)
    if innov * innov > gate * gate * S:
        ns[cnt] += 1.0
        if ns[cnt] < 3.0:
            return False
        P[0 if h0 != 0.0 else 4] += innov * innov
        P[8] += innov * innov
        ph0 = P[0] * h0 + P[1] * h1 + P[2] * h2
        ph1 = P[3] * h0 + P[4] * h1 + P[5] * h2
        ph2 = P[6] * h0 + P[7] * h1 + P[8] * h2
        S = h0 * ph0 + h1 * ph1 + h2 * ph2 + r
    ns[cnt] = 0.0
    k0 = ph0 / S
    k1 = ph1 / S
    k2 = ph2 / S
    ns[base + KF_POS] += k0 * innov
    ns[base + KF_VEL] += k1 * innov
    ns[base + KF_BIAS] += k2 * innov
    # P <- P - K (H P), H P = (P H)^T for symmetric P (stays symmetric: K (PH)^T = S K K^T)
    P[0] -= k0 * ph0
    P[1] -= k0 * ph1
    P[2] -= k0 * ph2
    P[4] -= k1 * ph1
    P[5] -= k1 * ph2
    P[8] -= k2 * ph2
    P[3] = P[1]
    P[6] = P[2]
    P[7] = P[5]
    return True


@njit(cache=True, error_model="numpy", _nrt=False)
def hor_aid_reference(hs: np.ndarray, hg: np.ndarray) -> tuple[bool, float, float]:
    """``(aided, f_x, f_y)``: while GPS velocity fixes are fresh, the horizontal specific
    force the accelerometer should read, ``a_I - b`` (``b`` clamped at ``aid_max``)."""
    aided = (hg[HG_AID] != 0.0 and hs[H_INIT] != 0.0
             and hs[H_VAGE] <= hg[HG_AID_TIMEOUT])
    fx = 0.0
    fy = 0.0
    if aided:
        bx = hs[H_AXIS + KF_BIAS]
        by = hs[H_AXIS + KF_N + KF_BIAS]
        bn = math.sqrt(bx * bx + by * by)
        if bn > hg[HG_AID_MAX]:
            bx *= hg[HG_AID_MAX] / bn
            by *= hg[HG_AID_MAX] / bn
        fx = hs[H_ACC] - bx
        fy = hs[H_ACC + 1] - by
    return aided, fx, fy


@njit(cache=True, error_model="numpy", _nrt=False)
def hor_step(hs: np.ndarray, hg: np.ndarray, aix: float, aiy: float, dt: float,
             gps: np.ndarray, new_gps: bool) -> None:
    """Predict with the inertial acceleration ``(aix, aiy)`` over ``dt``, apply a new GPS
    fix (``gps``: X, Y, Z and optionally Xd, Yd; NaN velocity = not reported, NaN X or
    Y = a velocity-only fix, applied once the filter runs; Z is not used), and pull the
    output estimate towards the filter.  :data:`H_FIX_APPLIED` says which of the fix's
    updates were applied."""
    hs[H_ACC] = aix
    hs[H_ACC + 1] = aiy
    hs[H_AGE] += dt
    hs[H_VAGE] += dt
    for ax in range(2):
        b = H_AXIS + ax * KF_N
        a = (aix if ax == 0 else aiy) - hs[b + KF_BIAS]
        hs[b + KF_POS] += hs[b + KF_VEL] * dt + 0.5 * a * dt * dt
        hs[b + KF_VEL] += a * dt
        o = H_OUT + 2 * ax
        hs[o] += hs[o + 1] * dt + 0.5 * a * dt * dt
        hs[o + 1] += a * dt
    has_v = gps.shape[0] >= 5 and math.isfinite(gps[3]) and math.isfinite(gps[4])
    has_p = math.isfinite(gps[0]) and math.isfinite(gps[1])
    v_ok = True
    if new_gps:
        hs[H_FIX_APPLIED] = 0.0
    # a fix initialises the filter with its position; once running, a fix without a
    # position (the receiver's velocity alone: its GGA and RMC lost on the line)
    # applies its velocity
    if new_gps and (has_p or (has_v and hs[H_INIT] != 0.0)):
        sp = hg[HG_SIGMA_P]
        sv = hg[HG_SIGMA_V]
        if hs[H_INIT] == 0.0:
            for ax in range(2):
                b = H_AXIS + ax * KF_N
                hs[b + KF_POS] = gps[ax]
                hs[b + KF_VEL] = gps[3 + ax] if has_v else 0.0
                hs[b + KF_BIAS] = 0.0
                for j in range(9):
                    hs[b + KF_P + j] = 0.0
                hs[b + KF_REJECT] = 0.0
                hs[b + KF_VREJECT] = 0.0
                hs[b + KF_P + 0] = sp * sp
                hs[b + KF_P + 4] = sv * sv if has_v else 4.0
                hs[b + KF_P + 8] = hg[HG_BIAS0] ** 2
                hs[H_OUT + 2 * ax] = hs[b + KF_POS]
                hs[H_OUT + 2 * ax + 1] = hs[b + KF_VEL]
            hs[H_INIT] = 1.0
            hs[H_FIX_APPLIED] = FIX_POS_X + FIX_POS_Y + (FIX_VEL_X + FIX_VEL_Y if has_v else 0)
        else:
            lat = hg[HG_LATENCY]
            fresh = hs[H_VAGE] <= hg[HG_AID_TIMEOUT]
            qa = hg[HG_ACC_NOISE if fresh else HG_ACC_NOISE_UNAIDED] ** 2
            qb = hg[HG_BIAS_WALK] ** 2
            gate = hg[HG_GATE]
            for ax in range(2):
                b = H_AXIS + ax * KF_N
                kf_predict(hs, b, hs[H_AGE], qa, qb)
                if has_p:
                    a = (aix if ax == 0 else aiy) - hs[b + KF_BIAS]
                    # the fix describes the vehicle lat ago
                    zp = hs[b + KF_POS] - hs[b + KF_VEL] * lat + 0.5 * a * lat * lat
                    if kf_update(hs, b, 1.0, -lat, -0.5 * lat * lat, gps[ax] - zp, sp * sp,
                                 gate):
                        hs[H_FIX_APPLIED] += FIX_POS_X if ax == 0 else FIX_POS_Y
                if has_v:
                    a = (aix if ax == 0 else aiy) - hs[b + KF_BIAS]
                    zv = hs[b + KF_VEL] - a * lat
                    if kf_update(hs, b, 0.0, 1.0, lat, gps[3 + ax] - zv, sv * sv, gate):
                        hs[H_FIX_APPLIED] += FIX_VEL_X if ax == 0 else FIX_VEL_Y
                    else:
                        v_ok = False
        hs[H_AGE] = 0.0
        if has_v and v_ok:
            hs[H_VAGE] = 0.0

    # output estimate: pulled towards the filter's state (no steps at the fixes)
    tau = hg[HG_OUT_TAU]
    kout = 1.0 if tau <= dt else dt / tau
    for ax in range(2):
        b = H_AXIS + ax * KF_N
        o = H_OUT + 2 * ax
        hs[o] += kout * (hs[b + KF_POS] - hs[o])
        hs[o + 1] += kout * (hs[b + KF_VEL] - hs[o + 1])
