"""The sensors as one table (issue 12, item 4): each sensor's spec, kernel, rate, latency,
noise, state and the estimator's measurement kind its readings feed.

Both sampling front ends are driven by it and by nothing else per sensor: the
simulator's sensing stage (:mod:`quadmanip.sim.sensing` builds the arrays,
:func:`quadmanip.sim._sensing.sense_step` reads the due sensors in the compiled loop)
and :func:`quadmanip.sensors.simulate_sensors` (a recorded trajectory).  Both call each
sensor's kernel through one compiled dispatcher,
:func:`quadmanip.sensors.schedule.read_sensor`, built from the ``kernel`` column, on the
one schedule of :mod:`quadmanip.sensors.schedule` (reading ``k`` due at
``t0 + k / rate``, seeing the true state ``latency`` seconds old).  The estimator's side
is :data:`quadmanip.estimation.navigation.MEAS_KINDS`; ``tests/sensors/test_sensor_table.py``
walks this table and checks every row against both front ends and the estimator.

Adding a sensor: its spec (a field of :class:`~quadmanip.sensors.SensorSuite`), its
kernel (signature of :func:`quadmanip.sensors.models.read_gyro`) and a row here
(``docs/estimation.md``, "Adding a sensor").
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from . import models as m
from .specs import (
    AC_NOISE,
    BA_NOISE,
    GP_NOISE,
    GP_VEL_NOISE,
    GY_NOISE,
    MG_NOISE,
    NACS,
    NBAS,
    NGYS,
    SO_NOISE,
    SensorSuite,
)

__all__ = ["IMU_SENSORS", "N_SENSORS", "OPTIONAL_SENSORS", "SENSORS", "SENSOR_ORDER",
           "SensorKind", "sensor_index"]


def _own_rate(suite: SensorSuite, name: str) -> float:
    return float(getattr(suite, name).rate_hz)


def _no_latency(suite: SensorSuite, name: str) -> float:
    return 0.0


@dataclass(frozen=True)
class SensorKind:
    """One row of :data:`SENSORS`: everything the front ends know about a sensor."""

    #: also the field of :class:`~quadmanip.sensors.SensorSuite` holding its spec (whose
    #: ``to_array()`` is the kernel's ``spec`` and ``initial_state(rng)`` its turn-on state)
    name: str
    #: compiled ``kernel(q, v, v_dot, spec, state, noise, out)`` (``models.read_*``)
    kernel: Any
    #: entries of one reading (``out``)
    width: int
    #: standard normals per reading, as blocks drawn one after the other (each block for
    #: all readings before the next): a block added at the end leaves the earlier noise
    noise: tuple[int, ...]
    #: entries of the sensor's own state (biases, drift, GPS error)
    n_state: int
    #: the estimator's measurement kind its readings feed (``navigation.MEAS_KINDS``);
    #: None for the IMU (gyro, accelerometer), whose reading drives the estimator's step,
    #: and for a sensor that is only recorded
    measurement: str | None
    #: the spec's ``initial_state(rng)`` draws a turn-on state before the noise
    has_state: bool = False
    #: the kernel reads the true acceleration ``v_dot``
    uses_accel: bool = False
    #: sample rate [Hz] of the sensor in a suite (the accelerometer is read with the gyro)
    rate: Callable[[SensorSuite, str], float] = _own_rate
    #: age [s] of the true state the sensor reports (the scheduler delays it)
    latency: Callable[[SensorSuite, str], float] = _no_latency
    #: where :class:`~quadmanip.sensors.SensorStreams` keeps its readings: the time field,
    #: then ``(field, columns)`` per part of the reading in order; None: in ``extra``
    stream: tuple[str, tuple[tuple[str, int], ...]] | None = None

    @property
    def n_noise(self) -> int:
        """Standard normals per reading (all blocks)."""
        return sum(self.noise)

    def rate_hz(self, suite: SensorSuite) -> float:
        """This sensor's sample rate in ``suite`` [Hz]."""
        return self.rate(suite, self.name)

    def latency_s(self, suite: SensorSuite) -> float:
        """This sensor's latency in ``suite`` [s]."""
        return self.latency(suite, self.name)


def _gyro_rate(suite: SensorSuite, name: str) -> float:
    return float(suite.gyro.rate_hz)


def _spec_latency(suite: SensorSuite, name: str) -> float:
    return float(getattr(suite, name).latency)


#: Order matters (append only): it is the order of the per-sensor child Generators
#: (``rng.spawn``), so a new row does not change the existing sensors' noise.
SENSORS: tuple[SensorKind, ...] = (
    SensorKind("gyro", m.read_gyro, 3, (GY_NOISE,), NGYS, None, has_state=True,
               stream=("t_imu", (("gyro", 3),))),
    SensorKind("accel", m.read_accel, 3, (AC_NOISE,), NACS, None, has_state=True,
               uses_accel=True, rate=_gyro_rate, stream=("t_imu", (("accel", 3),))),
    SensorKind("mag", m.read_mag, 3, (MG_NOISE,), 0, "mag", stream=("t_mag", (("mag", 3),))),
    SensorKind("baro", m.read_baro, 1, (BA_NOISE,), NBAS, "baro", has_state=True,
               stream=("t_baro", (("baro", 0),))),
    SensorKind("sonar", m.read_sonar, 1, (SO_NOISE,), 0, "sonar",
               stream=("t_sonar", (("sonar", 0),))),
    SensorKind("gps", m.read_gps, 5, (GP_NOISE, GP_VEL_NOISE), 3, "gps",
               latency=_spec_latency, stream=("t_gps", (("gps", 3), ("gps_vel", 2)))),
)
SENSOR_ORDER: tuple[str, ...] = tuple(s.name for s in SENSORS)
N_SENSORS = len(SENSORS)
#: The IMU: read together at the gyro's rate, its reading drives the estimator's step,
#: always read (every other sensor may be disabled in a scenario)
IMU_SENSORS: tuple[str, ...] = ("gyro", "accel")
OPTIONAL_SENSORS: tuple[str, ...] = tuple(n for n in SENSOR_ORDER if n not in IMU_SENSORS)


def sensor_index(name: str) -> int:
    """Row of sensor ``name`` in :data:`SENSORS`."""
    return SENSOR_ORDER.index(name)
