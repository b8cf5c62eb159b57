"""Python faces of the sensor kernels: per-step sensor objects and batch streams.

* :class:`SensorModel` is the sensors stage's interface (a ``typing.Protocol``);
  :class:`Gyro`, :class:`Accelerometer`, :class:`Magnetometer`,
  :class:`Barometer`, :class:`Sonar` and :class:`Gps` implement it, one sample per
  call, each with its own seeded Generator.
* :func:`simulate_sensors` samples a whole true trajectory, every sensor of the sensor
  table (:data:`quadmanip.sensors.table.SENSORS`) at its own rate and latency, through
  the same compiled per-sensor kernels as the simulator's sensing stage
  (:func:`quadmanip.sensors.schedule.read_sensor`), and returns :class:`SensorStreams`
  (the input of :func:`quadmanip.estimation.run_estimator`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

from ..errors import InputError
from ..state import IPHI, IPSI, NQ, NV
from . import models as m
from .schedule import draw_sensor, read_rows, sample_times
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
from .table import SENSORS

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
    # the method, not np.all(...): its dispatch wrapper was ~5 us of the check's 7 us, and
    # the check runs three times per reading (a virtual board: 87 -> 64 us per reply)
    if not np.isfinite(a).all():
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
    :func:`simulate_sensors` returns).  Optional streams may be empty.  ``extra``: the
    readings ``(t, values)`` of table sensors without a field here (a sensor added to
    :data:`quadmanip.sensors.table.SENSORS` with ``stream=None``); :meth:`reading` gives
    any sensor's.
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
    extra: Mapping[str, tuple[np.ndarray, np.ndarray]] = field(default_factory=dict)

    @classmethod
    def from_readings(cls, readings: Mapping[str, tuple[np.ndarray, np.ndarray]],
                      omit: tuple[str, ...] = ()) -> SensorStreams:
        """Streams from each table sensor's readings ``name -> (t (n,), values (n, width))``,
        split into the fields of the table's ``stream`` column; fields in ``omit`` stay
        at their defaults (empty)."""
        fields: dict[str, np.ndarray] = {}
        extra: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        for k in SENSORS:
            t, x = readings[k.name]
            if k.stream is None:
                extra[k.name] = (t, x)
                continue
            t_field, parts = k.stream
            fields.setdefault(t_field, np.ascontiguousarray(t))
            c = 0
            for name, cols in parts:
                if name not in omit:
                    part = x[:, c] if cols == 0 else x[:, c:c + cols]
                    fields[name] = np.ascontiguousarray(part)
                c += max(cols, 1)
        return cls(**fields, extra=extra)

    def reading(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """Times (n,) and values (n, width) of table sensor ``name``'s readings (parts
        left empty, such as ``gps_vel`` from :func:`simulate_sensors`, are NaN)."""
        k = SENSORS[TABLE_ORDER.index(name)]
        if k.stream is None:
            return self.extra[name]
        t_field, parts = k.stream
        t = getattr(self, t_field)
        cols = []
        for field_name, w in parts:
            x = getattr(self, field_name)
            if x.shape[0] != t.shape[0]:
                x = np.full((t.shape[0], max(w, 1)), np.nan)
            cols.append(x.reshape(t.shape[0], -1))
        return t, np.hstack(cols)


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
    rng : seeded Generator; one child per sensor is spawned in ``SENSOR_ORDER``, and
        each draws the sensor's turn-on state, then its noise
        (:func:`quadmanip.sensors.schedule.draw_sensor`, as the simulator).

    Every sensor of the table is read at its nominal instants ``t0 + k / rate``
    (:func:`sample_times`; the accelerometer at the gyro's) from the state linearly
    interpolated ``latency`` seconds earlier (clamped to ``t[0]``; roll and yaw
    unwrapped first), so the true trajectory should be sampled finer than the fastest
    sensor.  The GPS's velocity is left out (``gps_vel`` empty), as before the
    sensor table.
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
    gens = rng.spawn(len(SENSORS))
    readings: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    # the true state at each distinct (rate, latency): the IMU's two sensors share it
    states: dict[tuple[float, float], tuple[np.ndarray, ...]] = {}
    for s, (k, gen) in enumerate(zip(SENSORS, gens, strict=True)):
        rate, latency = k.rate_hz(suite), k.latency_s(suite)
        ts = sample_times(t[0], t[-1], rate)
        if (rate, latency) not in states:
            td = ts if latency == 0.0 else np.clip(ts - latency, t[0], t[-1])
            states[rate, latency] = tuple(_interp_rows(t, x, td) for x in (qa, va, ada))
        qs, vs, ads = states[rate, latency]
        state, noise = draw_sensor(k, suite, gen, ts.size)
        out = np.empty((ts.size, k.width))
        read_rows(s, qs, vs, ads, getattr(suite, k.name).to_array(), state, noise, out)
        readings[k.name] = (ts, out)
    return SensorStreams.from_readings(readings, omit=("gps_vel",))
