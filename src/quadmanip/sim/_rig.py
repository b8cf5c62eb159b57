"""The compiled loop of the test rigs (thesis Chapter 3, "Testing and Results").

Plant: the quadrotor alone (the arm is absent: the thesis tests the identified
quadrotor on the rigs before the manipulator exists, Chapter 4) on a pivot
through its centre of mass that leaves one rotation free -- about body x (roll
rig), body y (pitch rig) or inertial z (yaw rig: bearing).  With the other two
angles locked at 0 the free angle's rate is the body rate about the same axis
(``phi_dot = p`` at ``theta = 0``; ``theta_dot = q`` at ``phi = 0``;
``psi_dot = r`` at ``phi = theta = 0``), and Euler's equations about a principal
axis through the CoM reduce exactly to

    I_axis omega_dot = tau_axis - c omega

(the product-of-inertia and rotor-gyroscopic terms act only about the locked
axes, where the pivot takes them; gravity and thrust act through the pivot).
``c`` is the pivot's viscous friction (``rig_setup.damping``).  The torque is held
over each control period (zero-order hold), so each step is integrated exactly.

Per control sample (as :mod:`quadmanip.sim._loop`): sensors/estimation ->
reference (steps) -> attitude FBL PID (:func:`quadmanip.control.attitude.attitude_fbl_step`)
-> allocation (all four rotors, the collective thrust held) -> log -> plant -> guard.
Only the free axis's loop acts: the locked axes' torques are set to zero before
allocation (the thesis tests one controller per rig).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..allocation._kernels import allocate, rotor_outputs
from ..control.attitude import AR_POS, AR_SIZE, attitude_fbl_step
from ..signals import STATUS_COMMAND, STATUS_OK
from ..state import IPHI, XV
from ._loop import _guard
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

# rig memory layout (carried between chunks)
R_TAU = 0  #: torque about the free axis held over the last period [N m]
R_SIZE = 1


@njit(cache=True)
def rig_advance(x, axis, inertia, damping, tau, h):
    """Advance the free angle ``x[IPHI + axis]`` and its rate by ``h`` [s] under a
    constant torque ``tau`` (exact solution of ``I w' = tau - c w``)."""
    ia = IPHI + axis
    w = x[XV + ia]
    if damping > 0.0:
        k = damping / inertia
        w_inf = tau / damping
        e = math.exp(-k * h)
        x[ia] += w_inf * h + (w - w_inf) * (1.0 - e) / k
        x[XV + ia] = w_inf + (w - w_inf) * e
    else:
        a = tau / inertia
        x[ia] += w * h + 0.5 * a * h * h
        x[XV + ia] = w + a * h


@njit(cache=True)
def run_rig_chunk(k0, k1, axis, x, mem, cstate, omega_r, p, rotor_model, Einv, G_pwm_inv,
                  A_pwm, cparams, sp_t, sp_angle, inertia, damping, Tc, n_sub, guard, sspec,
                  sst, noise, rec, ng, log):
    """Simulate rig samples ``k0 .. k1 - 1``; returns ``(status, k, variable)``.

    ``axis`` 0, 1, 2: roll, pitch, yaw.  ``sp_t``/``sp_angle``: the setpoint steps.
    Other arguments as :func:`quadmanip.sim._loop.run_chunk`.
    """
    dt = Tc / n_sub
    meas = np.empty(20)
    ref = np.zeros(AR_SIZE)
    cmd = np.empty(4)
    pwm = np.empty(4)
    wrench = np.empty(4)
    vdot = np.zeros(8)
    ia = IPHI + axis
    n_sp = sp_t.shape[0]
    for k in range(k0, k1):
        t = k * Tc
        # 1. sensors / estimation (the pivot is at the CoM: no linear acceleration)
        if sst is not None:
            if imu_due(sst, t):
                vdot[ia] = (mem[R_TAU] - damping * x[XV + ia]) / inertia
            sense_step(t, x[:8], x[8:], vdot, sspec, sst, noise, rec, ng)
            estimate_into(sst, x[:8], x[8:], meas)
        else:
            for i in range(16):
                meas[i] = x[i]
        for i in range(4):
            meas[16 + i] = omega_r[i]
        # 2. reference: the last setpoint at or before t
        j = 0
        while j + 1 < n_sp and sp_t[j + 1] <= t + 1e-9 * Tc:
            j += 1
        ref[AR_POS + axis] = sp_angle[j]
        # 3. control (the locked axes' loops do not act)
        attitude_fbl_step(cparams, cstate, p, t, meas, ref, cmd)
        for i in range(4):
            if not math.isfinite(cmd[i]):
                return STATUS_COMMAND, k, i
        for i in range(3):
            if i != axis:
                cmd[1 + i] = 0.0
        # 4. allocation
        sat_r = allocate(p, rotor_model, Einv, G_pwm_inv, A_pwm, cmd, pwm, wrench)
        rotor_outputs(p, rotor_model, pwm, omega_r, wrench)
        tau = wrench[1 + axis]
        # 5. log
        row = log[k]
        row[L_T] = t
        for i in range(8):
            row[L_Q + i] = x[i]
            row[L_V + i] = x[8 + i]
            row[L_QD + i] = x[i] if i < 6 else math.nan
        for i in range(6, 8):
            row[L_Q + i] = math.nan
            row[L_V + i] = math.nan
        for i in range(3):
            row[L_QD + 3 + i] = ref[AR_POS + i]
        for i in range(6):
            row[L_EE + i] = math.nan
            row[L_EED + i] = math.nan
        row[L_EE_POS_ERR] = math.nan
        row[L_EE_ROT_ERR] = math.nan
        for i in range(4):
            row[L_PWM + i] = pwm[i]
            row[L_WRENCH + i] = wrench[i]
            row[L_OMEGA + i] = omega_r[i]
            row[L_CMD + i] = cmd[i]
        row[L_TJ] = 0.0
        row[L_TJ + 1] = 0.0
        row[L_CMD + 4] = 0.0
        row[L_CMD + 5] = 0.0
        row[L_PAYLOAD] = 0.0
        row[L_SAT_ROTOR] = 1.0 if sat_r else 0.0
        row[L_SAT_SERVO] = 0.0
        for i in range(6):
            row[L_EST + i] = meas[i]
            row[L_EST + 6 + i] = meas[8 + i]
        if sst is not None:
            for i in range(5):
                row[L_NSENS + i] = sst[ST_COUNT + (0 if i == 0 else i + 1)]
        else:
            for i in range(5):
                row[L_NSENS + i] = 0.0
        # 6. plant, torque held over the period; sensors read at the step instants
        mem[R_TAU] = tau
        for i_sub in range(n_sub):
            if sst is not None and i_sub > 0:
                ts = t + i_sub * dt
                if imu_due(sst, ts):
                    vdot[ia] = (tau - damping * x[XV + ia]) / inertia
                sense_step(ts, x[:8], x[8:], vdot, sspec, sst, noise, rec, ng)
            rig_advance(x, axis, inertia, damping, tau, dt)
        # 7. guard
        status, var = _guard(x, guard)
        if status != STATUS_OK:
            return status, k, var
    return STATUS_OK, k1 - 1, -1
