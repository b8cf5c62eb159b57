"""The sensor table drives both sampling front ends and agrees with the estimator's
measurement kinds (issue 12, item 4).

The table is walked, not named: every row found in ``SENSORS`` must have a spec in the
suite, a compiled kernel, a rate, a latency, a consistent noise and state, a measurement
kind the estimator knows (or none: the IMU), and readings from both the simulator's
sensing stage and ``simulate_sensors`` -- the same readings, bit for bit, on the same
seed for a vehicle at rest, since both call the same kernel on the same noise rows.
"""

from __future__ import annotations

import math
from dataclasses import fields

import numpy as np
import pytest

from quadmanip.estimation.navigation import MEAS_NAMES, MEAS_OFFSET, MEAS_WIDTH, N_MEAS
from quadmanip.sensors import SensorStreams, SensorSuite, simulate_sensors, streams
from quadmanip.sensors.schedule import (
    delay_line,
    delay_push,
    delay_read,
    draw_sensor,
    read_sensor,
    sample_times,
)
from quadmanip.sensors.table import IMU_SENSORS, OPTIONAL_SENSORS, SENSOR_ORDER, SENSORS
from quadmanip.sim import _sensing
from quadmanip.sim.columns import SENSOR_COUNT_NAMES
from quadmanip.sim.sensing import build_sensing
from quadmanip.state import IZ, NQ, NV

SUITE = SensorSuite()
REST_Z = 1.0  # hover height: inside the sonar's range
SEED = 11


def test_every_reading_has_a_measurement_kind_and_every_kind_a_sensor():
    fed = [k.measurement for k in SENSORS if k.measurement is not None]
    assert sorted(fed) == sorted(MEAS_NAMES)  # one sensor per kind, no kind unfed
    # the IMU drives the step: it feeds no kind, and every other sensor can be disabled
    assert all(SENSORS[SENSOR_ORDER.index(n)].measurement is None for n in IMU_SENSORS)
    assert set(OPTIONAL_SENSORS) | set(IMU_SENSORS) == set(SENSOR_ORDER)
    for k in SENSORS:  # a reading fills its kind's slot in the estimator's queue
        if k.measurement is not None:
            assert k.width >= MEAS_WIDTH[MEAS_NAMES.index(k.measurement)]
    # the front ends and the log use the table's order
    assert streams.SENSOR_ORDER == SENSOR_ORDER == _sensing.SENSOR_ORDER
    assert len(SENSOR_COUNT_NAMES) == len(SENSORS) - 1  # the accelerometer counts with the gyro


def test_measurement_slots_are_disjoint():
    ends = [o + 1 + w for o, w in zip(MEAS_OFFSET, MEAS_WIDTH, strict=True)]
    assert list(MEAS_OFFSET[1:]) == ends[:-1] and ends[-1] == N_MEAS


@pytest.mark.parametrize("kind", SENSORS, ids=SENSOR_ORDER)
def test_every_row_has_spec_kernel_rate_latency_noise_and_state(kind):
    spec = getattr(SUITE, kind.name)  # its spec is a field of the suite
    assert spec.to_array().ndim == 1 and np.all(np.isfinite(spec.to_array()))
    rate = kind.rate_hz(SUITE)
    assert math.isfinite(rate) and rate > 0
    latency = kind.latency_s(SUITE)
    assert math.isfinite(latency) and latency >= 0
    assert hasattr(kind.kernel, "py_func")  # compiled
    assert kind.width >= 1 and kind.n_noise >= 0 and all(w > 0 for w in kind.noise)
    state, noise = draw_sensor(kind, SUITE, np.random.default_rng(0), 4)
    assert state.shape == (kind.n_state,) and noise.shape == (4, kind.n_noise)
    assert kind.has_state == hasattr(spec, "initial_state")
    if kind.stream is not None:  # its SensorStreams fields exist
        names = {f.name for f in fields(SensorStreams)}
        assert kind.stream[0] in names and all(p in names for p, _ in kind.stream[1])
        assert sum(max(c, 1) for _, c in kind.stream[1]) == kind.width
    # the one dispatcher reaches this row's kernel and writes the whole reading
    q, v, vd = np.zeros(NQ), np.zeros(NV), np.zeros(NV)
    q[IZ] = REST_Z
    out = np.full(kind.width, -1e300)
    assert read_sensor(SENSOR_ORDER.index(kind.name), q, v, vd, spec.to_array(), state.copy(),
                       noise[0], out)
    assert not np.any(out == -1e300)
    assert not read_sensor(len(SENSORS), q, v, vd, spec.to_array(), state, noise[0], out)


