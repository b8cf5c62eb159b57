"""Attitude benchmark on real recordings: quadmanip's DCM beside VQF, ahrs and imufusion.

Data: every trial in ``<repo>/../shared/data/imu/broad`` (or
``$QUADMANIP_SHARED/data/imu/broad``) of BROAD, D. Laidig, M. Caruso, A. Cereatti,
T. Seel, "BROAD - A Benchmark for Robust Inertial Orientation Estimation", Data
6(7):72, 2021, doi:10.3390/data6070072 (CC BY 4.0).  Metric: BROAD's total, heading
and inclination RMSE [deg] over the ``movement`` samples of ``q_est * q_ref^-1`` (no
heading offset removed: the reference is ENU aligned with magnetic north), per trial
and averaged per group (undisturbed / disturbed, from the trial's name).

Filters, each at a fixed, stated setting and converted to body -> ENU:

* quadmanip DCM, ``robust`` preset (default) and ``thesis`` preset (the old defaults);
* ``vqf`` (D. Laidig, T. Seel, "VQF: Highly accurate IMU orientation estimation with
  bias estimation and magnetic disturbance rejection", Information Fusion 91, 2023)
  9D and 6D, default parameters -- the anchor (the strongest peer);
* ``ahrs`` Madgwick, beta 0.1 (``updateMARG``; its magnetic reference is
  (b_x, 0, b_z), i.e. North-West-Up: ``q_ENU = Rz(+90 deg) * q_NWU``);
* ``ahrs`` Mahony, Kp 0.74, Ki 0.0012 (BROAD's best common setting for Mahony;
  its reference is (0, b_h, b_z), already ENU);
* ``imufusion`` (x-io Fusion) gain 0.5, rejections 10 deg, timeout 5 s, ENU
  convention.  imufusion 1.3.3's ``AhrsSettings(convention=...)`` keyword is
  silently ignored (it stays NWU); the convention is set as an attribute and
  checked.

Madgwick and Mahony start from the same accelerometer/magnetometer alignment as the
DCM filter; VQF and imufusion use their own start-up.

Cost per sample, like with like: (a) compiled, over a whole recording in one call:
``dcm_run`` against ``vqf.offlineVQF`` (C++); (b) called sample by sample from Python,
each returning the quaternion: ``AttitudeFilter.update`` against ``VQF.update`` +
``getQuat9D`` and imufusion's ``update`` + ``quaternion``, in the same loop over the
same rows (the loop and the row indexing, timed alone, are printed too, and each
filter's cost net of it).  Times are the process's CPU time (``time.process_time``),
best of a few repeats: on the shared 2-core machine the wall clock counts the waits for
a core (load 6: 2-3x), the CPU time does not, and the ratios come from the same process.

Run: ``python benchmarks/bench_estimation.py`` (``--no-ahrs`` skips the two slow
pure-Python anchors, ~4 s per trial each).
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np

from quadmanip.estimation import AttitudeFilter, broad_rmse, estimate_attitude, quat_multiply
from quadmanip.estimation.dcm import (
    DcmGains,
    dcm_align,
    dcm_quaternion,
    dcm_run,
    new_state,
)
from quadmanip.estimation.io import read_recording

SHARED = Path(os.environ.get("QUADMANIP_SHARED",
                             Path(__file__).resolve().parents[1] / ".." / "shared"))
DATA = SHARED / "data" / "imu"
Q_NWU_TO_ENU = np.array([np.sqrt(0.5), 0.0, 0.0, np.sqrt(0.5)])  # Rz(+90 deg)


def initial_quaternion(rec) -> np.ndarray:
    s = new_state()
    dcm_align(s, np.ascontiguousarray(rec.accel[0]), np.ascontiguousarray(rec.mag[0]), True)
    q = np.empty(4)
    dcm_quaternion(s, q)
    return q


def run_madgwick(rec, beta: float = 0.1) -> np.ndarray:
    from ahrs.filters import Madgwick

    fs = 1.0 / float(np.median(np.diff(rec.t)))
    f = Madgwick(frequency=fs, gain=beta)
    q_enu_to_nwu = Q_NWU_TO_ENU * np.array([1.0, -1.0, -1.0, -1.0])
    q = quat_multiply(q_enu_to_nwu, initial_quaternion(rec))
    out = np.empty((rec.t.size, 4))
    for k in range(rec.t.size):
        q = f.updateMARG(q, rec.gyro[k], rec.accel[k], rec.mag[k])
        out[k] = q
    return quat_multiply(Q_NWU_TO_ENU, out)


def run_mahony(rec, kp: float = 0.74, ki: float = 0.0012) -> np.ndarray:
    from ahrs.filters import Mahony

    fs = 1.0 / float(np.median(np.diff(rec.t)))
    f = Mahony(frequency=fs, k_P=kp, k_I=ki)
    q = initial_quaternion(rec)
    out = np.empty((rec.t.size, 4))
    for k in range(rec.t.size):
        q = f.updateMARG(q, rec.gyro[k], rec.accel[k], rec.mag[k])
        out[k] = q
    return out


def fusion_ahrs(fs: float):
    import imufusion

    settings = imufusion.AhrsSettings(sample_rate=fs, gain=0.5, gyroscope_range=2000,
                                      acceleration_rejection=10, magnetic_rejection=10,
                                      rejection_timeout=int(5 * fs))
    settings.convention = imufusion.CONVENTION_ENU  # the keyword is ignored in 1.3.3
    if settings.convention != imufusion.CONVENTION_ENU:
        raise RuntimeError("imufusion did not accept the ENU convention")
    ahrs = imufusion.Ahrs()
    ahrs.set_settings(settings)
    return ahrs


def run_fusion(rec) -> tuple[np.ndarray, float]:
    """imufusion quaternions (body -> ENU) and its time per update [s]."""
    fs = 1.0 / float(np.median(np.diff(rec.t)))
    ahrs = fusion_ahrs(fs)
    gyro = np.degrees(rec.gyro)
    acc = rec.accel / 9.80665
    mag = rec.mag
    out = np.empty((rec.t.size, 4))
    t0 = time.perf_counter()
    for k in range(rec.t.size):
        ahrs.update(gyro[k], acc[k], mag[k])
        out[k] = ahrs.get_quaternion()
    return out, (time.perf_counter() - t0) / rec.t.size


def run_vqf(rec) -> tuple[np.ndarray, np.ndarray]:
    """VQF 9D and 6D quaternions (default parameters; offline = the online filter's output)."""
    from vqf import offlineVQF

    out = offlineVQF(np.ascontiguousarray(rec.gyro), np.ascontiguousarray(rec.accel),
                     np.ascontiguousarray(rec.mag), float(rec.t[1] - rec.t[0]), {})
    return out["quat9D"], out["quat6D"]


def _best(fn, n: int, repeats: int) -> float:
    """Best CPU seconds per sample over ``repeats`` runs of ``fn`` (``n`` samples each)."""
    best = np.inf
    for _ in range(repeats):
        t0 = time.process_time()
        fn()
        best = min(best, (time.process_time() - t0) / n)
    return best


def cost_compiled(rec, repeats: int = 5) -> dict[str, float]:
    """Seconds per sample over a whole recording in one compiled call."""
    from vqf import offlineVQF

    n = rec.t.size
    dt = np.empty(n)
    dt[0] = 0.0
    dt[1:] = np.diff(rec.t)
    g = DcmGains().to_array()
    use = np.ones(n, dtype=np.bool_)
    q = np.empty((n, 4))
    om = np.empty((n, 3))
    gy, ac, mg = (np.ascontiguousarray(x) for x in (rec.gyro, rec.accel, rec.mag))
    dcm_run(new_state(), g, dt, gy, ac, mg, use, q, om)  # compile / load the cache
    ts = float(rec.t[1] - rec.t[0])
    return {"dcm_run": _best(lambda: dcm_run(new_state(), g, dt, gy, ac, mg, use, q, om), n,
                             repeats),
            "vqf.offlineVQF": _best(lambda: offlineVQF(gy, ac, mg, ts, {}), n, repeats)}


def cost_python(rec, n: int = 20000, repeats: int = 5) -> dict[str, float]:
    """Seconds per sample, called sample by sample from Python (quaternion returned)."""
    import vqf

    n = min(n, rec.t.size)
    gy, ac, mg = (np.ascontiguousarray(x[:n]) for x in (rec.gyro, rec.accel, rec.mag))
    ts = float(rec.t[1] - rec.t[0])
    f = AttitudeFilter()
    f.update(gy[0], ac[0], mg[0], 0.0)

    def ours():
        for k in range(n):
            f.update(gy[k], ac[k], mg[k], ts)

    v = vqf.VQF(ts)

    def theirs():
        for k in range(n):
            v.update(gy[k], ac[k], mg[k])
            v.getQuat9D()

    fu = fusion_ahrs(1.0 / ts)
    gd, ag = np.degrees(gy), ac / 9.80665

    def fusion():
        for k in range(n):
            fu.update(gd[k], ag[k], mg[k])
            fu.get_quaternion()

    def loop():
        for k in range(n):
            gy[k], ac[k], mg[k]  # noqa: B018

    return {"AttitudeFilter.update": _best(ours, n, repeats),
            "VQF.update+getQuat9D": _best(theirs, n, repeats),
            "imufusion update+quaternion": _best(fusion, n, repeats),
            "loop and row indexing alone": _best(loop, n, repeats)}


def fmt(r: dict[str, float]) -> str:
    return f"{r['total']:7.3f} {r['heading']:8.3f} {r['inclination']:8.3f}"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--no-ahrs", action="store_true", help="skip the slow ahrs anchors")
    parser.add_argument("--cost-only", action="store_true", help="only the cost per sample")
    args = parser.parse_args()
    broad = DATA / "broad"
    trials = sorted(p.stem for p in broad.glob("*.hdf5")) if broad.is_dir() else []
    if not trials:
        print(f"BROAD data not found at {broad.resolve()}")
        return 1
    if args.cost_only:
        print_costs(read_recording(broad / f"{trials[0]}.hdf5", "broad"), trials[0])
        return 0
    print("BROAD (Laidig et al., Data 6(7):72, 2021, CC BY 4.0): RMSE [deg] over 'movement'")
    print(f"{'trial':<34} {'filter':<26} {'total':>7} {'heading':>8} {'incl':>8}")
    table: dict[str, dict[str, dict[str, float]]] = {}
    for name in trials:
        rec = read_recording(broad / f"{name}.hdf5", "broad")
        ref, mv = rec.reference["opt_quat"], rec.reference["movement"]
        q9, q6 = run_vqf(rec)
        rows = [("quadmanip robust", estimate_attitude(rec.t, rec.gyro, rec.accel, rec.mag)),
                ("quadmanip thesis", estimate_attitude(rec.t, rec.gyro, rec.accel, rec.mag,
                                                       preset="thesis")),
                ("VQF 9D", q9), ("VQF 6D", q6)]
        if not args.no_ahrs:
            rows.append(("ahrs Madgwick b=0.1", run_madgwick(rec)))
            rows.append(("ahrs Mahony 0.74/0.0012", run_mahony(rec)))
        rows.append(("imufusion gain 0.5", run_fusion(rec)[0]))
        table[name] = {label: broad_rmse(q, ref, mv) for label, q in rows}
        for label, r in table[name].items():
            print(f"{name:<34} {label:<26} {fmt(r)}")
        ours, anchor = table[name]["quadmanip robust"]["total"], table[name]["VQF 9D"]["total"]
        print(f"{name:<34} robust / VQF 9D = {ours / anchor:.3f} "
              f"({'OK' if ours <= anchor + 0.5 else 'WORSE'}: VQF + 0.5 deg allowed)")
    labels = list(next(iter(table.values())))
    print(f"\n{'group':<16} {'filter':<26} {'total':>7} {'heading':>8} {'incl':>8}  (means)")
    groups = {"undisturbed": [t for t in trials if "_undisturbed_" in t],
              "disturbed": [t for t in trials if "_disturbed_" in t], "all": trials}
    for gname, members in groups.items():
        if not members:
            continue
        for label in labels:
            m = {k: float(np.mean([table[t][label][k] for t in members]))
                 for k in ("total", "heading", "inclination")}
            print(f"{gname + f' ({len(members)})':<16} {label:<26} {fmt(m)}")
        worst = max(table[t]["quadmanip robust"]["total"] - table[t]["VQF 9D"]["total"]
                    for t in members)
        ratio = (np.mean([table[t]["quadmanip robust"]["total"] for t in members])
                 / np.mean([table[t]["VQF 9D"]["total"] for t in members]))
        print(f"{gname:<16} robust / VQF 9D mean ratio {ratio:.3f}; worst trial "
              f"robust - VQF 9D = {worst:+.3f} deg")

    print_costs(read_recording(broad / f"{trials[0]}.hdf5", "broad"), trials[0])

    example = DATA / "fusion_example" / "sensor_data.csv"
    if example.is_file():
        rec = read_recording(example, "xio")
        q_dcm = estimate_attitude(rec.t, rec.gyro, rec.accel, rec.mag)
        q_fus, _ = run_fusion(rec)
        skip = rec.t > rec.t[0] + 5.0  # imufusion's start-up ramp
        d = broad_rmse(q_dcm, q_fus, skip)
        print(f"x-io Fusion example (no ground truth): DCM vs imufusion after 5 s: {fmt(d)}")
    return 0


def print_costs(rec, name: str) -> None:
    print(f"\ncost per sample ({name}, {rec.t.size} samples)")
    c = cost_compiled(rec)
    print(f"  compiled, whole recording: dcm_run {c['dcm_run'] * 1e9:.0f} ns, vqf.offlineVQF "
          f"{c['vqf.offlineVQF'] * 1e9:.0f} ns, ratio {c['dcm_run'] / c['vqf.offlineVQF']:.3f}")
    p = cost_python(rec)
    ref = p["VQF.update+getQuat9D"]
    loop = p["loop and row indexing alone"]
    for label, v in p.items():
        net = "" if v is loop else f", net of the loop {(v - loop) * 1e6:6.3f} us"
        print(f"  from Python, per sample: {label:<30} {v * 1e6:6.3f} us  "
              f"(/ VQF {v / ref:.3f}{net})")


if __name__ == "__main__":
    raise SystemExit(main())
