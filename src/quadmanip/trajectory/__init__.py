"""Reference trajectories: quintic polynomials (Spong) and the thesis's mission pipeline.

Chapter 5 (Trajectory Generation): end-effector pose targets go through inverse
kinematics to quadrotor and joint targets ``X, Y, Z, psi, theta1, theta2``, then
quintic polynomials with zero boundary velocity and acceleration join them
(sinusoid-like acceleration, gentle on vibration modes).

>>> seg = quintic(0.0, 5.0, 0.0, 10.0)
>>> [round(float(x), 12) for x in seg.evaluate(10.0)]
[5.0, 0.0, 0.0]

The reference a controller reads at each sample is a flat float64 vector of
``REF_SIZE`` entries (:data:`quadmanip.signals.REFERENCE`): positions, velocities and
accelerations of the six reference variables, indexed ``REF_POS + RV_*``,
``REF_VEL + RV_*``, ``REF_ACC + RV_*``, then the rigs' attitude blocks (zero here).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numba import njit

from .._validate import scalar, vector
from ..errors import InputError
from ..kinematics import Unreachable, solve_ik
from ..params import SystemParams
from ..state import NQ

# the reference layout is declared once, in quadmanip.signals (re-exported here)

__all__ = [
    "REF_ACC",
    "REF_NAMES",
    "REF_POS",
    "REF_SIZE",
    "REF_VEL",
    "RV_PSI",
    "RV_TH1",
    "RV_TH2",
    "RV_X",
    "RV_Y",
    "RV_Z",
    "NRV",
    "PiecewiseQuintic",
    "PoseTarget",
    "QuinticSegment",
    "evaluate_piecewise",
    "mission_plan",
    "quintic",
    "quintic_coefficients",
]

from ..signals import (  # noqa: E402
    NRV,
    REF_ACC,
    REF_NAMES,
    REF_POS,
    REF_Q_INDEX,
    REF_SIZE,
    REF_VEL,
    RV_PSI,
    RV_TH1,
    RV_TH2,
    RV_X,
    RV_Y,
    RV_Z,
)


def quintic_coefficients(q0: float, qf: float, t0: float, tf: float, v0: float = 0.0,
                         vf: float = 0.0, a0: float = 0.0, af: float = 0.0) -> np.ndarray:
    """Coefficients ``c`` (6,) of ``q(t) = sum_k c_k (t - t0)^k`` meeting the boundary
    position, velocity and acceleration at ``t0`` and ``tf`` (Spong, Sec. 5.5.x).

    Closed form in ``T = tf - t0`` and ``h = qf - q0``.
    """
    T = tf - t0
    if not T > 0:
        raise InputError(f"quintic: tf - t0 = {T}: must be > 0 s")
    h = qf - q0
    c0, c1, c2 = q0, v0, 0.5 * a0
    c3 = (20 * h - (8 * vf + 12 * v0) * T - (3 * a0 - af) * T**2) / (2 * T**3)
    c4 = (-30 * h + (14 * vf + 16 * v0) * T + (3 * a0 - 2 * af) * T**2) / (2 * T**4)
    c5 = (12 * h - 6 * (vf + v0) * T + (af - a0) * T**2) / (2 * T**5)
    return np.array([c0, c1, c2, c3, c4, c5])


@dataclass(frozen=True)
class QuinticSegment:
    """One quintic segment on ``[t0, tf]`` with coefficients ``c`` in ``(t - t0)``."""

    t0: float
    tf: float
    c: np.ndarray

    def evaluate(self, t: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position, velocity and acceleration at ``t`` (clamped to the segment)."""
        tau = np.clip(np.asarray(t, dtype=np.float64), self.t0, self.tf) - self.t0
        c = self.c
        pos = c[0] + tau * (c[1] + tau * (c[2] + tau * (c[3] + tau * (c[4] + tau * c[5]))))
        vel = c[1] + tau * (2 * c[2] + tau * (3 * c[3] + tau * (4 * c[4] + tau * 5 * c[5])))
        acc = 2 * c[2] + tau * (6 * c[3] + tau * (12 * c[4] + tau * 20 * c[5]))
        return pos, vel, acc


