"""How the robust DCM preset's gains were chosen (record, reproducible).

Two data sets:

* **BROAD**: the shared trials in ``<repo>/../shared/data/imu/broad`` (Laidig et al.,
  Data 6(7):72, 2021, CC BY 4.0), each scored by BROAD's total RMSE [deg] over its
  ``movement`` samples (:func:`quadmanip.estimation.broad_rmse`);
* **MultiWii (simulated)**: :func:`quadmanip.sensors.simulate_sensors` with the
  thesis's datasheet sensor suite (ITG3205, BMA180, HMC5883L at their own rates,
  turn-on biases drawn per seed) on closed-form trajectories -- 10 s of rest (as the
  simulator's 10 s on the pad), then rotation and translation at two speeds, then
  rest -- run through
  :func:`quadmanip.estimation.run_estimator` (the simulator's estimator path: the
  magnetometer held and rotated between its 75 Hz readings), scored by the total RMSE
  against the known attitude after the first 5 s.

Objective (smaller is better): ``mean + 0.25 * worst`` of the total RMSE over the
training cases (BROAD trials and simulated runs, each one case).  The worst term keeps
the search from trading one bad trial for several slightly better ones (the issue's
acceptance is per trial).

Procedure: optuna's TPE sampler (seeded) over the parameters in :data:`SPACE` (log
scales), starting from VQF-like values.  Group-wise cross-validation: the BROAD trials
fall in four pairs of one kind each (rotation, translation, tapping/vibration,
magnets); each fold tunes on three pairs plus simulated seeds 0-2 and reports the
held-out pair plus simulated seeds 10-11 (a kind of motion or disturbance it has not
seen).  The shipped gains are then tuned on all trials and seeds 0-2, and the held-out
distribution from the folds is what ``docs/estimation.md`` reports as the expected
error on unseen trials.

The rest detector's ``rest_rate_limit`` (a later rest must agree with the bias already
estimated) is not searched -- the data sets have no controller holding a biased
estimate, which is what it guards against -- but set from a measurement on the same
training cases (:func:`rest_statistic`, ``--rest-statistic``): with the limit off, how far
the gyro's low-pass during each declared rest after the first lies from the bias held
when that rest's window opened (the bias change between rests plus the low-pass's
noise) has a 99.9th percentile ``p``; the limit is ``4 p`` rounded up to 0.05 deg/s,
so true rests pass with a wide margin while a creep of a few tenths of a degree per
second does not.

Run: ``python tools/tune_attitude.py --trials 150 --out tuning.json`` (about 4 min on
an idle core, 20 min on the shared machine; needs optuna); ``--final-only`` skips the
folds.  The recorded run is ``tools/tune_attitude_result.json``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from quadmanip.estimation import (
    DcmGains,
    NavGains,
    broad_errors,
    broad_rmse,
    estimate_attitude,
    euler_to_quat,
    run_estimator,
)
from quadmanip.estimation.io import read_recording
from quadmanip.sensors import SensorSuite, simulate_sensors
from quadmanip.state import IPHI, IPSI, ITHETA, IX, IY, IZ, NQ, NV

#: shared data beside the checkout (``<repo>/../shared``), or where ``QUADMANIP_SHARED`` says
SHARED = Path(os.environ.get("QUADMANIP_SHARED",
                             Path(__file__).resolve().parents[1] / ".." / "shared"))
BROAD = SHARED / "data" / "imu" / "broad"
DEG = math.pi / 180.0

#: name -> (low, high, log scale); bounds in the units of :class:`DcmGains`.  The
#: magnetometer's rejection thresholds and the rest detector stay at VQF's published
#: values (Laidig & Seel 2023, tuned there on all of BROAD): a first run that also
#: searched them (8 parameters) held out the two magnet trials at 4.7 and 3.9 deg (VQF
#: 2.4, 1.7) -- with no disturbed field in the training folds the search had nothing
#: to set them by.
SPACE: dict[str, tuple[float, float, bool]] = {
    "kp_rp": (0.05, 5.0, True),
    "ki_rp": (1e-4, 0.1, True),
    "kp_yaw": (0.01, 1.0, True),
    "tau_acc": (0.5, 10.0, True),
    "bias_motion_limit": (0.01 * DEG, 2.0 * DEG, True),
}
START: dict[str, float] = {"kp_rp": 0.5, "ki_rp": 0.01, "kp_yaw": 0.11, "tau_acc": 3.0,
                           "bias_motion_limit": 0.5 * DEG}
#: BROAD trials by kind: the cross-validation folds
GROUPS: dict[str, tuple[str, ...]] = {
    "rotation": ("02", "07"),
    "translation": ("10", "15"),
    "tapping_vibration": ("24", "27"),
    "magnets": ("28", "32"),
}
TRAIN_SEEDS = (0, 1, 2)
HELD_OUT_SEEDS = (10, 11)


@dataclass
class Case:
    """One scored recording: a BROAD trial or a simulated MultiWii run."""

    name: str
    kind: str  # "broad" or "sim"
    data: Any
    truth: np.ndarray  # (N, 4) reference quaternions at the evaluated instants
    mask: np.ndarray  # (N,) bool: samples scored


def load_broad(directory: Path = BROAD) -> list[Case]:
    """Every ``*.hdf5`` trial of ``directory`` (sorted), as cases."""
    cases = []
    for p in sorted(directory.glob("*.hdf5")):
        rec = read_recording(p, "broad")
        cases.append(Case(p.stem, "broad", rec, rec.reference["opt_quat"],
                          rec.reference["movement"]))
    return cases


def trajectory(t: np.ndarray, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(q, v, v_dot) (N, 8) of a seeded test motion: 10 s rest, 20 s slow and 20 s fast
    rotation with translation (accelerations up to ~6 m/s^2), 10 s rest.

    Smooth by construction: every signal is ``env(t) * A sin(w t + phase)`` with the
    envelope ``env`` a raised-cosine ramp, differentiated analytically."""
    rng = np.random.default_rng(1000 + seed)
    n = t.size
    q = np.zeros((n, NQ))
    v = np.zeros((n, NV))
    vd = np.zeros((n, NV))

    def env(t0: float, t1: float, ramp: float = 2.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        # C2 smoothstep (5th-order) up at t0 and down at t1, and its derivatives
        def ss(u):
            return u * u * u * (10 - 15 * u + 6 * u * u)

        def dss(u):
            return 30 * u * u * (1 - u) ** 2

        def ddss(u):
            return 60 * u * (1 - u) * (1 - 2 * u)

        u1 = np.clip((t - t0) / ramp, 0, 1)
        u2 = np.clip((t1 - t) / ramp, 0, 1)
        e = ss(u1) * ss(u2)
        de = (dss(u1) * ss(u2) - ss(u1) * dss(u2)) / ramp
        dde = (ddss(u1) * ss(u2) - 2 * dss(u1) * dss(u2) + ss(u1) * ddss(u2)) / ramp**2
        return e, de, dde

    phases = rng.uniform(0, 2 * np.pi, 12)
    segments = ((10.0, 30.0, 1.0), (30.0, 50.0, 2.5))  # (start, end, speed factor)
    ang = np.zeros((n, 3))
    dang = np.zeros((n, 3))
    pos = np.zeros((n, 3))
    dpos = np.zeros((n, 3))
    ddpos = np.zeros((n, 3))
    for s0, s1, sp in segments:
        e, de, dde = env(s0, s1)
        for k, (amp, f) in enumerate(((0.5, 0.25), (0.4, 0.2), (1.5, 0.1))):
            w = 2 * np.pi * f * sp
            s = np.sin(w * t + phases[k])
            c = np.cos(w * t + phases[k])
            ang[:, k] += amp * e * s
            dang[:, k] += amp * (de * s + e * w * c)
        for k, (amp, f) in enumerate(((0.6, 0.3), (0.5, 0.35), (0.2, 0.4))):
            w = 2 * np.pi * f * sp
            s = np.sin(w * t + phases[6 + k])
            c = np.cos(w * t + phases[6 + k])
            pos[:, k] += amp * e * s
            dpos[:, k] += amp * (de * s + e * w * c)
            ddpos[:, k] += amp * (dde * s + 2 * de * w * c - e * w * w * s)
    q[:, IX], q[:, IY], q[:, IZ] = pos[:, 0], pos[:, 1], 1.0 + pos[:, 2]
    v[:, IX], v[:, IY], v[:, IZ] = dpos.T
    vd[:, IX], vd[:, IY], vd[:, IZ] = ddpos.T
    q[:, IPHI], q[:, ITHETA], q[:, IPSI] = ang.T
    phi, theta = ang[:, 0], ang[:, 1]
    phid, thetad, psid = dang.T
    v[:, IPHI] = phid - psid * np.sin(theta)
    v[:, IPHI + 1] = thetad * np.cos(phi) + psid * np.sin(phi) * np.cos(theta)
    v[:, IPSI] = -thetad * np.sin(phi) + psid * np.cos(phi) * np.cos(theta)
    return q, v, vd


def load_sim(seeds: tuple[int, ...], duration: float = 60.0) -> list[Case]:
    """Simulated MultiWii runs (datasheet noise and biases), one per seed."""
    t = np.arange(0.0, duration + 1e-9, 1e-3)
    cases = []
    for seed in seeds:
        q, v, vd = trajectory(t, seed)
        s = simulate_sensors(t, q, v, vd, SensorSuite(), rng=np.random.default_rng(seed))
        qt = euler_to_quat(np.column_stack([np.interp(s.t_imu, t, q[:, k])
                                            for k in (IPHI, ITHETA, IPSI)]))
        cases.append(Case(f"sim_seed{seed}", "sim", s, qt, s.t_imu >= 5.0))
    return cases


def score_case(case: Case, gains: DcmGains) -> dict[str, float]:
    """Total / heading / inclination RMSE [deg] of one case under ``gains``."""
    if case.kind == "broad":
        r = case.data
        q = estimate_attitude(r.t, r.gyro, r.accel, r.mag, **gains.model_dump())
        return broad_rmse(q, case.truth, case.mask)
    out = run_estimator(case.data, gains=NavGains(attitude=gains), t_ctrl=case.data.t_imu)
    tot, head, incl = broad_errors(out.quaternion, case.truth)
    m = case.mask

    def rms(x: np.ndarray) -> float:
        return float(np.degrees(np.sqrt(np.nanmean(x[m] ** 2))))

    return {"total": rms(tot), "heading": rms(head), "inclination": rms(incl)}


def objective_value(totals: list[float]) -> float:
    """``mean + 0.25 * worst`` (diverged or NaN counts as 180 deg)."""
    x = np.array([v if math.isfinite(v) else 180.0 for v in totals])
    return float(x.mean() + 0.25 * x.max())


def tune(cases: list[Case], n_trials: int, seed: int = 0) -> tuple[dict[str, float], float]:
    """TPE search over :data:`SPACE` on ``cases``; returns the best gains and objective."""
    try:
        import optuna
    except ImportError:
        raise SystemExit("tools/tune_attitude.py needs optuna: pip install 'optuna>=3,<6'"
                         ) from None

    optuna.logging.set_verbosity(optuna.logging.WARNING)

    def f(trial: optuna.Trial) -> float:
        p = {k: trial.suggest_float(k, lo, hi, log=log) for k, (lo, hi, log) in SPACE.items()}
        g = DcmGains(preset="robust", **p)
        return objective_value([score_case(c, g)["total"] for c in cases])

    study = optuna.create_study(sampler=optuna.samplers.TPESampler(seed=seed))
    study.enqueue_trial(START)
    study.optimize(f, n_trials=n_trials)
    return dict(study.best_params), float(study.best_value)


def rest_statistic(cases: list[Case]) -> dict[str, Any]:
    """How far a later rest's gyro mean lies from the bias held before it: with the limit
    switched off, at every sample of every declared rest after the first,
    ``|gyro_lp + omega_I(window opened)|`` [deg/s] (bias change since the last rest plus
    the low-pass's noise); and the limit it gives (``4 x`` the pooled 99.9th percentile,
    rounded up to 0.05 deg/s)."""
    from quadmanip.estimation import dcm

    g = DcmGains(rest_rate_limit=10.0).to_array()
    pooled: list[np.ndarray] = []
    per_case: dict[str, list[float]] = {}
    for c in cases:
        if c.kind == "broad":
            t, gyro, acc, mag = c.data.t, c.data.gyro, c.data.accel, c.data.mag
        else:
            s = c.data
            t, gyro, acc = s.t_imu, s.gyro, s.accel
            idx = np.clip(np.searchsorted(s.t_mag, t, side="right") - 1, 0, None)
            mag = s.mag[idx]
        gyro, acc, mag = (np.ascontiguousarray(x, dtype=np.float64) for x in (gyro, acc, mag))
        st = dcm.new_state()
        vals = []
        held = np.zeros(3)
        seen_before = False
        for k in range(t.size):
            if st[dcm.S_REST_T] == 0.0:  # no window open: the bias a new window compares with
                held = st[dcm.S_OMEGA_I:dcm.S_OMEGA_I + 3].copy()
                seen_before = st[dcm.S_REST_SEEN] != 0.0
            dcm.dcm_update(st, g, gyro[k], acc[k], mag[k], True, 0.0 if k == 0 else
                           float(t[k] - t[k - 1]))
            if seen_before and st[dcm.S_REST] != 0.0:
                cv = st[dcm.S_GYRO_LP:dcm.S_GYRO_LP + 3] + held
                vals.append(math.degrees(math.sqrt(float(cv @ cv))))
        v = np.array(vals)
        pooled.append(v)
        per_case[c.name] = ([float(x) for x in np.percentile(v, [50, 99.9, 100])] if v.size
                            else [])
    a = np.concatenate(pooled)
    p = float(np.percentile(a, 99.9))
    return {"samples": int(a.size), "p50_deg_s": float(np.percentile(a, 50)),
            "p99_9_deg_s": p, "max_deg_s": float(a.max()),
            "limit_deg_s": math.ceil(4.0 * p / 0.05 - 1e-9) * 0.05,
            "per_case_p50_p99_9_max": per_case}


def table(cases: list[Case], gains: DcmGains) -> dict[str, dict[str, float]]:
    return {c.name: score_case(c, gains) for c in cases}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--trials", type=int, default=150, help="optuna trials per search")
    ap.add_argument("--final-only", action="store_true", help="skip the cross-validation")
    ap.add_argument("--out", type=Path, default=None, help="write the results as JSON")
    ap.add_argument("--rest-statistic", action="store_true",
                    help="only measure the statistic rest_rate_limit is set from")
    args = ap.parse_args()
    broad = load_broad()
    if not broad:
        raise SystemExit(f"no BROAD trials in {BROAD}")
    sim_train = load_sim(TRAIN_SEEDS)
    if args.rest_statistic:
        print(json.dumps(rest_statistic(broad + sim_train), indent=1))
        return
    sim_test = load_sim(HELD_OUT_SEEDS)
    result: dict[str, Any] = {"objective": "mean + 0.25 * worst total RMSE [deg]",
                              "space": {k: list(v) for k, v in SPACE.items()},
                              "trials_per_search": args.trials, "folds": {}}
    t0 = time.time()
    if not args.final_only:
        for fold, ids in GROUPS.items():
            train = [c for c in broad if c.name[:2] not in ids] + sim_train
            test = [c for c in broad if c.name[:2] in ids] + sim_test
            best, val = tune(train, args.trials)
            held = table(test, DcmGains(preset="robust", **best))
            result["folds"][fold] = {"train": [c.name for c in train], "best": best,
                                     "train_objective": val, "held_out": held}
            print(f"[{time.time() - t0:6.0f} s] fold {fold}: train objective {val:.3f}; "
                  + ", ".join(f"{k[:2]} {v['total']:.2f}" for k, v in held.items()), flush=True)
    best, val = tune(broad + sim_train, args.trials)
    g = DcmGains(preset="robust", **best)
    result["final"] = {"best": best, "objective": val,
                       "all": table(broad + sim_train + sim_test, g)}
    print(f"[{time.time() - t0:6.0f} s] final objective {val:.3f}")
    print(json.dumps(best, indent=1))
    if args.out is not None:
        args.out.write_text(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
