"""Compiled sensing stage of the simulator: sensors at their own rates -> the estimator.

Called by the simulation loops at every integration-step instant ``t`` (the loop
knows the true state only there).  Each sensor ``s`` has a next due time; when
``t`` reaches it the sensor is read from the true state (a reading is therefore
taken on the first step instant at or after its nominal time, as a polled
sensor in a fixed-rate loop is: the average rate is exact, the spacing jitters
by at most one step when the rate does not divide the step rate).  The
gyro and accelerometer are read together at the gyro's rate (one IMU read);
each slower reading is handed to the estimator as it is taken
(:func:`quadmanip.estimation.navigation.nav_measure`, by measurement kind), and every
IMU read runs one :func:`~quadmanip.estimation.navigation.nav_imu`, which consumes
them.  The
estimate is kept in the state vector (``ST_XHAT``, layout of
:mod:`quadmanip.state`) for the controller.

The GPS delay line records the true position at every step instant.  Noise is
drawn beforehand (``quadmanip.sim.sensing``): one array of standard normals per
sensor, row ``j`` for the sensor's ``j``-th reading.  Every reading is also
recorded (time and value), so a run's sensor streams can be replayed through
:func:`quadmanip.estimation.run_estimator`.

Flat layouts (named offsets below; never index by number):

``spec``
    the six sensors' spec arrays (``SP_*`` offsets, the ``quadmanip.sensors.specs``
    layouts), then the sample rates ``SP_RATE + s`` for ``s`` in
    :data:`SENSOR_ORDER` (the accelerometer's period is the gyro's).
``st``
    next due times, reading counts, last IMU time,
    sensor states (gyro and accelerometer biases, barometer drift), the latest
    readings, the estimate ``x_hat`` (16), the nav state, and last the GPS delay
    line (variable length).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..estimation.navigation import M_BARO, M_GPS, M_MAG, M_SONAR, NNS, nav_imu, nav_measure
from ..sensors.models import (
    accel_sample,
    baro_sample,
    gps_delayed,
    gps_push,
    gps_sample,
    gyro_sample,
    mag_sample,
    sonar_sample,
)
from ..sensors.schedule import is_due, nominal_time
from ..sensors.specs import GP_LATENCY, GP_NOISE, NAC, NACS, NBA, NBAS, NGP, NGY, NGYS, NMG, NSO
from ..sensors.table import N_SENSORS, SENSOR_ORDER
from ..state import ITH1, ITH2, IX, IY, NX, XV

#: Sensor order (also the order of the noise and count arrays): the sensor table's
#: (:data:`quadmanip.sensors.table.SENSORS`).
S_GYRO, S_ACCEL, S_MAG, S_BARO, S_SONAR, S_GPS = (SENSOR_ORDER.index(n) for n in (
    "gyro", "accel", "mag", "baro", "sonar", "gps"))

# ---------------------------------------------------------------- spec layout
SP_GYRO = 0
SP_ACCEL = SP_GYRO + NGY
SP_MAG = SP_ACCEL + NAC
SP_BARO = SP_MAG + NMG
SP_SONAR = SP_BARO + NBA
SP_GPS = SP_SONAR + NSO
SP_RATE = SP_GPS + NGP  #: + sensor index: sample rate [Hz] (sensors.schedule)
SP_GPS_VEL_SIGMA = SP_RATE + N_SENSORS  #: GPS velocity noise std [m/s] (< 0: no velocity)
SP_LINE_LEN = SP_GPS_VEL_SIGMA + 1  #: length of each GPS delay line in ``st``
SP_SIZE = SP_LINE_LEN + 1

# ---------------------------------------------------------------- state layout
ST_NEXT = 0  #: + sensor: next due time [s]
ST_COUNT = ST_NEXT + N_SENSORS  #: + sensor: readings taken (= next noise row)
ST_T0 = ST_COUNT + N_SENSORS  #: origin of the schedule (reading 0 of every sensor) [s]
ST_T_IMU = ST_T0 + 1  #: time of the last IMU read [s] (NaN: none yet)
ST_GYRO_S = ST_T_IMU + 1  #: gyro state (bias)
ST_ACCEL_S = ST_GYRO_S + NGYS  #: accelerometer state (bias)
ST_BARO_S = ST_ACCEL_S + NACS  #: barometer state (drift)
ST_GYRO = ST_BARO_S + NBAS  #: last gyro reading (3) [rad/s]
ST_ACCEL = ST_GYRO + 3  #: last accelerometer reading (3) [m/s^2]
ST_MAG = ST_ACCEL + 3  #: last magnetometer reading (3) [T]
ST_BARO = ST_MAG + 3  #: last barometer altitude [m]
ST_SONAR = ST_BARO + 1  #: last sonar range [m] (NaN: no echo)
ST_GPS_FIX = ST_SONAR + 1  #: last GPS fix (5): X, Y, Z [m], Xd, Yd [m/s] (NaN: none)
ST_XHAT = ST_GPS_FIX + 5  #: the estimate (NX), layout of quadmanip.state
ST_NAV = ST_XHAT + NX  #: nav state (navigation.NNS)
ST_SCRATCH = ST_NAV + NNS  #: scratch (3)
ST_GPS_LINE = ST_SCRATCH + 3  #: GPS delay line of the position (models.gps_state)
#: then the delay line of the velocity (same length, spec[SP_LINE_LEN]), to the end

#: Width of the recorded rows per sensor stream: IMU (t, gyro 3, accel 3), mag (t, 3),
#: baro (t, z), sonar (t, range), GPS (t, X, Y, Z, Xd, Yd).
REC_IMU, REC_MAG, REC_BARO, REC_SONAR, REC_GPS = range(5)
REC_WIDTH: tuple[int, ...] = (7, 4, 2, 2, 6)

#: Extra standard normals per GPS fix for the velocity (Xd, Yd).
GPS_VEL_NOISE = 2


@njit(cache=True)
def imu_due(st, t):
    """True when the IMU is read at step instant ``t``."""
    return is_due(t, st[ST_NEXT + S_GYRO])


@njit(cache=True)
def _due(st, s, t):
    return is_due(t, st[ST_NEXT + s])


@njit(cache=True)
def _advance(st, spec, s, t):
    """Count reading ``s`` and schedule the next one at its nominal instant
    ``t0 + k / rate`` (:mod:`quadmanip.sensors.schedule`, as ``simulate_sensors``)."""
    st[ST_COUNT + s] += 1.0
    st[ST_NEXT + s] = nominal_time(st[ST_T0], st[ST_COUNT + s], spec[SP_RATE + s])
    # a step longer than the period would read several at once: refused by the builder
    while st[ST_NEXT + s] <= t:
        st[ST_COUNT + s] += 1.0
        st[ST_NEXT + s] = nominal_time(st[ST_T0], st[ST_COUNT + s], spec[SP_RATE + s])


@njit(cache=True)
def sense_step(t, q, v, vdot, spec, st, noise, rec, ng):
    """Read the sensors due at step instant ``t`` and run the estimator on an IMU read.

    Parameters
    ----------
    t : float
        Step instant [s].
    q, v : (8,) true state; ``vdot`` (8,) its true acceleration (read only when
        the IMU is due, see :func:`imu_due`: pass anything otherwise).
    spec, st : flat spec and state (module layouts); ``st`` is updated.
    noise : tuple of six (n_s, width_s) arrays of standard normals, in
        :data:`SENSOR_ORDER`.
    rec : tuple of five (n_s, REC_WIDTH) arrays, the readings recorded.
    ng : nav gains (``NavGains().to_array()``).

    Returns True when an IMU read (and a nav step) happened.
    """
    n_line = int(spec[SP_LINE_LEN])
    pline = st[ST_GPS_LINE:ST_GPS_LINE + n_line]
    vline = st[ST_GPS_LINE + n_line:ST_GPS_LINE + 2 * n_line]
    gps_push(pline, t, q)
    gps_push(vline, t, v)  # v[IX], v[IY], v[IZ] are Xd, Yd, Zd: the same delay line
    # slow sensors first, so that an IMU read at the same instant sees them as new
    if _due(st, S_MAG, t):
        j = int(st[ST_COUNT + S_MAG])
        if j < noise[S_MAG].shape[0]:
            mag_sample(q, spec[SP_MAG:SP_BARO], noise[S_MAG][j], st[ST_MAG:ST_MAG + 3])
            r = rec[REC_MAG][j]
            r[0] = t
            for i in range(3):
                r[1 + i] = st[ST_MAG + i]
            nav_measure(st[ST_NAV:ST_NAV + NNS], M_MAG, st[ST_MAG:ST_MAG + 3])
        _advance(st, spec, S_MAG, t)
    if _due(st, S_BARO, t):
        j = int(st[ST_COUNT + S_BARO])
        if j < noise[S_BARO].shape[0]:
            st[ST_BARO] = baro_sample(q, spec[SP_BARO:SP_SONAR], st[ST_BARO_S:ST_BARO_S + NBAS],
                                      noise[S_BARO][j])
            rec[REC_BARO][j, 0] = t
            rec[REC_BARO][j, 1] = st[ST_BARO]
            nav_measure(st[ST_NAV:ST_NAV + NNS], M_BARO, st[ST_BARO:ST_BARO + 1])
        _advance(st, spec, S_BARO, t)
    if _due(st, S_SONAR, t):
        j = int(st[ST_COUNT + S_SONAR])
        if j < noise[S_SONAR].shape[0]:
            st[ST_SONAR] = sonar_sample(q, spec[SP_SONAR:SP_GPS], noise[S_SONAR][j])
            rec[REC_SONAR][j, 0] = t
            rec[REC_SONAR][j, 1] = st[ST_SONAR]
            nav_measure(st[ST_NAV:ST_NAV + NNS], M_SONAR, st[ST_SONAR:ST_SONAR + 1])
        _advance(st, spec, S_SONAR, t)
    if _due(st, S_GPS, t):
        j = int(st[ST_COUNT + S_GPS])
        if j < noise[S_GPS].shape[0]:
            nz = noise[S_GPS][j]
            fix = st[ST_GPS_FIX:ST_GPS_FIX + 5]
            ok = gps_sample(pline, spec[SP_GPS:SP_RATE], t, nz, fix[:3])
            if not ok:
                for i in range(5):
                    fix[i] = math.nan
            sv = spec[SP_GPS_VEL_SIGMA]
            vel = st[ST_SCRATCH:ST_SCRATCH + 3]
            if ok and sv >= 0.0 and gps_delayed(vline, t - spec[SP_GPS + GP_LATENCY], vel):
                # Doppler velocity (NMEA RMC speed and course), as old as the position
                fix[3] = vel[IX] + sv * nz[GP_NOISE]
                fix[4] = vel[IY] + sv * nz[GP_NOISE + 1]
            elif ok:
                fix[3] = math.nan
                fix[4] = math.nan
            r = rec[REC_GPS][j]
            r[0] = t
            for i in range(5):
                r[1 + i] = fix[i]
            nav_measure(st[ST_NAV:ST_NAV + NNS], M_GPS, fix)
        _advance(st, spec, S_GPS, t)
    if not imu_due(st, t):
        return False
    j = int(st[ST_COUNT + S_GYRO])
    if j >= noise[S_GYRO].shape[0]:
        _advance(st, spec, S_GYRO, t)
        return False
    gyro_sample(q, v, spec[SP_GYRO:SP_ACCEL], st[ST_GYRO_S:ST_GYRO_S + NGYS], noise[S_GYRO][j],
                st[ST_GYRO:ST_GYRO + 3])
    accel_sample(q, v, vdot, spec[SP_ACCEL:SP_MAG], st[ST_ACCEL_S:ST_ACCEL_S + NACS],
                 noise[S_ACCEL][j], st[ST_ACCEL:ST_ACCEL + 3])
    r = rec[REC_IMU][j]
    r[0] = t
    for i in range(3):
        r[1 + i] = st[ST_GYRO + i]
        r[4 + i] = st[ST_ACCEL + i]
    dt = 0.0 if math.isnan(st[ST_T_IMU]) else t - st[ST_T_IMU]
    st[ST_T_IMU] = t
    # the readings handed over since the last IMU read are consumed here, by kind
    nav_imu(st[ST_NAV:ST_NAV + NNS], ng, dt, st[ST_GYRO:ST_GYRO + 3], st[ST_ACCEL:ST_ACCEL + 3],
            st[ST_XHAT:ST_XHAT + NX])
    st[ST_COUNT + S_ACCEL] += 1.0
    _advance(st, spec, S_GYRO, t)
    return True


@njit(cache=True)
def preflight(t0, step, n, x0, spec, st, noise, rec, ng):
    """Read the sensors and run the estimator at the ``n`` step instants
    ``t0 + i step`` before the run, the vehicle at rest at ``x0[:8]`` (the board on
    the pad: zero velocity, specific force ``+g`` up)."""
    q = x0[:8].copy()
    v = np.zeros(8)
    vdot = np.zeros(8)
    for i in range(n):
        sense_step(t0 + i * step, q, v, vdot, spec, st, noise, rec, ng)


@njit(cache=True)
def estimate_into(st, q, v, meas):
    """Write the estimate into the controller's ``meas`` (q 8, v 8): every vehicle entry
    from the estimator, the joints (servo angles and rates) from ``q``, ``v``."""
    for i in range(NX):
        meas[i] = st[ST_XHAT + i]
    for i in (ITH1, ITH2):
        meas[i] = q[i]
        meas[XV + i] = v[i]
