"""Compiled sensing stage of the simulator: sensors at their own rates -> the estimator.

Called by the simulation loops at every integration-step instant ``t`` (the loop
knows the true state only there).  :func:`sense_step` walks the sensor table
(:data:`quadmanip.sensors.table.SENSORS`; nothing here is written per sensor): each
sensor ``s`` has a next due time on the one schedule of
:mod:`quadmanip.sensors.schedule` (reading ``k`` at ``t0 + k / rate``); when ``t``
reaches it the sensor is read (a reading is therefore taken on the first step instant
at or after its nominal time, as a polled sensor in a fixed-rate loop is: the average
rate is exact, the spacing jitters by at most one step when the rate does not divide
the step rate) by :func:`quadmanip.sensors.schedule.read_sensor`, the table's kernel,
from the true state -- ``latency`` old from the delay line of the true state for a
sensor with latency (the GPS).  The accelerometer runs on the gyro's schedule (the
builder refuses another rate), so the two are read at the same instants (one IMU
read).  Each reading of a sensor with a measurement kind is handed to the estimator as
it is taken (:func:`quadmanip.estimation.navigation.nav_measure`, by kind); every IMU
read runs one :func:`~quadmanip.estimation.navigation.nav_imu`, which consumes them.
The estimate is kept in the state vector (``ST_XHAT``, layout of :mod:`quadmanip.state`)
for the controller.

Noise is drawn beforehand (``quadmanip.sim.sensing``): one array of standard normals
per sensor, row ``j`` for the sensor's ``j``-th reading.  Every reading is also
recorded (time and value), so a run's sensor streams can be replayed through
:func:`quadmanip.estimation.run_estimator`.

Flat layouts (named offsets below, derived from the table; never index by number):

``spec``
    each sensor's spec array (``SP_SPEC + SPEC_OFF[s]``, the ``quadmanip.sensors.specs``
    layouts), then per sensor the sample rate ``SP_RATE + s`` and latency
    ``SP_LATENCY + s``, then the length of the delay line.
``st``
    next due times, reading counts, schedule origin, last IMU time, the sensors' own
    states (``ST_SSTATE + STATE_OFF[s]``: biases, drift, GPS error), their latest
    readings (``ST_READ + READ_OFF[s]``), the estimate ``x_hat`` (16), the nav state,
    a delayed true state (scratch) and last the delay line (variable length).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..estimation.navigation import MEAS_NAMES, NNS, nav_imu, nav_measure
from ..sensors.schedule import delay_push, delay_read, is_due, nominal_time, read_sensor
from ..sensors.specs import SensorSuite
from ..sensors.table import N_SENSORS, SENSOR_ORDER, SENSORS
from ..state import ITH1, ITH2, NQ, NV, NX, XV

#: Sensor order (also the order of the noise, record and count arrays): the table's.
S_GYRO, S_ACCEL = SENSOR_ORDER.index("gyro"), SENSOR_ORDER.index("accel")

# ---------------------------------------------------------------- derived from the table
_SUITE = SensorSuite()
SPEC_SIZE: tuple[int, ...] = tuple(getattr(_SUITE, k.name).to_array().size for k in SENSORS)
SPEC_OFF: tuple[int, ...] = tuple(sum(SPEC_SIZE[:i]) for i in range(N_SENSORS))
STATE_SIZE: tuple[int, ...] = tuple(k.n_state for k in SENSORS)
STATE_OFF: tuple[int, ...] = tuple(sum(STATE_SIZE[:i]) for i in range(N_SENSORS))
WIDTH: tuple[int, ...] = tuple(k.width for k in SENSORS)
READ_OFF: tuple[int, ...] = tuple(sum(WIDTH[:i]) for i in range(N_SENSORS))
#: the estimator's measurement kind of each sensor's readings (-1: the IMU)
MEAS_OF: tuple[int, ...] = tuple(-1 if k.measurement is None else MEAS_NAMES.index(k.measurement)
                                 for k in SENSORS)
#: the sensors whose kernel reads the true acceleration
ACCEL_ROWS: tuple[int, ...] = tuple(i for i, k in enumerate(SENSORS) if k.uses_accel)
#: Width of the recorded rows per sensor: time, then the reading.
REC_WIDTH: tuple[int, ...] = tuple(1 + w for w in WIDTH)

# ---------------------------------------------------------------- spec layout
SP_SPEC = 0  #: + SPEC_OFF[s]: sensor s's spec array
SP_RATE = SP_SPEC + sum(SPEC_SIZE)  #: + sensor index: sample rate [Hz] (sensors.schedule)
SP_LATENCY = SP_RATE + N_SENSORS  #: + sensor index: latency [s] (0: the current state)
SP_LINE_LEN = SP_LATENCY + N_SENSORS  #: length of the delay line in ``st``
SP_SIZE = SP_LINE_LEN + 1

# ---------------------------------------------------------------- state layout
ST_NEXT = 0  #: + sensor: next due time [s]
ST_COUNT = ST_NEXT + N_SENSORS  #: + sensor: readings taken (= next noise row)
ST_T0 = ST_COUNT + N_SENSORS  #: origin of the schedule (reading 0 of every sensor) [s]
ST_T_IMU = ST_T0 + 1  #: time of the last IMU read [s] (NaN: none yet)
ST_SSTATE = ST_T_IMU + 1  #: + STATE_OFF[s]: sensor s's own state
ST_READ = ST_SSTATE + sum(STATE_SIZE)  #: + READ_OFF[s]: sensor s's latest reading
ST_XHAT = ST_READ + sum(WIDTH)  #: the estimate (NX), layout of quadmanip.state
ST_NAV = ST_XHAT + NX  #: nav state (navigation.NNS)
ST_QD = ST_NAV + NNS  #: scratch: the delayed true q (NQ) a sensor with latency sees
ST_VD = ST_QD + NQ  #: and v (NV)
ST_LINE = ST_VD + NV  #: delay line of the true state (schedule.delay_line), to the end


@njit(cache=True, error_model="numpy", _nrt=False)
def imu_due(st, t):
    """True when a sensor that reads the true acceleration (the accelerometer: the
    table's ``uses_accel``) is due at step instant ``t``: the loop then computes it."""
    for s in ACCEL_ROWS:
        if is_due(t, st[ST_NEXT + s]):
            return True
    return False


@njit(cache=True, error_model="numpy", _nrt=False)
def _advance(st, spec, s, t):
    """Count reading ``s`` and schedule the next one at its nominal instant
    ``t0 + k / rate`` (:mod:`quadmanip.sensors.schedule`, as ``simulate_sensors``)."""
    st[ST_COUNT + s] += 1.0
    st[ST_NEXT + s] = nominal_time(st[ST_T0], st[ST_COUNT + s], spec[SP_RATE + s])
    # a step longer than the period would read several at once: refused by the builder
    while st[ST_NEXT + s] <= t:
        st[ST_COUNT + s] += 1.0
        st[ST_NEXT + s] = nominal_time(st[ST_T0], st[ST_COUNT + s], spec[SP_RATE + s])


@njit(cache=True, error_model="numpy", _nrt=False)
def sense_step(t, q, v, vdot, spec, st, noise, rec, ng):
    """Read the sensors due at step instant ``t`` and run the estimator on an IMU read.

    Parameters
    ----------
    t : float
        Step instant [s].
    q, v : (8,) true state; ``vdot`` (8,) its true acceleration (read only when
        :func:`imu_due`: pass anything otherwise).
    spec, st : flat spec and state (module layouts); ``st`` is updated.
    noise : tuple of (n_s, n_noise_s) arrays of standard normals, one per sensor of
        the table.
    rec : tuple of (n_s, REC_WIDTH[s]) arrays, the readings recorded.
    ng : nav gains (``NavGains().to_array()``).

    Returns True when an IMU read (and a nav step) happened.
    """
    line = st[ST_LINE:ST_LINE + int(spec[SP_LINE_LEN])]
    delay_push(line, t, q, v)
    ns = st[ST_NAV:ST_NAV + NNS]
    qd = st[ST_QD:ST_QD + NQ]
    vd = st[ST_VD:ST_VD + NV]
    qvd = st[ST_QD:ST_VD + NV]  # the two above, as delay_read fills them
    imu = False
    for s in range(N_SENSORS):
        if not is_due(t, st[ST_NEXT + s]):
            continue
        j = int(st[ST_COUNT + s])
        if j < noise[s].shape[0]:
            out = st[ST_READ + READ_OFF[s]:ST_READ + READ_OFF[s] + WIDTH[s]]
            sp = spec[SP_SPEC + SPEC_OFF[s]:SP_SPEC + SPEC_OFF[s] + SPEC_SIZE[s]]
            ss = st[ST_SSTATE + STATE_OFF[s]:ST_SSTATE + STATE_OFF[s] + STATE_SIZE[s]]
            lat = spec[SP_LATENCY + s]
            if lat > 0.0:
                delay_read(line, t - lat, qvd)
                read_sensor(s, qd, vd, vdot, sp, ss, noise[s][j], out)
            else:
                read_sensor(s, q, v, vdot, sp, ss, noise[s][j], out)
            r = rec[s][j]
            r[0] = t
            for i in range(WIDTH[s]):
                r[1 + i] = out[i]
            if MEAS_OF[s] >= 0:
                nav_measure(ns, MEAS_OF[s], out)
            elif s == S_GYRO:
                imu = True
        _advance(st, spec, s, t)
    if not imu:
        return False
    dt = 0.0 if math.isnan(st[ST_T_IMU]) else t - st[ST_T_IMU]
    st[ST_T_IMU] = t
    # the readings handed over since the last IMU read are consumed here, by kind
    og = ST_READ + READ_OFF[S_GYRO]
    oa = ST_READ + READ_OFF[S_ACCEL]
    nav_imu(ns, ng, dt, st[og:og + 3], st[oa:oa + 3], st[ST_XHAT:ST_XHAT + NX])
    return True


@njit(cache=True, error_model="numpy", _nrt=True)
def preflight(t0, step, n, x0, spec, st, noise, rec, ng):
    """Read the sensors and run the estimator at the ``n`` step instants
    ``t0 + i step`` before the run, the vehicle at rest at ``x0[:8]`` (the board on
    the pad: zero velocity, specific force ``+g`` up)."""
    q = x0[:8].copy()
    v = np.zeros(8)
    vdot = np.zeros(8)
    for i in range(n):
        sense_step(t0 + i * step, q, v, vdot, spec, st, noise, rec, ng)


@njit(cache=True, error_model="numpy", _nrt=False)
def estimate_into(st, q, v, meas):
    """Write the estimate into the controller's ``meas`` (q 8, v 8): every vehicle entry
    from the estimator, the joints (servo angles and rates) from ``q``, ``v``."""
    for i in range(NX):
        meas[i] = st[ST_XHAT + i]
    for i in (ITH1, ITH2):
        meas[i] = q[i]
        meas[XV + i] = v[i]
