"""Figures of merit of a simulation's time series (``summary.json``).

The figures are computed in compiled code (:mod:`quadmanip.sim._post`): a run's from its
raw log inside the loop's compiled world (:func:`~quadmanip.sim.simulate` and every
vehicle of :func:`~quadmanip.sim.simulate_batch` call the same pass), and
:func:`summarize` from a table of columns through the same series and reduction, so it
can be checked on a synthetic series.  Python here turns the flat figures into the
dictionary (:func:`figures_dict`).  Orientation errors of the end effector are rotation
angles between the actual and desired frames (thesis-notes: the hanging arm sits on the
ZYX singularity, Euler differences mislead); per-angle Euler errors are reported too,
wrapped to (-pi, pi].
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..state import Q_NAMES, V_NAMES
from . import _post as P
from ._post import EVENT_WINDOW_S
from .columns import EE_NAMES, EST_NAMES

__all__ = ["EventWindow", "HoldWindow", "estimation_errors", "figures_dict", "summarize",
           "summarize_rig", "EVENT_WINDOW_S", "THESIS_BANDS_DEG"]

#: The thesis's measured steady oscillation on the rigs [deg] (Chapter 3, "Testing and
#: Results"): roll within +-0.5 deg, pitch within +0.2 / -0.1 deg; none for yaw.
THESIS_BANDS_DEG: dict[str, tuple[float, float] | None] = {
    "roll": (-0.5, 0.5), "pitch": (-0.1, 0.2), "yaw": None}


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


#: The INPUT blocks and the columns that fill them.
_INPUT_COLUMNS: tuple[tuple[int, tuple[str, ...]], ...] = (
    (P.IN_Q, Q_NAMES), (P.IN_QD, tuple(f"{n}_d" for n in Q_NAMES)), (P.IN_EE, EE_NAMES),
    (P.IN_EED, tuple(f"{n}_d" for n in EE_NAMES)), (P.IN_PE, ("ee_pos_err",)),
    (P.IN_RE, ("ee_rot_err",)), (P.IN_SAT_ROTOR, ("sat_rotor",)),
    (P.IN_SAT_SERVO, ("sat_servo",)), (P.IN_V, V_NAMES), (P.IN_EST_Q, EST_NAMES[:P.N_EST]),
    (P.IN_EST_V, EST_NAMES[P.N_EST:]))


def _series(cols: Mapping[str, np.ndarray], has_est: bool) -> np.ndarray:
    """The SERIES rows of a table of columns (absent optional columns NaN)."""
    t = np.asarray(cols["t"], dtype=float)
    inp = np.full((t.size, P.IN_SIZE), np.nan)
    for off, names in _INPUT_COLUMNS:
        for i, name in enumerate(names):
            if name in cols:
                inp[:, off + i] = np.asarray(cols[name], dtype=float)
    S = np.empty((P.SE_SIZE, t.size))
    P.series_from_inputs(inp, has_est, S)
    S[P.SE_T] = t
    return S


def _reduce(S: np.ndarray, events: Sequence[EventWindow], holds: Sequence[HoldWindow],
            joint_limits: tuple[tuple[float, float], tuple[float, float]] | None,
            has_est: bool) -> np.ndarray:
    fig = np.empty(P.figures_size(len(events), len(holds)))
    ev_a = np.array([ev.t for ev in events], dtype=float)
    ev_b = np.array([ev.t + EVENT_WINDOW_S for ev in events], dtype=float)
    h0 = np.array([h.t0 for h in holds], dtype=float)
    h1 = np.array([h.t1 for h in holds], dtype=float)
    jl = np.array(joint_limits if joint_limits is not None else ((0.0, 0.0), (0.0, 0.0)),
                  dtype=float)
    P.reduce_series(S, S.shape[1], ev_a, ev_b, h0, h1, jl, joint_limits is not None,
                    has_est, fig)
    return fig


def _pair(fig: np.ndarray, o: int) -> dict[str, float]:
    return {"rms": float(fig[o]), "max": float(fig[o + 1])}


def _estimation(fig: np.ndarray, t_from: float) -> dict[str, Any]:
    out: dict[str, Any] = {"from_t_s": t_from}
    for j, name in enumerate(P.EST_NAMES_STATS):
        out[name] = _pair(fig, P.FG_EST + 2 * j)
    return out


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
    S = _series({k: np.asarray(v)[w] for k, v in cols.items()}, True)
    return _estimation(_reduce(S, (), (), None, True), t_from)


def figures_dict(fig: np.ndarray, *, control_period: float,
                 events: Sequence[EventWindow] = (), holds: Sequence[HoldWindow] = (),
                 joint_limits: bool = True, estimation: bool = True,
                 status: str = "completed", message: str = "",
                 wall_time: float = float("nan"), duration: float | None = None,
                 ) -> dict[str, Any]:
    """The summary dictionary of a run from its flat figures (:data:`quadmanip.sim._post.
    FIGURES`, with ``events`` and ``holds`` the windows they were computed over)."""
    out: dict[str, Any] = {"status": status, "message": message,
                           "stable": status == "completed"}
    out["errors"] = {name: _pair(fig, P.FG_ERR + 2 * j)
                     for j, name in enumerate(P.ERR_NAMES)}
    out["errors"]["ee_position"] = _pair(fig, P.FG_EE_POS)
    out["errors"]["ee_orientation"] = _pair(fig, P.FG_EE_ROT)
    o = P.FG_SIZE
    ev_out = []
    for ev in events:
        seen = fig[o + P.EV_N] > 0
        ev_out.append({
            "kind": ev.kind, "t": ev.t, "mass": ev.mass,
            "peak_ee_position_deviation": float(fig[o + P.EV_PEAK_POS]) if seen else None,
            "peak_ee_orientation_deviation": float(fig[o + P.EV_PEAK_ROT]) if seen else None,
            "window_s": EVENT_WINDOW_S,
        })
        o += P.EV_SIZE
    out["events"] = ev_out
    hold_out = []
    for h in holds:
        if fig[o + P.HD_N] > 0:
            hold_out.append({
                "target": h.index, "t0": h.t0, "t1": h.t1,
                "ee_position_error_mean": float(fig[o + P.HD_POS_MEAN]),
                "ee_position_error_max": float(fig[o + P.HD_POS_MAX]),
                "ee_orientation_error_mean": float(fig[o + P.HD_ROT_MEAN]),
                "ee_orientation_error_max": float(fig[o + P.HD_ROT_MAX]),
                "ee_position_error_final": float(fig[o + P.HD_POS_FINAL]),
                "ee_orientation_error_final": float(fig[o + P.HD_ROT_FINAL]),
            })
        o += P.HD_SIZE
    out["holds"] = hold_out
    out["final_hold"] = hold_out[-1] if hold_out else None
    out["saturation_time_s"] = {
        "rotors": float(int(fig[P.FG_SAT]) * control_period),
        "servos": float(int(fig[P.FG_SAT + 1]) * control_period),
    }
    if joint_limits:
        viol = float(fig[P.FG_JOINT])
        out["joint_limits"] = {"within": viol <= 1e-9, "max_violation_rad": viol}
    if estimation:
        out["estimation"] = _estimation(fig, 0.0)
    n = int(fig[P.FG_N])
    sim_time = float(fig[P.FG_T + 1] - fig[P.FG_T]) if n else 0.0
    _timing(out, sim_time, duration, wall_time)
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
        ``sat_servo``; with ``phi_est`` (and the other ``*_est`` and the velocities)
        the estimation errors too.
    control_period : float
        Sample period [s] (saturation time = flagged samples x period).
    events, holds
        Payload events and target holds to report on.
    joint_limits : ((lo1, hi1), (lo2, hi2)), optional
        Joint limits [rad] to check ``theta1``, ``theta2`` against.
    """
    has_est = "phi_est" in cols
    fig = _reduce(_series(cols, has_est), events, holds, joint_limits, has_est)
    return figures_dict(fig, control_period=control_period, events=events, holds=holds,
                        joint_limits=joint_limits is not None, estimation=has_est,
                        status=status, message=message, wall_time=wall_time,
                        duration=duration)


def _timing(out: dict[str, Any], sim_time: float, duration: float | None,
            wall_time: float) -> None:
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
    _timing(out, float(t[-1] - t[0]) if t.size else 0.0, duration, wall_time)
    return out
