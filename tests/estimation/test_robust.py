"""The robust DCM preset: gravity reference, rest bias, magnetometer rejection, presets."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation
from truth import rotation_history

from quadmanip.errors import InputError
from quadmanip.estimation import AttitudeFilter, DcmGains, NavGains, estimate_attitude
from quadmanip.estimation.dcm import (
    PRESETS,
    S_MAG_DIST,
    S_MAG_W,
    S_R,
    S_REST,
)
from quadmanip.estimation.metrics import broad_errors
from quadmanip.sensors import GyroSpec, SensorSuite, simulate_sensors

G = 9.80665
FIELD = np.array([0.0, 20e-6, -45e-6])  # ENU, y = magnetic north, dip ~66 deg (as BROAD's)
DEG = math.pi / 180


def readings(R_ib: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return R_ib.T @ np.array([0.0, 0.0, G]), R_ib.T @ FIELD


def quat(R: np.ndarray) -> np.ndarray:
    q = Rotation.from_matrix(R).as_quat()
    return np.roll(q, 1) * np.sign(q[3] if q[3] != 0 else 1)


def test_presets_fill_defaults_and_explicit_gains_win():
    thesis = DcmGains(preset="thesis")
    for k, v in PRESETS["thesis"].items():
        assert getattr(thesis, k) == v
    assert DcmGains().preset == "robust"
    assert DcmGains(preset="thesis", kp_rp=0.3).kp_rp == 0.3
    # the scenario's [estimator_gains] table: attitude = { preset = "thesis" }
    nav = NavGains.model_validate({"attitude": {"preset": "thesis"}})
    assert nav.attitude == thesis
    # in flight the robust preset is the default too (docs/estimation.md, "Rest in
    # flight"), also when an attitude table overrides a gain without naming a preset
    assert NavGains().attitude == DcmGains()
    assert NavGains.model_validate({"attitude": {"kp_rp": 0.3}}).attitude.preset == "robust"
    assert NavGains.model_validate({"attitude": {"preset": "robust"}}).attitude == DcmGains()
    with pytest.raises(InputError, match="preset"):
        AttitudeFilter(preset="fast")


def test_robust_converges_from_tilt_and_heading_errors():
    R_true = Rotation.from_euler("ZYX", [0.8, 0.1, -0.2]).as_matrix()
    a, mg = readings(R_true)
    f = AttitudeFilter(kp_rp=1.0, kp_yaw=1.0, tau_acc=0.5)
    f.update(np.zeros(3), a, mg, 0.0)
    Rz = Rotation.from_euler("z", 20 * DEG).as_matrix()
    Rx = Rotation.from_euler("x", 10 * DEG).as_matrix()
    f.state[S_R:S_R + 9] = (Rx @ Rz @ R_true).ravel()
    q_true = quat(R_true)[None]
    incl, head = [], []
    for _ in range(5000):  # 10 s at 500 Hz
        q = f.update(np.zeros(3), a, mg, 0.002)
        _, h, i = broad_errors(q[None], q_true)
        incl.append(i[0])
        head.append(h[0])
    # the tilt: two first-order lags (tau_acc = 0.5 s, 1/kp = 1 s; the low-pass still holds
    # the unperturbed "up" at the start), so after 1 s e(t)/e0 = 2 e^-1 - e^-2 = 0.60
    # (0.37 for a single lag)
    assert incl[500] / incl[0] == pytest.approx(2 * math.exp(-1) - math.exp(-2), rel=0.15)
    assert incl[-1] < 0.01 * incl[0]
    assert head[-1] < 0.01 * head[0]
    # heading: exp(-kp_yaw t) = 0.7 % after 5 s alone, plus the tilt error seen through
    # the field's 66 deg dip (x tan(66 deg) = 2.2) while the tilt decays; measured 2.8 %
    assert head[2500] / head[0] < 0.05


def test_a_shake_is_not_gravity_but_a_held_acceleration_tilts():
    """Specific force low-passed in the inertial frame: a +-6 m/s^2 shake at 1 Hz along a
    45 deg diagonal (x and z) averages out; normalising each sample first (and weighting
    by |a|, the thesis preset) keeps the low-g half and tilts the estimate by 7 deg.  A
    1 m/s^2 acceleration held for 60 s does tilt it by atan(1/g), as it must."""
    dt = 0.005
    t = np.arange(0, 60, dt)
    shake = 6.0 * np.sin(2 * np.pi * 1.0 * t) / np.sqrt(2)
    a_b = np.column_stack([shake, np.zeros(t.size), G + shake])  # level, body = inertial
    mg = np.tile(FIELD, (t.size, 1))
    gyro = np.zeros((t.size, 3))
    level = np.tile([1.0, 0, 0, 0], (t.size, 1))
    late = t > 20

    def incl(q):
        return np.degrees(broad_errors(q, level)[2][late])

    robust = incl(estimate_attitude(t, gyro, a_b, mg))
    thesis = incl(estimate_attitude(t, gyro, a_b, mg, preset="thesis"))
    # measured: robust 0.06 deg mean, 0.11 max; thesis 7.27 mean (0.23 / 7.26 at 0.5 Hz)
    assert robust.max() < 0.3
    assert thesis.mean() > 5.0
    a_b2 = np.tile([1.0, 0.0, G], (t.size, 1))
    q2 = estimate_attitude(t, gyro, a_b2, mg)
    incl2 = np.degrees(broad_errors(q2[-1:], level[-1:])[2][0])
    assert incl2 == pytest.approx(np.degrees(math.atan(1.0 / G)), abs=0.1)


def _rest_then_motion(bias: np.ndarray, seed: int):
    """Simulated MultiWii IMU (datasheet noise, no turn-on bias) plus a known gyro bias:
    10 s at rest, then 30 s of rotation and translation."""
    t = np.arange(0.0, 40.0, 1e-3)
    q, v, vd = rotation_history(t, amp=(0.5, 0.4, 2.0), freq=(0.31, 0.23, 0.11), z0=1.0,
                                xy_amp=2.0)
    ramp = np.clip((t - 10.0) / 2.0, 0.0, 1.0)[:, None]
    rest_q = q[np.searchsorted(t, 10.0)]
    q = rest_q + ramp * (q - rest_q)  # constant attitude before 10 s, ramping into motion
    v = ramp * v
    vd = ramp * vd
    suite = SensorSuite(gyro=GyroSpec(bias0_sigma=0.0, bias_rw=0.0))
    s = simulate_sensors(t, q, v, vd, suite, rng=np.random.default_rng(seed))
    mag = np.column_stack([np.interp(s.t_imu, s.t_mag, s.mag[:, k]) for k in range(3)])
    return s.t_imu, s.gyro + bias, s.accel, mag


@pytest.mark.parametrize("seed", [0, 1])
def test_gyro_bias_within_0p05_deg_s_after_5_s_at_rest(seed):
    bias = np.array([0.3, -0.25, 0.4]) * DEG
    t, gyro, acc, mag = _rest_then_motion(bias, seed)
    f = AttitudeFilter()
    dts = np.diff(t, prepend=t[0])
    err = []
    for k in range(t.size):
        f.update(gyro[k], acc[k], mag[k], dts[k])
        if t[k] >= 5.0 and t[k] < 10.0:
            err.append(np.abs(f.gyro_bias - bias).max())
        if t[k] == pytest.approx(9.0, abs=5e-4):
            assert f.state[S_REST] == 1.0
    # measured 0.009-0.017 deg/s over 5-10 s (seeds 0, 1)
    assert np.degrees(max(err)) < 0.05
    # in motion the bias may wander only within bias_motion_limit of the rest value
    lim = f.gains.bias_motion_limit
    assert np.abs(f.gyro_bias - bias).max() < lim + 0.05 * DEG


def _bias_error_after_heading_errors(preset: str) -> float:
    R_true = Rotation.from_euler("ZYX", [0.4, 0.05, -0.1]).as_matrix()
    a, mg = readings(R_true)
    bias = np.array([0.1, -0.2, 0.15]) * DEG
    f = AttitudeFilter(preset=preset)
    f.update(bias, a, mg, 0.0)
    Rz = Rotation.from_euler("z", 40 * DEG).as_matrix()
    f.state[S_R:S_R + 9] = (Rz @ R_true).ravel()
    turned = Rotation.from_euler("z", 30 * DEG).as_matrix().T @ mg
    rng = np.random.default_rng(3)
    worst = 0.0
    for k in range(20000):  # 40 s at 500 Hz, the last 20 s with a turned field
        f.update(bias + 1e-4 * rng.standard_normal(3), a, mg if k < 10000 else turned, 0.002)
        if k > 1000:
            worst = max(worst, float(np.abs(f.gyro_bias - bias).max()))
    return float(np.degrees(worst))


def test_a_heading_error_never_shows_up_as_bias():
    """Start 40 deg off in heading, later a magnet turning the field by 30 deg: the
    heading loop corrects the attitude but the bias stays at the gyro's (measured
    0.0002 deg/s; the thesis preset's heading integrator: 0.36 deg/s)."""
    assert _bias_error_after_heading_errors("robust") < 0.01
    assert _bias_error_after_heading_errors("thesis") > 0.1


