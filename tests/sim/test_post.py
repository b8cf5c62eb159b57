"""The compiled summary pass (``sim._post``) against an independent numpy computation.

The reference below is the numpy summary the project used before the pass was compiled
(whole-column numpy on the assembled log: ``np.mean``, boolean windows, ``einsum``
rotations), kept here as the check: every figure of ``simulate(sc).summary()`` must
equal it computed from the run's own log columns.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from quadmanip.control.authority import actuator_authority
from quadmanip.sim import Scenario, default_scenario, simulate
from quadmanip.sim._post import pairwise_sum
from quadmanip.sim.columns import EE_NAMES, LOG_COLUMNS
from quadmanip.sim.missions import MissionKnobs, random_missions
from quadmanip.sim.summary import EVENT_WINDOW_S, summarize
from quadmanip.state import Q_NAMES
from quadmanip.sweep.spec import apply_values

ANGLES = {"phi", "theta", "psi", "phi_ee", "theta_ee", "psi_ee"}
MACHINE = ("wall_time_s", "realtime_factor")


# ------------------------------------------------------------------ numpy reference
def _wrap(e):
    return np.arctan2(np.sin(e), np.cos(e))


def _stats(x):
    if x.size == 0:
        return {"rms": float("nan"), "max": float("nan")}
    return {"rms": float(np.sqrt(np.mean(x**2))), "max": float(np.max(np.abs(x)))}


def _rot(phi, theta, psi):
    c, s = np.cos, np.sin
    R = np.empty(phi.shape + (3, 3))
    R[:, 0, 0] = c(psi) * c(theta)
    R[:, 0, 1] = c(psi) * s(theta) * s(phi) - s(psi) * c(phi)
    R[:, 0, 2] = c(psi) * s(theta) * c(phi) + s(psi) * s(phi)
    R[:, 1, 0] = s(psi) * c(theta)
    R[:, 1, 1] = s(psi) * s(theta) * s(phi) + c(psi) * c(phi)
    R[:, 1, 2] = s(psi) * s(theta) * c(phi) - c(psi) * s(phi)
    R[:, 2, 0] = -s(theta)
    R[:, 2, 1] = c(theta) * s(phi)
    R[:, 2, 2] = c(theta) * c(phi)
    return R


def _estimation(cols):
    def c(n):
        return np.asarray(cols[n], dtype=float)

    out = {"from_t_s": 0.0}
    for n in ("phi", "theta", "psi"):
        out[n] = _stats(_wrap(c(f"{n}_est") - c(n)))
    A = np.einsum("nki,nkj->nij", _rot(c("phi"), c("theta"), c("psi")),
                  _rot(c("phi_est"), c("theta_est"), c("psi_est")))
    cos = 0.5 * (np.trace(A, axis1=1, axis2=2) - 1.0)
    sin = 0.5 * np.sqrt((A[:, 2, 1] - A[:, 1, 2]) ** 2 + (A[:, 0, 2] - A[:, 2, 0]) ** 2
                        + (A[:, 1, 0] - A[:, 0, 1]) ** 2)
    out["attitude"] = _stats(np.arctan2(sin, cos))
    out["rates"] = _stats(np.sqrt(sum((c(f"{n}_est") - c(n)) ** 2 for n in ("p", "q", "r"))))
    out["altitude"] = _stats(c("Z_est") - c("Z"))
    out["horizontal"] = _stats(np.hypot(c("X_est") - c("X"), c("Y_est") - c("Y")))
    out["vertical_speed"] = _stats(c("Zd_est") - c("Zd"))
    out["horizontal_speed"] = _stats(np.hypot(c("Xd_est") - c("Xd"), c("Yd_est") - c("Yd")))
    return out


def _bounds(cols, params, period):
    au = actuator_authority(params)
    out = {}
    for lp, col, u_max in (("z", "T_cmd", None), ("phi", "tau1_cmd", au.roll_torque),
                           ("theta", "tau2_cmd", au.pitch_torque),
                           ("psi", "tau3_cmd", au.yaw_torque),
                           ("theta1", "tau_j1_cmd", au.joint1_torque),
                           ("theta2", "tau_j2_cmd", au.joint2_torque)):
        u = np.asarray(cols[col], dtype=float)
        if u_max is None:
            hit = (u >= au.thrust_max * 0.999) | (u <= au.thrust_min * 1.001)
        else:
            hit = np.abs(u) >= u_max * 0.999
        hit &= np.isfinite(u)
        longest = 0
        if hit.any():
            edges = np.flatnonzero(np.diff(np.concatenate(([0], hit.view(np.int8), [0]))))
            longest = int(np.max(edges[1::2] - edges[::2]))
        out[lp] = {"time_s": float(hit.sum() * period), "longest_s": float(longest * period)}
    return out


def reference(cols, *, control_period, events=(), holds=(), joint_limits=None,
              estimation=True):
    """The summary figures (no status / timing keys) in numpy."""
    t = np.asarray(cols["t"], dtype=float)
    out = {"errors": {}}
    for n in Q_NAMES + EE_NAMES:
        e = cols[f"{n}_d"] - cols[n]
        out["errors"][n] = _stats(_wrap(e) if n in ANGLES else e)
    pe = np.asarray(cols["ee_pos_err"], dtype=float)
    re = np.asarray(cols["ee_rot_err"], dtype=float)
    out["errors"]["ee_position"] = _stats(pe)
    out["errors"]["ee_orientation"] = _stats(re)
    out["events"] = []
    for ev in events:
        w = (t >= ev.t) & (t <= ev.t + EVENT_WINDOW_S)
        out["events"].append({
            "kind": ev.kind, "t": ev.t, "mass": ev.mass,
            "peak_ee_position_deviation": float(pe[w].max()) if w.any() else None,
            "peak_ee_orientation_deviation": float(re[w].max()) if w.any() else None,
            "window_s": EVENT_WINDOW_S})
    out["holds"] = []
    for h in holds:
        w = (t >= h.t0) & (t <= h.t1)
        if w.any():
            out["holds"].append({
                "target": h.index, "t0": h.t0, "t1": h.t1,
                "ee_position_error_mean": float(pe[w].mean()),
                "ee_position_error_max": float(pe[w].max()),
                "ee_orientation_error_mean": float(re[w].mean()),
                "ee_orientation_error_max": float(re[w].max()),
                "ee_position_error_final": float(pe[w][-1]),
                "ee_orientation_error_final": float(re[w][-1])})
    out["final_hold"] = out["holds"][-1] if out["holds"] else None
    out["saturation_time_s"] = {
        "rotors": float(np.sum(np.asarray(cols["sat_rotor"]) > 0) * control_period),
        "servos": float(np.sum(np.asarray(cols["sat_servo"]) > 0) * control_period)}
    if joint_limits is not None:
        viol = 0.0
        for name, (lo, hi) in zip(("theta1", "theta2"), joint_limits, strict=True):
            x = np.asarray(cols[name], dtype=float)
            viol = max(viol, float(np.max(np.maximum(lo - x, x - hi), initial=0.0)))
        out["joint_limits"] = {"within": viol <= 1e-9, "max_violation_rad": viol}
    if estimation:
        out["estimation"] = _estimation(cols)
    out["sim_time_s"] = float(t[-1] - t[0]) if t.size else 0.0
    return out


# ------------------------------------------------------------------ comparison
def _diff(a, b, path, rel):
    """Paths where ``a`` and ``b`` differ (floats: exactly, or to ``rel`` relative)."""
    if isinstance(a, dict):
        if a.keys() != b.keys():
            return [f"{path}: keys {sorted(a)} != {sorted(b)}"]
        return [d for k in a for d in _diff(a[k], b[k], f"{path}.{k}", rel)]
    if isinstance(a, list):
        if len(a) != len(b):
            return [f"{path}: {len(a)} != {len(b)} entries"]
        return [d for i, (x, y) in enumerate(zip(a, b, strict=True))
                for d in _diff(x, y, f"{path}.{i}", rel)]
    if isinstance(a, float) and isinstance(b, float):
        if math.isnan(a) and math.isnan(b):
            return []
        ok = a == b if rel == 0 else abs(a - b) <= rel * max(abs(a), abs(b))
        return [] if ok else [f"{path}: {a!r} != {b!r}"]
    return [] if (type(a) is type(b) and a == b) else [f"{path}: {a!r} != {b!r}"]


def _check(res, rel=0.0):
    """``res.summary()`` against the numpy reference over ``res``'s own log."""
    sc = res.scenario
    tab = res.log if res.full_log is None else res.full_log
    cols = {n: tab[:, i] for i, n in enumerate(LOG_COLUMNS)}
    arm = res.params.arm
    ref = reference(cols, control_period=sc.sim.control_period, events=res.events,
                    holds=res.holds, joint_limits=((arm.theta1_min, arm.theta1_max),
                                                   (arm.theta2_min, arm.theta2_max)))
    every = sc.sim.log_every
    ref["output_bound_s"] = _bounds({n: res.log[:, i] for i, n in enumerate(LOG_COLUMNS)},
                                    res.params, sc.sim.control_period * every)
    got = res.summary()
    assert res.figures is not None  # the compiled pass made them
    assert set(ref) <= set(got)
    return _diff(ref, {k: got[k] for k in ref}, "summary", rel)