def quintic(q0: float, qf: float, t0: float, tf: float, v0: float = 0.0, vf: float = 0.0,
            a0: float = 0.0, af: float = 0.0) -> QuinticSegment:
    """A quintic segment from ``(q0, v0, a0)`` at ``t0`` to ``(qf, vf, af)`` at ``tf``."""
    vals = [scalar(n, x) for n, x in
            zip(("q0", "qf", "t0", "tf", "v0", "vf", "a0", "af"),
                (q0, qf, t0, tf, v0, vf, a0, af), strict=True)]
    return QuinticSegment(vals[2], vals[3], quintic_coefficients(*vals[:2], vals[2], vals[3],
                                                                 *vals[4:]))


@njit(cache=True, error_model="numpy", _nrt=False)
def evaluate_piecewise(breaks, coeffs, t, out):
    """Evaluate a piecewise quintic into the reference vector ``out`` (REF_SIZE,).

    ``breaks`` (n + 1,) segment boundaries, ``coeffs`` (n, NRV, 6) coefficients in
    ``t - breaks[i]``.  Before the first break the start is held, after the last
    the end (zero velocity and acceleration beyond the plan).
    """
    n = coeffs.shape[0]
    nv = coeffs.shape[1]
    if t <= breaks[0]:
        i = 0
        tau = 0.0
    elif t >= breaks[n]:
        i = n - 1
        tau = breaks[n] - breaks[n - 1]
    else:
        # few segments: a linear scan is cheaper than bisection
        i = 0
        while t >= breaks[i + 1]:
            i += 1
        tau = t - breaks[i]
    for v in range(nv):
        c0 = coeffs[i, v, 0]
        c1 = coeffs[i, v, 1]
        c2 = coeffs[i, v, 2]
        c3 = coeffs[i, v, 3]
        c4 = coeffs[i, v, 4]
        c5 = coeffs[i, v, 5]
        out[REF_POS + v] = c0 + tau * (c1 + tau * (c2 + tau * (c3 + tau * (c4 + tau * c5))))
        out[REF_VEL + v] = c1 + tau * (2 * c2 + tau * (3 * c3 + tau * (4 * c4 + tau * 5 * c5)))
        out[REF_ACC + v] = 2 * c2 + tau * (6 * c3 + tau * (12 * c4 + tau * 20 * c5))
    if t >= breaks[n] or t <= breaks[0]:
        for v in range(nv):
            out[REF_VEL + v] = 0.0
            out[REF_ACC + v] = 0.0


@dataclass(frozen=True)
class PiecewiseQuintic:
    """Piecewise quintic reference for the six variables ``REF_NAMES``.

    Attributes
    ----------
    breaks : numpy.ndarray (n + 1,)
    coeffs : numpy.ndarray (n, NRV, 6)
    """

    breaks: np.ndarray
    coeffs: np.ndarray

    def __post_init__(self) -> None:
        # The compiled evaluator trusts these shapes (numba does no bounds checks):
        # check them once here and freeze the arrays.
        br = np.array(self.breaks, dtype=np.float64)
        co = np.ascontiguousarray(self.coeffs, dtype=np.float64)
        if co.ndim != 3 or co.shape[1:] != (NRV, 6) or co.shape[0] < 1:
            raise InputError(f"coeffs has shape {co.shape}: must be (n >= 1, {NRV}, 6)")
        if br.shape != (co.shape[0] + 1,):
            raise InputError(f"breaks has shape {br.shape}: must be ({co.shape[0] + 1},) "
                             "for that many segments")
        if not (np.all(np.isfinite(br)) and np.all(np.isfinite(co))):
            raise InputError("breaks and coeffs must be finite")
        if np.any(np.diff(br) <= 0):
            raise InputError(f"breaks = {br.tolist()}: must be strictly increasing")
        br.flags.writeable = False
        co.flags.writeable = False
        object.__setattr__(self, "breaks", br)
        object.__setattr__(self, "coeffs", co)

    def evaluate(self, t: float) -> np.ndarray:
        """Reference vector (REF_SIZE,) at time ``t``."""
        out = np.zeros(REF_SIZE)
        evaluate_piecewise(self.breaks, self.coeffs, float(t), out)
        return out

    def sample(self, t: Any) -> np.ndarray:
        """Reference vectors at each time of ``t``: shape (len(t), REF_SIZE)."""
        ts = np.atleast_1d(np.asarray(t, dtype=np.float64))
        out = np.zeros((ts.size, REF_SIZE))
        for k, tk in enumerate(ts):
            evaluate_piecewise(self.breaks, self.coeffs, float(tk), out[k])
        return out

    @property
    def t_end(self) -> float:
        """Time of the last break [s]."""
        return float(self.breaks[-1])


