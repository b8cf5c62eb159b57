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
5. X, Y: a Kalman filter per axis on GPS position and velocity, in its own module,
   :mod:`quadmanip.estimation.horizontal` (:func:`~quadmanip.estimation.horizontal.hor_step`).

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
from pydantic import BaseModel, ConfigDict

from .._fields import Real
from .._fields import unit_field as _g
from ..errors import InputError
from ..sensors.table import SENSORS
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
from .horizontal import (
    H_AXIS,
    H_INIT,
    H_OUT,
    H_VAGE,
    KF_BIAS,
    KF_N,
    NH,
    NHG,
    HorizontalGains,
    hor_aid_reference,
    hor_step,
)

# --------------------------------------------------------------------------- measurement kinds
#: The readings the estimator consumes besides the IMU (whose sample drives the step), as
#: one table: (kind, width of a reading).  A reading is handed over with
#: :func:`nav_measure` as soon as it is taken; the next :func:`nav_imu` consumes every
#: pending reading, each by its kind (the latest of a kind wins), as Crazyflie's
#: estimator empties its measurement queue on each prediction.  A new kind: a row here,
#: its slot is derived below, and its handling in :func:`nav_imu`.
MEAS_KINDS: tuple[tuple[str, int], ...] = (
    ("mag", 3),  # body-axes field, any unit
    ("baro", 1),  # altitude [m]
    ("sonar", 1),  # slant range [m], NaN: no echo
    ("gps", 5),  # local ENU X, Y, Z [m], then Xd, Yd [m/s] (NaN: not reported)
)
M_MAG, M_BARO, M_SONAR, M_GPS = range(len(MEAS_KINDS))
MEAS_NAMES: tuple[str, ...] = tuple(k for k, _ in MEAS_KINDS)
MEAS_WIDTH: tuple[int, ...] = tuple(w for _, w in MEAS_KINDS)
#: offset of each kind's slot in the pending block: a flag (1.0: pending), then the reading
MEAS_OFFSET: tuple[int, ...] = tuple(sum(1 + w for w in MEAS_WIDTH[:i])
                                     for i in range(len(MEAS_KINDS)))
N_MEAS = sum(1 + w for w in MEAS_WIDTH)  #: length of the pending block
#: the sensor feeding each kind (:data:`quadmanip.sensors.table.SENSORS`): where
#: :class:`~quadmanip.sensors.SensorStreams` keeps its readings is its ``stream`` column
#: (None: in ``SensorStreams.extra`` under its name)
_MEAS_SENSOR = {k.measurement: k for k in SENSORS if k.measurement is not None}

# --------------------------------------------------------------------------- nav layouts
N_DCM = 0  #: DCM state (dcm.NS entries)
N_ALT = N_DCM + NS  #: altitude state (altitude.NA entries)
N_HOR = N_ALT + NA  #: horizontal state (NH entries)
N_MAG = N_HOR + NH  #: held magnetometer sample (3), body axes
N_MAG_AGE = N_MAG + 3  #: its age [s]
N_PSI = N_MAG_AGE + 1  #: last (unwrapped) yaw [rad]
N_PSI_OK = N_PSI + 1  #: 1.0 once N_PSI is set
N_PEND = N_PSI_OK + 1  #: pending readings, one slot per kind (N_MEAS, layout MEAS_OFFSET)
NNS = N_PEND + N_MEAS  #: length of the nav state

NG_DCM = 0  #: DCM gains (dcm.NG)
NG_ALT = NG_DCM + NG  #: altitude gains (altitude.NAG)
NG_HOR = NG_ALT + NAG  #: horizontal gains (NHG)
NG_MAG_TIMEOUT = NG_HOR + NHG  #: held magnetometer sample used for at most this long [s]
NNG = NG_MAG_TIMEOUT + 1  #: length of the nav gains




class NavGains(BaseModel):
    """All estimator gains: attitude, altitude, horizontal, magnetometer hold."""

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)

    #: the robust preset, as everywhere (issue 12): its rest detector also requires, once
    #: a rest has given a bias, the bias-corrected rate below ``rest_rate_limit``, so a
    #: slow rotation (the rigs' creep, the climb after take-off) is not learned as bias
    #: (docs/estimation.md, "Rest in flight").  ``attitude = { preset = "thesis" }``
    #: flies the thesis's DCM.
    attitude: DcmGains = DcmGains()
    altitude: AltitudeGains = AltitudeGains()
    horizontal: HorizontalGains = HorizontalGains()
    mag_timeout: Real = _g(0.1, unit="s", gt=0, le=10, source="assumed (7 HMC5883L periods)",
                            description="a held magnetometer sample is used at most this long")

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


