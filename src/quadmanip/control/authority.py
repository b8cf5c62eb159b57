"""What the vehicle can do: actuator authority, rated payload and the fuzzy loops' bounds.

Pure functions of a :class:`~quadmanip.params.SystemParams` (no state, no loop), so the
fuzzy controllers, the summary and the tuner read one derivation.  Every number is
derived in ``docs/fuzzy.md`` ("Universes from the actuator authority"); in short:

* rotor thrust range per rotor ``F_i = K_F,i Omega_i^2`` with ``Omega^2`` at the PWM
  limits (Eq. pwm_wi), taken conservatively over the rotors (smallest ``F_max``,
  largest ``F_min``);
* collective thrust ``[4 F_min, 4 F_max]``;
* roll and pitch torque ``d (F_max - F_min)`` (one rotor of a pair at its ceiling, the
  other at its floor: ``tau_1 = d (F_4 - F_2)``, ``tau_2 = d (F_3 - F_1)``, Eq.
  control_matrix);
* yaw torque ``2 (K_M / K_F) (F_max - F_min)`` (two rotors of one spin at the ceiling,
  two of the other at the floor);
* joint torques: the servo limits ``tau1_max``, ``tau2_max``;
* **rated payload**: the largest payload the lift margin and the servos allow:
  ``min(m_lift, m_servo1, m_servo2)`` with ``m_lift = 4 F_max cos(tilt_max) / g -
  m_total`` (hover with the payload at the tilt limit) and the servo limits with the
  arm stretched horizontally (the payload at link 2's tip);
* **rated disturbance** of each loop: what the rated payload does to its output when
  it is picked (force ``m_r g`` on Z; moment ``m_r g (L1 + L2)`` about body x, the arm's
  plane, and the same figure for pitch since the vehicle may face any way; ``m_r g
  (L1 + L2)`` on joint 1, ``m_r g L2`` on joint 2; none on yaw), and the inertia it acts
  on (with the payload);
* **input-gain ceilings** of the auto-tuning (Eq. auto_tune): a window of ``T_a``
  seconds of that disturbance with no counter-action moves the output by
  ``e_d = D T_a^2 / (2 J)`` at rate ``c_d = D T_a / J``; ``g_e <= 1 / e_d`` and ``g_c <=
  1 / c_d`` keep that error inside the input universe, so a calm hold cannot focus the
  rule base so tightly that the pick lands on never-learned rules (the divergence of
  Table "FMRLC Parameters" 0.6 s after the pick).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from ..params import SystemParams

__all__ = [
    "LOOPS",
    "Authority",
    "actuator_authority",
    "auto_tune_ceilings",
    "bound_runs",
    "bound_times_dict",
    "fmrlc_output_gains",
    "output_bound_limits",
    "output_bound_times",
    "rated_disturbance",
]

#: The fuzzy loops whose outputs drive an actuator, in the FMRLC's order.
LOOPS: tuple[str, ...] = ("z", "phi", "theta", "psi", "theta1", "theta2")

#: The tilt limit the rated payload is derived at [rad] (DFLCGains.tilt_max's default).
_TILT_RATED = 0.6


@dataclass(frozen=True)
class Authority:
    """Actuator authority and rated payload of a parameter set (SI units).

    Attributes
    ----------
    rotor_thrust_min, rotor_thrust_max : float
        Per-rotor thrust range [N] (conservative over the four rotors).
    thrust_min, thrust_max : float
        Collective thrust range [N].
    roll_torque, pitch_torque, yaw_torque : float
        Largest body torque magnitudes [N m].
    joint1_torque, joint2_torque : float
        Servo limits [N m].
    payload_lift, payload_servo1, payload_servo2 : float
        Payload limits from the lift margin and each servo [kg].
    rated_payload : float
        Their minimum [kg] (never negative).
    """

    rotor_thrust_min: float
    rotor_thrust_max: float
    thrust_min: float
    thrust_max: float
    roll_torque: float
    pitch_torque: float
    yaw_torque: float
    joint1_torque: float
    joint2_torque: float
    payload_lift: float
    payload_servo1: float
    payload_servo2: float
    rated_payload: float

    def output_universe(self, loop: str) -> float:
        """Half-width of loop ``loop``'s output universe [N or N m]: the actuator's
        authority (the thrust ceiling for ``z``: the FMRLC's learned centres carry the
        weight, no offset)."""
        return {"z": self.thrust_max, "phi": self.roll_torque, "theta": self.pitch_torque,
                "psi": self.yaw_torque, "theta1": self.joint1_torque,
                "theta2": self.joint2_torque}[loop]


def actuator_authority(params: SystemParams, tilt_max: float = _TILT_RATED) -> Authority:
    """The :class:`Authority` of ``params`` (see the module docstring for each bound).

    Parameters
    ----------
    params : SystemParams
    tilt_max : float
        Tilt [rad] at which the lift-limited payload is taken (default 0.6 rad).
    """
    kf = np.array([r.K_F for r in params.rotors])
    km = np.array([r.K_M for r in params.rotors])
    f_hi = kf * np.array([r.omega_sq_max for r in params.rotors])
    f_lo = kf * np.array([r.omega_sq_min for r in params.rotors])
    fmax, fmin = float(f_hi.min()), float(f_lo.max())
    span = fmax - fmin
    d = params.body.d
    g = params.environment.g
    a = params.arm
    m_lift = 4.0 * fmax * math.cos(tilt_max) / g - params.total_mass
    # servo 1 holds the stretched arm (link CoMs at mid-length) and the payload at the tip
    arm1 = g * (a.m1 * 0.5 * a.L1 + a.m2 * (a.L1 + 0.5 * a.L2))
    m_s1 = (a.tau1_max - arm1) / (g * (a.L1 + a.L2))
    m_s2 = (a.tau2_max - g * a.m2 * 0.5 * a.L2) / (g * a.L2)
    rated = max(0.0, min(m_lift, m_s1, m_s2))
    return Authority(
        rotor_thrust_min=fmin, rotor_thrust_max=fmax, thrust_min=4.0 * fmin,
        thrust_max=4.0 * fmax, roll_torque=d * span, pitch_torque=d * span,
        yaw_torque=2.0 * float(np.min(km / kf)) * span, joint1_torque=a.tau1_max,
        joint2_torque=a.tau2_max, payload_lift=m_lift, payload_servo1=m_s1,
        payload_servo2=m_s2, rated_payload=rated)


def rated_disturbance(params: SystemParams, loop: str,
                      auth: Authority | None = None) -> tuple[float, float]:
    """``(D, J)``: the rated payload's step disturbance on loop ``loop`` [N or N m] and
    the inertia it acts on [kg or kg m^2], with the payload (``D = 0`` for yaw)."""
    au = auth if auth is not None else actuator_authority(params)
    m = au.rated_payload
    g = params.environment.g
    a = params.arm
    reach = a.L1 + a.L2
    if loop == "z":
        return m * g, params.total_mass + m
    if loop in ("phi", "theta"):
        inertia = params.body.Ix if loop == "phi" else params.body.Iy
        return m * g * reach, inertia + m * (a.L0 + reach) ** 2
    if loop == "psi":
        return 0.0, params.body.Iz
    if loop == "theta1":
        J = (a.m1 * a.L1**2 / 3.0 + a.m2 * a.L2**2 / 12.0 + a.m2 * (a.L1 + 0.5 * a.L2) ** 2
             + m * reach**2)
        return m * g * reach, J
    if loop == "theta2":
        return m * g * a.L2, a.m2 * a.L2**2 / 3.0 + m * a.L2**2
    raise ValueError(f"loop {loop!r}: allowed values are {', '.join(LOOPS)}")


def auto_tune_ceilings(params: SystemParams, loop: str, T_a: float,
                       auth: Authority | None = None) -> tuple[float, float]:
    """``(g_e_ceiling, g_c_ceiling)`` of loop ``loop`` auto-tuned every ``T_a`` seconds.

    ``1 / e_d`` and ``1 / c_d`` with ``e_d = D T_a^2 / (2 J)``, ``c_d = D T_a / J``
    (:func:`rated_disturbance`); ``inf`` where there is no disturbance or no
    auto-tuning.
    """
    D, J = rated_disturbance(params, loop, auth)
    if D <= 0.0 or T_a <= 0.0:
        return math.inf, math.inf
    return 2.0 * J / (D * T_a * T_a), J / (D * T_a)


def fmrlc_output_gains(params: SystemParams) -> dict[str, float]:
    """Every FMRLC loop's output gain ``g_u``: its output universe (:class:`Authority`)."""
    au = actuator_authority(params)
    return {lp: au.output_universe(lp) for lp in LOOPS}


