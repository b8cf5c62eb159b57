"""The sensor table and the estimator's measurement kinds agree (issue 12, item 4)."""

from __future__ import annotations

from quadmanip.estimation.navigation import MEAS_NAMES, MEAS_OFFSET, MEAS_WIDTH, N_MEAS
from quadmanip.sensors import SensorSuite, streams
from quadmanip.sensors.table import SENSOR_ORDER, SENSORS
from quadmanip.sim import _sensing


def test_every_reading_has_a_measurement_kind_and_every_kind_a_sensor():
    fed = [k.measurement for k in SENSORS if k.measurement is not None]
    assert sorted(fed) == sorted(MEAS_NAMES)  # one sensor per kind, no kind unfed
    imu = [k.name for k in SENSORS if k.measurement is None]
    assert imu == ["gyro", "accel"]  # the IMU drives the step
    # every row names a field of the suite, and the front ends use the table's order
    assert all(hasattr(SensorSuite(), k.name) for k in SENSORS)
    assert streams.SENSOR_ORDER == SENSOR_ORDER == _sensing.SENSOR_ORDER


def test_measurement_slots_are_disjoint():
    ends = [o + 1 + w for o, w in zip(MEAS_OFFSET, MEAS_WIDTH, strict=True)]
    assert list(MEAS_OFFSET[1:]) == ends[:-1] and ends[-1] == N_MEAS