@njit(cache=True, error_model="numpy", _nrt=False)
def nav_measure(ns: np.ndarray, kind: int, z: np.ndarray) -> None:
    """Hand a reading of ``kind`` (``M_*``) to the estimator; consumed by the next
    :func:`nav_imu`.  ``z`` holds up to ``MEAS_WIDTH[kind]`` entries (the rest: NaN)."""
    o = N_PEND + MEAS_OFFSET[kind]
    ns[o] = 1.0
    for j in range(MEAS_WIDTH[kind]):
        ns[o + 1 + j] = z[j] if j < z.shape[0] else math.nan


@njit(cache=True, error_model="numpy", _nrt=False)
def nav_measure1(ns: np.ndarray, kind: int, z: float) -> None:
    """:func:`nav_measure` for a one-entry reading (barometer, sonar)."""
    o = N_PEND + MEAS_OFFSET[kind]
    ns[o] = 1.0
    ns[o + 1] = z


@njit(cache=True, error_model="numpy", _nrt=False)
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
    """:func:`nav_measure` for each reading flagged new, then :func:`nav_imu`.

    ``sonar`` is the slant range (NaN: no echo); ``gps`` (>= 2,) is the local ENU fix
    (X, Y used), optionally followed (5 entries: X, Y, Z, Xd, Yd) by the receiver's
    horizontal velocity (NaN: not reported).
    """
    if new_mag:
        nav_measure(ns, M_MAG, mag_b)
    if new_baro:
        nav_measure1(ns, M_BARO, baro)
    if new_sonar:
        nav_measure1(ns, M_SONAR, sonar)
    if new_gps:
        nav_measure(ns, M_GPS, gps)
    nav_imu(ns, ng, dt, gyro_b, accel_b, x_hat)


@njit(cache=True, error_model="numpy", _nrt=False)
def nav_imu(
    ns: np.ndarray,
    ng: np.ndarray,
    dt: float,
    gyro_b: np.ndarray,
    accel_b: np.ndarray,
    x_hat: np.ndarray,
) -> None:
    """One estimator step at the IMU rate, consuming the pending readings by kind;
    writes the estimate into ``x_hat`` (16,)."""
    # take the pending readings (the queue is empty afterwards, even if the step returns
    # early before alignment)
    pend = ns[N_PEND:N_PEND + N_MEAS]
    om = MEAS_OFFSET[M_MAG]
    ob = MEAS_OFFSET[M_BARO]
    oso = MEAS_OFFSET[M_SONAR]
    og = MEAS_OFFSET[M_GPS]
    new_mag = pend[om] != 0.0
    new_baro = pend[ob] != 0.0
    new_sonar = pend[oso] != 0.0
    new_gps = pend[og] != 0.0
    for k in range(len(MEAS_OFFSET)):
        pend[MEAS_OFFSET[k]] = 0.0
    mag_b = pend[om + 1:om + 4]
    baro = pend[ob + 1]
    sonar = pend[oso + 1]
    gps = pend[og + 1:og + 6]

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
    hs = ns[N_HOR:N_HOR + NH]
    hg = ng[NG_HOR:NG_HOR + NHG]
    aided, fx, fy = hor_aid_reference(hs, hg)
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
            hs[H_AXIS + KF_BIAS] += rr[0] * cx + rr[1] * cy + rr[2] * cz
            hs[H_AXIS + KF_N + KF_BIAS] += rr[3] * cx + rr[4] * cy + rr[5] * cz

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
    hor_step(hs, hg, aix, aiy, dt, gps, new_gps)

    # estimate in the layout of quadmanip.state
    if hs[H_INIT] != 0.0:
        x_hat[IX] = hs[H_OUT]
        x_hat[IY] = hs[H_OUT + 2]
        x_hat[XV + IX] = hs[H_OUT + 1]
        x_hat[XV + IY] = hs[H_OUT + 3]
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


