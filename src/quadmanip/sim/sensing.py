"""Sensors and estimator of a run (``estimator = "dcm"``): the arrays the compiled loop needs.

:func:`build_sensing` turns a :class:`~quadmanip.sensors.SensorSuite`, a seed and
the run's length into the flat spec, state, noise and record arrays of
:mod:`quadmanip.sim._sensing`.  Randomness: one child Generator per sensor is
spawned from ``numpy.random.default_rng(seed)`` in the order
:data:`~quadmanip.sim._sensing.SENSOR_ORDER`, as
:func:`quadmanip.sensors.simulate_sensors` does, and each child draws first the
sensor's initial state (turn-on biases) and then all its noise rows, so one
sensor's rate or spec does not change another's noise.  The GPS's velocity noise
is drawn after its position noise from the same child.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..estimation import NavGains
from ..sensors import SensorStreams, SensorSuite, draw_noise
from ..sensors.models import gps_state
from ..sensors.table import SENSORS
from ..state import NX
from . import _sensing as K

__all__ = ["Sensing", "build_sensing"]

#: standard normals per reading, per sensor of the table (the GPS's velocity noise after
#: its position noise)
_NOISE_WIDTH = tuple(k.noise + (K.GPS_VEL_NOISE if k.name == "gps" else 0) for k in SENSORS)
#: where each sensor's turn-on state lives in the sensing state (rows with has_state)
_STATE_SLOT = {"gyro": (K.ST_GYRO_S, K.ST_ACCEL_S), "accel": (K.ST_ACCEL_S, K.ST_BARO_S),
               "baro": (K.ST_BARO_S, K.ST_GYRO)}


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

    def streams(self) -> SensorStreams:
        """The readings of the run as :class:`~quadmanip.sensors.SensorStreams`
        (replayable through :func:`quadmanip.estimation.run_estimator`)."""
        c = self.counts()

        def take(r: int, n: int) -> np.ndarray:
            return self.rec[r][:min(n, self.rec[r].shape[0])]

        imu = take(K.REC_IMU, c["gyro"])
        mag = take(K.REC_MAG, c["mag"])
        baro = take(K.REC_BARO, c["baro"])
        sonar = take(K.REC_SONAR, c["sonar"])
        gps = take(K.REC_GPS, c["gps"])
        return SensorStreams(t_imu=imu[:, 0].copy(), gyro=imu[:, 1:4].copy(),
                             accel=imu[:, 4:7].copy(), t_mag=mag[:, 0].copy(),
                             mag=mag[:, 1:4].copy(), t_baro=baro[:, 0].copy(),
                             baro=baro[:, 1].copy(), t_sonar=sonar[:, 0].copy(),
                             sonar=sonar[:, 1].copy(), t_gps=gps[:, 0].copy(),
                             gps=gps[:, 1:4].copy(),
                             gps_vel=gps[:, 4:6].copy() if self.suite.gps.velocity
                             else np.zeros((0, 2)))

    def gps_velocity(self) -> np.ndarray:
        """The GPS's velocity readings (n_gps, 2) [m/s] (NaN when not reported)."""
        n = min(self.counts()["gps"], self.rec[K.REC_GPS].shape[0])
        return self.rec[K.REC_GPS][:n, 4:6].copy()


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
    # the accelerometer is read with the gyro (one IMU read), at the gyro's rate
    rates = tuple(getattr(suite, "gyro" if k.name == "accel" else k.name).rate_hz
                  for k in SENSORS)
    if enabled:
        if abs(suite.accel.rate_hz - suite.gyro.rate_hz) > 1e-9 * suite.gyro.rate_hz:
            raise InputError(f"sensors.accel.rate_hz = {suite.accel.rate_hz:g} Hz: must equal "
                             f"sensors.gyro.rate_hz = {suite.gyro.rate_hz:g} Hz (one IMU read)")
        for name, r in zip(K.SENSOR_ORDER, rates, strict=True):
            _rate_ok(name, r, step)
    line = gps_state(suite.gps.latency, step)
    n_pre = int(round(preflight / step)) if enabled else 0
    t_pre = n_pre * step
    spec = np.zeros(K.SP_SIZE)
    spec[K.SP_GYRO:K.SP_ACCEL] = suite.gyro.to_array()
    spec[K.SP_ACCEL:K.SP_MAG] = suite.accel.to_array()
    spec[K.SP_MAG:K.SP_BARO] = suite.mag.to_array()
    spec[K.SP_BARO:K.SP_SONAR] = suite.baro.to_array()
    spec[K.SP_SONAR:K.SP_GPS] = suite.sonar.to_array()
    spec[K.SP_GPS:K.SP_RATE] = suite.gps.to_array()
    for i, r in enumerate(rates):
        spec[K.SP_RATE + i] = r
    spec[K.SP_GPS_VEL_SIGMA] = suite.gps.velocity_sigma if suite.gps.velocity else -1.0
    spec[K.SP_LINE_LEN] = line.size

    st = np.zeros(K.ST_GPS_LINE + 2 * line.size)
    st[K.ST_T0] = -t_pre
    st[K.ST_NEXT:K.ST_NEXT + K.N_SENSORS] = -t_pre  # reading 0 of every sensor is due at t0
    for name in disabled:
        if name not in K.SENSOR_ORDER[2:]:
            raise InputError(f"sensors.disabled: {name!r}; allowed: "
                             f"{', '.join(K.SENSOR_ORDER[2:])} (the IMU is always read)")
        st[K.ST_NEXT + K.SENSOR_ORDER.index(name)] = math.inf
    st[K.ST_T_IMU] = math.nan
    st[K.ST_XHAT:K.ST_XHAT + NX] = math.nan
    st[K.ST_GPS_FIX:K.ST_GPS_FIX + 5] = math.nan
    st[K.ST_SONAR] = math.nan
    from ..estimation.navigation import NNS, new_nav_state

    st[K.ST_NAV:K.ST_NAV + NNS] = new_nav_state()
    st[K.ST_GPS_LINE:K.ST_GPS_LINE + line.size] = line
    st[K.ST_GPS_LINE + line.size:] = line

    gens = dict(zip(K.SENSOR_ORDER, np.random.default_rng(seed).spawn(len(K.SENSOR_ORDER)),
                    strict=True))
    n = [int(math.floor((duration + t_pre) * r + 1e-9)) + 2 if enabled else 0 for r in rates]
    # each sensor's child Generator draws its turn-on state first, then all its noise
    noise = []
    for k, m in zip(SENSORS, n, strict=True):
        gen = gens[k.name]
        if k.has_state:
            a, b = _STATE_SLOT[k.name]
            st[a:b] = getattr(suite, k.name).initial_state(gen)
        z = draw_noise(gen, m, k.noise)
        if k.name == "gps":
            z = np.ascontiguousarray(np.hstack([z, draw_noise(gen, m, K.GPS_VEL_NOISE)]))
        noise.append(z)
    assert tuple(a.shape[1] for a in noise) == _NOISE_WIDTH
    rec_rows = (n[0], n[2], n[3], n[4], n[5])
    rec = tuple(np.full((m, w), np.nan) for m, w in zip(rec_rows, K.REC_WIDTH, strict=True))
    out = Sensing(suite=suite, gains=gains, spec=spec, state=st, noise=tuple(noise), rec=rec,
                  nav_gains=gains.to_array(), enabled=enabled)
    if n_pre > 0:
        if x0 is None:
            raise InputError("build_sensing: preflight needs the initial state x0")
        K.preflight(-t_pre, step, n_pre, np.ascontiguousarray(x0, dtype=float), out.spec,
                    out.state, out.noise, out.rec, out.nav_gains)
    return out