KN = MissionKnobs.make(targets=(2, 3), distance=(0.0, 4.0), altitude=(1.0, 3.0),
                       hold=(2.0, 3.0), event_hold=(6.5, 7.0), event_delay=0.5,
                       payloads=(1, 1))


@pytest.mark.parametrize("i, values", [
    (0, {}),
    (1, {"estimator": "dcm"}),         # estimation errors not zero
    (2, {"sim.log_every": 4}),         # the full-rate table differs from the log
    (3, {"sim.max_tilt": 1e-4}),       # diverged: the figures stop at the guard
])
def test_mission_summary_equals_numpy(i, values):
    sc = random_missions(4, seed=21, knobs=KN)[i]
    sc = apply_values(sc, values, f"mission {i}") if values else sc
    res = simulate(sc)
    assert res.status == ("diverged" if i == 3 else "completed")
    if i < 3:
        assert res.summary()["events"], "a mission with a pick and a place"
    assert _check(res) == []


def test_lost_summary_equals_numpy():
    sc = default_scenario().with_controller("dflc")
    d = sc.model_dump()
    d["duration"] = 12.0
    d["target"] = d["target"][:1]
    d["payload"] = []
    d["sim"] = {**d["sim"], "lost_radius": 0.02, "lost_time": 0.5}
    res = simulate(Scenario.model_validate(d))
    assert res.status == "lost"
    assert _check(res) == []


