"""DCM filter kernel: exact integration, alignment, the PI loops, weighting, gating.

The loop-dynamics tests here are of the ``thesis`` preset (Premerlani & Bizard's loops);
the robust preset's are in ``test_robust.py``."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from quadmanip.estimation import AttitudeFilter, DcmGains, estimate_attitude
from quadmanip.estimation.dcm import (
    S_ACC_W,
    S_MAG_W,
    S_R,
    dcm_align,
    dcm_update,
    new_state,
)
from quadmanip.estimation.metrics import broad_errors

G = 9.80665
FIELD = np.array([0.0, 31e-6, -30e-6])  # ENU, y = magnetic north
DEG = math.pi / 180


def readings(R_ib: np.ndarray):
    return R_ib.T @ np.array([0.0, 0.0, G]), R_ib.T @ FIELD


def quat(R):
    q = Rotation.from_matrix(R).as_quat()
    return np.roll(q, 1) * np.sign(q[3] if q[3] != 0 else 1)


def test_alignment_recovers_attitude_from_one_sample():
    for e in ([0.3, -0.5, 2.0], [-1.0, 0.4, -2.8], [0.0, 0.0, 0.0]):
        R = Rotation.from_euler("ZYX", e[::-1]).as_matrix()
        a, mg = readings(R)
        s = new_state()
        assert dcm_align(s, a, mg, True)
        np.testing.assert_allclose(s[S_R:S_R + 9].reshape(3, 3), R, atol=1e-12)
        s = new_state()
        assert dcm_align(s, a, mg, False)  # no magnetometer: same tilt, psi = 0
        R0 = s[S_R:S_R + 9].reshape(3, 3)
        np.testing.assert_allclose(R0[2], R[2], atol=1e-12)
        assert abs(math.atan2(R0[1, 0], R0[0, 0])) < 1e-12


def _spin(first_order: bool, rate=10.0, dt=0.01, n=1000):
    """Gyro-only propagation (no corrections) of a constant rate about a tilted axis."""
    axis = np.array([0.3, -0.6, 0.74])
    axis /= np.linalg.norm(axis)
    w = rate * axis
    g = DcmGains(kp_rp=0, ki_rp=0, kp_yaw=0, ki_yaw=0, first_order=first_order).to_array()
    s = new_state()
    dcm_align(s, np.array([0.0, 0.0, G]), FIELD, True)
    for _ in range(n):
        dcm_update(s, g, w, np.array([0.0, 0.0, G]), FIELD, False, dt)
    R = s[S_R:S_R + 9].reshape(3, 3)
    truth = Rotation.from_rotvec(w * dt * n).as_matrix()
    return Rotation.from_matrix(R.T @ truth).magnitude()


def test_exact_integration_at_fast_rotation_and_first_order_baseline():
    err_exact = _spin(False)
    err_first = _spin(True)
    assert err_exact < 1e-9
    # the first-order update loses O((w dt)^3) per step even after renormalisation:
    # at 10 rad/s and 100 Hz it is off by tens of degrees after 10 s
    assert err_first > 0.3


def test_convergence_from_a_wrong_attitude_and_yaw_loop_only_turns_yaw():
    R_true = Rotation.from_euler("ZYX", [0.8, 0.1, -0.2]).as_matrix()
    a, mg = readings(R_true)
    f = AttitudeFilter(preset="thesis", kp_rp=1.0, kp_yaw=1.0)
    f.update(np.zeros(3), a, mg, 0.0)
    # perturb: 20 deg about inertial z (heading only) and 10 deg about inertial x (tilt)
    Rz = Rotation.from_euler("z", 20 * DEG).as_matrix()
    Rx = Rotation.from_euler("x", 10 * DEG).as_matrix()
    f.state[S_R:S_R + 9] = (Rx @ Rz @ R_true).ravel()
    q_true = quat(R_true)[None]
    incl, head = [], []
    for _ in range(3000):  # 6 s at 500 Hz
        q = f.update(np.zeros(3), a, mg, 0.002)
        _, h, i = broad_errors(q[None], q_true)
        incl.append(i[0])
        head.append(h[0])
    # first-order loops with kp = 1 rad/s per rad: exp(-6) ~ 0.25 % left after 6 s
    assert incl[-1] < 0.005 * incl[0] and head[-1] < 0.005 * head[0]
    assert incl[500] / incl[0] == pytest.approx(math.exp(-1.0), rel=0.15)
    assert head[500] / head[0] == pytest.approx(math.exp(-1.0), rel=0.15)


def test_magnetometer_never_tilts_roll_pitch():
    # level and still, but the magnetometer claims a 60 deg heading change
    R = np.eye(3)
    a, _ = readings(R)
    Rd = Rotation.from_euler("z", 60 * DEG).as_matrix()
    mg_disturbed = Rd.T @ FIELD
    f = AttitudeFilter(kp_yaw=2.0, mag_norm_tolerance=1.0)
    f.update(np.zeros(3), a, FIELD, 0.0)
    for _ in range(2000):
        f.update(np.zeros(3), a, mg_disturbed, 0.002)
    phi, theta, psi = f.euler
    assert abs(phi) < 1e-9 and abs(theta) < 1e-9
    assert abs(psi - 60 * DEG) < 0.01  # the heading followed the (wrong) magnetometer


def test_gyro_bias_is_estimated_by_the_integrators():
    bias = np.array([0.5, -0.3, 0.4]) * DEG
    R = Rotation.from_euler("ZYX", [0.5, 0.2, -0.1]).as_matrix()
    a, mg = readings(R)
    n = 300 * 200  # 300 s at 200 Hz
    t = np.arange(n) * 0.005
    q = estimate_attitude(t, np.tile(bias, (n, 1)), np.tile(a, (n, 1)), np.tile(mg, (n, 1)),
                          preset="thesis", kp_rp=0.5, ki_rp=0.05, kp_yaw=0.5, ki_yaw=0.05)
    f = AttitudeFilter(preset="thesis", kp_rp=0.5, ki_rp=0.05, kp_yaw=0.5, ki_yaw=0.05)
    dts = np.diff(t, prepend=t[0])
    for k in range(n):
        f.update(bias, a, mg, dts[k])
    np.testing.assert_allclose(f.gyro_bias, bias, atol=0.01 * DEG)
    np.testing.assert_array_equal(q[-1], f.quaternion)  # one implementation
    tot, _, _ = broad_errors(q[-1:], quat(R)[None])
    assert tot[0] < 0.01 * DEG


def test_accelerometer_weight_falls_with_the_acceleration():
    for norm, slope, w in ((1.0, 1.0, 1.0), (1.5, 1.0, 0.5), (1.5, 2.0, 0.0), (0.8, 2.0, 0.6),
                           (3.0, 1.0, 0.0)):
        f = AttitudeFilter(preset="thesis", acc_weight_slope=slope)
        f.update(np.zeros(3), np.array([0, 0, G]), None, 0.0)
        f.update(np.zeros(3), np.array([0, 0, G * norm]), None, 0.01)
        assert f.state[S_ACC_W] == pytest.approx(w)


def test_magnetic_disturbance_gate():
    a, mg = readings(np.eye(3))
    f = AttitudeFilter(preset="thesis", kp_yaw=1.0)
    f.update(np.zeros(3), a, mg, 0.0)
    f.update(np.zeros(3), a, 1.05 * mg, 0.01)
    assert f.state[S_MAG_W] == 1.0
    # a magnet: field 20 % weaker and pointing elsewhere -> ignored, heading kept
    Rd = Rotation.from_euler("z", 90 * DEG).as_matrix()
    for _ in range(500):
        f.update(np.zeros(3), a, 0.8 * (Rd.T @ mg), 0.01)
    assert f.state[S_MAG_W] == 0.0
    assert abs(f.euler[2]) < 1e-6


def test_nan_samples_hold_the_gyro_and_skip_corrections():
    rate = np.array([0.0, 0.0, 1.0])
    a, mg = readings(np.eye(3))
    g = DcmGains(kp_rp=0, ki_rp=0, kp_yaw=0, ki_yaw=0).to_array()
    s = new_state()
    for k in range(101):
        gy = rate if k % 10 else np.full(3, np.nan)
        ac = a if k % 7 else np.full(3, np.nan)
        dcm_update(s, g, gy, ac, mg, True, 0.01 if k else 0.0)
    R = s[S_R:S_R + 9].reshape(3, 3)
    assert math.atan2(R[1, 0], R[0, 0]) == pytest.approx(1.0, abs=1e-9)
