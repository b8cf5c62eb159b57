"""GPS velocity in the estimator: the X/Y Kalman filter and the GPS-aided attitude."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from truth import rotation_history

from quadmanip.errors import InputError
from quadmanip.estimation import HorizontalGains, NavGains, run_estimator
from quadmanip.sensors import SensorSuite, simulate_sensors
from quadmanip.state import IPHI, ITHETA, IX, IY, XV

LATENCY = 0.2
SIGMA_V = 0.1


@pytest.fixture(scope="module")
def flight():
    """The navigation tests' flight (10 m X/Y swings, 0.4 m/s^2), plus GPS velocity as the
    simulator's receiver reports it: the true velocity LATENCY ago + 0.1 m/s noise."""
    t = np.arange(0.0, 80.0, 1e-3)
    q, v, vd = rotation_history(t, amp=(0.08, 0.06, 2.0), z0=0.5, climb=0.075, xy_amp=10.0)
    s = simulate_sensors(t, q, v, vd, SensorSuite(), rng=np.random.default_rng(42))
    rng = np.random.default_rng(7)
    tv = s.t_gps - LATENCY
    gv = np.stack([np.interp(tv, t, v[:, IX]), np.interp(tv, t, v[:, IY])], axis=1)
    aided = dataclasses.replace(s, gps_vel=gv + SIGMA_V * rng.standard_normal(gv.shape))
    return t, q, v, s, aided


def _rms(out, t, x, k, t0=10.0, col=None):
    """RMS after t0 of estimate column ``col`` (default ``k``) against truth ``x[:, k]``."""
    late = out.t > t0
    c = k if col is None else col
    return float(np.sqrt(np.mean((out.x_hat[late, c] - np.interp(out.t[late], t, x[:, k]))
                                 ** 2)))


def test_gps_velocity_improves_position_and_velocity(flight):
    t, q, v, s, aided = flight
    pos_only = run_estimator(s, 100.0)
    with_v = run_estimator(aided, 100.0)
    for k in (IX, IY):
        # measured: 2.5 / 2.8 m position only, 1.0 / 0.34 m with velocity (seed 42; seeds
        # 1, 2: 0.4-0.8 m)
        assert _rms(with_v, t, q, k) < 1.5
        assert _rms(with_v, t, q, k) < 0.6 * _rms(pos_only, t, q, k)
        # velocity, the receiver's 0.1 m/s Doppler: measured 0.13 / 0.19 m/s (0.82 / 0.88
        # position only)
        assert _rms(with_v, t, v, k, col=XV + k) < 0.25
        assert _rms(with_v, t, v, k, col=XV + k) < 0.6 * _rms(pos_only, t, v, k, col=XV + k)


def test_gps_aided_attitude_removes_the_acceleration_tilt(flight):
    """A gravity-only DCM tilts by ~a/g under the flight's sustained 0.4 m/s^2; compared
    with the specific force the filter expects, it does not."""
    t, q, _, s, aided = flight
    unaided = run_estimator(s, 100.0)
    on = run_estimator(aided, 100.0)
    off = run_estimator(aided, 100.0, gains=NavGains(horizontal=HorizontalGains(
        aid_attitude=False)))
    for k in (IPHI, ITHETA):
        e_on = np.degrees(_rms(on, t, q, k))
        e_un = np.degrees(_rms(unaided, t, q, k))
        # measured 0.30 / 0.39 deg aided against 0.82 / 0.83 deg gravity-only
        assert e_on < 0.6
        assert e_on < 0.6 * e_un
        # without aiding, GPS velocity leaves the attitude exactly as gravity-only
        np.testing.assert_array_equal(off.x_hat[:, k], unaided.x_hat[:, k])


def test_filter_recovers_from_a_gps_jump(flight):
    """A 40 m glitch on one fix is gated out; a lasting 40 m jump (a new satellite
    solution) is accepted after three rejections (gate lock-out guard)."""
    t, q, _, _, aided = flight
    gps = aided.gps.copy()
    i = int(np.searchsorted(aided.t_gps, 30.0))
    glitch = gps.copy()
    glitch[i, IX] += 40.0
    out = run_estimator(dataclasses.replace(aided, gps=glitch), 100.0)
    w = (out.t > 30.0) & (out.t < 35.0)
    err = np.abs(out.x_hat[w, IX] - np.interp(out.t[w], t, q[:, IX]))
    assert np.max(err) < 3.0  # the glitch did not get in
    jump = gps.copy()
    jump[i:, IX] += 40.0
    out = run_estimator(dataclasses.replace(aided, gps=jump), 100.0)
    late = out.t > 45.0
    err = out.x_hat[late, IX] - (np.interp(out.t[late], t, q[:, IX]) + 40.0)
    assert np.sqrt(np.mean(err**2)) < 2.0  # it follows the new solution