#: The logged command column of each loop.
_CMD_COLUMNS = {"z": "T_cmd", "phi": "tau1_cmd", "theta": "tau2_cmd", "psi": "tau3_cmd",
                "theta1": "tau_j1_cmd", "theta2": "tau_j2_cmd"}


def output_bound_limits(params: SystemParams) -> tuple[np.ndarray, np.ndarray]:
    """``(lo, hi)`` per loop of :data:`LOOPS` (the command entries' order): a command
    ``u`` is at its bound when ``u >= hi`` or ``u <= lo`` -- ``[thrust_min, thrust_max]``
    for Z, ``(-u_max, u_max)`` for the others, less 0.1 % (a command on the bound
    counts).  ``|u| >= c`` is ``u >= c or u <= -c`` exactly."""
    au = actuator_authority(params)
    lo = np.empty(len(LOOPS))
    hi = np.empty(len(LOOPS))
    for i, lp in enumerate(LOOPS):
        if lp == "z":
            hi[i], lo[i] = au.thrust_max * 0.999, au.thrust_min * 1.001
        else:
            c = au.output_universe(lp) * 0.999
            hi[i], lo[i] = c, -c
    return lo, hi


@njit(cache=True, error_model="numpy", _nrt=False, nogil=True)
def bound_runs(u, lo, hi, counts):
    """``counts[i] = (samples, longest run)`` of column ``i`` of ``u`` (m, len(LOOPS))
    finite and at its bound (:func:`output_bound_limits`): the one count behind
    :func:`output_bound_times` and the compiled summary (``quadmanip.sim._post``)."""
    for i in range(u.shape[1]):
        c = 0
        run = 0
        longest = 0
        for k in range(u.shape[0]):
            x = u[k, i]
            if math.isfinite(x) and (x >= hi[i] or x <= lo[i]):
                c += 1
                run += 1
                if run > longest:
                    longest = run
            else:
                run = 0
        counts[i, 0] = c
        counts[i, 1] = longest


def output_bound_times(cols: dict[str, np.ndarray], params: SystemParams,
                       control_period: float) -> dict[str, dict[str, float]]:
    """Per loop, how long its command sat at or beyond its actuator's bound.

    ``{"z": {"time_s": ..., "longest_s": ...}, ...}``: total and longest continuous
    time [s] with the command outside ``(-u_max, u_max)`` (``[thrust_min,
    thrust_max]`` for Z) less 0.1 % (a command on the bound counts).
    """
    lo, hi = output_bound_limits(params)
    u = np.column_stack([np.asarray(cols[_CMD_COLUMNS[lp]], dtype=float) for lp in LOOPS])
    counts = np.zeros((len(LOOPS), 2), dtype=np.int64)
    bound_runs(u, lo, hi, counts)
    return bound_times_dict(counts, control_period)


def bound_times_dict(counts: np.ndarray, control_period: float) -> dict[str, dict[str, float]]:
    """:func:`output_bound_times`'s dictionary from :func:`bound_runs`' counts."""
    return {lp: {"time_s": float(int(counts[i, 0]) * control_period),
                 "longest_s": float(int(counts[i, 1]) * control_period)}
            for i, lp in enumerate(LOOPS)}
