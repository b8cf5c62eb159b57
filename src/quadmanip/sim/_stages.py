"""The loop's stage kernels that are not another package's (events, measurement,
actuation, integration with sensing, guard).  Each takes the bundles it needs; the
order they run in is :func:`quadmanip.sim._loop.run_chunk`."""

from __future__ import annotations

import math

from numba import njit

from ..allocation._kernels import allocate_into, omega_bar
from ..params.layout import N_ROTORS, P_TAU1_MAX, P_TAU2_MAX
from ..signals import (
    A_PWM,
    A_SAT_ROTOR,
    A_SAT_SERVO,
    A_U,
    C_SIZE,
    C_U,
    G_POS,
    G_RATE,
    G_SPEED,
    G_TILT,
    LM_ACT,
    LM_NEXT_EVENT,
    LM_OMEGA,
    LM_OMEGA_BAR,
    LM_PAYLOAD,
    LM_U,
    M_OMEGA,
    STATUS_NONFINITE,
    STATUS_OK,
    STATUS_POSITION,
    STATUS_RATE,
    STATUS_SPEED,
    STATUS_TILT,
)
from ..state import IPHI, ITHETA, IX, IZ, NQ, NU, NX, UJ1, UJ2, UT, UTAU3, XV
from ._sensing import estimate_into, imu_due, sense_step
from .plants import plant_accel, plant_advance

#: Tolerance of "at or before t" for scheduled events, in control periods.
EVENT_TOL = 1e-9


@njit(cache=True, error_model="numpy", _nrt=False, inline="always")
def apply_events(events, mem, t, Tc):
    """Payload picks/places scheduled at or before ``t`` take effect; returns the mass."""
    ev_t, ev_m = events
    n_ev = ev_t.shape[0]
    while mem[LM_NEXT_EVENT] < n_ev and ev_t[int(mem[LM_NEXT_EVENT])] <= t + EVENT_TOL * Tc:
        mem[LM_PAYLOAD] = ev_m[int(mem[LM_NEXT_EVENT])]
        mem[LM_NEXT_EVENT] += 1
    return mem[LM_PAYLOAD]


@njit(cache=True, error_model="numpy", _nrt=False, inline="always")
def measure(pk, plant, sensing, mem, mp, t, xdot, meas):
    """The controller's view: the estimate from the sensors due at ``t`` (the
    accelerometer under the inputs held until ``t``), or the true state; then the
    rotor speeds at the last command."""
    _p, _pc, x = plant
    if sensing is not None:
        sspec, sst, noise, rec, ng = sensing
        if imu_due(sst, t):
            plant_accel(pk, plant, mem[LM_U:LM_U + NU], mp, mem[LM_OMEGA_BAR], xdot)
        sense_step(t, x[:NQ], x[XV:], xdot[XV:], sspec, sst, noise, rec, ng)
        estimate_into(sst, x[:NQ], x[XV:], meas)
    else:
        for i in range(NX):
            meas[i] = x[i]
    for i in range(N_ROTORS):
        meas[M_OMEGA + i] = mem[LM_OMEGA + i]


@njit(cache=True, error_model="numpy", _nrt=False, inline="always")
def first_nonfinite(cmd):
    """Index of the first non-finite command entry, or -1."""
    for i in range(C_SIZE):
        if not math.isfinite(cmd[i]):
            return i
    return -1


@njit(cache=True, error_model="numpy", _nrt=False, inline="always")
def _clip(x, lim):
    return -lim if x < -lim else (lim if x > lim else x)


@njit(cache=True, error_model="numpy", _nrt=False, inline="always")
def actuate(alloc, p, cmd, mem):
    """Wrench to saturated PWM per rotor, the rotors' wrench and speeds at it
    (:func:`quadmanip.allocation.allocate`), joint torques clipped to the servo
    limits: the actuation (``mem[LM_ACT:]``) held over the next period."""
    model, Einv, G_pwm_inv, A_pwm = alloc
    act = mem[LM_ACT:]
    pwm = act[A_PWM:A_PWM + N_ROTORS]
    wrench = act[A_U + UT:A_U + UTAU3 + 1]
    omega = mem[LM_OMEGA:LM_OMEGA + N_ROTORS]
    # the rotors' wrench and speeds at the PWM come with the allocation (computing them
    # again here cost a second rotor evaluation per sample)
    sat_r = allocate_into(p, model, Einv, G_pwm_inv, A_pwm, cmd[C_U + UT:C_U + UTAU3 + 1],
                          pwm, wrench, omega)
    tj1 = _clip(cmd[C_U + UJ1], p[P_TAU1_MAX])
    tj2 = _clip(cmd[C_U + UJ2], p[P_TAU2_MAX])
    act[A_U + UJ1] = tj1
    act[A_U + UJ2] = tj2
    act[A_SAT_ROTOR] = 1.0 if sat_r else 0.0
    act[A_SAT_SERVO] = 1.0 if (tj1 != cmd[C_U + UJ1] or tj2 != cmd[C_U + UJ2]) else 0.0
    mem[LM_OMEGA_BAR] = omega_bar(omega)


@njit(cache=True, error_model="numpy", _nrt=False, inline="always")
def integrate(pk, plant, sensing, mem, mp, t, dt, n_sub, xdot, xn):
    """``n_sub`` plant steps of ``dt`` with the actuation held (zero-order hold); with
    sensors, those due at each intermediate step instant are read before its step."""
    _p, _pc, x = plant
    u = mem[LM_U:LM_U + NU]
    ob = mem[LM_OMEGA_BAR]
    for i_sub in range(n_sub):
        if sensing is not None and i_sub > 0:
            sspec, sst, noise, rec, ng = sensing
            ts = t + i_sub * dt
            if imu_due(sst, ts):
                plant_accel(pk, plant, u, mp, ob, xdot)
            sense_step(ts, x[:NQ], x[XV:], xdot[XV:], sspec, sst, noise, rec, ng)
        plant_advance(pk, plant, u, mp, ob, dt, xn)
        for i in range(NX):
            x[i] = xn[i]


@njit(cache=True, error_model="numpy", _nrt=False, inline="always")
def guard_check(x, guard):
    """Status and offending state index of ``x`` (NX,)."""
    for i in range(NX):
        if not math.isfinite(x[i]):
            return STATUS_NONFINITE, i
    for i in (IPHI, ITHETA):
        if abs(x[i]) > guard[G_TILT]:
            return STATUS_TILT, i
    for i in range(IX, IZ + 1):
        if abs(x[i]) > guard[G_POS]:
            return STATUS_POSITION, i
    for i in range(XV + IX, XV + IZ + 1):
        if abs(x[i]) > guard[G_SPEED]:
            return STATUS_SPEED, i
    for i in range(XV + IPHI, NX):
        if abs(x[i]) > guard[G_RATE]:
            return STATUS_RATE, i
    return STATUS_OK, -1
