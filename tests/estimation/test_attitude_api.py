"""estimate_attitude / AttitudeFilter: contract, validation, the Protocol."""

from __future__ import annotations

import inspect

import numpy as np
import pytest

import quadmanip.estimation as est
from quadmanip.errors import InputError
from quadmanip.estimation import AttitudeFilter, estimate_attitude, to_euler

G = 9.80665


def still(n=200, mag=True):
    t = np.arange(n) * 0.01
    gyro = np.zeros((n, 3))
    acc = np.tile([0.0, 0.0, G], (n, 1))
    m = np.tile([0.0, 30.0, -30.0], (n, 1)) if mag else None
    return t, gyro, acc, m


def test_output_contract():
    t, g, a, m = still()
    q = estimate_attitude(t, g, a, m)
    assert q.shape == (t.size, 4)
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-12)
    assert np.all(q[:, 0] >= 0)
    np.testing.assert_allclose(q, np.tile([1.0, 0, 0, 0], (t.size, 1)), atol=1e-12)
    e = to_euler(q)
    assert e.shape == (t.size, 3)
    # magnetometer pointing east in body axes: the body's x axis points south-ish
    m_east = np.tile([30.0, 0.0, -30.0], (t.size, 1))  # north component along body x
    psi = to_euler(estimate_attitude(t, g, a, m_east))[:, 2]
    np.testing.assert_allclose(psi, np.pi / 2, atol=1e-9)  # body x -> north = yaw +90 deg


def test_without_magnetometer_heading_starts_at_zero_and_follows_gyro():
    t, g, a, _ = still()
    g[:, 2] = 0.5
    psi = np.unwrap(to_euler(estimate_attitude(t, g, a))[:, 2])
    np.testing.assert_allclose(psi, 0.5 * t, atol=1e-9)


@pytest.mark.parametrize("case,match", [
    ("nonmonotonic", "not strictly increasing at row 5"),
    ("shape", r"gyro: shape \(200, 2\)"),
    ("nanrun", r"accel column y: 60 consecutive NaN values at rows 10-69"),
    ("inf", "mag: infinite value at row 3"),
    ("gain", "kp_rp"),
    ("unknown_gain", "nonsense"),
    ("t_nan", "non-finite time at row 7"),
])
def test_bad_input_is_rejected_with_a_clear_message(case, match):
    t, g, a, m = still()
    kw = {}
    if case == "nonmonotonic":
        t[5] = t[4]
    elif case == "shape":
        g = g[:, :2]
    elif case == "nanrun":
        a[10:70, 1] = np.nan
    elif case == "inf":
        m[3, 0] = np.inf
    elif case == "gain":
        kw = {"kp_rp": -1.0}
    elif case == "unknown_gain":
        kw = {"nonsense": 1.0}
    elif case == "t_nan":
        t[7] = np.nan
    with pytest.raises(InputError, match=match):
        estimate_attitude(t, g, a, m, **kw)


def test_short_nan_gaps_are_tolerated():
    t, g, a, m = still()
    a[10:15] = np.nan
    m[::3] = np.nan  # a slower magnetometer logged in a faster table
    g[50:52] = np.nan
    q = estimate_attitude(t, g, a, m)
    assert np.all(np.isfinite(q))


def test_filter_object_equals_batch_run():
    rng = np.random.default_rng(4)
    t, g, a, m = still(300)
    g += 0.05 * rng.standard_normal(g.shape)
    a += 0.2 * rng.standard_normal(a.shape)
    q = estimate_attitude(t, g, a, m, kp_rp=0.3)
    f = AttitudeFilter(kp_rp=0.3)
    dt = np.diff(t, prepend=t[0])
    out = np.array([f.update(g[k], a[k], m[k], dt[k]) for k in range(t.size)])
    np.testing.assert_array_equal(out, q)
    # without a magnetometer (the step kernel takes it as an all-NaN sample), both presets
    for preset in ("robust", "thesis"):
        q6 = estimate_attitude(t, g, a, preset=preset)
        f6 = AttitudeFilter(preset=preset)
        out6 = np.array([f6.update(g[k], a[k], None, dt[k]) for k in range(t.size)])
        np.testing.assert_array_equal(out6, q6)


def test_attitude_estimators_implement_the_protocol():
    impls = [obj for _, obj in inspect.getmembers(est, inspect.isclass)
             if hasattr(obj, "update") and obj is not est.AttitudeEstimator]
    assert impls
    for cls in impls:
        f = cls()
        assert isinstance(f, est.AttitudeEstimator)
        q = f.update(np.zeros(3), np.array([0.0, 0.0, G]), None, 0.0)
        assert q.shape == (4,) and abs(np.linalg.norm(q) - 1) < 1e-12
        with pytest.raises(InputError):
            f.update(np.zeros(2), np.zeros(3), None, 0.01)
