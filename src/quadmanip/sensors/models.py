"""Sensor sample kernels (numba) fed by the simulator's true state.

Every kernel takes the true state in the layout of :mod:`quadmanip.state`
(``q`` (8,), ``v`` (8,), and for the accelerometer ``v_dot`` (8,) =
``[Xdd, Ydd, Zdd (inertial), pdot, qdot, rdot, th1dd, th2dd]``), a flat spec
array (``specs.*_`` layouts, from ``Spec.to_array()``), the sensor's own state
array where it has memory (biases, drift, GPS delay line), and a row of
**standard normal draws** ``noise``.  Kernels cannot take a
``numpy.random.Generator``, so the caller draws the noise from a seeded
Generator (``rng.standard_normal((n_samples, *_NOISE))``) and passes rows in:
runs are reproducible by seed, and each sensor should get its own child
generator (``rng.spawn``) so that changing one sensor's rate does not change the
others' noise.

Models (thesis Chapter 2, "Sensors"; values in :mod:`quadmanip.sensors.specs`):

* gyro: ``omega_m = omega_b + b + sigma n``, ``b <- b + sigma_rw sqrt(T) n_b``;
* accelerometer: specific force ``f_b = R_IB^T (a_I - g_I)``, ``g_I = (0, 0, -g)``,
  plus bias and white noise (IMU at the centre of mass: decision, no lever arm);
* magnetometer: ``m_b = R_IB^T m_I + hard_iron + sigma n`` (m_I in ENU);
* barometer: altitude ``Z + offset + drift + sigma n``, quantised to 1 Pa;
* sonar: slant range ``(Z - Z_ground) / (cos phi cos theta)`` along body -z, NaN
  (no reading) outside [min, max] or beyond the beam half-angle;
* GPS: the position ``latency`` seconds ago plus (optionally Gauss-Markov) noise, and
  the horizontal velocity as old plus white noise (NMEA RMC speed and course).

All outputs are saturated at the full-scale range and quantised to the LSB.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..rotations import to_body as _to_body
from ..state import IPHI, IPSI, ITHETA, IX, IY, IZ
from .specs import (
    AC_G,
    AC_LSB,
    AC_RANGE,
    AC_RW_STEP,
    AC_SIGMA,
    ACS_BIAS,
    BA_LSB,
    BA_OFFSET,
    BA_RW_STEP,
    BA_SIGMA,
    BAS_DRIFT,
    GP_GM_A,
    GP_GM_B,
    GP_LATENCY,
    GP_NOISE,
    GP_SIGMA_H,
    GP_SIGMA_V,
    GP_VEL_SIGMA,
    GPS_BUF,
    GPS_CAP,
    GPS_COUNT,
    GPS_ERR,
    GPS_HEAD,
    GPS_REC,
    GY_LSB,
    GY_RANGE,
    GY_RW_STEP,
    GY_SIGMA,
    GYS_BIAS,
    MG_FIELD,
    MG_HARD_IRON,
    MG_LSB,
    MG_RANGE,
    MG_SIGMA,
    SO_COS_HALF,
    SO_GROUND,
    SO_LSB,
    SO_MAX,
    SO_MIN,
    SO_SIGMA,
)

# the kernels embed the layouts of specs.py and state.py: rebuild the cache if they change


@njit(cache=True, error_model="numpy", _nrt=False)
def _adc(x: float, lsb: float, full_scale: float) -> float:
    """Saturate at +-full_scale, then quantise to the nearest LSB (lsb = 0: none)."""
    if x > full_scale:
        x = full_scale
    elif x < -full_scale:
        x = -full_scale
    if lsb > 0.0:
        x = round(x / lsb) * lsb
    return x


@njit(cache=True, error_model="numpy", _nrt=False)
def gyro_sample(q: np.ndarray, v: np.ndarray, spec: np.ndarray, state: np.ndarray,
                noise: np.ndarray, out: np.ndarray) -> None:
    """One gyro sample ``out`` (3,) [rad/s]; advances the bias random walk in ``state``.

    ``noise`` (6,) standard normals: white (0:3), bias walk (3:6).
    """
    for i in range(3):
        b = state[GYS_BIAS + i]
        out[i] = _adc(v[IPHI + i] + b + spec[GY_SIGMA] * noise[i], spec[GY_LSB], spec[GY_RANGE])
        state[GYS_BIAS + i] = b + spec[GY_RW_STEP] * noise[3 + i]


@njit(cache=True, error_model="numpy", _nrt=False)
def accel_sample(q: np.ndarray, v: np.ndarray, v_dot: np.ndarray, spec: np.ndarray,
                 state: np.ndarray, noise: np.ndarray, out: np.ndarray) -> None:
    """One accelerometer sample ``out`` (3,) [m/s^2]: ``R_IB^T (a_I - g_I)`` + bias + noise.

    ``noise`` (6,): white (0:3), bias walk (3:6).
    """
    fx, fy, fz = _to_body(q[IPHI], q[ITHETA], q[IPSI], v_dot[IX], v_dot[IY],
                          v_dot[IZ] + spec[AC_G])
    f = (fx, fy, fz)
    for i in range(3):
        b = state[ACS_BIAS + i]
        out[i] = _adc(f[i] + b + spec[AC_SIGMA] * noise[i], spec[AC_LSB], spec[AC_RANGE])
        state[ACS_BIAS + i] = b + spec[AC_RW_STEP] * noise[3 + i]


@njit(cache=True, error_model="numpy", _nrt=False)
def mag_sample(q: np.ndarray, spec: np.ndarray, noise: np.ndarray, out: np.ndarray) -> None:
    """One magnetometer sample ``out`` (3,) [T]: ``R_IB^T m_I`` + hard iron + noise."""
    mx, my, mz = _to_body(q[IPHI], q[ITHETA], q[IPSI], spec[MG_FIELD], spec[MG_FIELD + 1],
                          spec[MG_FIELD + 2])
    m = (mx, my, mz)
    for i in range(3):
        out[i] = _adc(m[i] + spec[MG_HARD_IRON + i] + spec[MG_SIGMA] * noise[i],
                      spec[MG_LSB], spec[MG_RANGE])


@njit(cache=True, error_model="numpy", _nrt=False)
def baro_sample(q: np.ndarray, spec: np.ndarray, state: np.ndarray, noise: np.ndarray) -> float:
    """One barometric altitude [m] (``noise`` (2,): white, drift walk)."""
    d = state[BAS_DRIFT]
    z = q[IZ] + spec[BA_OFFSET] + d + spec[BA_SIGMA] * noise[0]
    state[BAS_DRIFT] = d + spec[BA_RW_STEP] * noise[1]
    if spec[BA_LSB] > 0.0:
        z = round(z / spec[BA_LSB]) * spec[BA_LSB]
    return z


@njit(cache=True, error_model="numpy", _nrt=False)
def sonar_sample(q: np.ndarray, spec: np.ndarray, noise: np.ndarray) -> float:
    """One sonar range [m] along body -z, or NaN when no echo (out of range or tilted).

    Flat ground at ``Z = ground``; the slant range is ``h / (cos phi cos theta)``.
    """
    h = q[IZ] - spec[SO_GROUND]
    c = math.cos(q[IPHI]) * math.cos(q[ITHETA])
    if c < spec[SO_COS_HALF] or h <= 0.0:
        return math.nan
    r = h / c
    if r < spec[SO_MIN] or r > spec[SO_MAX]:
        return math.nan
    r = r + spec[SO_SIGMA] * noise[0]
    if spec[SO_LSB] > 0.0:
        r = round(r / spec[SO_LSB]) * spec[SO_LSB]
    return r


# --------------------------------------------------------------------------- GPS
def gps_state(latency: float, push_dt: float, margin: int = 4) -> np.ndarray:
    """A GPS state with a delay line long enough for ``latency`` at ``push_dt`` pushes."""
    cap = int(math.ceil(max(latency, 0.0) / push_dt)) + margin
    s = np.zeros(GPS_BUF + GPS_REC * cap)
    s[GPS_CAP] = cap
    return s


@njit(cache=True, error_model="numpy", _nrt=False)
def gps_push(state: np.ndarray, t: float, q: np.ndarray) -> None:
    """Record the true position at time ``t`` into the delay line (call every sim step)."""
    cap = int(state[GPS_CAP])
    head = int(state[GPS_HEAD])
    base = GPS_BUF + GPS_REC * head
    state[base] = t
    state[base + 1] = q[IX]
    state[base + 2] = q[IY]
    state[base + 3] = q[IZ]
    state[GPS_HEAD] = (head + 1) % cap
    if state[GPS_COUNT] < cap:
        state[GPS_COUNT] += 1.0


@njit(cache=True, error_model="numpy", _nrt=False)
def ring_interp(line: np.ndarray, head_i: int, count_i: int, cap_i: int, buf: int,
                rec: int, t: float, out: np.ndarray) -> bool:
    """The values at time ``t`` of a ring buffer of records ``(t, x_0 .. x_{rec-2})``
    in ``line`` (head, count and capacity at the given indices, records from ``buf``)
    into ``out``: linear interpolation between the records around ``t``, clamped at
    the buffer's ends.  False when it is empty.  The one reader of both delay lines
    (the GPS position's, :func:`gps_delayed`, and the true state's,
    :func:`quadmanip.sensors.schedule.delay_read`)."""
    cap = int(line[cap_i])
    count = int(line[count_i])
    if count == 0:
        return False
    head = int(line[head_i])
    # newest first: walk back until a record at or before t
    prev = -1
    base = 0
    for k in range(count):
        idx = (head - 1 - k) % cap
        base = buf + rec * idx
        if line[base] <= t:
            break
        prev = idx
        base = -1
    if base < 0:  # older than the whole line: the oldest record
        base = buf + rec * prev
        prev = -1
    if prev < 0:
        for i in range(rec - 1):
            out[i] = line[base + 1 + i]
        return True
    pb = buf + rec * prev
    span = line[pb] - line[base]
    a = (t - line[base]) / span if span > 0.0 else 0.0
    for i in range(rec - 1):
        x0 = line[base + 1 + i]
        out[i] = x0 + a * (line[pb + 1 + i] - x0)
    return True


@njit(cache=True, error_model="numpy", _nrt=False)
def gps_delayed(state: np.ndarray, t: float, out: np.ndarray) -> bool:
    """Position at time ``t`` from the delay line (linear interpolation, clamped at its ends)."""
    return ring_interp(state, GPS_HEAD, GPS_COUNT, GPS_CAP, GPS_BUF, GPS_REC, t, out)


@njit(cache=True, error_model="numpy", _nrt=False)
def gps_error_step(spec: np.ndarray, state: np.ndarray, noise: np.ndarray,
                   pos: np.ndarray, out: np.ndarray) -> None:
    """``out = pos + e``, ``e <- a e + b sigma n`` (Gauss-Markov; white when a = 0)."""
    a = spec[GP_GM_A]
    b = spec[GP_GM_B]
    for j in range(3):
        sig = spec[GP_SIGMA_V] if j == 2 else spec[GP_SIGMA_H]
        e = a * state[GPS_ERR + j] + b * sig * noise[j]
        state[GPS_ERR + j] = e
        out[j] = pos[j] + e


@njit(cache=True, error_model="numpy", _nrt=True)
def gps_sample(state: np.ndarray, spec: np.ndarray, t: float, noise: np.ndarray,
               out: np.ndarray) -> bool:
    """One GPS fix at time ``t``: the delay line's position at ``t - latency`` plus noise."""
    pos = np.empty(3)
    if not gps_delayed(state, t - spec[GP_LATENCY], pos):
        return False
    gps_error_step(spec, state, noise, pos, out)
    return True