def test_magnetic_disturbance_rejected_then_recovered():
    a, mg = readings(np.eye(3))
    f = AttitudeFilter(kp_yaw=1.0, mag_reject_time=20.0)
    f.update(np.zeros(3), a, mg, 0.0)
    for _ in range(100):
        f.update(np.zeros(3), a, mg, 0.01)
    assert f.state[S_MAG_W] == 1.0 and f.state[S_MAG_DIST] == 0.0
    # a magnet: field 20 % weaker and turned by 90 deg about z -> rejected, heading kept
    Rd = Rotation.from_euler("z", 90 * DEG).as_matrix()
    md = 0.8 * (Rd.T @ mg)
    for _ in range(1500):  # 15 s < mag_reject_time
        f.update(np.zeros(3), a, md, 0.01)
        if _ == 50:
            psi0 = f.euler[2]
    assert f.state[S_MAG_DIST] == 1.0 and f.state[S_MAG_W] == 0.0
    # the field's norm is low-passed over 0.05 s: the first samples still pull (measured
    # 2.7 deg at kp_yaw = 1), then the heading is held on the gyro alone
    assert abs(psi0) < 5 * DEG and f.euler[2] == psi0
    # a dip change alone (norm unchanged, field tilted by 20 deg) is rejected too
    g = AttitudeFilter(kp_yaw=1.0)
    g.update(np.zeros(3), a, mg, 0.0)
    tilt = Rotation.from_euler("x", 20 * DEG).as_matrix()
    for _ in range(300):
        g.update(np.zeros(3), a, tilt @ mg, 0.01)
    assert g.state[S_MAG_DIST] == 1.0 and abs(g.euler[2]) < 5 * DEG
    # past mag_reject_time the magnetometer is used again at a reduced gain: recovery
    for _ in range(1000):
        f.update(np.zeros(3), a, md, 0.01)
    assert 0.0 < f.state[S_MAG_W] < 1.0
    assert abs(f.euler[2]) > 10 * DEG


