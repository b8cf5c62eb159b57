"""Sensor models: geometry against scipy, noise statistics, limits, rates, seeding."""

from __future__ import annotations

import inspect
import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import quadmanip.sensors as sensors
from quadmanip.errors import InputError
from quadmanip.sensors import models as m
from quadmanip.sensors.schedule import read_rows
from quadmanip.sensors.specs import (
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
from quadmanip.sensors.table import sensor_index
from quadmanip.state import IPHI, IPSI, ITHETA, IX, IY, IZ, NQ, NV

DEG = math.pi / 180


def state(phi=0.0, theta=0.0, psi=0.0, z=1.0, rates=(0.0, 0.0, 0.0), acc=(0.0, 0.0, 0.0)):
    q = np.zeros(NQ)
    v = np.zeros(NV)
    vd = np.zeros(NV)
    q[IPHI], q[ITHETA], q[IPSI], q[IZ] = phi, theta, psi, z
    v[IPHI:IPSI + 1] = rates
    vd[IX:IZ + 1] = acc
    return q, v, vd


def r_ib(phi, theta, psi):
    # independent reference: intrinsic Z-Y-X = Rz(psi) Ry(theta) Rx(phi)
    return Rotation.from_euler("ZYX", [psi, theta, phi]).as_matrix()


ANGLES = [(0.3, -0.4, 2.0), (-1.2, 0.7, -2.9), (2.5, 1.3, 0.4), (0.0, 0.0, 0.0)]


@pytest.mark.parametrize("phi,theta,psi", ANGLES)
def test_accel_specific_force_matches_scipy(phi, theta, psi):
    spec = AccelSpec().model_copy(update={"noise_density": 0.0, "lsb": 0.0}).to_array()
    acc = np.array([1.5, -0.7, 2.0])
    q, v, vd = state(phi, theta, psi, acc=acc)
    out = np.empty(3)
    m.accel_sample(q, v, vd, spec, np.zeros(3), np.zeros(AC_NOISE), out)
    g_i = np.array([0.0, 0.0, -9.80665])
    expect = r_ib(phi, theta, psi).T @ (acc - g_i)
    np.testing.assert_allclose(out, expect, atol=1e-12)


def test_accel_level_rest_reads_plus_g_and_bias():
    spec = AccelSpec().model_copy(update={"noise_density": 0.0, "lsb": 0.0}).to_array()
    q, v, vd = state()
    out = np.empty(3)
    bias = np.array([0.1, -0.2, 0.05])
    m.accel_sample(q, v, vd, spec, bias.copy(), np.zeros(AC_NOISE), out)
    np.testing.assert_allclose(out, [0.1, -0.2, 9.80665 + 0.05], atol=1e-12)


@pytest.mark.parametrize("phi,theta,psi", ANGLES)
def test_mag_field_and_hard_iron_match_scipy(phi, theta, psi):
    hi = (3e-6, -2e-6, 1e-6)
    spec = MagSpec(hard_iron=hi, noise_sigma=0.0, lsb=0.0)
    out = np.empty(3)
    q, _, _ = state(phi, theta, psi)
    m.mag_sample(q, spec.to_array(), np.zeros(MG_NOISE), out)
    expect = r_ib(phi, theta, psi).T @ np.array(spec.field_enu) + np.array(hi)
    np.testing.assert_allclose(out, expect, atol=1e-15)


def test_gyro_reads_body_rates_with_bias_and_noise_statistics():
    spec = GyroSpec()
    arr = spec.to_array()
    n = 40000
    q, v, _ = state(rates=(0.3, -0.2, 1.0))
    qs = np.tile(q, (n, 1))
    vs = np.tile(v, (n, 1))
    rng = np.random.default_rng(7)
    bias = np.array([0.01, -0.02, 0.005])
    st = bias.copy()
    noise = rng.standard_normal((n, GY_NOISE))
    noise[:, 3:] = 0.0  # no walk: stationary statistics
    out = np.empty((n, 3))
    read_rows(sensor_index("gyro"), qs, vs, vs, arr, st, noise, out)
    sigma = spec.noise_density * math.sqrt(spec.rate_hz / 2)
    np.testing.assert_allclose(out.mean(axis=0), [0.31, -0.22, 1.005],
                               atol=5 * sigma / math.sqrt(n))
    # quantisation (LSB 0.07 deg/s) adds lsb^2/12 to the variance
    expect_std = math.sqrt(sigma**2 + spec.lsb**2 / 12)
    np.testing.assert_allclose(out.std(axis=0), expect_std, rtol=0.03)
    # every reading is a whole number of LSBs
    k = out / spec.lsb
    np.testing.assert_allclose(k, np.round(k), atol=1e-6)


def test_gyro_bias_random_walk_variance_grows_linearly():
    spec = GyroSpec(bias_rw=0.01, noise_density=0.0, lsb=0.0)
    arr = spec.to_array()
    rng = np.random.default_rng(3)
    walks, steps = 400, 500
    q, v, _ = state()
    qs, vs = np.tile(q, (steps, 1)), np.tile(v, (steps, 1))
    final = np.empty((walks, 3))
    out = np.empty((steps, 3))
    for w in range(walks):
        st = np.zeros(3)
        read_rows(sensor_index("gyro"), qs, vs, vs, arr, st,
                  rng.standard_normal((steps, GY_NOISE)), out)
        final[w] = st
    t = steps / spec.rate_hz
    var = final.var(axis=0)
    np.testing.assert_allclose(var, spec.bias_rw**2 * t, rtol=0.2)


def test_saturation_at_full_scale():
    spec = GyroSpec(noise_density=0.0, bias0_sigma=0.0)
    out = np.empty(3)
    q, v, _ = state(rates=(100.0, -100.0, 0.0))
    m.gyro_sample(q, v, spec.to_array(), np.zeros(3), np.zeros(GY_NOISE), out)
    assert out[0] == pytest.approx(spec.full_scale, abs=spec.lsb)
    assert out[1] == pytest.approx(-spec.full_scale, abs=spec.lsb)


def test_baro_offset_quantisation_and_noise():
    spec = BaroSpec(offset=1.5, drift_rw=0.0)
    arr = spec.to_array()
    n = 20000
    q, _, _ = state(z=10.0)
    rng = np.random.default_rng(11)
    out2 = np.empty((n, 1))
    qs = np.tile(q, (n, 1))
    read_rows(sensor_index("baro"), qs, qs, qs, arr, np.zeros(1),
              rng.standard_normal((n, BA_NOISE)), out2)
    out = out2[:, 0]
    assert out.mean() == pytest.approx(11.5, abs=0.02)
    assert out.std() == pytest.approx(math.hypot(spec.noise_sigma, spec.lsb / math.sqrt(12)),
                                      rel=0.03)
    np.testing.assert_allclose(out / spec.lsb, np.round(out / spec.lsb), atol=1e-6)


def test_sonar_slant_range_and_no_reading_out_of_range():
    spec = SonarSpec(noise_sigma=0.0)
    arr = spec.to_array()
    z0 = np.zeros(SO_NOISE)
    q, _, _ = state(phi=10 * DEG, theta=-5 * DEG, z=2.0)
    r = m.sonar_sample(q, arr, z0)
    assert r == pytest.approx(2.0 / (math.cos(10 * DEG) * math.cos(5 * DEG)), rel=1e-12)
    for kw in ({"z": 3.5}, {"z": 0.01}, {"z": -1.0}, {"z": 1.0, "phi": 20 * DEG}):
        qq, _, _ = state(**kw)
        assert math.isnan(m.sonar_sample(qq, arr, z0)), kw
    # just inside the limits
    qq, _, _ = state(z=2.99)
    assert m.sonar_sample(qq, arr, z0) == pytest.approx(2.99)


def test_gps_delay_line_reports_the_position_latency_ago():
    spec = GpsSpec(cep=0.0, sigma_v=0.0, latency=0.25)
    arr = spec.to_array()
    dt = 0.01
    st = m.gps_state(spec.latency, dt)
    out = np.empty(3)
    q = np.zeros(NQ)
    checked = 0
    for k in range(400):
        t = k * dt
        q[IX], q[IY], q[IZ] = 2.0 * t, -1.0 * t, 0.5 * t
        m.gps_push(st, t, q)
        if k % 100 == 50:
            assert m.gps_sample(st, arr, t, np.zeros(GP_NOISE), out)
            td = t - spec.latency
            np.testing.assert_allclose(out, [2.0 * td, -td, 0.5 * td], atol=1e-12)
            checked += 1
    assert checked == 4


def test_gps_noise_from_cep_and_gauss_markov_correlation():
    n = 20000
    rng = np.random.default_rng(5)
    qs = np.zeros((n, NQ))
    for tau, expect_a in ((0.0, 0.0), (10.0, math.exp(-1 / 10.0))):
        spec = GpsSpec(correlation_time=tau)
        out = np.empty((n, 5))
        read_rows(sensor_index("gps"), qs, qs, qs, spec.to_array(), np.zeros(3),
                  rng.standard_normal((n, GP_NOISE + 2)), out)
        assert out[:, 0].std() == pytest.approx(spec.sigma_h, rel=0.1 if tau else 0.03)
        # CEP: half of the horizontal errors inside it
        inside = np.mean(np.hypot(out[:, 0], out[:, 1]) < spec.cep)
        assert inside == pytest.approx(0.5, abs=0.05 if tau else 0.015)
        lag1 = np.corrcoef(out[1:, 0], out[:-1, 0])[0, 1]
        assert lag1 == pytest.approx(expect_a, abs=0.03)


def test_simulate_sensors_rates_seeding_and_independence():
    t = np.arange(0.0, 2.0 + 1e-9, 1e-3)
    q = np.zeros((t.size, NQ))
    q[:, IZ] = 1.0
    v = np.zeros((t.size, NV))
    vd = np.zeros((t.size, NV))
    suite = SensorSuite()
    a = sensors.simulate_sensors(t, q, v, vd, suite, rng=np.random.default_rng(1))
    b = sensors.simulate_sensors(t, q, v, vd, suite, rng=np.random.default_rng(1))
    c = sensors.simulate_sensors(t, q, v, vd, suite, rng=np.random.default_rng(2))
    for name, rate in (("t_imu", suite.gyro.rate_hz), ("t_mag", suite.mag.rate_hz),
                       ("t_baro", suite.baro.rate_hz), ("t_sonar", suite.sonar.rate_hz),
                       ("t_gps", suite.gps.rate_hz)):
        ts = getattr(a, name)
        assert ts.size == math.floor(2.0 * rate + 1e-9) + 1
        np.testing.assert_allclose(np.diff(ts), 1 / rate)
    np.testing.assert_array_equal(a.gyro, b.gyro)
    np.testing.assert_array_equal(a.gps, b.gps)
    assert not np.array_equal(a.gyro, c.gyro)
    # a different magnetometer rate leaves the gyro's noise untouched (own child generator)
    slow = suite.model_copy(update={"mag": MagSpec(rate_hz=15.0)})
    d = sensors.simulate_sensors(t, q, v, vd, slow, rng=np.random.default_rng(1))
    np.testing.assert_array_equal(a.gyro, d.gyro)
    assert d.t_mag.size == 31
    # hover at 1 m: accelerometer reads gravity, sonar about 1 m
    assert np.mean(a.accel[:, 2]) == pytest.approx(9.80665, abs=0.3)
    assert np.nanmean(a.sonar) == pytest.approx(1.0, abs=0.01)


def test_simulate_sensors_rejects_bad_input():
    t = np.arange(0.0, 1.0, 0.01)
    q = np.zeros((t.size, NQ))
    with pytest.raises(InputError, match="v_dot"):
        sensors.simulate_sensors(t, q, q, q[:, :3], rng=np.random.default_rng(0))
    with pytest.raises(InputError, match="rng"):
        sensors.simulate_sensors(t, q, q, q, rng=np.random.RandomState(0))  # noqa: NPY002
    with pytest.raises(InputError, match="increasing"):
        sensors.simulate_sensors(t[::-1].copy(), q, q, q, rng=np.random.default_rng(0))


def test_specs_validate_and_document_every_field():
    with pytest.raises(ValueError):
        GyroSpec(noise_density=-1.0)
    with pytest.raises(ValueError):
        SonarSpec(beam_half_angle=2.0)
    with pytest.raises(ValueError):
        GyroSpec(unknown=1.0)
    for spec in (GyroSpec(), AccelSpec(), MagSpec(), BaroSpec(), SonarSpec(), GpsSpec()):
        for name, _value, unit, source in spec.describe():
            assert unit and source, f"{type(spec).__name__}.{name} lacks unit/source"
    assert GyroSpec().lsb == pytest.approx(DEG / 14.375)
    assert GpsSpec().sigma_h == pytest.approx(3.0 / 1.1774, rel=1e-3)


def _implementations():
    return [obj for _, obj in inspect.getmembers(sensors, inspect.isclass)
            if obj.__module__.startswith("quadmanip.sensors") and hasattr(obj, "sample")
            and obj is not sensors.SensorModel]


def test_every_sensor_model_implements_the_protocol():
    impls = _implementations()
    assert {c.__name__ for c in impls} >= {"Gyro", "Accelerometer", "Magnetometer", "Barometer",
                                           "Sonar", "Gps"}
    q, v, vd = state(0.1, -0.1, 0.5, z=1.0, rates=(0.1, 0.2, 0.3))
    for cls in impls:
        a = cls(rng=np.random.default_rng(0))
        b = cls(rng=np.random.default_rng(0))
        assert isinstance(a, sensors.SensorModel), cls
        assert a.rate_hz > 0
        ya = a.sample(0.0, q, v, vd)
        yb = b.sample(0.0, q, v, vd)
        assert ya.ndim == 1 and ya.size in (1, 3), cls
        assert np.all(np.isfinite(ya)), cls
        np.testing.assert_array_equal(ya, yb)  # reproducible by seed
        with pytest.raises(InputError):
            a.sample(0.0, q[:3], v, vd)


def test_sample_refuses_a_non_finite_state_and_takes_a_large_finite_one():
    """NaN or inf anywhere in the state is refused naming the argument; large finite
    entries (whose sum overflows) are not."""
    from quadmanip.errors import InputError
    from quadmanip.sensors import Gyro
    from quadmanip.state import NQ, NV

    gyro = Gyro(rng=np.random.default_rng(0))
    q, v = np.zeros(NQ), np.zeros(NV)
    for name, bad in (("q", q.copy()), ("v", v.copy()), ("v_dot", v.copy())):
        bad[2] = np.nan if name != "v" else -np.inf
        args = {"q": q, "v": v, "v_dot": v} | {name: bad}
        with pytest.raises(InputError, match=f"^{name}: contains NaN or inf"):
            gyro.sample(0.0, args["q"], args["v"], args["v_dot"])
    big = np.zeros(NV)
    big[6:] = 1.7e308  # joint rates: the gyro reads the body's; the sum overflows
    assert np.all(np.isfinite(gyro.sample(0.0, q, big, v)))
