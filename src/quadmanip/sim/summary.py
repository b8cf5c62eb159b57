"""Figures of merit computed from a simulation's time series (``summary.json``).

Everything here is a function of the logged columns only, so it can be checked on a
synthetic series.  Orientation errors of the end effector are rotation angles
between the actual and desired frames (thesis-notes: the hanging arm sits on the
ZYX singularity, Euler differences mislead); per-angle Euler errors are reported
too, wrapped to (-pi, pi].
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..rotations import rot_zyx_batch
from ..state import Q_NAMES
from .columns import EE_NAMES

__all__ = ["EventWindow", "HoldWindow", "estimation_errors", "summarize", "summarize_rig",
           "EVENT_WINDOW_S", "THESIS_BANDS_DEG"]

#: The thesis's measured steady oscillation on the rigs [deg] (Chapter 3, "Testing and
#: Results"): roll within +-0.5 deg, pitch within +0.2 / -0.1 deg; none for yaw.
THESIS_BANDS_DEG: dict[str, tuple[float, float] | None] = {
    "roll": (-0.5, 0.5), "pitch": (-0.1, 0.2), "yaw": None}

#: Length of the window after a pick or place in which the peak deviation is taken [s].
EVENT_WINDOW_S = 5.0

_ANGLES = {"phi", "theta", "psi", "phi_ee", "theta_ee", "psi_ee"}


@dataclass(frozen=True)
class EventWindow:
    """A payload event: ``kind`` ("pick"/"place") at ``t`` [s]."""

    kind: str
    t: float
    mass: float


@dataclass(frozen=True)
class HoldWindow:
    """A hold at target ``index`` from ``t0`` to ``t1`` [s]."""

    index: int
    t0: float
    t1: float


def _err(cols: Mapping[str, np.ndarray], name: str) -> np.ndarray:
    e = cols[f"{name}_d"] - cols[name]
    if name in _ANGLES:
        e = np.arctan2(np.sin(e), np.cos(e))
    return e


def _stats(x: np.ndarray) -> dict[str, float]:
    if x.size == 0:
        return {"rms": float("nan"), "max": float("nan")}
    return {"rms": float(np.sqrt(np.mean(x**2))), "max": float(np.max(np.abs(x)))}


def _wrap(e: np.ndarray) -> np.ndarray:
    return np.arctan2(np.sin(e), np.cos(e))


def _rot(phi: np.ndarray, theta: np.ndarray, psi: np.ndarray) -> np.ndarray:
    """(n, 3, 3) ``Rz(psi) Ry(theta) Rx(phi)`` (:func:`quadmanip.rotations.rot_zyx`)."""
    phi, theta, psi = (np.ascontiguousarray(a, dtype=float) for a in (phi, theta, psi))
    R = np.empty(phi.shape + (3, 3))
    rot_zyx_batch(phi, theta, psi, R)
    return R


def estimation_errors(cols: Mapping[str, np.ndarray], t_from: float = 0.0) -> dict[str, Any]:
    """RMS and max of the errors of what the controller was given (``*_est``) against the
    truth, from ``t_from`` [s] on.

    Keys: ``phi``, ``theta``, ``psi`` (wrapped) and ``attitude`` (the rotation angle
    between the estimated and the true body frames) [rad]; ``rates`` (norm of the
    body-rate error) [rad/s]; ``altitude`` (Z), ``horizontal`` (``sqrt(dX^2 + dY^2)``)
    [m]; ``vertical_speed``, ``horizontal_speed`` [m/s].  Zero for a true-state run.
    """
    t = np.asarray(cols["t"], dtype=float)
    w = t >= t_from

    def c(name: str) -> np.ndarray:
        return np.asarray(cols[name], dtype=float)[w]

    out: dict[str, Any] = {"from_t_s": t_from}
    for n in ("phi", "theta", "psi"):
        out[n] = _stats(_wrap(c(f"{n}_est") - c(n)))
    Ra = _rot(c("phi"), c("theta"), c("psi"))
    Rb = _rot(c("phi_est"), c("theta_est"), c("psi_est"))
    A = np.einsum("nki,nkj->nij", Ra, Rb)  # Ra^T Rb
    cos = 0.5 * (np.trace(A, axis1=1, axis2=2) - 1.0)
    sin = 0.5 * np.sqrt((A[:, 2, 1] - A[:, 1, 2]) ** 2 + (A[:, 0, 2] - A[:, 2, 0]) ** 2
                        + (A[:, 1, 0] - A[:, 0, 1]) ** 2)
    out["attitude"] = _stats(np.arctan2(sin, cos))  # accurate near 0, unlike arccos
    out["rates"] = _stats(np.sqrt(sum((c(f"{n}_est") - c(n)) ** 2 for n in ("p", "q", "r"))))
    out["altitude"] = _stats(c("Z_est") - c("Z"))
    out["horizontal"] = _stats(np.hypot(c("X_est") - c("X"), c("Y_est") - c("Y")))
    out["vertical_speed"] = _stats(c("Zd_est") - c("Zd"))
    out["horizontal_speed"] = _stats(np.hypot(c("Xd_est") - c("Xd"), c("Yd_est") - c("Yd")))
    return out


def summarize(cols: Mapping[str, np.ndarray], *, control_period: float,
              events: Sequence[EventWindow] = (), holds: Sequence[HoldWindow] = (),
              joint_limits: tuple[tuple[float, float], tuple[float, float]] | None = None,
              status: str = "completed", message: str = "", wall_time: float = float("nan"),
              duration: float | None = None) -> dict[str, Any]:
    """The summary dictionary of a run.

    Parameters
    ----------
    cols : mapping of column name to array
        At least ``t``, the eight configuration variables and the six end-effector
        variables with their ``_d``, ``ee_pos_err``, ``ee_rot_err``, ``sat_rotor``,
        ``sat_servo``.
    control_period : float
        Sample period [s] (saturation time = flagged samples x period).
    events, holds
        Payload events and target holds to report on.
    joint_limits : ((lo1, hi1), (lo2, hi2)), optional
        Joint limits [rad] to check ``theta1``, ``theta2`` against.
    """
    t = np.asarray(cols["t"], dtype=float)
    out: dict[str, Any] = {"status": status, "message": message,
                           "stable": status == "completed"}
    out["errors"] = {name: _stats(_err(cols, name)) for name in Q_NAMES + EE_NAMES}
    pos_err = np.asarray(cols["ee_pos_err"], dtype=float)
    rot_err = np.asarray(cols["ee_rot_err"], dtype=float)
    out["errors"]["ee_position"] = _stats(pos_err)
    out["errors"]["ee_orientation"] = _stats(rot_err)
    ev_out = []
    for ev in events:
        w = (t >= ev.t) & (t <= ev.t + EVENT_WINDOW_S)
        ev_out.append({
            "kind": ev.kind, "t": ev.t, "mass": ev.mass,
            "peak_ee_position_deviation": float(pos_err[w].max()) if w.any() else None,
            "peak_ee_orientation_deviation": float(rot_err[w].max()) if w.any() else None,
            "window_s": EVENT_WINDOW_S,
        })
    out["events"] = ev_out
    hold_out = []
    for h in holds:
        w = (t >= h.t0) & (t <= h.t1)
        if not w.any():
            continue
        hold_out.append({
            "target": h.index, "t0": h.t0, "t1": h.t1,
            "ee_position_error_mean": float(pos_err[w].mean()),
            "ee_position_error_max": float(pos_err[w].max()),
            "ee_orientation_error_mean": float(rot_err[w].mean()),
            "ee_orientation_error_max": float(rot_err[w].max()),
            "ee_position_error_final": float(pos_err[w][-1]),
            "ee_orientation_error_final": float(rot_err[w][-1]),
        })
    out["holds"] = hold_out
    out["final_hold"] = hold_out[-1] if hold_out else None
    out["saturation_time_s"] = {
        "rotors": float(np.sum(np.asarray(cols["sat_rotor"]) > 0) * control_period),
        "servos": float(np.sum(np.asarray(cols["sat_servo"]) > 0) * control_period),
    }
    if joint_limits is not None:
        viol = 0.0
        for name, (lo, hi) in zip(("theta1", "theta2"), joint_limits, strict=True):
            x = np.asarray(cols[name], dtype=float)
            viol = max(viol, float(np.max(np.maximum(lo - x, x - hi), initial=0.0)))
        out["joint_limits"] = {"within": viol <= 1e-9, "max_violation_rad": viol}
    if "phi_est" in cols:
        out["estimation"] = estimation_errors(cols)
    _timing(out, t, duration, wall_time)
    return out


def _timing(out: dict[str, Any], t: np.ndarray, duration: float | None,
            wall_time: float) -> None:
    sim_time = float(t[-1] - t[0]) if t.size else 0.0
    out["sim_time_s"] = sim_time
    if duration is not None:
        out["duration_s"] = duration
    out["wall_time_s"] = wall_time
    out["realtime_factor"] = sim_time / wall_time if wall_time and wall_time > 0 else None


def _band(e_deg: np.ndarray) -> dict[str, float]:
    if e_deg.size == 0:
        nan = float("nan")
        return {"min": nan, "max": nan, "peak_to_peak": nan, "mean": nan, "std": nan}
    return {"min": float(e_deg.min()), "max": float(e_deg.max()),
            "peak_to_peak": float(np.ptp(e_deg)), "mean": float(e_deg.mean()),
            "std": float(e_deg.std())}


def summarize_rig(cols: Mapping[str, np.ndarray], *, rig: str,
                  setpoints: Sequence[tuple[float, float]], band_settle: float,
                  control_period: float, status: str = "completed", message: str = "",
                  wall_time: float = float("nan"),
                  duration: float | None = None) -> dict[str, Any]:
    """The summary of a rig run: step responses and the steady oscillation band.

    The **band** is taken in each setpoint's hold from ``band_settle`` [s] after the
    step (or, for a hold shorter than twice that, its second half) to the next
    step: min and max of ``angle - setpoint`` [deg], for the estimated angle (what
    the thesis recorded from its board) and for the true angle.  The headline
    ``band`` is the last hold's.  Per step: overshoot [% of the step], and the
    settling time to within 5 % of the step (at least 0.5 deg) [s].
    """
    name = {"roll": "phi", "pitch": "theta", "yaw": "psi"}[rig]
    t = np.asarray(cols["t"], dtype=float)
    ang = np.asarray(cols[name], dtype=float)
    est = np.asarray(cols[f"{name}_est"], dtype=float)
    ref = np.asarray(cols[f"{name}_d"], dtype=float)
    out: dict[str, Any] = {"status": status, "message": message,
                           "stable": status == "completed", "rig": rig, "angle": name}
    t_end = float(t[-1]) if t.size else 0.0
    holds = []
    prev = None
    for i, (t0, a) in enumerate(setpoints):
        t1 = setpoints[i + 1][0] if i + 1 < len(setpoints) else (
            duration if duration is not None else t_end)
        span = t1 - t0
        settle = band_settle if span >= 2 * band_settle else 0.5 * span
        w = (t >= t0 + settle) & (t < t1 - 1e-9) if i + 1 < len(setpoints) else (
            t >= t0 + settle)
        h: dict[str, Any] = {"t0": t0, "t1": t1, "setpoint_deg": float(np.degrees(a)),
                             "band_from_s": t0 + settle,
                             "band_est_deg": _band(np.degrees(est[w] - ref[w])),
                             "band_true_deg": _band(np.degrees(ang[w] - ref[w]))}
        start = prev if prev is not None else (float(ang[0]) if ang.size else a)
        step = a - start
        ws = (t >= t0) & (t < t1 - 1e-9)
        if abs(step) > 1e-9 and ws.any():
            y = ang[ws]
            over = np.max((y - a) * np.sign(step))
            h["step_deg"] = float(np.degrees(step))
            h["overshoot_pct"] = float(max(0.0, over) / abs(step) * 100.0)
            tol = max(0.05 * abs(step), np.radians(0.5))
            bad = np.nonzero(np.abs(y - a) > tol)[0]
            tt = t[ws]
            h["settling_time_s"] = (0.0 if bad.size == 0 else (
                float(tt[bad[-1] + 1] - t0) if bad[-1] + 1 < tt.size else None))
        holds.append(h)
        prev = a
    out["holds"] = holds
    last = holds[-1] if holds else None
    out["band_est_deg"] = last["band_est_deg"] if last else None
    out["band_true_deg"] = last["band_true_deg"] if last else None
    tb = THESIS_BANDS_DEG.get(rig)
    out["thesis_band_deg"] = {"min": tb[0], "max": tb[1]} if tb else None
    out["saturation_time_s"] = {
        "rotors": float(np.sum(np.asarray(cols["sat_rotor"]) > 0) * control_period)}
    out["estimation"] = estimation_errors(cols)
    _timing(out, t, duration, wall_time)
    return out