# --------------------------------------------------------------------------- table kernels
# One signature for every sensor, the ``kernel`` column of quadmanip.sensors.table:
# ``read_<name>(q, v, v_dot, spec, state, noise, out)``: the true state the sensor sees
# (already ``latency`` old: the scheduler delays it, quadmanip.sensors.schedule), its
# flat spec, its own state (biases, drift, GPS error; may be empty), one row of standard
# normals and the reading ``out`` (the table's ``width``).  ``v_dot`` is valid only for
# the rows with ``uses_accel`` (the simulator computes it only when one of them is due).


@njit(cache=True, error_model="numpy", _nrt=False)
def read_gyro(q: np.ndarray, v: np.ndarray, v_dot: np.ndarray, spec: np.ndarray,
              state: np.ndarray, noise: np.ndarray, out: np.ndarray) -> None:
    """Table kernel of the gyro: :func:`gyro_sample`, ``out`` (3,) [rad/s]."""
    gyro_sample(q, v, spec, state, noise, out)


@njit(cache=True, error_model="numpy", _nrt=False)
def read_accel(q: np.ndarray, v: np.ndarray, v_dot: np.ndarray, spec: np.ndarray,
               state: np.ndarray, noise: np.ndarray, out: np.ndarray) -> None:
    """Table kernel of the accelerometer: :func:`accel_sample`, ``out`` (3,) [m/s^2]."""
    accel_sample(q, v, v_dot, spec, state, noise, out)


