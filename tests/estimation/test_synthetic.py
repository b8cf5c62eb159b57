"""A known rotation history through the sensor models: the estimator recovers it."""

from __future__ import annotations

import numpy as np
import pytest
from truth import euler_rates_to_body, rotation_history

from quadmanip.estimation import (
    DcmGains,
    NavGains,
    broad_errors,
    estimate_attitude,
    euler_to_quat,
    run_estimator,
)
from quadmanip.estimation.rotations import matrix_from_euler
from quadmanip.sensors import SensorSuite, simulate_sensors
from quadmanip.state import IPHI, IPSI, IZ

T_END = 60.0
DT_TRUE = 1e-3


@pytest.fixture(scope="module")
def truth():
    t = np.arange(0.0, T_END + 1e-9, DT_TRUE)
    q, v, vd = rotation_history(t, z0=1.0)
    return t, q, v, vd


def test_truth_rates(truth):
    """The analytic body rates equal vee(R^T dR/dt) of the Euler history."""
    t, q, v, _ = truth
    k = np.arange(1000, 50000, 7919)
    h = 1e-6
    for i in k:
        e0 = q[i, IPHI:IPSI + 1]
        de = (q[i + 1, IPHI:IPSI + 1] - q[i - 1, IPHI:IPSI + 1]) / (2 * DT_TRUE)
        R0, R1 = np.empty((3, 3)), np.empty((3, 3))
        matrix_from_euler(*(e0 - h * de), R0)
        matrix_from_euler(*(e0 + h * de), R1)
        W = R0.T @ (R1 - R0) / (2 * h) + R1.T @ (R1 - R0) / (2 * h)
        w = 0.5 * np.array([W[2, 1], W[0, 2], W[1, 0]])
        ref = euler_rates_to_body(e0[None], de[None])[0]
        np.testing.assert_allclose(w, ref, atol=1e-5)


def _errors_deg(t_out, q_out, t, q):
    qt = euler_to_quat(np.column_stack([np.interp(t_out, t, q[:, k])
                                        for k in (IPHI, IPHI + 1, IPSI)]))
    tot, head, incl = broad_errors(q_out, qt)
    return np.degrees(tot), np.degrees(head), np.degrees(incl)


def test_noiseless_sensors_recover_the_attitude(truth):
    t, q, v, vd = truth
    s = simulate_sensors(t, q, v, vd, SensorSuite().noiseless(), rng=np.random.default_rng(0))
    out = run_estimator(s, 200.0)
    tot, _, _ = _errors_deg(out.t, out.quaternion, t, q)
    # measured 0.05 deg rms, 0.15 deg max (rectangular gyro integration at 556 Hz,
    # magnetometer held between its 75 Hz samples)
    assert np.sqrt(np.mean(tot**2)) < 0.1
    assert tot.max() < 0.3
    om = np.column_stack([np.interp(out.t, t, v[:, k]) for k in (IPHI, IPHI + 1, IPSI)])
    np.testing.assert_allclose(out.x_hat[:, 11:14], om, atol=0.02)


@pytest.mark.parametrize("preset", ["thesis", "robust"])
@pytest.mark.parametrize("seed", [0, 1])
def test_datasheet_noise_recovers_the_attitude(truth, seed, preset):
    t, q, v, vd = truth
    s = simulate_sensors(t, q, v, vd, SensorSuite(), rng=np.random.default_rng(seed))
    out = run_estimator(s, 200.0, gains=NavGains(attitude=DcmGains(preset=preset)))
    tot, head, incl = _errors_deg(out.t, out.quaternion, t, q)
    late = out.t > 10.0
    rms = float(np.sqrt(np.mean(tot[late] ** 2)))
    # measured (seeds 0, 1, 2): 0.43-0.51 deg rms, max 0.77-0.99 deg; the accelerometer's
    # residual bias (10 mg per axis ~ 0.6 deg of tilt) dominates, the ITG3205's turn-on
    # bias is absorbed by the integrators.  The robust preset (the default) learns the
    # bias at rest, and this motion never rests: it keeps the turn-on z bias as a heading
    # error b_z / kp_yaw, measured 0.50-0.83 deg rms, max 0.76-1.31 (docs/estimation.md;
    # in flight the 10 s on the pad is the rest)
    assert rms < (0.8 if preset == "thesis" else 1.0)
    assert tot[late].max() < (1.5 if preset == "thesis" else 1.6)
    # hover at 1 m, but tilts up to 34 deg put the ground outside the sonar's beam most
    # of the time: the altitude rests on the barometer (0.25 m noise, drifting 1 cm/rt(s))
    assert np.nanmean(np.abs(out.x_hat[late, IZ] - 1.0)) < 0.3


def test_estimate_attitude_on_simulated_imu_matches_run_estimator(truth):
    """Same kernel: with the magnetometer resampled to the IMU clock both agree closely."""
    t, q, v, vd = truth
    s = simulate_sensors(t, q, v, vd, SensorSuite().noiseless(), rng=np.random.default_rng(0))
    no_mag = s.__class__(**{**s.__dict__, "t_mag": s.t_mag[:0], "mag": s.mag[:0]})
    for preset in ("robust", "thesis"):  # the default (also in flight) and the thesis DCM
        q1 = estimate_attitude(s.t_imu, s.gyro, s.accel, preset=preset)
        out = run_estimator(no_mag, gains=NavGains(attitude=DcmGains(preset=preset)))
        np.testing.assert_allclose(out.quaternion, q1, atol=1e-12)