@dataclass(frozen=True)
class PoseTarget:
    """An end-effector pose target, reached at ``t_arrive`` after a move from ``t_start``.

    ``t_start = None`` means "when the previous target is reached" (or 0 for the
    first).  ``orientation`` is ZYX ``(phi_ee, theta_ee, psi_ee)``.
    """

    t_arrive: float
    position: tuple[float, float, float]
    orientation: tuple[float, float, float]
    t_start: float | None = None
    q: np.ndarray = field(default_factory=lambda: np.zeros(0), compare=False)


def mission_plan(params: SystemParams, q_initial: Any, targets: Sequence[PoseTarget]
                 ) -> tuple[PiecewiseQuintic, list[np.ndarray]]:
    """The thesis's pipeline: pose targets -> inverse kinematics -> quintic references.

    Each target is solved by :func:`~quadmanip.kinematics.solve_ik` (psi unwrapped
    next to the previous heading, and used in the singular cases), then every
    variable of ``REF_NAMES`` moves rest to rest on ``[t_start, t_arrive]`` and holds
    between moves.

    Returns
    -------
    plan : PiecewiseQuintic
    configurations : list of numpy.ndarray
        The IK configuration (8,) of each target.

    Raises
    ------
    InputError
        Target times out of order; :class:`~quadmanip.kinematics.Unreachable` (an
        ``InputError``) naming the target that cannot be reached.
    """
    q0 = vector("initial q", q_initial, NQ)
    if not targets:
        raise InputError("mission: at least one target is required")
    current = np.array([q0[i] for i in REF_Q_INDEX])
    t_prev = 0.0
    breaks: list[float] = []
    coeffs: list[np.ndarray] = []
    configs: list[np.ndarray] = []
    for n, tgt in enumerate(targets):
        t_arrive = scalar(f"target[{n}].t_arrive", tgt.t_arrive, lo=0.0)
        t_start = t_prev if tgt.t_start is None else scalar(f"target[{n}].t_start",
                                                           tgt.t_start, lo=0.0)
        position = vector(f"target[{n}].position", tgt.position, 3)
        orientation = vector(f"target[{n}].orientation", tgt.orientation, 3)
        if t_start < t_prev - 1e-12:
            raise InputError(
                f"target[{n}].t_start = {t_start} s: must be >= the previous target's "
                f"t_arrive = {t_prev} s"
            )
        if not t_arrive > t_start:
            raise InputError(
                f"target[{n}].t_arrive = {t_arrive} s: must be > t_start = {t_start} s"
            )
        try:
            sol = solve_ik(params, position, orientation, psi=float(current[RV_PSI]))
        except Unreachable as err:
            raise Unreachable(f"target[{n}] {position.tolist()} m, "
                              f"{orientation.tolist()} rad: {err}") from None
        goal = np.array([sol.q[i] for i in REF_Q_INDEX])
        configs.append(sol.q)
        if t_start > t_prev + 1e-12:  # hold
            if not breaks:
                breaks.append(t_prev)
            c = np.zeros((NRV, 6))
            c[:, 0] = current
            coeffs.append(c)
            breaks.append(t_start)
        if not breaks:
            breaks.append(t_start)
        c = np.zeros((NRV, 6))
        for v in range(NRV):
            c[v] = quintic_coefficients(current[v], goal[v], t_start, t_arrive)
        coeffs.append(c)
        breaks.append(t_arrive)
        current = goal
        t_prev = t_arrive
    plan = PiecewiseQuintic(np.array(breaks), np.ascontiguousarray(np.array(coeffs)))
    return plan, configs