@njit(cache=True, error_model="numpy", _nrt=False)
def read_mag(q: np.ndarray, v: np.ndarray, v_dot: np.ndarray, spec: np.ndarray,
             state: np.ndarray, noise: np.ndarray, out: np.ndarray) -> None:
    """Table kernel of the magnetometer: :func:`mag_sample`, ``out`` (3,) [T]."""
    mag_sample(q, spec, noise, out)


@njit(cache=True, error_model="numpy", _nrt=False)
def read_baro(q: np.ndarray, v: np.ndarray, v_dot: np.ndarray, spec: np.ndarray,
              state: np.ndarray, noise: np.ndarray, out: np.ndarray) -> None:
    """Table kernel of the barometer: :func:`baro_sample`, ``out`` (1,) [m]."""
    out[0] = baro_sample(q, spec, state, noise)


@njit(cache=True, error_model="numpy", _nrt=False)
def read_sonar(q: np.ndarray, v: np.ndarray, v_dot: np.ndarray, spec: np.ndarray,
               state: np.ndarray, noise: np.ndarray, out: np.ndarray) -> None:
    """Table kernel of the sonar: :func:`sonar_sample`, ``out`` (1,) [m] (NaN: no echo)."""
    out[0] = sonar_sample(q, spec, noise)


@njit(cache=True, error_model="numpy", _nrt=False)
def read_gps(q: np.ndarray, v: np.ndarray, v_dot: np.ndarray, spec: np.ndarray,
             state: np.ndarray, noise: np.ndarray, out: np.ndarray) -> None:
    """Table kernel of the GPS: ``out`` (5,) = X, Y, Z [m] of the (delayed) true state
    plus the error of :func:`gps_error_step` (``state``: the Gauss-Markov error, 3), then
    Xd, Yd [m/s] plus white noise of ``spec[GP_VEL_SIGMA]`` (NaN when it is < 0: no
    velocity).  ``noise`` (5,): position (``GP_NOISE``), then velocity."""
    gps_error_step(spec, state, noise, q[IX:IZ + 1], out)
    sv = spec[GP_VEL_SIGMA]
    if sv >= 0.0:
        # Doppler velocity (NMEA RMC speed and course), as old as the position
        out[3] = v[IX] + sv * noise[GP_NOISE]
        out[4] = v[IY] + sv * noise[GP_NOISE + 1]
    else:
        out[3] = math.nan
        out[4] = math.nan