def test_magnetometer_never_tilts_the_estimate():
    R = Rotation.from_euler("ZYX", [0.3, 0.1, 0.2]).as_matrix()
    a, mg = readings(R)
    f = AttitudeFilter(kp_yaw=2.0)
    f.update(np.zeros(3), a, mg, 0.0)
    Rd = Rotation.from_euler("z", 60 * DEG).as_matrix()  # heading change, same norm and dip
    for _ in range(3000):
        f.update(np.zeros(3), a, R.T @ Rd.T @ FIELD, 0.002)
    _, _, incl = broad_errors(f.quaternion[None], quat(R)[None])
    assert incl[0] < 1e-9


@settings(max_examples=30, deadline=None)
@given(st.floats(-3.0, 3.0), st.floats(-1.2, 1.2), st.floats(-3.0, 3.0),
       st.sampled_from(["robust", "thesis"]))
def test_at_rest_the_true_attitude_is_a_fixed_point(yaw, pitch, roll, preset):
    R = Rotation.from_euler("ZYX", [yaw, pitch, roll]).as_matrix()
    a, mg = readings(R)
    f = AttitudeFilter(preset=preset)
    f.update(np.zeros(3), a, mg, 0.0)
    for _ in range(200):
        q = f.update(np.zeros(3), a, mg, 0.01)
    tot, _, _ = broad_errors(q[None], quat(R)[None])
    assert tot[0] < 1e-6


def test_step_input_checks_inside_the_kernel():
    f = AttitudeFilter()
    z = np.zeros(3)
    a = np.array([0.0, 0.0, G])
    with pytest.raises(InputError, match="gyro"):
        f.update(np.array([0.0, np.inf, 0.0]), a, None, 0.01)
    with pytest.raises(InputError, match="accel: shape"):
        f.update(z, np.zeros(4), None, 0.01)
    with pytest.raises(InputError, match="mag"):
        f.update(z, a, np.array([np.inf, 0.0, 0.0]), 0.01)
    with pytest.raises(InputError, match="dt"):
        f.update(z, a, None, -0.01)
    with pytest.raises(InputError, match="dt"):
        f.update(z, a, None, float("nan"))
    assert not f.aligned  # nothing was run
    q = f.update([0, 0, 0], [0, 0, G], None, 0)  # lists and ints are converted
    assert f.aligned and q.shape == (4,)
    f.update(np.zeros(3, dtype=np.float32), a, None, 0.01)
