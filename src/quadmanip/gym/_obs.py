"""The observation kernel and the physical action map of the gym environments.

One compiled pass per environment step writes the observation (layout
:func:`observation_layout`) from the plant state, the parameter vector and the
mission's reference plan; the end-effector orientation error is a rotation vector
(the log map of ``R_ee^T R_ee_d``), free of the ZYX singularity the hanging arm sits
on (thesis-notes).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numba import njit

from ..allocation import rotor_wrench
from ..kinematics._kernels import forward_kinematics_into, rot_zyx
from ..params import SystemParams
from ..params.layout import (
    P_TAU1_MAX,
    P_TAU2_MAX,
    P_TH1_MAX,
    P_TH1_MIN,
    P_TH2_MAX,
    P_TH2_MIN,
    R_PWM_MAX,
    R_PWM_MIN,
    params_array,
    rotor_index,
)
from ..signals import (
    NRV,
    REF_POS,
    REF_SIZE,
    RV_PSI,
    RV_TH1,
    RV_TH2,
    RV_X,
    RV_Y,
    RV_Z,
    Layout,
    chain,
)
from ..state import IPHI, IPSI, ITH1, ITH2, ITHETA, IX, IY, IZ, NQ, NU, XV
from ..trajectory import evaluate_piecewise

__all__ = ["OBS_WORK", "ActionLimits", "observation_layout", "observe"]


def observation_layout(n_ahead: int) -> Layout:
    """The observation's named slices, sizes derived (``n_ahead`` look-ahead times)."""
    return chain("observation", [
        ("position", 3),        # body CoM X, Y, Z in {I} [m]
        ("attitude_6d", 6),     # first two columns of R_IB (6-D rotation representation)
        ("velocity", 3),        # inertial velocity of the CoM [m/s]
        ("omega_b", 3),         # body angular velocity in {B} [rad/s]
        ("joints", 2),          # theta1, theta2 [rad]
        ("joint_rates", 2),     # [rad/s]
        ("ee_pos_err", 3),      # p_ee_d - p_ee in {I} [m]
        ("ee_rot_err", 3),      # rotation vector of R_ee^T R_ee_d, in {ee} [rad]
        ("ref_ahead", NRV * n_ahead),  # per look-ahead: X,Y,Z - body, psi (wrapped), joints
    ])


@njit(cache=True, error_model="numpy")
def _wrap(a):
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@njit(cache=True, error_model="numpy")
def _rotvec(E, out):
    """Rotation vector (log map) of the rotation matrix ``E`` into ``out`` (3,)."""
    w0 = 0.5 * (E[2, 1] - E[1, 2])
    w1 = 0.5 * (E[0, 2] - E[2, 0])
    w2 = 0.5 * (E[1, 0] - E[0, 1])
    s = math.sqrt(w0 * w0 + w1 * w1 + w2 * w2)
    c = 0.5 * (E[0, 0] + E[1, 1] + E[2, 2] - 1.0)
    a = math.atan2(s, c)
    if s > 1e-7:
        f = a / s
        out[0], out[1], out[2] = f * w0, f * w1, f * w2
    elif c > 0.0:  # near identity: a ~ s
        out[0], out[1], out[2] = w0, w1, w2
    else:  # near pi: the axis from the diagonal of (E + I) / 2
        for i in range(3):
            out[i] = a * math.sqrt(max(0.0, 0.5 * (E[i, i] + 1.0)))
        # signs of the axis from the off-diagonal terms (relative to the largest entry)
        k = 0
        for i in range(3):
            if out[i] > out[k]:
                k = i
        for i in range(3):
            if i != k and E[k, i] + E[i, k] < 0.0:
                out[i] = -out[i]


#: Scratch of :func:`observe` (float64 entries): R_IB, the two arm rotations and
#: origins of the forward kinematics, T, T_d, E, the rotation vector, the reference and
#: the desired configuration.  Passed in, so a step allocates nothing (the 17 small
#: arrays it allocated were ~0.35 us of a ~0.8 us observation, measured).
OBS_WORK = 9 + 9 + 9 + 3 + 3 + 16 + 16 + 9 + 3 + REF_SIZE + NQ


