"""The sensors as one table (issue 12, item 4): name, spec, noise per reading, the
estimator's measurement kind.

Both sampling front ends read it: the simulator's sensing stage
(:mod:`quadmanip.sim.sensing` / :mod:`quadmanip.sim._sensing`: order of the per-sensor
Generators and noise arrays, noise widths, rates, reading counts, the measurement kind
each reading is handed to the estimator as) and
:func:`quadmanip.sensors.simulate_sensors` (the order its per-sensor Generators are
spawned in).  The estimator's side is :data:`quadmanip.estimation.navigation.MEAS_KINDS`;
``tests/sensors/test_sensor_table.py`` checks the two agree.
"""

from __future__ import annotations

from dataclasses import dataclass

from .specs import AC_NOISE, BA_NOISE, GP_NOISE, GY_NOISE, MG_NOISE, SO_NOISE


@dataclass(frozen=True)
class SensorKind:
    """One row of :data:`SENSORS`."""

    name: str  #: also the field of :class:`~quadmanip.sensors.SensorSuite` holding its spec
    noise: int  #: standard normals drawn per reading (its kernel's ``*_NOISE``)
    #: the estimator's measurement kind its readings feed (``navigation.MEAS_KINDS``);
    #: None for the IMU, whose reading drives the estimator's step
    measurement: str | None
    has_state: bool  #: a turn-on state drawn before the noise (biases, drift)


#: Order matters (append only): it is the order of the per-sensor child Generators
#: (``rng.spawn``), so a new row does not change the existing sensors' noise.
SENSORS: tuple[SensorKind, ...] = (
    SensorKind("gyro", GY_NOISE, None, True),
    SensorKind("accel", AC_NOISE, None, True),
    SensorKind("mag", MG_NOISE, "mag", False),
    SensorKind("baro", BA_NOISE, "baro", True),
    SensorKind("sonar", SO_NOISE, "sonar", False),
    SensorKind("gps", GP_NOISE, "gps", False),
)
SENSOR_ORDER: tuple[str, ...] = tuple(s.name for s in SENSORS)
N_SENSORS = len(SENSORS)
