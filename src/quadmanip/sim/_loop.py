"""The compiled simulation loop: it only wires the stages, in this order, per sample.

At each control sample ``k`` (time ``t = k Tc``):

1. **events** — payload pick/place scheduled at or before ``t`` take effect (link
   2's mass, CoM and inertia change; velocities are continuous: thesis-notes);
2. **sensors / estimation** — the measurement: with sensors (``sst`` not None) the
   sensors due at
   ``t`` are read from the true state (the accelerometer from the true
   acceleration under the inputs held until ``t``) and the estimator runs
   (:mod:`quadmanip.sim._sensing`); the controller gets the estimate of the
   vehicle's state, the true joint angles and rates (servo feedback) and the
   rotor speeds at the last command.  Without it, the true state;
3. **trajectory** — the reference at ``t``;
4. **control** — :func:`quadmanip.control.dispatch.controller_step`;
5. **allocation** — wrench to PWM per rotor, saturated
   (:func:`quadmanip.allocation.allocate`); joint torques clipped to the servo
   limits;
6. **log** — the row of sample ``k`` (state, reference, applied inputs);
7. **dynamics** — ``n_sub`` RK4 steps with the inputs held (zero-order hold), the
   rotors' gyroscopic torque evaluated inside each stage; with sensors, those due
   at each intermediate step instant are read before its step;
8. **guard** — a non-finite or runaway state stops the run, naming the variable.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..allocation._kernels import allocate, omega_bar, rotor_outputs
from ..control.dispatch import controller_step
from ..dynamics._kernels import rk4_step, state_derivative
from ..kinematics._kernels import ee_pose_kernel, forward_kinematics_kernel, rotation_angle
from ..params.layout import P_TAU1_MAX, P_TAU2_MAX
from ..signals import (
    G_POS,
    G_RATE,
    G_SPEED,
    G_TILT,
    STATUS_COMMAND,
    STATUS_NONFINITE,
    STATUS_OK,
    STATUS_POSITION,
    STATUS_RATE,
    STATUS_SPEED,
    STATUS_TILT,
)
from ..trajectory import evaluate_piecewise
from ._sensing import ST_COUNT, estimate_into, imu_due, sense_step
from .columns import (
    L_CMD,
    L_EE,
    L_EE_POS_ERR,
    L_EE_ROT_ERR,
    L_EED,
    L_EST,
    L_NSENS,
    L_OMEGA,
    L_PAYLOAD,
    L_PWM,
    L_Q,
    L_QD,
    L_SAT_ROTOR,
    L_SAT_SERVO,
    L_T,
    L_TJ,
    L_V,
    L_WRENCH,
)

# loop memory layout (carried between chunks)
S_PAYLOAD = 0
S_NEXT_EVENT = 1
S_U = 2  #: inputs held over the last period (6): T, tau1..3, tau_j1, tau_j2
S_OBAR = S_U + 6  #: Omega_bar held over the last period [rad/s]
S_SIZE = S_OBAR + 1


@njit(cache=True)
def _clip(x, lim):
    return -lim if x < -lim else (lim if x > lim else x)


@njit(cache=True)
def _guard(x, guard):
    """Status and offending state index of ``x`` (16,)."""
    for i in range(x.shape[0]):
        if not math.isfinite(x[i]):
            return STATUS_NONFINITE, i
    for i in (3, 4):
        if abs(x[i]) > guard[G_TILT]:
            return STATUS_TILT, i
    for i in range(3):
        if abs(x[i]) > guard[G_POS]:
            return STATUS_POSITION, i
    for i in range(8, 11):
        if abs(x[i]) > guard[G_SPEED]:
            return STATUS_SPEED, i
    for i in range(11, 16):
        if abs(x[i]) > guard[G_RATE]:
            return STATUS_RATE, i
    return STATUS_OK, -1


@njit(cache=True)
def run_chunk(k0, k1, x, mem, cstate, omega_r, p_true, p_nom, rotor_model, Einv, G_pwm_inv,
              A_pwm, kind, cparams, breaks, coeffs, ev_t, ev_m, Tc, n_sub, guard, sspec, sst,
              noise, rec, ng, log):
    """Simulate control samples ``k0 .. k1 - 1``; returns ``(status, k, variable)``.

    Mutates ``x`` (16,) state, ``mem`` (S_SIZE,) payload, event index and held
    inputs, ``cstate`` controller memory, ``omega_r`` (4,) rotor speeds, ``sst``
    the sensing state, and writes rows ``k0 .. k`` of ``log``.
    On a guard failure at sample ``k`` the row ``k`` holds the last good state and
    ``x`` the offending one.  ``sspec``, ``sst``, ``noise``, ``rec``, ``ng``: see
    :func:`quadmanip.sim._sensing.sense_step`; all None for a true-state run -- numba
    then prunes the sensing branches at compile time, so that specialisation never
    compiles the sensors and the estimator.
    """
    dt = Tc / n_sub
    meas = np.empty(20)
    ref = np.empty(18)
    cmd = np.empty(8)
    pwm = np.empty(4)
    wrench = np.empty(4)
    u = mem[S_U:S_U + 6]
    xn = np.empty(16)
    qd = np.empty(8)
    T_ee = np.empty((4, 4))
    T_eed = np.empty((4, 4))
    xdot = np.zeros(16)
    tau1_max = p_true[P_TAU1_MAX]
    tau2_max = p_true[P_TAU2_MAX]
    n_ev = ev_t.shape[0]
    for k in range(k0, k1):
        t = k * Tc
        # 1. events
        while mem[S_NEXT_EVENT] < n_ev and ev_t[int(mem[S_NEXT_EVENT])] <= t + 1e-9 * Tc:
            mem[S_PAYLOAD] = ev_m[int(mem[S_NEXT_EVENT])]
            mem[S_NEXT_EVENT] += 1
        mp = mem[S_PAYLOAD]
        # 2. measurement: the estimate from the sensors, or the true state
        if sst is not None:
            if imu_due(sst, t):
                # the specific force under the inputs held until t
                state_derivative(p_true, x, u, mp, mem[S_OBAR], xdot)
            sense_step(t, x[:8], x[8:], xdot[8:], sspec, sst, noise, rec, ng)
            estimate_into(sst, x[:8], x[8:], meas)
        else:
            for i in range(16):
                meas[i] = x[i]
        for i in range(4):
            meas[16 + i] = omega_r[i]
        # 3. reference
        evaluate_piecewise(breaks, coeffs, t, ref)
        # 4. control
        controller_step(kind, cparams, cstate, p_nom, t, meas, ref, cmd)
        for i in range(8):
            if not math.isfinite(cmd[i]):
                return STATUS_COMMAND, k, i
        # 5. allocation and servo limits
        sat_r = allocate(p_true, rotor_model, Einv, G_pwm_inv, A_pwm, cmd[:4], pwm, wrench)
        rotor_outputs(p_true, rotor_model, pwm, omega_r, wrench)
        tj1 = _clip(cmd[4], tau1_max)
        tj2 = _clip(cmd[5], tau2_max)
        sat_s = tj1 != cmd[4] or tj2 != cmd[5]
        # 6. log
        row = log[k]
        row[L_T] = t
        for i in range(8):
            row[L_Q + i] = x[i]
            row[L_V + i] = x[8 + i]
        # desired configuration: the plan with the controller's phi_d, theta_d
        row[L_QD + 0] = ref[0]
        row[L_QD + 1] = ref[1]
        row[L_QD + 2] = ref[2]
        row[L_QD + 3] = cmd[6]
        row[L_QD + 4] = cmd[7]
        row[L_QD + 5] = ref[3]
        row[L_QD + 6] = ref[4]
        row[L_QD + 7] = ref[5]
        ee_pose_kernel(p_true, x[:8], row[L_EE:L_EE + 6])
        # desired end effector: the planned (level) configuration, as inverse kinematics
        qd[0], qd[1], qd[2] = ref[0], ref[1], ref[2]
        qd[3], qd[4], qd[5] = 0.0, 0.0, ref[3]
        qd[6], qd[7] = ref[4], ref[5]
        ee_pose_kernel(p_true, qd, row[L_EED:L_EED + 6])
        forward_kinematics_kernel(p_true, x[:8], T_ee)
        forward_kinematics_kernel(p_true, qd, T_eed)
        row[L_EE_POS_ERR] = math.sqrt((T_ee[0, 3] - T_eed[0, 3]) ** 2
                                      + (T_ee[1, 3] - T_eed[1, 3]) ** 2
                                      + (T_ee[2, 3] - T_eed[2, 3]) ** 2)
        row[L_EE_ROT_ERR] = rotation_angle(T_ee[:3, :3], T_eed[:3, :3])
        for i in range(4):
            row[L_PWM + i] = pwm[i]
            row[L_WRENCH + i] = wrench[i]
            row[L_OMEGA + i] = omega_r[i]
        row[L_TJ] = tj1
        row[L_TJ + 1] = tj2
        for i in range(6):
            row[L_CMD + i] = cmd[i]
        row[L_PAYLOAD] = mp
        for i in range(6):
            row[L_EST + i] = meas[i]
            row[L_EST + 6 + i] = meas[8 + i]
        # cumulative readings: IMU (gyro), mag, baro, sonar, GPS
        if sst is not None:
            for i in range(5):
                row[L_NSENS + i] = sst[ST_COUNT + (0 if i == 0 else i + 1)]
        else:
            for i in range(5):
                row[L_NSENS + i] = 0.0
        row[L_SAT_ROTOR] = 1.0 if sat_r else 0.0
        row[L_SAT_SERVO] = 1.0 if sat_s else 0.0
        # 7. dynamics, inputs held over the control period
        for i in range(4):
            u[i] = wrench[i]
        u[4] = tj1
        u[5] = tj2
        ob = omega_bar(omega_r)
        mem[S_OBAR] = ob
        for i_sub in range(n_sub):
            if sst is not None and i_sub > 0:
                ts = t + i_sub * dt
                if imu_due(sst, ts):
                    state_derivative(p_true, x, u, mp, ob, xdot)
                sense_step(ts, x[:8], x[8:], xdot[8:], sspec, sst, noise, rec, ng)
            rk4_step(p_true, x, u, mp, ob, dt, xn)
            for i in range(16):
                x[i] = xn[i]
        # 8. guard
        status, var = _guard(x, guard)
        if status != STATUS_OK:
            return status, k, var
    return STATUS_OK, k1 - 1, -1