@pytest.fixture(scope="module")
def both_paths():
    """The vehicle at rest at ``REST_Z`` for 2 s, through both front ends, one seed."""
    t = np.arange(0.0, 2.0 + 1e-9, 1e-3)
    q = np.zeros((t.size, NQ))
    q[:, IZ] = REST_Z
    z = np.zeros((t.size, NV))
    off = simulate_sensors(t, q, z, z, SUITE, rng=np.random.default_rng(SEED))
    x0 = np.zeros(NQ + NV)
    x0[IZ] = REST_Z
    # the preflight runs the simulator's sensing stage with the vehicle at rest
    sim = build_sensing(SUITE, SEED, 0.0, 1e-3, preflight=2.0, x0=x0)
    return off, sim


@pytest.mark.parametrize("kind", SENSORS, ids=SENSOR_ORDER)
def test_both_front_ends_read_every_sensor_alike(kind, both_paths):
    off, sim = both_paths
    t_off, x_off = off.reading(kind.name)
    t_sim, x_sim = sim.readings(kind.name)
    rate = kind.rate_hz(SUITE)
    np.testing.assert_array_equal(t_off, sample_times(0.0, 2.0, rate))
    assert x_off.shape == (t_off.size, kind.width)
    # the simulator reads at the first step at or after each nominal instant, over the
    # preflight's [-2, 0) (simulate_sensors over [0, 2]: one reading more at most)
    n = t_sim.size
    assert t_off.size - 1 <= n <= t_off.size and x_sim.shape[1] == kind.width
    np.testing.assert_allclose(t_sim - t_sim[0], t_off[:n], atol=1e-3 + 1e-9)
    t_off, x_off = t_off[:n], x_off[:n]
    # same kernel, same noise rows, same (constant) state: the same readings
    cols = slice(None)
    if kind.stream is not None and any(p in ("gps_vel",) for p, _ in kind.stream[1]):
        cols = slice(0, 3)  # simulate_sensors leaves the GPS velocity out
    assert np.all(np.isfinite(x_off[:, cols]))
    np.testing.assert_array_equal(x_sim[:, cols], x_off[:, cols])


def test_latency_delays_the_true_state_in_both_front_ends():
    """GPS (latency 0.2 s) on X = t, noiseless: each fix is the position 0.2 s old."""
    suite = SUITE.noiseless()
    lat = suite.gps.latency
    t = np.arange(0.0, 3.0 + 1e-9, 1e-3)
    q = np.zeros((t.size, NQ))
    v = np.zeros((t.size, NV))
    q[:, 0] = t
    v[:, 0] = 1.0
    s = simulate_sensors(t, q, v, np.zeros_like(v), suite, rng=np.random.default_rng(0))
    np.testing.assert_allclose(s.gps[:, 0], np.clip(s.t_gps - lat, 0.0, None), atol=1e-12)
    # the simulator's delay line of the true state gives the same, step by step
    line = delay_line(lat, 1e-3)
    qv = np.empty(NQ + NV)
    qd, vd = qv[:NQ], qv[NQ:]
    for k in range(t.size):
        delay_push(line, t[k], q[k], v[k])
    assert delay_read(line, t[-1] - lat, qv)
    assert qd[0] == pytest.approx(t[-1] - lat, abs=1e-12) and vd[0] == 1.0