def test_the_check_can_fail():
    """A perturbed log is told apart: the comparison is not vacuous."""
    sc = random_missions(1, seed=21, knobs=KN)[0]
    res = simulate(sc)
    res.log[5, LOG_COLUMNS.index("X")] += 1e-3  # the reference reads the log, the figures not
    assert any("errors.X" in d for d in _check(res))


def test_summarize_columns_equals_numpy():
    """The public summarize() over a synthetic table (events, holds, NaN-free) and over
    a run's columns goes through the same compiled reduction."""
    rng = np.random.default_rng(3)
    n = 2345
    t = np.arange(n) * 0.01
    cols = {"t": t}
    for name in Q_NAMES + EE_NAMES:
        cols[name] = rng.normal(size=n) * 3.0
        cols[f"{name}_d"] = rng.normal(size=n) * 3.0
    cols["ee_pos_err"] = np.abs(rng.normal(size=n))
    cols["ee_rot_err"] = np.abs(rng.normal(size=n))
    cols["sat_rotor"] = (rng.random(n) < 0.1).astype(float)
    cols["sat_servo"] = (rng.random(n) < 0.2).astype(float)
    from quadmanip.sim.summary import EventWindow, HoldWindow

    evs = [EventWindow("pick", 3.0, 0.1), EventWindow("place", 22.0, 0.1),
           EventWindow("pick", 30.0, 0.1)]  # the last one after the end: no window
    holds = [HoldWindow(0, 1.0, 4.5), HoldWindow(1, 10.0, 23.44), HoldWindow(2, 40.0, 41.0)]
    jl = ((-1.0, 1.0), (-2.0, 2.0))
    got = summarize(cols, control_period=0.01, events=evs, holds=holds, joint_limits=jl)
    ref = reference(cols, control_period=0.01, events=evs, holds=holds, joint_limits=jl,
                    estimation=False)
    assert "estimation" not in got
    # errors of several radians: numpy's vectorised sin / cos and the C library's (what
    # the compiled wrap calls) differ by an ulp on some of them, so the wrapped angles'
    # RMS may differ in the last bit (seen: 1 figure of 40, 1.2e-16 relative); the
    # missions above (small angles) match exactly
    assert _diff(ref, {k: got[k] for k in ref}, "summary", 1e-12) == []
    assert got["events"][2]["peak_ee_position_deviation"] is None
    assert len(got["holds"]) == 2


@settings(max_examples=40, deadline=None)
@given(n=st.integers(0, 5000), seed=st.integers(0, 2**31 - 1))
def test_pairwise_sum_is_numpys(n, seed):
    a = np.random.default_rng(seed).normal(size=n) * 10.0 ** np.random.default_rng(
        seed + 1).uniform(-4, 4, size=n)
    assert pairwise_sum(a, 0, n) == np.sum(a)
    if n > 10:
        assert pairwise_sum(a, 3, n - 7) == np.sum(a[3:n - 4])
