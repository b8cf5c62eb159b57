"""The full estimator on simulated streams at their own rates (the simulator's hook)."""

from __future__ import annotations

import numpy as np
import pytest
from truth import rotation_history

from quadmanip.errors import InputError
from quadmanip.estimation import DcmGains, NavGains, run_estimator
from quadmanip.estimation.navigation import NNS, nav_step, new_nav_state
from quadmanip.sensors import SensorSuite, simulate_sensors
from quadmanip.state import IPSI, ITH1, ITH2, IX, IY, IZ, NX, XV


@pytest.fixture(scope="module")
def flight():
    """Gentle attitude (sonar sees the ground), climb 0.5 -> 6.5 m, 10 m circle-ish in X/Y."""
    t = np.arange(0.0, 80.0, 1e-3)
    q, v, vd = rotation_history(t, amp=(0.08, 0.06, 2.0), z0=0.5, climb=0.075, xy_amp=10.0)
    s = simulate_sensors(t, q, v, vd, SensorSuite(), rng=np.random.default_rng(42))
    return t, q, v, s


@pytest.mark.parametrize("preset", ["thesis", "robust"])
def test_estimate_layout_and_accuracy(flight, preset):
    t, q, v, s = flight
    out = run_estimator(s, 100.0, gains=NavGains(attitude=DcmGains(preset=preset)))
    assert out.x_hat.shape == (out.t.size, NX)
    np.testing.assert_allclose(np.diff(out.t), 0.01)
    assert np.all(np.isnan(out.x_hat[:, [ITH1, ITH2, XV + ITH1, XV + ITH2]]))
    late = out.t > 10.0
    z = np.interp(out.t, t, q[:, IZ])
    ez = out.x_hat[:, IZ] - z
    low = late & (z < 2.6)
    high = late & (z > 3.0)
    # measured (seeds 42, 1, 2): 5-6 mm rms on the sonar, 0.05-0.11 m on the barometer
    assert np.sqrt(np.mean(ez[low] ** 2)) < 0.02
    assert np.sqrt(np.mean(ez[high] ** 2)) < 0.2
    assert np.max(np.abs(ez[late])) < 0.4
    for k in (IX, IY):
        e = out.x_hat[late, k] - np.interp(out.t[late], t, q[:, k])
        # GPS: 2.5 m per axis at 1 Hz (raw fixes 2.7 m rms here), position only (these
        # streams carry no GPS velocity); measured 1.8-2.8 m rms (seeds 42, 1, 2): the
        # 0.4 m/s^2 horizontal acceleration tilts the gravity-only DCM estimate (~a/g),
        # which biases the accelerometer-driven prediction (with GPS velocity the
        # attitude is aided: tests/estimation/test_gps_aided.py).  The robust preset (the
        # default) low-passes the gravity reference over 3 s, so a held acceleration
        # tilts it more: measured 3.1-4.1 m rms (seeds 42, 1; docs/estimation.md)
        assert np.sqrt(np.mean(e**2)) < (3.0 if preset == "thesis" else 4.5)
    vz = np.interp(out.t, t, v[:, IZ])
    # measured 0.03-0.05 m/s rms (the altitude filter estimates the accelerometer bias)
    assert np.sqrt(np.mean((out.x_hat[late, XV + IZ] - vz[late]) ** 2)) < 0.08


def test_yaw_is_unwrapped(flight):
    t, q, _, s = flight
    out = run_estimator(s, 50.0)
    psi = out.x_hat[:, IPSI]
    assert np.max(np.abs(np.diff(psi))) < 0.2  # no 2 pi jumps
    assert np.ptp(psi) > 3.5  # the history sweeps +-2 rad: beyond +-pi would wrap
    e = psi - np.interp(out.t, t, q[:, IPSI])
    assert np.max(np.abs(e[out.t > 10])) < np.radians(5)


def test_control_rate_is_a_zero_order_hold_of_the_imu_rate(flight):
    _, _, _, s = flight
    full = run_estimator(s)  # at the IMU instants
    tc = np.array([-1.0, 0.0, 0.00123, 5.0, 33.3333, 79.99])
    some = run_estimator(s, t_ctrl=tc)
    assert np.all(np.isnan(some.x_hat[0]))
    for j, tj in enumerate(tc[1:], start=1):
        k = np.searchsorted(s.t_imu, tj, side="right") - 1
        np.testing.assert_array_equal(some.x_hat[j], full.x_hat[k])
        np.testing.assert_array_equal(some.quaternion[j], full.quaternion[k])


def test_nav_step_hook_matches_run_estimator(flight):
    """What a compiled simulator loop would do: one nav_step per IMU sample with flags."""
    _, _, _, s = flight
    n = 4000
    ref = run_estimator(s, t_ctrl=s.t_imu[:n])
    g = NavGains().to_array()
    ns = new_nav_state()
    assert ns.size == NNS
    x = np.full(NX, np.nan)
    out = np.empty((n, NX))
    im = ib = i_s = ig = 0
    mag = np.zeros(3)
    gps = np.zeros(3)
    for k in range(n):
        tk = s.t_imu[k]
        new_mag = im < s.t_mag.size and s.t_mag[im] <= tk
        if new_mag:
            mag = s.mag[im]
            im += 1
        new_baro = ib < s.t_baro.size and s.t_baro[ib] <= tk
        baro = s.baro[ib] if new_baro else np.nan
        ib += new_baro
        new_sonar = i_s < s.t_sonar.size and s.t_sonar[i_s] <= tk
        sonar = s.sonar[i_s] if new_sonar else np.nan
        i_s += new_sonar
        new_gps = ig < s.t_gps.size and s.t_gps[ig] <= tk
        if new_gps:
            gps = s.gps[ig]
            ig += 1
        dt = tk - s.t_imu[k - 1] if k else 0.0
        nav_step(ns, g, dt, s.gyro[k], s.accel[k], mag, new_mag, baro, new_baro, sonar,
                 new_sonar, gps, new_gps, x)
        out[k] = x
    np.testing.assert_array_equal(out, ref.x_hat)


def test_run_estimator_validates_streams(flight):
    _, _, _, s = flight
    bad = s.__class__(**{**s.__dict__, "gyro": s.gyro[:-1]})
    with pytest.raises(InputError, match="gyro"):
        run_estimator(bad)
    with pytest.raises(InputError, match="control_rate_hz"):
        run_estimator(s, -1.0)
