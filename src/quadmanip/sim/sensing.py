"""Sensors and estimator of a run (``estimator = "dcm"``): the arrays the compiled loop needs.

:func:`build_sensing` turns a :class:`~quadmanip.sensors.SensorSuite`, a seed and
the run's length into the flat spec, state, noise and record arrays of
:mod:`quadmanip.sim._sensing`, row by row of the sensor table
(:data:`quadmanip.sensors.table.SENSORS`).  Randomness: one child Generator per sensor
is spawned from ``numpy.random.default_rng(seed)`` in the table's order, as
:func:`quadmanip.sensors.simulate_sensors` does, and each child draws first the
sensor's turn-on state and then all its noise, block by block
(:func:`quadmanip.sensors.schedule.draw_sensor`, shared with ``simulate_sensors``), so
one sensor's rate or spec does not change another's noise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..estimation import NavGains
from ..estimation.navigation import NNS, new_nav_state
from ..sensors import SensorStreams, SensorSuite
from ..sensors.schedule import delay_line, draw_sensor
from ..sensors.table import OPTIONAL_SENSORS, SENSORS
from ..state import NX
from . import _sensing as K

__all__ = ["Sensing", "build_sensing"]


@dataclass
class Sensing:
    """Arrays of the sensing stage (see :mod:`quadmanip.sim._sensing`) and the suite."""

    suite: SensorSuite
    gains: NavGains
    spec: np.ndarray
    state: np.ndarray
    noise: tuple[np.ndarray, ...]
    rec: tuple[np.ndarray, ...]
    nav_gains: np.ndarray
    enabled: bool

    def counts(self) -> dict[str, int]:
        """Readings taken so far, per sensor."""
        return {n: int(self.state[K.ST_COUNT + i]) for i, n in enumerate(K.SENSOR_ORDER)}

    def readings(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """The readings of sensor ``name`` so far: times (n,) [s] and values (n, width)."""
        s = K.SENSOR_ORDER.index(name)
        r = self.rec[s][:min(int(self.state[K.ST_COUNT + s]), self.rec[s].shape[0])]
        return r[:, 0].copy(), r[:, 1:].copy()

    def streams(self) -> SensorStreams:
        """The readings of the run as :class:`~quadmanip.sensors.SensorStreams`
        (replayable through :func:`quadmanip.estimation.run_estimator`)."""
        return SensorStreams.from_readings({k.name: self.readings(k.name) for k in SENSORS},
                                           omit=() if self.suite.gps.velocity else ("gps_vel",))

    def gps_velocity(self) -> np.ndarray:
        """The GPS's velocity readings (n_gps, 2) [m/s] (NaN when not reported)."""
        return self.readings("gps")[1][:, 3:5].copy()


def _rate_ok(name: str, rate: float, step: float) -> None:
    if rate * step > 1.0 + 1e-9:
        raise InputError(f"sensors.{name}.rate_hz = {rate:g} Hz is faster than the integration "
                         f"step ({1.0 / step:g} Hz): the simulator reads sensors at step instants")


def build_sensing(suite: SensorSuite, seed: int, duration: float, step: float,
                  gains: NavGains | None = None, enabled: bool = True,
                  disabled: tuple[str, ...] = (), preflight: float = 0.0,
                  x0: np.ndarray | None = None) -> Sensing:
    """Arrays for a run of ``duration`` [s] with integration step ``step`` [s].

    ``enabled=False`` returns empty noise and record arrays (the loop's
    ``estimator = "none"`` path never reads them).  Sensors named in ``disabled``
    ("mag", "baro", "sonar", "gps") are never due (their noise is still drawn, so
    disabling one does not change the others').  ``preflight`` [s]: the sensors and
    the estimator run that long before ``t = 0`` with the vehicle at rest at
    ``x0`` (:func:`quadmanip.sim._sensing.preflight`), so the run starts with an
    aligned, settled estimate.

    Raises
    ------
    InputError
        A sensor faster than the step rate, or an accelerometer rate different
        from the gyro's (they are read together).
    """
    gains = gains if gains is not None else NavGains()
    rates = tuple(k.rate_hz(suite) for k in SENSORS)
    latencies = tuple(k.latency_s(suite) for k in SENSORS)
    if enabled:
        # the accelerometer is read with the gyro (one IMU read), at the gyro's rate
        if abs(suite.accel.rate_hz - suite.gyro.rate_hz) > 1e-9 * suite.gyro.rate_hz:
            raise InputError(f"sensors.accel.rate_hz = {suite.accel.rate_hz:g} Hz: must equal "
                             f"sensors.gyro.rate_hz = {suite.gyro.rate_hz:g} Hz (one IMU read)")
        for name, r in zip(K.SENSOR_ORDER, rates, strict=True):
            _rate_ok(name, r, step)
    for name in disabled:
        if name not in OPTIONAL_SENSORS:
            raise InputError(f"sensors.disabled: {name!r}; allowed: "
                             f"{', '.join(OPTIONAL_SENSORS)} (the IMU is always read)")
    line = delay_line(max(latencies), step)
    n_pre = int(round(preflight / step)) if enabled else 0
    t_pre = n_pre * step
    spec = np.zeros(K.SP_SIZE)
    st = np.zeros(K.ST_LINE + line.size)
    st[K.ST_T0] = -t_pre
    st[K.ST_T_IMU] = math.nan
    st[K.ST_READ:K.ST_XHAT] = math.nan
    st[K.ST_XHAT:K.ST_XHAT + NX] = math.nan
    st[K.ST_NAV:K.ST_NAV + NNS] = new_nav_state()
    st[K.ST_LINE:] = line
    spec[K.SP_LINE_LEN] = line.size

    gens = np.random.default_rng(seed).spawn(len(SENSORS))
    noise = []
    rec = []
    for s, (k, gen) in enumerate(zip(SENSORS, gens, strict=True)):
        o = K.SP_SPEC + K.SPEC_OFF[s]
        spec[o:o + K.SPEC_SIZE[s]] = getattr(suite, k.name).to_array()
        spec[K.SP_RATE + s] = rates[s]
        spec[K.SP_LATENCY + s] = latencies[s]
        # reading 0 of every sensor is due at t0; a disabled one never
        st[K.ST_NEXT + s] = math.inf if k.name in disabled else -t_pre
        m = int(math.floor((duration + t_pre) * rates[s] + 1e-9)) + 2 if enabled else 0
        # each sensor's child Generator draws its turn-on state first, then all its noise
        state, z = draw_sensor(k, suite, gen, m)
        o = K.ST_SSTATE + K.STATE_OFF[s]
        st[o:o + k.n_state] = state
        noise.append(z)
        rec.append(np.full((m, K.REC_WIDTH[s]), np.nan))
    out = Sensing(suite=suite, gains=gains, spec=spec, state=st, noise=tuple(noise),
                  rec=tuple(rec), nav_gains=gains.to_array(), enabled=enabled)
    if n_pre > 0:
        if x0 is None:
            raise InputError("build_sensing: preflight needs the initial state x0")
        K.preflight(-t_pre, step, n_pre, np.ascontiguousarray(x0, dtype=float), out.spec,
                    out.state, out.noise, out.rec, out.nav_gains)
    return out
