"""Compiled rotor models and mixers (thesis Chapter 3 and Eq. control_matrix).

Rotor layout and signs exactly as Eqs. (Ta1)-(Ta3) and (omega_bar)::

    T     = F1 + F2 + F3 + F4
    tau_1 = d (F4 - F2)
    tau_2 = d (F3 - F1)
    tau_3 = -M1 + M2 - M3 + M4
    Omega_bar = Omega1 - Omega2 + Omega3 - Omega4

Two rotor models (thesis-notes: they disagree by ~25 % at the same PWM, keep both
and say which one is used):

* ``ROTOR_OMEGA``: ``Omega^2 = a u + b`` (Eq. pwm_wi), ``F = K_F Omega^2``,
  ``M = K_M Omega^2`` (Eqs. Fi-Mi) — the thesis's simulation model;
* ``ROTOR_PWM``: ``F = c u + d``, ``M = e u + h`` (Eqs. F_j, M_j) — the on-board
  model behind the PWM mixer of Eq. (pwm_controlsignal).

PWM saturates to ``[pwm_min, pwm_max]`` (1000-2000 us); no fit ever produces a
negative thrust, moment or Omega^2 (thesis-notes).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..dynamics._kernels import rotor_gyro_torque
from ..params.layout import (
    N_ROTORS,
    P_D,
    P_ROTOR0,
    P_ROTOR_STRIDE,
    R_A,
    R_B,
    R_C,
    R_D,
    R_E,
    R_H,
    R_KF,
    R_KM,
    R_PWM_MAX,
    R_PWM_MIN,
)

#: Rotor model: Omega^2 = a u + b, F = K_F Omega^2, M = K_M Omega^2.
ROTOR_OMEGA = 0
#: Rotor model: F = c u + d, M = e u + h (zero-clipped).
ROTOR_PWM = 1

#: Sign of each rotor's drag moment in tau_3 (Eq. Ta3) and its speed in Omega_bar.
SPIN = (-1.0, 1.0, -1.0, 1.0)


@njit(cache=True, error_model="numpy", _nrt=False, inline="always")
def _r(p, j, field):
    return p[P_ROTOR0 + j * P_ROTOR_STRIDE + field]


@njit(cache=True, error_model="numpy", _nrt=False)
def clip_pwm(p, j, u):
    """PWM of rotor ``j`` saturated to ``[pwm_min, pwm_max]``."""
    lo, hi = _r(p, j, R_PWM_MIN), _r(p, j, R_PWM_MAX)
    if u < lo:
        return lo
    if u > hi:
        return hi
    return u


@njit(cache=True, error_model="numpy", _nrt=False)
def omega_sq_from_pwm(p, j, u):
    """``Omega_j^2 = a_j u + b_j`` [rad^2/s^2] (Eq. pwm_wi), PWM saturated, floored at 0."""
    w2 = _r(p, j, R_A) * clip_pwm(p, j, u) + _r(p, j, R_B)
    return w2 if w2 > 0.0 else 0.0


@njit(cache=True, error_model="numpy", _nrt=False)
def pwm_from_omega_sq(p, j, w2):
    """Inverse of :func:`omega_sq_from_pwm`: ``u = (Omega^2 - b) / a``, saturated."""
    return clip_pwm(p, j, (w2 - _r(p, j, R_B)) / _r(p, j, R_A))


@njit(cache=True, error_model="numpy", _nrt=False)
def thrust_from_pwm_fit(p, j, u):
    """``F_j = c_j u + d_j`` [N] (Eq. F_j), PWM saturated, never negative."""
    f = _r(p, j, R_C) * clip_pwm(p, j, u) + _r(p, j, R_D)
    return f if f > 0.0 else 0.0


@njit(cache=True, error_model="numpy", _nrt=False)
def moment_from_pwm_fit(p, j, u):
    """``M_j = e_j u + h_j`` [N m] (Eq. M_j), PWM saturated, never negative."""
    m = _r(p, j, R_E) * clip_pwm(p, j, u) + _r(p, j, R_H)
    return m if m > 0.0 else 0.0


@njit(cache=True, error_model="numpy", _nrt=False)
def effectiveness_omega(p, E):
    """Effectiveness ``E`` (4, 4): ``[T, tau1, tau2, tau3] = E Omega^2`` (Eq. control_matrix).

    The thesis's mixer matrix ``G`` of Eq. (control_matrix) is ``E^-1``.
    """
    d = p[P_D]
    for j in range(N_ROTORS):
        kf = _r(p, j, R_KF)
        km = _r(p, j, R_KM)
        E[0, j] = kf
        E[1, j] = 0.0
        E[2, j] = 0.0
        E[3, j] = SPIN[j] * km
    # tau_1 = d (F4 - F2), tau_2 = d (F3 - F1)
    E[1, 1] = -d * _r(p, 1, R_KF)
    E[1, 3] = d * _r(p, 3, R_KF)
    E[2, 0] = -d * _r(p, 0, R_KF)
    E[2, 2] = d * _r(p, 2, R_KF)


@njit(cache=True, error_model="numpy", _nrt=False)
def effectiveness_pwm(p, G, A):
    """``G`` (4, 4) and ``A`` (4,) of Eq. (pwm_controlsignal): ``U = G u + A``.

    Valid where every rotor's fits are positive (above ~1114 us for the thesis's
    rotor 1); below it the real rotor gives zero, not the fit's negative value.
    """
    d = p[P_D]
    for j in range(N_ROTORS):
        G[0, j] = _r(p, j, R_C)
        G[1, j] = 0.0
        G[2, j] = 0.0
        G[3, j] = SPIN[j] * _r(p, j, R_E)
    G[1, 1] = -d * _r(p, 1, R_C)
    G[1, 3] = d * _r(p, 3, R_C)
    G[2, 0] = -d * _r(p, 0, R_C)
    G[2, 2] = d * _r(p, 2, R_C)
    A[0] = _r(p, 0, R_D) + _r(p, 1, R_D) + _r(p, 2, R_D) + _r(p, 3, R_D)
    A[1] = d * (_r(p, 3, R_D) - _r(p, 1, R_D))
    A[2] = d * (_r(p, 2, R_D) - _r(p, 0, R_D))
    A[3] = -_r(p, 0, R_H) + _r(p, 1, R_H) - _r(p, 2, R_H) + _r(p, 3, R_H)


@njit(cache=True, error_model="numpy", _nrt=False)
def rotor_outputs(p, model, pwm, omega_out, wrench_out):
    """What the rotors produce at PWM ``pwm`` (4,): speeds ``omega_out`` (4,) [rad/s]
    and ``wrench_out`` (4,) = ``[T, tau1, tau2, tau3]`` (Eqs. thrust_sum, Ta1-Ta3).

    ``model`` is :data:`ROTOR_OMEGA` or :data:`ROTOR_PWM`.
    """
    # scalars, not two small arrays: no allocation per call (the loop calls this every
    # sample); a loop over j, not four calls with constant j (numba compiled the rotor
    # kernels once per literal index: +1.5 s of cold start); sums in the same order
    f_sum = 0.0
    m_sum = 0.0
    f0 = f1 = f2 = f3 = 0.0
    for j in range(N_ROTORS):
        f, m = _rotor_fm(p, model, j, pwm[j], omega_out)
        f_sum += f
        m_sum = m_sum - m if j % 2 == 0 else m_sum + m
        if j == 0:
            f0 = f
        elif j == 1:
            f1 = f
        elif j == 2:
            f2 = f
        else:
            f3 = f
    d = p[P_D]
    wrench_out[0] = f_sum
    wrench_out[1] = d * (f3 - f1)
    wrench_out[2] = d * (f2 - f0)
    wrench_out[3] = m_sum


@njit(cache=True, error_model="numpy", _nrt=False, inline="always")
def _rotor_fm(p, model, j, pwm_j, omega_out):
    """Rotor ``j``'s thrust and drag moment at PWM ``pwm_j``; its speed into
    ``omega_out[j]``."""
    w2 = omega_sq_from_pwm(p, j, pwm_j)
    omega_out[j] = math.sqrt(w2)
    if model == ROTOR_OMEGA:
        return _r(p, j, R_KF) * w2, _r(p, j, R_KM) * w2
    return thrust_from_pwm_fit(p, j, pwm_j), moment_from_pwm_fit(p, j, pwm_j)


@njit(cache=True, error_model="numpy", _nrt=False)
def omega_bar(omega):
    """``Omega_bar = Omega1 - Omega2 + Omega3 - Omega4`` [rad/s] (Eq. omega_bar)."""
    return omega[0] - omega[1] + omega[2] - omega[3]


@njit(cache=True, error_model="numpy", _nrt=False)
def gyro_torque(p, omega, omega_b, out):
    """Rotor gyroscopic torque on the body (3,) [N m] at rotor speeds ``omega`` (4,):
    :func:`quadmanip.dynamics._kernels.rotor_gyro_torque` with ``Omega_bar`` of
    Eq. (omega_bar) (the integrator uses that same kernel)."""
    rotor_gyro_torque(p, omega_bar(omega), omega_b, out)


@njit(cache=True, error_model="numpy", _nrt=True)
def allocate(p, model, Einv, G_pwm_inv, A_pwm, wrench, pwm_out, produced_out):
    """Map a commanded wrench to saturated PWM per rotor (:func:`allocate_into`, the
    rotor speeds discarded)."""
    omega = np.empty(N_ROTORS)
    return allocate_into(p, model, Einv, G_pwm_inv, A_pwm, wrench, pwm_out, produced_out,
                         omega)


@njit(cache=True, error_model="numpy", _nrt=False)
def allocate_into(p, model, Einv, G_pwm_inv, A_pwm, wrench, pwm_out, produced_out,
                  omega_out):
    """Map a commanded wrench ``[T, tau1, tau2, tau3]`` to saturated PWM per rotor.

    * ``ROTOR_OMEGA``: ``Omega^2 = E^-1 wrench`` (Eq. control_matrix), each rotor's
      Omega^2 saturated to its range ``[a pwm_min + b, a pwm_max + b]`` (floored at
      0), then ``u = (Omega^2 - b) / a``;
    * ``ROTOR_PWM``: ``u = G^-1 (U - A)`` (Eq. ui_consig), saturated per rotor.

    ``produced_out`` (4,) is the wrench the rotors actually produce at ``pwm_out``
    (same rotor model), ``omega_out`` (4,) their speeds [rad/s].  Returns True when any
    rotor saturated.
    """
    sat = False
    for j in range(N_ROTORS):
        if model == ROTOR_OMEGA:
            w2 = 0.0
            for k in range(4):
                w2 += Einv[j, k] * wrench[k]
            u = (w2 - _r(p, j, R_B)) / _r(p, j, R_A)
        else:
            u = 0.0
            for k in range(4):
                u += G_pwm_inv[j, k] * (wrench[k] - A_pwm[k])
        uc = clip_pwm(p, j, u)
        if uc != u:
            sat = True
        pwm_out[j] = uc
    rotor_outputs(p, model, pwm_out, omega_out, produced_out)
    # also saturated where a fit was floored at zero (requested below what a rotor gives)
    for k in range(4):
        if abs(produced_out[k] - wrench[k]) > 1e-9 * (1.0 + abs(wrench[k])):
            sat = True
    return sat
