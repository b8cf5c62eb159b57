"""Python faces of the sensor kernels: per-step sensor objects and batch streams.

* :class:`SensorModel` is the sensors stage's interface (a ``typing.Protocol``);
  :class:`Gyro`, :class:`Accelerometer`, :class:`Magnetometer`,
  :class:`Barometer`, :class:`Sonar` and :class:`Gps` implement it, one sample per
  call, each with its own seeded Generator.
* :func:`simulate_sensors` samples a whole true trajectory, every sensor at its
  own rate, in compiled loops, and returns :class:`SensorStreams`
  (the input of :func:`quadmanip.estimation.run_estimator`).

A compiled simulator loop should call the kernels of
:mod:`quadmanip.sensors.models` directly, with noise drawn beforehand from one
child Generator per sensor (see :func:`draw_noise`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

from ..errors import InputError
from ..state import IPHI, IPSI, IX, IZ, NQ, NV
from . import models as m
from .schedule import sample_times
from .specs import (
    AC_NOISE,
    BA_NOISE,
    GP_NOISE,
    GY_NOISE,
    MG_NOISE,
    SO_NOISE,
    AccelSpec,
    BaroSpec,
    GpsSpec,
    GyroSpec,
    MagSpec,
    SensorSuite,
    SonarSpec,
)
from .table import SENSOR_ORDER as TABLE_ORDER

__all__ = [
    "Accelerometer",
    "Barometer",
    "Gps",
    "Gyro",
    "Magnetometer",
    "SensorModel",
    "SensorStreams",
    "Sonar",
    "draw_noise",
    "sample_times",
    "simulate_sensors",
]

#: Order in which :func:`simulate_sensors` spawns one child Generator per sensor (the
#: sensor table's, :data:`quadmanip.sensors.table.SENSORS`).
SENSOR_ORDER: tuple[str, ...] = TABLE_ORDER


def draw_noise(rng: np.random.Generator, n: int, width: int) -> np.ndarray:
    """``n`` rows of ``width`` standard normals (float64, C order) for a kernel loop."""
    return np.ascontiguousarray(rng.standard_normal((n, width)))


def _vec(x: np.ndarray, n: int, name: str) -> np.ndarray:
    a = np.ascontiguousarray(x, dtype=np.float64)
    if a.shape != (n,):
        raise InputError(f"{name}: shape {a.shape}; expected ({n},)")
    if not np.all(np.isfinite(a)):
        raise InputError(f"{name}: contains NaN or inf")
    return a


@runtime_checkable
class SensorModel(Protocol):
    """One sensor: ``sample`` returns its reading for the true state at time ``t``.

    Every implementation samples at its own ``rate_hz`` (the caller decides when
    to call), draws its randomness from the seeded Generator it was given, and
    returns an array (NaN entries = no reading).
    """

    rate_hz: float

    def sample(self, t: float, q: np.ndarray, v: np.ndarray, v_dot: np.ndarray) -> np.ndarray:
        """Reading for the true state ``q`` (8,), ``v`` (8,), ``v_dot`` (8,) at time ``t``."""
        ...


class _Sensor:
    def __init__(self, spec, rng: np.random.Generator) -> None:
        if not isinstance(rng, np.random.Generator):
            raise InputError(f"rng: {type(rng).__name__}; expected a seeded numpy.random.Generator")
        self.spec = spec
        self.rate_hz = float(spec.rate_hz)
        self._spec = spec.to_array()
        self._rng = rng

    @staticmethod
    def _check(q: np.ndarray, v: np.ndarray, v_dot: np.ndarray):
        return (_vec(q, NQ, "q"), _vec(v, NV, "v"), _vec(v_dot, NV, "v_dot"))


class Gyro(_Sensor):
    """ITG3205 gyro: reading (3,) [rad/s]; ``bias`` is the current true bias."""

    def __init__(self, spec: GyroSpec | None = None, *, rng: np.random.Generator) -> None:
        super().__init__(spec or GyroSpec(), rng)
        self.state = self.spec.initial_state(rng)

    @property
    def bias(self) -> np.ndarray:
        return self.state.copy()

    def sample(self, t: float, q: np.ndarray, v: np.ndarray, v_dot: np.ndarray) -> np.ndarray:
        q, v, v_dot = self._check(q, v, v_dot)
        out = np.empty(3)
        m.gyro_sample(q, v, self._spec, self.state, self._rng.standard_normal(GY_NOISE), out)
        return out


class Accelerometer(_Sensor):
    """BMA180 accelerometer: specific force (3,) [m/s^2]."""

    def __init__(self, spec: AccelSpec | None = None, *, rng: np.random.Generator) -> None:
        super().__init__(spec or AccelSpec(), rng)
        self.state = self.spec.initial_state(rng)

    def sample(self, t: float, q: np.ndarray, v: np.ndarray, v_dot: np.ndarray) -> np.ndarray:
        q, v, v_dot = self._check(q, v, v_dot)
        out = np.empty(3)
        m.accel_sample(q, v, v_dot, self._spec, self.state, self._rng.standard_normal(AC_NOISE),
                       out)
        return out


class Magnetometer(_Sensor):
    """HMC5883L magnetometer: field (3,) [T] in body axes."""

    def __init__(self, spec: MagSpec | None = None, *, rng: np.random.Generator) -> None:
        super().__init__(spec or MagSpec(), rng)

    def sample(self, t: float, q: np.ndarray, v: np.ndarray, v_dot: np.ndarray) -> np.ndarray:
        q, v, v_dot = self._check(q, v, v_dot)
        out = np.empty(3)
        m.mag_sample(q, self._spec, self._rng.standard_normal(MG_NOISE), out)
        return out


class Barometer(_Sensor):
    """BMP085 barometer: altitude (1,) [m]."""

    def __init__(self, spec: BaroSpec | None = None, *, rng: np.random.Generator) -> None:
        super().__init__(spec or BaroSpec(), rng)
        self.state = self.spec.initial_state(rng)

    def sample(self, t: float, q: np.ndarray, v: np.ndarray, v_dot: np.ndarray) -> np.ndarray:
        q, v, v_dot = self._check(q, v, v_dot)
        return np.array([m.baro_sample(q, self._spec, self.state,
                                       self._rng.standard_normal(BA_NOISE))])


class Sonar(_Sensor):
    """SRF04 sonar: slant range (1,) [m], NaN when there is no echo."""

    def __init__(self, spec: SonarSpec | None = None, *, rng: np.random.Generator) -> None:
        super().__init__(spec or SonarSpec(), rng)

    def sample(self, t: float, q: np.ndarray, v: np.ndarray, v_dot: np.ndarray) -> np.ndarray:
        q, v, v_dot = self._check(q, v, v_dot)
        return np.array([m.sonar_sample(q, self._spec, self._rng.standard_normal(SO_NOISE))])


class Gps(_Sensor):
    """SKM53 GPS: local ENU position (3,) [m], ``latency`` seconds old.

    The delay line must see the true position more often than the fix rate:
    call :meth:`observe` every simulation step (``push_dt``); :meth:`sample`
    also records its own state before reading.
    """

    def __init__(self, spec: GpsSpec | None = None, *, rng: np.random.Generator,
                 push_dt: float = 1e-3) -> None:
        super().__init__(spec or GpsSpec(), rng)
        if not push_dt > 0:
            raise InputError(f"push_dt={push_dt}: must be > 0 s")
        self.state = m.gps_state(self.spec.latency, push_dt)

    def observe(self, t: float, q: np.ndarray) -> None:
        m.gps_push(self.state, float(t), _vec(q, NQ, "q"))

    def sample(self, t: float, q: np.ndarray, v: np.ndarray, v_dot: np.ndarray) -> np.ndarray:
        q, v, v_dot = self._check(q, v, v_dot)
        m.gps_push(self.state, float(t), q)
        out = np.full(3, np.nan)
        m.gps_sample(self.state, self._spec, float(t), self._rng.standard_normal(GP_NOISE), out)
        return out


# --------------------------------------------------------------------------- batch streams
@dataclass(frozen=True)
class SensorStreams:
    """Sensor readings, each stream at its own rate (times in seconds).

    ``gyro``/``accel`` (n_imu, 3) share ``t_imu`` (one IMU read); ``mag`` (n_mag, 3);
    ``baro`` (n_baro,) altitude; ``sonar`` (n_sonar,) slant range with NaN = no echo;
    ``gps`` (n_gps, 3) local ENU position; ``gps_vel`` (n_gps, 2) the receiver's
    horizontal velocity [m/s] (NaN: not reported), or empty (no velocity: what
    :func:`simulate_sensors` returns).  Optional streams may be empty.
    """

    t_imu: np.ndarray
    gyro: np.ndarray
    accel: np.ndarray
    t_mag: np.ndarray
    mag: np.ndarray
    t_baro: np.ndarray
    baro: np.ndarray
    t_sonar: np.ndarray
    sonar: np.ndarray
    t_gps: np.ndarray
    gps: np.ndarray
    gps_vel: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))


def _interp_rows(t: np.ndarray, x: np.ndarray, ts: np.ndarray) -> np.ndarray:
    out = np.empty((ts.shape[0], x.shape[1]))
    for j in range(x.shape[1]):
        out[:, j] = np.interp(ts, t, x[:, j])
    return np.ascontiguousarray(out)


def simulate_sensors(
    t: np.ndarray,
    q: np.ndarray,
    v: np.ndarray,
    v_dot: np.ndarray,
    suite: SensorSuite | None = None,
    *,
    rng: np.random.Generator,
) -> SensorStreams:
    """Sample a true trajectory with every sensor of ``suite`` at its own rate.

    Parameters
    ----------
    t : (N,) strictly increasing times [s] of the true states.
    q, v, v_dot : (N, 8) true coordinates, velocities and accelerations in the layout
        of :mod:`quadmanip.state` (``v_dot[:3]`` inertial acceleration).
    suite : sensor specifications (default: the thesis's parts, datasheet values).
    rng : seeded Generator; one child per sensor is spawned in ``SENSOR_ORDER``.

    The state is linearly interpolated to each sensor's sample instants (roll and
    yaw unwrapped first), so the true trajectory should be sampled finer than the
    fastest sensor.
    """
    suite = suite or SensorSuite()
    if not isinstance(rng, np.random.Generator):
        raise InputError(f"rng: {type(rng).__name__}; expected a seeded numpy.random.Generator")
    t = np.ascontiguousarray(t, dtype=np.float64)
    n = t.shape[0]
    arrays = {}
    for name, arr, width in (("q", q, NQ), ("v", v, NV), ("v_dot", v_dot, NV)):
        a = np.asarray(arr, dtype=np.float64)
        if a.shape != (n, width):
            raise InputError(f"{name}: shape {a.shape}; expected ({n}, {width}) to match t")
        if not np.all(np.isfinite(a)):
            raise InputError(f"{name}: contains NaN or inf")
        arrays[name] = a
    if t.ndim != 1 or n < 2 or not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
        raise InputError("t: expected >= 2 finite, strictly increasing times")
    qa = arrays["q"].copy()
    qa[:, IPHI] = np.unwrap(qa[:, IPHI])
    qa[:, IPSI] = np.unwrap(qa[:, IPSI])
    va, ada = arrays["v"], arrays["v_dot"]
    gens = dict(zip(SENSOR_ORDER, rng.spawn(len(SENSOR_ORDER)), strict=True))

    # IMU: gyro and accelerometer read together at the gyro's rate
    t_imu = sample_times(t[0], t[-1], suite.gyro.rate_hz)
    qi, vi, ai = (_interp_rows(t, x, t_imu) for x in (qa, va, ada))
    gyro = np.empty((t_imu.size, 3))
    gstate = suite.gyro.initial_state(gens["gyro"])
    m.gyro_run(qi, vi, suite.gyro.to_array(), gstate,
               draw_noise(gens["gyro"], t_imu.size, GY_NOISE), gyro)
    accel = np.empty((t_imu.size, 3))
    astate = suite.accel.initial_state(gens["accel"])
    m.accel_run(qi, vi, ai, suite.accel.to_array(), astate,
                draw_noise(gens["accel"], t_imu.size, AC_NOISE), accel)

    t_mag = sample_times(t[0], t[-1], suite.mag.rate_hz)
    mag = np.empty((t_mag.size, 3))
    m.mag_run(_interp_rows(t, qa, t_mag), suite.mag.to_array(),
              draw_noise(gens["mag"], t_mag.size, MG_NOISE), mag)

    t_baro = sample_times(t[0], t[-1], suite.baro.rate_hz)
    baro = np.empty(t_baro.size)
    m.baro_run(_interp_rows(t, qa, t_baro), suite.baro.to_array(),
               suite.baro.initial_state(gens["baro"]),
               draw_noise(gens["baro"], t_baro.size, BA_NOISE), baro)

    t_sonar = sample_times(t[0], t[-1], suite.sonar.rate_hz)
    sonar = np.empty(t_sonar.size)
    m.sonar_run(_interp_rows(t, qa, t_sonar), suite.sonar.to_array(),
                draw_noise(gens["sonar"], t_sonar.size, SO_NOISE), sonar)

    t_gps = sample_times(t[0], t[-1], suite.gps.rate_hz)
    delayed = np.clip(t_gps - suite.gps.latency, t[0], t[-1])
    pos = _interp_rows(t, np.ascontiguousarray(qa[:, IX:IZ + 1]), delayed)
    gps = np.empty((t_gps.size, 3))
    gspec = suite.gps.to_array()
    m.gps_run(pos, gspec, np.zeros(m.GPS_BUF), draw_noise(gens["gps"], t_gps.size, GP_NOISE), gps)

    return SensorStreams(t_imu=t_imu, gyro=gyro, accel=accel, t_mag=t_mag, mag=mag,
                         t_baro=t_baro, baro=baro, t_sonar=t_sonar, sonar=sonar,
                         t_gps=t_gps, gps=gps)