@njit(cache=True, error_model="numpy", _nrt=True)
def _run_streams(ns, ng, t_imu, gyro, accel, t_meas, z_meas, t_ctrl, x_out, q_out):
    """The estimator over recorded streams: ``t_meas``/``z_meas`` hold one stream per
    measurement kind (``MEAS_KINDS`` order), times (n_k,) and readings (n_k, width_k)."""
    n = t_imu.shape[0]
    idx = np.zeros(len(MEAS_KINDS), np.int64)
    jc = 0
    nc = t_ctrl.shape[0]
    x_hat = np.full(NX, np.nan)
    qbuf = np.zeros(4)
    dcm = ns[N_DCM:N_DCM + NS]
    t_prev = t_imu[0]
    for k in range(n):
        t = t_imu[k]
        # every reading up to this IMU sample is handed over (the latest of a kind wins)
        for m in range(len(MEAS_KINDS)):
            tm = t_meas[m]
            while idx[m] < tm.shape[0] and tm[idx[m]] <= t:
                nav_measure(ns, m, z_meas[m][idx[m]])
                idx[m] += 1
        nav_imu(ns, ng, t - t_prev, gyro[k], accel[k], x_hat)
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
    imu = {}
    for vn in ("gyro", "accel"):
        imu[vn] = arr(vn, 3)
        if imu[vn].shape[0] != t_imu.shape[0]:
            raise InputError(f"streams.{vn}: {imu[vn].shape[0]} rows but t_imu has "
                             f"{t_imu.shape[0]}")
    # one stream per measurement kind, from the fields the sensor table names for it: the
    # first part of a reading is required (its stream may be empty), later ones (the
    # GPS's velocity) may be empty, and are NaN then
    t_meas, z_meas = [], []
    for kind, width in MEAS_KINDS:
        sensor = _MEAS_SENSOR[kind]
        if sensor.stream is None:  # a table sensor without fields of its own
            tt, zz = getattr(streams, "extra", {}).get(
                sensor.name, (np.zeros(0), np.zeros((0, width))))
            tt = np.ascontiguousarray(tt, dtype=np.float64)
            zz = np.ascontiguousarray(zz, dtype=np.float64).reshape(tt.shape[0], -1)
            if tt.ndim != 1 or np.any(np.diff(tt) < 0) or zz.shape[1] < width:
                raise InputError(f"streams.extra[{sensor.name!r}]: expected non-decreasing "
                                 f"times (n,) and readings (n, >= {width})")
            t_meas.append(tt)
            z_meas.append(np.ascontiguousarray(zz[:, :width]))
            continue
        t_field, parts = sensor.stream
        tt = arr(t_field, None)
        if tt.size and np.any(np.diff(tt) < 0):
            raise InputError(f"streams.{t_field}: times must be non-decreasing")
        z = np.full((tt.shape[0], width), np.nan)
        c = 0
        for i, (vn, cols) in enumerate(parts):
            w = max(cols, 1)
            if i == 0:
                vv = arr(vn, cols or None)
                if vv.shape[0] != tt.shape[0]:
                    raise InputError(f"streams.{vn}: {vv.shape[0]} rows but {t_field} has "
                                     f"{tt.shape[0]}")
            else:
                vv = np.ascontiguousarray(getattr(streams, vn, np.zeros((0, w))),
                                          dtype=np.float64)
                if vv.size == 0:
                    c += w
                    continue
                if vv.shape != (tt.shape[0], w):
                    raise InputError(f"streams.{vn}: shape {vv.shape}; expected "
                                     f"({tt.shape[0]}, {w}) or empty")
            if c < width:
                z[:, c:min(c + w, width)] = vv.reshape(tt.shape[0], w)[:, :width - c]
            c += w
        t_meas.append(tt)
        z_meas.append(z)
    if t_ctrl is None:
        if control_rate_hz is None:
            t_ctrl = t_imu.copy()
        else:
            if not (control_rate_hz > 0 and math.isfinite(control_rate_hz)):
                raise InputError(f"control_rate_hz={control_rate_hz}: must be > 0")
            n = int(math.floor((t_imu[-1] - t_imu[0]) * control_rate_hz + 1e-9)) + 1
            t_ctrl = t_imu[0] + np.arange(n) / control_rate_hz
    t_ctrl = np.ascontiguousarray(t_ctrl, dtype=np.float64)
    if t_ctrl.ndim != 1 or np.any(np.diff(t_ctrl) < 0):
        raise InputError("t_ctrl: expected a non-decreasing 1-D array of times")
    x_out = np.full((t_ctrl.size, NX), np.nan)
    q_out = np.full((t_ctrl.size, 4), np.nan)
    _run_streams(new_nav_state(), gains.to_array(), t_imu, imu["gyro"], imu["accel"],
                 tuple(t_meas), tuple(z_meas), t_ctrl, x_out, q_out)
    return EstimatorOutput(t=t_ctrl, x_hat=x_out, quaternion=q_out)