def test_a_fix_without_position_applies_its_velocity(flight):
    """Three fixes in four lose their position (receiver epochs whose GGA and RMC were
    lost on the line: their VTG alone, docs/hardware.md): their velocity is applied,
    and the estimate is better than with those fixes lost whole."""
    t, q, v, _, aided = flight
    lost = np.arange(aided.t_gps.size) % 4 != 0
    v_only = aided.gps.copy()
    v_only[lost] = np.nan
    lost_vel = aided.gps_vel.copy()
    lost_vel[lost] = np.nan
    with_v = run_estimator(dataclasses.replace(aided, gps=v_only), 100.0)
    whole = run_estimator(dataclasses.replace(aided, gps=v_only, gps_vel=lost_vel), 100.0)
    for k in (IX, IY):
        # measured: velocity 0.13 / 0.19 m/s against 0.28 / 0.32 m/s, position 0.83 /
        # 0.45 m against 1.49 / 1.11 m
        assert _rms(with_v, t, v, k, col=XV + k) < 0.75 * _rms(whole, t, v, k, col=XV + k)
        assert _rms(with_v, t, q, k) < 0.75 * _rms(whole, t, q, k)


def test_output_estimate_does_not_step_at_the_fixes(flight):
    t, _, _, _, aided = flight
    smooth = run_estimator(aided, t_ctrl=np.arange(0.0, 80.0, 0.002))
    raw = run_estimator(aided, t_ctrl=np.arange(0.0, 80.0, 0.002),
                        gains=NavGains(horizontal=HorizontalGains(output_tau=0.0)))
    late = smooth.t > 10.0
    jump_s = np.max(np.abs(np.diff(smooth.x_hat[late, IX])))
    jump_r = np.max(np.abs(np.diff(raw.x_hat[late, IX])))
    # 2 ms samples at ~2 m/s move ~4 mm; the raw filter steps by the fix's correction
    assert jump_s < 0.02 < jump_r
    assert np.max(np.abs(np.diff(smooth.x_hat[late, XV + IX]))) < 0.01


def test_gps_velocity_stream_is_validated(flight):
    *_, aided = flight
    with pytest.raises(InputError, match="gps_vel"):
        run_estimator(dataclasses.replace(aided, gps_vel=aided.gps_vel[:-1]), 100.0)


def test_kalman_steps_match_the_textbook_matrices():
    """The scalar-written covariance step and update against ``F P F^T + Q`` (Q checked
    against the integral of Phi G Qc G^T Phi^T) and ``P - K H P``."""
    from quadmanip.estimation.horizontal import KF_P
    from quadmanip.estimation.horizontal import kf_predict as _kf_predict
    from quadmanip.estimation.horizontal import kf_update as _kf_update

    rng = np.random.default_rng(0)

    def phi(u):
        return np.array([[1.0, u, -u * u / 2], [0.0, 1.0, -u], [0.0, 0.0, 1.0]])

    for _ in range(5):
        a = rng.standard_normal((3, 3))
        P = a @ a.T
        T = rng.uniform(0.1, 2.0)
        qa, qb = rng.uniform(0.01, 1.0, 2)
        ns = np.zeros(20)
        ns[KF_P:KF_P + 9] = P.ravel()
        _kf_predict(ns, 0, T, qa, qb)
        s = np.linspace(0.0, T, 4001)
        w = np.full(s.size, s[1] - s[0])
        w[[0, -1]] *= 0.5
        Q = sum(wi * (qa * np.outer(phi(u)[:, 1], phi(u)[:, 1])
                      + qb * np.outer(phi(u)[:, 2], phi(u)[:, 2]))
                for u, wi in zip(s, w, strict=True))
        F = phi(T)
        np.testing.assert_allclose(ns[KF_P:KF_P + 9].reshape(3, 3), F @ P @ F.T + Q,
                                   rtol=1e-6, atol=1e-9)
        Pm = ns[KF_P:KF_P + 9].reshape(3, 3).copy()
        H = np.array([1.0, -0.2, -0.02])
        K = Pm @ H / (H @ Pm @ H + 2.0)
        assert _kf_update(ns, 0, H[0], H[1], H[2], 0.7, 2.0, 1e9)
        np.testing.assert_allclose(ns[KF_P:KF_P + 9].reshape(3, 3), Pm - np.outer(K, H @ Pm),
                                   atol=1e-12)
        np.testing.assert_allclose(ns[:3], K * 0.7, atol=1e-12)
