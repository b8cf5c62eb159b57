"""The full estimator: attitude (DCM), altitude (baro/sonar) and X, Y (GPS).

This is the hook for the simulator (issue 5, part 4 "flying on estimates"):
a compiled loop calls :func:`nav_step` once per IMU sample with whatever other
readings are new, and reads the estimate ``x_hat`` in the layout of
:mod:`quadmanip.state` (``[q, v]``, 16 entries).  :func:`run_estimator` does the
same over recorded :class:`~quadmanip.sensors.SensorStreams` and returns the
estimate at the control rate.

Per IMU step:

1. the magnetometer sample is held between its (slower) readings and rotated
   with the gyro, ``m_b <- m_b - (omega dt) x m_b``, so that the yaw correction
   keeps acting at the IMU rate on a vector consistent with the current attitude;
2. :func:`~quadmanip.estimation.dcm.dcm_update`;
3. inertial acceleration ``a_I = R_ib f_b + g_I``, ``g_I = (0, 0, -g)``;
4. altitude: :mod:`quadmanip.estimation.altitude` (sonar height uses the estimated
   tilt);
5. X, Y: a Kalman filter per axis with state ``(x, v, b)`` -- position, velocity
   and the bias ``b`` of the inertial acceleration ``a_I`` (mostly ``g`` times the
   attitude's tilt error, plus the accelerometer's bias) -- predicted with
   ``a_I - b`` at the IMU rate; on each GPS fix the covariance is propagated over
   the time since the previous fix (white acceleration noise, bias random walk)
   and the fix's position and, when the receiver reports it, its (Doppler)
   velocity are applied as scalar updates.  The fix describes the vehicle
   ``latency`` ago: it is compared with the estimate extrapolated back,
   ``x - v lat + (a_I - b) lat^2 / 2`` and ``v - (a_I - b) lat`` (decision: no
   delayed-state buffer).  Innovations beyond ``gate`` standard deviations are
   rejected.

GPS-aided attitude (``HorizontalGains.aid_attitude``): the DCM's accelerometer
correction assumes the accelerometer measures gravity only, so a sustained
horizontal acceleration ``a`` tilts a gravity-only estimate by about ``a / g``.
While GPS velocity fixes are fresh (younger than ``aid_timeout``), the DCM compares
the accelerometer with the specific force expected from the filter's own
acceleration estimate, ``f_I = (a_x - b_x, a_y - b_y, g)``
(:func:`~quadmanip.estimation.dcm.dcm_update_ref`; ArduPilot's ``AP_AHRS_DCM`` does
the same with the GPS velocity's derivative).  Expanded,
``R^T f_I = f_b - R^T b_h`` (vertical acceleration neglected): the roll/pitch
correction is then driven by the horizontal acceleration bias that the GPS
velocity reveals -- the tilt error -- and no longer by the vehicle's
acceleration.  Without GPS velocity (a receiver without it, a rig indoors, a
dropout) the gravity reference applies, as before.

``x_hat`` holds X, Y, Z, phi, theta, psi (psi unwrapped: continuous across
+-pi), Xd, Yd, Zd and the bias-corrected body rates p, q, r.  The joint entries
(theta1, theta2 and their rates) are not touched: the sensors here do not see
the arm, so the caller fills them (servo commands or encoders).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numba import njit
from pydantic import BaseModel, ConfigDict, model_validator

from .._fields import Real
from .._fields import unit_field as _g
from ..errors import InputError
from ..state import IPHI, IPSI, ITHETA, IX, IY, IZ, NX, XV
from .altitude import (
    A_INIT,
    A_VZ,
    A_Z,
    NA,
    NAG,
    AltitudeGains,
    alt_baro,
    alt_sonar,
    alt_step,
    new_altitude_state,
)
from .dcm import (
    G_GRAVITY,
    G_KP_RP,
    NG,
    NS,
    S_ACC_W,
    S_ERR_RP,
    S_INIT,
    S_OMEGA_B,
    S_R,
    DcmGains,
    dcm_quaternion,
    dcm_update_ref,
)
from .dcm import new_state as new_dcm_state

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
NH = H_OUT + 4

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

# --------------------------------------------------------------------------- nav layouts
N_DCM = 0  #: DCM state (dcm.NS entries)
N_ALT = N_DCM + NS  #: altitude state (altitude.NA entries)
N_HOR = N_ALT + NA  #: horizontal state (NH entries)
N_MAG = N_HOR + NH  #: held magnetometer sample (3), body axes
N_MAG_AGE = N_MAG + 3  #: its age [s]
N_PSI = N_MAG_AGE + 1  #: last (unwrapped) yaw [rad]
N_PSI_OK = N_PSI + 1  #: 1.0 once N_PSI is set
NNS = N_PSI_OK + 1  #: length of the nav state

NG_DCM = 0  #: DCM gains (dcm.NG)
NG_ALT = NG_DCM + NG  #: altitude gains (altitude.NAG)
NG_HOR = NG_ALT + NAG  #: horizontal gains (NHG)
NG_MAG_TIMEOUT = NG_HOR + NHG  #: held magnetometer sample used for at most this long [s]
NNG = NG_MAG_TIMEOUT + 1  #: length of the nav gains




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


class NavGains(BaseModel):
    """All estimator gains: attitude, altitude, horizontal, magnetometer hold."""

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)

    #: the thesis preset in flight for now: the robust preset's rest detector (VQF's
    #: 2 deg/s) takes a slow rotation below it for rest and learns it as bias -- the
    #: rigs' slow yaw and the noiseless flight test (tests/sim) fail; on the thesis
    #: mission itself it flies better (docs/estimation.md).  Select it with
    #: ``[estimator_gains] attitude = { preset = "robust" }``.
    attitude: DcmGains = DcmGains(preset="thesis")
    altitude: AltitudeGains = AltitudeGains()
    horizontal: HorizontalGains = HorizontalGains()
    mag_timeout: Real = _g(0.1, unit="s", gt=0, le=10, source="assumed (7 HMC5883L periods)",
                            description="a held magnetometer sample is used at most this long")

    @model_validator(mode="before")
    @classmethod
    def _attitude_preset(cls, data: Any) -> Any:
        """An ``attitude`` table without ``preset`` overrides the flight default (thesis)."""
        if isinstance(data, dict) and isinstance(data.get("attitude"), dict):
            data = {**data, "attitude": {"preset": "thesis", **data["attitude"]}}
        return data

    def to_array(self) -> np.ndarray:
        """The flat nav gains vector (layout ``NG_*``)."""
        g = np.empty(NNG)
        g[NG_DCM:NG_DCM + NG] = self.attitude.to_array()
        g[NG_ALT:NG_ALT + NAG] = self.altitude.to_array()
        g[NG_HOR:NG_HOR + NHG] = self.horizontal.to_array()
        g[NG_MAG_TIMEOUT] = self.mag_timeout
        return g


def new_nav_state() -> np.ndarray:
    """An uninitialised nav state (``NNS`` float64)."""
    s = np.zeros(NNS)
    s[N_DCM:N_DCM + NS] = new_dcm_state()
    s[N_ALT:N_ALT + NA] = new_altitude_state()
    s[N_MAG_AGE] = 1e30
    s[N_HOR + H_VAGE] = 1e30
    return s


@njit(cache=True)
def _kf_predict(ns, base, T, qa, qb):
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


@njit(cache=True)
def _kf_update(ns, base, h0, h1, h2, innov, r, gate):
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


@njit(cache=True)
def nav_step(
    ns: np.ndarray,
    ng: np.ndarray,
    dt: float,
    gyro_b: np.ndarray,
    accel_b: np.ndarray,
    mag_b: np.ndarray,
    new_mag: bool,
    baro: float,
    new_baro: bool,
    sonar: float,
    new_sonar: bool,
    gps: np.ndarray,
    new_gps: bool,
    x_hat: np.ndarray,
) -> None:
    """One estimator step at the IMU rate; writes the estimate into ``x_hat`` (16,).

    ``new_*`` flag the readings taken since the previous call; the others are
    ignored.  ``sonar`` is the slant range (NaN: no echo); ``gps`` (>= 2,) is the
    local ENU fix (X, Y used), optionally followed (5 entries: X, Y, Z, Xd, Yd) by
    the receiver's horizontal velocity (NaN: not reported).
    """
    dcm = ns[N_DCM:N_DCM + NS]
    alt = ns[N_ALT:N_ALT + NA]
    gd = ng[NG_DCM:NG_DCM + NG]

    # 1. magnetometer hold, rotated with the gyro between readings
    if new_mag and math.isfinite(mag_b[0]) and math.isfinite(mag_b[1]) and math.isfinite(mag_b[2]):
        for j in range(3):
            ns[N_MAG + j] = mag_b[j]
        ns[N_MAG_AGE] = 0.0
    else:
        ns[N_MAG_AGE] += dt
        wx = gyro_b[0] * dt
        wy = gyro_b[1] * dt
        wz = gyro_b[2] * dt
        if math.isfinite(wx) and math.isfinite(wy) and math.isfinite(wz):
            mx = ns[N_MAG + 0]
            my = ns[N_MAG + 1]
            mz = ns[N_MAG + 2]
            ns[N_MAG + 0] = mx - (wy * mz - wz * my)
            ns[N_MAG + 1] = my - (wz * mx - wx * mz)
            ns[N_MAG + 2] = mz - (wx * my - wy * mx)
    use_mag = ns[N_MAG_AGE] <= ng[NG_MAG_TIMEOUT]

    # 2. attitude; with fresh GPS velocity the accelerometer's reference is the specific
    # force expected from the horizontal filter's acceleration estimate
    h = N_HOR
    gh = NG_HOR
    fx = 0.0
    fy = 0.0
    if (ng[gh + HG_AID] != 0.0 and ns[h + H_INIT] != 0.0
            and ns[h + H_VAGE] <= ng[gh + HG_AID_TIMEOUT]):
        bx = ns[h + H_AXIS + KF_BIAS]
        by = ns[h + H_AXIS + KF_N + KF_BIAS]
        bn = math.sqrt(bx * bx + by * by)
        if bn > ng[gh + HG_AID_MAX]:
            bx *= ng[gh + HG_AID_MAX] / bn
            by *= ng[gh + HG_AID_MAX] / bn
        fx = ns[h + H_ACC] - bx
        fy = ns[h + H_ACC + 1] - by
    aided = (ng[gh + HG_AID] != 0.0 and ns[h + H_INIT] != 0.0
             and ns[h + H_VAGE] <= ng[gh + HG_AID_TIMEOUT])
    dcm_update_ref(dcm, gd, gyro_b, accel_b, ns[N_MAG:N_MAG + 3], use_mag, dt, fx, fy,
                   gd[G_GRAVITY])
    if dcm[S_INIT] == 0.0:
        return
    if aided:
        # error-state reset: the roll/pitch correction omega_rp just rotated R, which moves
        # the computed a_I = R f_b by R (omega_rp x f_b) dt; the filter's bias moves with
        # it, so the tilt is corrected once (by the DCM), not fought over by two loops
        kr = gd[G_KP_RP] * dcm[S_ACC_W] * dt
        wx = kr * dcm[S_ERR_RP]
        wy = kr * dcm[S_ERR_RP + 1]
        wz = kr * dcm[S_ERR_RP + 2]
        if math.isfinite(accel_b[0]) and math.isfinite(accel_b[1]) and math.isfinite(accel_b[2]):
            cx = wy * accel_b[2] - wz * accel_b[1]
            cy = wz * accel_b[0] - wx * accel_b[2]
            cz = wx * accel_b[1] - wy * accel_b[0]
            rr = dcm[S_R:S_R + 9]
            ns[h + H_AXIS + KF_BIAS] += rr[0] * cx + rr[1] * cy + rr[2] * cz
            ns[h + H_AXIS + KF_N + KF_BIAS] += rr[3] * cx + rr[4] * cy + rr[5] * cz

    # 3. inertial acceleration
    r = dcm[S_R:S_R + 9]
    aix = 0.0
    aiy = 0.0
    aiz = 0.0
    if math.isfinite(accel_b[0]) and math.isfinite(accel_b[1]) and math.isfinite(accel_b[2]):
        aix = r[0] * accel_b[0] + r[1] * accel_b[1] + r[2] * accel_b[2]
        aiy = r[3] * accel_b[0] + r[4] * accel_b[1] + r[5] * accel_b[2]
        aiz = r[6] * accel_b[0] + r[7] * accel_b[1] + r[8] * accel_b[2] - gd[G_GRAVITY]

    # 4. altitude
    if new_baro:
        alt_baro(alt, baro)
    if new_sonar:
        alt_sonar(alt, sonar, r[8])
    alt_step(alt, ng[NG_ALT:NG_ALT + NAG], aiz, dt)

    # 5. horizontal position: predict with a_I - b, correct on a GPS fix
    ns[h + H_ACC] = aix
    ns[h + H_ACC + 1] = aiy
    ns[h + H_AGE] += dt
    ns[h + H_VAGE] += dt
    for ax in range(2):
        b = h + H_AXIS + ax * KF_N
        a = (aix if ax == 0 else aiy) - ns[b + KF_BIAS]
        ns[b + KF_POS] += ns[b + KF_VEL] * dt + 0.5 * a * dt * dt
        ns[b + KF_VEL] += a * dt
        o = h + H_OUT + 2 * ax
        ns[o] += ns[o + 1] * dt + 0.5 * a * dt * dt
        ns[o + 1] += a * dt
    has_v = gps.shape[0] >= 5 and math.isfinite(gps[3]) and math.isfinite(gps[4])
    v_ok = True
    if new_gps and math.isfinite(gps[0]) and math.isfinite(gps[1]):
        sp = ng[gh + HG_SIGMA_P]
        sv = ng[gh + HG_SIGMA_V]
        if ns[h + H_INIT] == 0.0:
            for ax in range(2):
                b = h + H_AXIS + ax * KF_N
                ns[b + KF_POS] = gps[ax]
                ns[b + KF_VEL] = gps[3 + ax] if has_v else 0.0
                ns[b + KF_BIAS] = 0.0
                for j in range(9):
                    ns[b + KF_P + j] = 0.0
                ns[b + KF_REJECT] = 0.0
                ns[b + KF_VREJECT] = 0.0
                ns[b + KF_P + 0] = sp * sp
                ns[b + KF_P + 4] = sv * sv if has_v else 4.0
                ns[b + KF_P + 8] = ng[gh + HG_BIAS0] ** 2
                ns[h + H_OUT + 2 * ax] = ns[b + KF_POS]
                ns[h + H_OUT + 2 * ax + 1] = ns[b + KF_VEL]
            ns[h + H_INIT] = 1.0
        else:
            lat = ng[gh + HG_LATENCY]
            fresh = ns[h + H_VAGE] <= ng[gh + HG_AID_TIMEOUT]
            qa = ng[gh + (HG_ACC_NOISE if fresh else HG_ACC_NOISE_UNAIDED)] ** 2
            qb = ng[gh + HG_BIAS_WALK] ** 2
            gate = ng[gh + HG_GATE]
            for ax in range(2):
                b = h + H_AXIS + ax * KF_N
                _kf_predict(ns, b, ns[h + H_AGE], qa, qb)
                a = (aix if ax == 0 else aiy) - ns[b + KF_BIAS]
                # the fix describes the vehicle lat ago
                zp = ns[b + KF_POS] - ns[b + KF_VEL] * lat + 0.5 * a * lat * lat
                _kf_update(ns, b, 1.0, -lat, -0.5 * lat * lat, gps[ax] - zp, sp * sp, gate)
                if has_v:
                    a = (aix if ax == 0 else aiy) - ns[b + KF_BIAS]
                    zv = ns[b + KF_VEL] - a * lat
                    if not _kf_update(ns, b, 0.0, 1.0, lat, gps[3 + ax] - zv, sv * sv, gate):
                        v_ok = False
        ns[h + H_AGE] = 0.0
        if has_v and v_ok:
            ns[h + H_VAGE] = 0.0

    # output estimate: pulled towards the filter's state (no steps at the fixes)
    tau = ng[gh + HG_OUT_TAU]
    kout = 1.0 if tau <= dt else dt / tau
    for ax in range(2):
        b = h + H_AXIS + ax * KF_N
        o = h + H_OUT + 2 * ax
        ns[o] += kout * (ns[b + KF_POS] - ns[o])
        ns[o + 1] += kout * (ns[b + KF_VEL] - ns[o + 1])

    # estimate in the layout of quadmanip.state
    if ns[h + H_INIT] != 0.0:
        x_hat[IX] = ns[h + H_OUT]
        x_hat[IY] = ns[h + H_OUT + 2]
        x_hat[XV + IX] = ns[h + H_OUT + 1]
        x_hat[XV + IY] = ns[h + H_OUT + 3]
    else:
        x_hat[IX] = math.nan
        x_hat[IY] = math.nan
        x_hat[XV + IX] = math.nan
        x_hat[XV + IY] = math.nan
    if alt[A_INIT] != 0.0:
        x_hat[IZ] = alt[A_Z]
        x_hat[XV + IZ] = alt[A_VZ]
    else:
        x_hat[IZ] = math.nan
        x_hat[XV + IZ] = math.nan
    s = -r[6]
    if s > 1.0:
        s = 1.0
    elif s < -1.0:
        s = -1.0
    x_hat[IPHI] = math.atan2(r[7], r[8])
    x_hat[ITHETA] = math.asin(s)
    psi = math.atan2(r[3], r[0])
    if ns[N_PSI_OK] != 0.0:
        d = psi - ns[N_PSI]
        d -= 2.0 * math.pi * math.floor((d + math.pi) / (2.0 * math.pi))
        psi = ns[N_PSI] + d
    ns[N_PSI] = psi
    ns[N_PSI_OK] = 1.0
    x_hat[IPSI] = psi
    for j in range(3):
        x_hat[XV + IPHI + j] = dcm[S_OMEGA_B + j]


@njit(cache=True)
def _run_streams(ns, ng, t_imu, gyro, accel, t_mag, mag, t_baro, baro, t_sonar, sonar,
                 t_gps, gps, gps_vel, t_ctrl, x_out, q_out):
    n = t_imu.shape[0]
    im = 0
    ib = 0
    i_s = 0
    ig = 0
    jc = 0
    nc = t_ctrl.shape[0]
    x_hat = np.full(NX, np.nan)
    qbuf = np.zeros(4)
    magv = np.zeros(3)
    gpsv = np.full(5, np.nan)
    has_vel = gps_vel.shape[0] == t_gps.shape[0] and gps_vel.shape[0] > 0
    dcm = ns[N_DCM:N_DCM + NS]
    t_prev = t_imu[0]
    for k in range(n):
        t = t_imu[k]
        new_mag = False
        while im < t_mag.shape[0] and t_mag[im] <= t:
            for j in range(3):
                magv[j] = mag[im, j]
            new_mag = True
            im += 1
        new_baro = False
        bval = math.nan
        while ib < t_baro.shape[0] and t_baro[ib] <= t:
            bval = baro[ib]
            new_baro = True
            ib += 1
        new_sonar = False
        sval = math.nan
        while i_s < t_sonar.shape[0] and t_sonar[i_s] <= t:
            sval = sonar[i_s]
            new_sonar = True
            i_s += 1
        new_gps = False
        while ig < t_gps.shape[0] and t_gps[ig] <= t:
            for j in range(3):
                gpsv[j] = gps[ig, j]
            if has_vel:
                gpsv[3] = gps_vel[ig, 0]
                gpsv[4] = gps_vel[ig, 1]
            new_gps = True
            ig += 1
        nav_step(ns, ng, t - t_prev, gyro[k], accel[k], magv, new_mag, bval, new_baro, sval,
                 new_sonar, gpsv, new_gps, x_hat)
        t_prev = t
        t_next = t_imu[k + 1] if k + 1 < n else math.inf
        # control ticks in [t, t_next) see the estimate of this IMU sample
        while jc < nc and t_ctrl[jc] < t_next:
            if t_ctrl[jc] >= t:
                for j in range(NX):
                    x_out[jc, j] = x_hat[j]
                if dcm[S_INIT] != 0.0:
                    dcm_quaternion(dcm, qbuf)
                    for j in range(4):
                        q_out[jc, j] = qbuf[j]
            jc += 1


@dataclass(frozen=True)
class EstimatorOutput:
    """Estimates at the control instants ``t`` (NaN before a quantity is available).

    ``x_hat`` (M, 16) in the layout of :mod:`quadmanip.state` (joint entries NaN);
    ``quaternion`` (M, 4) body -> ENU (w, x, y, z).
    """

    t: np.ndarray
    x_hat: np.ndarray
    quaternion: np.ndarray


def run_estimator(streams: Any, control_rate_hz: float | None = None, *,
                  gains: NavGains | None = None, t_ctrl: np.ndarray | None = None
                  ) -> EstimatorOutput:
    """Run the full estimator over sensor streams, each at its own rate.

    Parameters
    ----------
    streams : :class:`quadmanip.sensors.SensorStreams` (or any object with the same
        fields); empty optional streams are allowed.
    control_rate_hz : output rate; default the IMU rate.  Ignored if ``t_ctrl`` given.
    gains : estimator gains (default :class:`NavGains`).
    t_ctrl : explicit output instants [s] (increasing).

    A control instant gets the estimate of the latest IMU sample at or before it
    (zero-order hold); instants before the first IMU sample get NaN.
    """
    gains = gains or NavGains()

    def arr(name: str, width: int | None) -> np.ndarray:
        a = np.ascontiguousarray(getattr(streams, name), dtype=np.float64)
        if width is None:
            if a.ndim != 1:
                raise InputError(f"streams.{name}: shape {a.shape}; expected (n,)")
        elif a.ndim != 2 or a.shape[1] != width:
            if a.size == 0:
                return np.zeros((0, width))
            raise InputError(f"streams.{name}: shape {a.shape}; expected (n, {width})")
        return a

    t_imu = arr("t_imu", None)
    if t_imu.size < 1 or np.any(np.diff(t_imu) <= 0) or not np.all(np.isfinite(t_imu)):
        raise InputError("streams.t_imu: expected finite, strictly increasing times")
    fields = {}
    for tn, vn, w in (("t_imu", "gyro", 3), ("t_imu", "accel", 3), ("t_mag", "mag", 3),
                      ("t_baro", "baro", None), ("t_sonar", "sonar", None),
                      ("t_gps", "gps", 3)):
        tt = arr(tn, None)
        vv = arr(vn, w)
        if vv.shape[0] != tt.shape[0]:
            raise InputError(f"streams.{vn}: {vv.shape[0]} rows but {tn} has {tt.shape[0]}")
        if tt.size and np.any(np.diff(tt) < 0):
            raise InputError(f"streams.{tn}: times must be non-decreasing")
        fields[tn] = tt
        fields[vn] = vv
    if t_ctrl is None:
        if control_rate_hz is None:
            t_ctrl = t_imu.copy()
        else:
            if not (control_rate_hz > 0 and math.isfinite(control_rate_hz)):
                raise InputError(f"control_rate_hz={control_rate_hz}: must be > 0")
            n = int(math.floor((t_imu[-1] - t_imu[0]) * control_rate_hz + 1e-9)) + 1
            t_ctrl = t_imu[0] + np.arange(n) / control_rate_hz
    gps_vel = np.ascontiguousarray(getattr(streams, "gps_vel", np.zeros((0, 2))),
                                   dtype=np.float64)
    if gps_vel.size == 0:
        gps_vel = np.zeros((0, 2))
    elif gps_vel.shape != (fields["t_gps"].shape[0], 2):
        raise InputError(f"streams.gps_vel: shape {gps_vel.shape}; expected "
                         f"({fields['t_gps'].shape[0]}, 2) or empty")
    t_ctrl = np.ascontiguousarray(t_ctrl, dtype=np.float64)
    if t_ctrl.ndim != 1 or np.any(np.diff(t_ctrl) < 0):
        raise InputError("t_ctrl: expected a non-decreasing 1-D array of times")
    x_out = np.full((t_ctrl.size, NX), np.nan)
    q_out = np.full((t_ctrl.size, 4), np.nan)
    _run_streams(new_nav_state(), gains.to_array(), t_imu, fields["gyro"], fields["accel"],
                 fields["t_mag"], fields["mag"], fields["t_baro"], fields["baro"],
                 fields["t_sonar"], fields["sonar"], fields["t_gps"], fields["gps"], gps_vel,
                 t_ctrl, x_out, q_out)
    return EstimatorOutput(t=t_ctrl, x_hat=x_out, quaternion=q_out)
