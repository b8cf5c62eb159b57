"""Accuracy on real recordings: BROAD (optical ground truth), VQF as the anchor.

D. Laidig, M. Caruso, A. Cereatti, T. Seel, "BROAD - A Benchmark for Robust
Inertial Orientation Estimation", Data 6(7):72, 2021, doi:10.3390/data6070072,
CC BY 4.0.  A 25 s excerpt of trial 15 lives in ``tests/data`` (always run); the
full shared trials in ``<repo>/../shared/data/imu/broad`` (or
``$QUADMANIP_SHARED/data/imu/broad``) are run when present.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from quadmanip.estimation import broad_rmse, estimate_attitude, quat_multiply
from quadmanip.estimation.io import read_recording

REPO = Path(__file__).resolve().parents[2]
SHARED = Path(os.environ.get("QUADMANIP_SHARED", REPO / ".." / "shared"))
BROAD = SHARED / "data" / "imu" / "broad"
FIXTURE = REPO / "tests" / "data" / "broad_15_fast_translation_excerpt.hdf5"
needs_broad = pytest.mark.skipif(not BROAD.is_dir(),
                                 reason=f"BROAD data not found at {BROAD} (shared/ not beside "
                                        "the checkout)")

# Total RMSE [deg] of the robust preset, measured (benchmarks/bench_estimation.py, VQF
# 2.1.2 beside it), and the bound each trial is held to: the measurement + 0.1 deg, and
# never above VQF 9D + 0.5 deg (the acceptance).  The thesis preset (the old
# defaults) measured 1.39, 3.04, 4.97, 40.58, 1.82, 4.84, 11.13, 8.22.
MEASURED = {
    "02_undisturbed_slow_rotation_B": (1.39, 1.01),  # (robust, VQF 9D)
    "07_undisturbed_fast_rotation_B": (1.87, 1.71),
    "10_undisturbed_slow_translation_A": (1.45, 2.09),
    "15_undisturbed_fast_translation_A": (2.34, 2.80),
    "24_disturbed_tapping_A": (1.50, 1.16),
    "27_disturbed_phone_vibration_B": (6.70, 6.41),
    "28_disturbed_stationary_magnet_A": (1.84, 2.38),
    "32_disturbed_attached_magnet_1cm": (1.87, 1.71),
}
BOUND = {k: min(r + 0.1, v + 0.5) for k, (r, v) in MEASURED.items()}


def vqf_quats(rec) -> tuple[np.ndarray, np.ndarray]:
    """VQF 9D and 6D (default parameters, offline = same as the online filter here)."""
    from vqf import offlineVQF

    out = offlineVQF(np.ascontiguousarray(rec.gyro), np.ascontiguousarray(rec.accel),
                     np.ascontiguousarray(rec.mag), float(rec.t[1] - rec.t[0]), {})
    return out["quat9D"], out["quat6D"]


def test_fixture_excerpt_robust_near_vqf_thesis_far_off():
    rec = read_recording(FIXTURE, "broad")
    ref, mv = rec.reference["opt_quat"], rec.reference["movement"]
    assert rec.t.size == 7143 and mv.sum() > 5000
    robust = broad_rmse(estimate_attitude(rec.t, rec.gyro, rec.accel, rec.mag), ref, mv)
    thesis = broad_rmse(estimate_attitude(rec.t, rec.gyro, rec.accel, rec.mag,
                                          preset="thesis"), ref, mv)
    v9 = broad_rmse(vqf_quats(rec)[0], ref, mv)
    # measured: robust 1.13 (heading 1.10, inclination 0.25), thesis 3.59 (2.92, 2.09),
    # VQF 9D 0.96
    assert robust["total"] < 1.25
    assert robust["total"] <= v9["total"] + 0.5
    assert thesis["total"] > 1.25
    assert robust["inclination"] < 0.35 < thesis["inclination"]


@needs_broad
@pytest.mark.parametrize("name", sorted(MEASURED))
def test_every_shared_trial_within_its_bound_and_vqf(name):
    path = BROAD / f"{name}.hdf5"
    if not path.is_file():
        pytest.skip(f"{path} absent")
    rec = read_recording(path, "broad")
    ref, mv = rec.reference["opt_quat"], rec.reference["movement"]
    r = broad_rmse(estimate_attitude(rec.t, rec.gyro, rec.accel, rec.mag), ref, mv)
    v9 = broad_rmse(vqf_quats(rec)[0], ref, mv)
    assert r["total"] <= BOUND[name]
    assert r["total"] <= v9["total"] + 0.5
    # components are consistent with the total (total^2 <= heading^2 + incl^2 + slack)
    assert r["total"] ** 2 <= (r["heading"] ** 2 + r["inclination"] ** 2) * 1.05
    if name[:2] in ("15", "28"):  # the bound is one the old defaults fail
        th = broad_rmse(estimate_attitude(rec.t, rec.gyro, rec.accel, rec.mag,
                                          preset="thesis"), ref, mv)
        assert th["total"] > BOUND[name]


@needs_broad
def test_mean_over_the_shared_trials_at_most_vqfs():
    ours, theirs = [], []
    for name in MEASURED:
        rec = read_recording(BROAD / f"{name}.hdf5", "broad")
        ref, mv = rec.reference["opt_quat"], rec.reference["movement"]
        ours.append(broad_rmse(estimate_attitude(rec.t, rec.gyro, rec.accel, rec.mag), ref,
                               mv)["total"])
        theirs.append(broad_rmse(vqf_quats(rec)[0], ref, mv)["total"])
    assert np.mean(ours) <= np.mean(theirs)


def run_imufusion(rec):
    import imufusion

    fs = 1.0 / float(np.median(np.diff(rec.t)))
    settings = imufusion.AhrsSettings(sample_rate=fs, gain=0.5, gyroscope_range=2000,
                                      acceleration_rejection=10, magnetic_rejection=10,
                                      rejection_timeout=int(5 * fs))
    settings.convention = imufusion.CONVENTION_ENU  # ignored as a keyword in 1.3.3
    assert settings.convention == imufusion.CONVENTION_ENU
    ahrs = imufusion.Ahrs()
    ahrs.set_settings(settings)
    g, a = np.degrees(rec.gyro), rec.accel / 9.80665
    out = np.empty((rec.t.size, 4))
    for k in range(rec.t.size):
        ahrs.update(g[k], a[k], rec.mag[k])
        out[k] = ahrs.get_quaternion()
    return out


def test_anchor_frame_conversion_is_right():
    """imufusion and VQF in ENU agree with the reference; NWU would be 90 deg off."""
    rec = read_recording(FIXTURE, "broad")
    ref, mv = rec.reference["opt_quat"], rec.reference["movement"]
    assert broad_rmse(run_imufusion(rec), ref, mv)["heading"] < 10.0
    assert broad_rmse(vqf_quats(rec)[0], ref, mv)["heading"] < 3.0
    rz = np.array([np.sqrt(0.5), 0, 0, -np.sqrt(0.5)])  # pretend the output were NWU
    wrong = broad_rmse(quat_multiply(rz, ref), ref, mv)
    assert wrong["heading"] == pytest.approx(90.0, abs=1e-4)
    assert wrong["inclination"] == pytest.approx(0.0, abs=1e-4)


@needs_broad
def test_first_order_integration_is_much_worse_on_fast_rotation():
    rec = read_recording(BROAD / "07_undisturbed_fast_rotation_B.hdf5", "broad")
    ref, mv = rec.reference["opt_quat"], rec.reference["movement"]
    exact = broad_rmse(estimate_attitude(rec.t, rec.gyro, rec.accel, rec.mag), ref, mv)
    first = broad_rmse(estimate_attitude(rec.t, rec.gyro, rec.accel, rec.mag, first_order=True),
                       ref, mv)
    # measured (thesis preset) 3.0 deg vs 34.5 deg
    assert first["total"] > 2 * exact["total"]


def test_metric_on_constructed_errors():
    rng = np.random.default_rng(0)
    ref = rng.standard_normal((500, 4))
    ref /= np.linalg.norm(ref, axis=1, keepdims=True)
    mv = np.ones(500, dtype=bool)
    r0 = broad_rmse(ref, ref, mv)
    assert max(r0.values()) < 1e-6
    a = np.radians(5.0)
    about_z = np.array([np.cos(a / 2), 0, 0, np.sin(a / 2)])
    about_x = np.array([np.cos(a / 2), np.sin(a / 2), 0, 0])
    rz = broad_rmse(quat_multiply(about_z, ref), ref, mv)
    rx = broad_rmse(quat_multiply(about_x, ref), ref, mv)
    assert rz["total"] == pytest.approx(5.0) and rz["heading"] == pytest.approx(5.0)
    assert rz["inclination"] == pytest.approx(0.0, abs=1e-4)
    assert rx["inclination"] == pytest.approx(5.0) and rx["heading"] == pytest.approx(0.0,
                                                                                        abs=1e-6)
    ref_nan = ref.copy()
    ref_nan[:100] = np.nan  # occluded markers are ignored
    assert broad_rmse(quat_multiply(about_z, ref), ref_nan, mv)["total"] == pytest.approx(5.0)