@njit(cache=True, error_model="numpy")
def observe(p, x, breaks, coeffs, t, horizons, off, out, work):
    """Write the observation of state ``x`` at time ``t`` into ``out`` (float64).

    ``off`` the offsets of the layout's fields in declaration order, ``horizons`` the
    look-ahead times [s]; the reference is the plan ``(breaks, coeffs)``; ``work``
    (:data:`OBS_WORK`,) scratch.  Returns ``(|ee_pos_err|, |ee_rot_err|)``.
    """
    R = work[0:9].reshape((3, 3))
    Rb1 = work[9:18].reshape((3, 3))
    Rb2 = work[18:27].reshape((3, 3))
    o1 = work[27:30]
    o2 = work[30:33]
    T = work[33:49].reshape((4, 4))
    Td = work[49:65].reshape((4, 4))
    E = work[65:74].reshape((3, 3))
    rv = work[74:77]
    ref = work[77:77 + REF_SIZE]
    qd = work[77 + REF_SIZE:77 + REF_SIZE + NQ]
    rot_zyx(x[IPHI], x[ITHETA], x[IPSI], R)
    o_pos, o_att, o_vel, o_om, o_j, o_jr, o_ep, o_er, o_ra = (
        off[0], off[1], off[2], off[3], off[4], off[5], off[6], off[7], off[8])
    for i in range(3):
        out[o_pos + i] = x[IX + i]
        out[o_att + i] = R[i, 0]
        out[o_att + 3 + i] = R[i, 1]
        out[o_vel + i] = x[XV + IX + i]
        out[o_om + i] = x[XV + IPHI + i]
    out[o_j] = x[ITH1]
    out[o_j + 1] = x[ITH2]
    out[o_jr] = x[XV + ITH1]
    out[o_jr + 1] = x[XV + ITH2]
    ref[:] = 0.0
    evaluate_piecewise(breaks, coeffs, t, ref)
    qd[:] = 0.0
    qd[IX] = ref[REF_POS + RV_X]
    qd[IY] = ref[REF_POS + RV_Y]
    qd[IZ] = ref[REF_POS + RV_Z]
    qd[IPSI] = ref[REF_POS + RV_PSI]
    qd[ITH1] = ref[REF_POS + RV_TH1]
    qd[ITH2] = ref[REF_POS + RV_TH2]
    forward_kinematics_into(p, x[:NQ], T, R, Rb1, Rb2, o1, o2)
    forward_kinematics_into(p, qd, Td, R, Rb1, Rb2, o1, o2)
    ep = 0.0
    for i in range(3):
        e = Td[i, 3] - T[i, 3]
        out[o_ep + i] = e
        ep += e * e
    for i in range(3):
        for j in range(3):
            s = 0.0
            for k in range(3):
                s += T[k, i] * Td[k, j]
            E[i, j] = s
    _rotvec(E, rv)
    for i in range(3):
        out[o_er + i] = rv[i]
    cur = (x[IX], x[IY], x[IZ], x[IPSI], x[ITH1], x[ITH2])
    for h in range(horizons.shape[0]):
        evaluate_piecewise(breaks, coeffs, t + horizons[h], ref)
        b = o_ra + NRV * h
        for v in range(NRV):
            d = ref[REF_POS + v] - cur[v]
            out[b + v] = _wrap(d) if v == RV_PSI else d
    return math.sqrt(ep), math.sqrt(rv[0] ** 2 + rv[1] ** 2 + rv[2] ** 2)


class ActionLimits:
    """The physical limits a normalised action maps to, from the parameter records.

    Attributes
    ----------
    thrust : (float, float)
        Collective thrust at every rotor's ``pwm_min`` and at every rotor's
        ``pwm_max`` [N] (:func:`quadmanip.allocation.rotor_wrench`).
    torque : numpy.ndarray (3,)
        Body-torque authority [N m]: the largest ``|tau_i|`` over the 16 corner PWM
        combinations (each rotor at its ``pwm_min`` or ``pwm_max``).
    joint_torque : numpy.ndarray (2,)
        Servo torque limits ``tau1_max``, ``tau2_max`` [N m].
    joints : numpy.ndarray (2, 2)
        Joint limits ``[[theta1_min, theta1_max], [theta2_min, theta2_max]]`` [rad].
    """

    def __init__(self, params: SystemParams, rotor_model: str = "omega") -> None:
        p = params_array(params)
        lo = np.array([p[rotor_index(j, R_PWM_MIN)] for j in range(4)])
        hi = np.array([p[rotor_index(j, R_PWM_MAX)] for j in range(4)])
        Ts, taus = [], []
        for corner in range(16):
            pwm = np.where([(corner >> j) & 1 for j in range(4)], hi, lo)
            w = rotor_wrench(params, pwm, rotor_model)[1]  # type: ignore[arg-type]
            Ts.append(w[0])
            taus.append(np.abs(w[1:4]))
        self.thrust = (float(min(Ts)), float(max(Ts)))
        self.torque = np.max(np.array(taus), axis=0)
        self.joint_torque = np.array([p[P_TAU1_MAX], p[P_TAU2_MAX]])
        self.joints = np.array([[p[P_TH1_MIN], p[P_TH1_MAX]], [p[P_TH2_MIN], p[P_TH2_MAX]]])

    def wrench(self, a: np.ndarray) -> np.ndarray:
        """Input ``u`` (NU,) of a normalised action ``a`` in ``[-1, 1]^6``: thrust over
        its range, torques over their authority, joint torques over the servo limits."""
        u = np.empty(NU)
        t0, t1 = self.thrust
        u[0] = t0 + 0.5 * (a[0] + 1.0) * (t1 - t0)
        u[1:4] = a[1:4] * self.torque
        u[4:6] = a[4:6] * self.joint_torque
        return u

    def scale(self) -> np.ndarray:
        """Half-range of each input (NU,): residual actions are ``a * scale * this``."""
        t0, t1 = self.thrust
        return np.concatenate([[0.5 * (t1 - t0)], self.torque, self.joint_torque])


def horizons_array(h: Sequence[float]) -> np.ndarray:
    """The look-ahead times as a float64 array."""
    return np.asarray(h, dtype=np.float64)
