"""Compiled kinematics kernels (numba, flat float64 arrays).

Rotations are ZYX (roll-pitch-yaw): ``R = Rz(psi) Ry(theta) Rx(phi)``, for the body
(thesis Eq. rot_mat is the transpose, ``R^B_I``) and, by the project's decision
(thesis-notes), for the end effector too.

Arm frames follow the thesis's DH table (Table D_H):

* ``A^B_0 = Rz(-pi/2) Tz(-L0) Rx(-pi/2)``: frame {0} at joint 1, ``z0 = x_B``;
* ``A^0_1 = Rz(theta1) Tx(L1) Rx(pi/2)``: frame {1} at joint 2, at link 1's far end;
* ``A^1_2 = Rz(theta2) Tx(L2)``: frame {2} at link 2's tip (the end effector).

The thesis writes ``A^I_B = R^I_B transl(X, Y, Z)``; that order is wrong (it rotates
the translation). Decision (thesis-notes): ``T^I_B = [R_IB p; 0 1]``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..params.layout import P_L0, P_L1, P_L2
from ..rotations import rot_zyx  # noqa: F401  (re-exported: the one ZYX rotation)

#: |sin(theta1)| below this is a singular inverse-kinematics case (2 or 3).
IK_SINGULAR_TOL = 1e-9


@njit(cache=True, error_model="numpy", _nrt=False)
def euler_zyx(R: np.ndarray, out: np.ndarray) -> None:
    """ZYX Euler angles ``(phi, theta, psi)`` of rotation ``R`` into ``out`` (3,).

    ``theta`` is in [-pi/2, pi/2].  At the gimbal singularity (``|r31| = 1``) roll
    and yaw are not separable: ``phi = 0`` and the whole heading goes to ``psi``.
    """
    r31 = R[2, 0]
    if r31 > 1.0:
        r31 = 1.0
    elif r31 < -1.0:
        r31 = -1.0
    theta = -math.asin(r31)
    if abs(r31) < 1.0 - 1e-12:
        out[0] = math.atan2(R[2, 1], R[2, 2])
        out[1] = theta
        out[2] = math.atan2(R[1, 0], R[0, 0])
    else:
        out[0] = 0.0
        out[1] = theta
        out[2] = math.atan2(-R[0, 1], R[1, 1])


@njit(cache=True, error_model="numpy", _nrt=False, inline="always")
def euler_rates(phi: float, theta: float, omega_b: np.ndarray, out: np.ndarray) -> None:
    """ZYX Euler-angle rates from the body angular velocity: ``eta_dot = W(phi, theta) omega_b``.

    Inverse of the thesis's Eq. (jac), ``nu_2 = J_v eta_dot``; singular at
    ``theta = +-pi/2``.
    """
    cf, sf = math.cos(phi), math.sin(phi)
    ct = math.cos(theta)
    tt = math.tan(theta)
    p, q, r = omega_b[0], omega_b[1], omega_b[2]
    out[0] = p + (sf * q + cf * r) * tt
    out[1] = cf * q - sf * r
    out[2] = (sf * q + cf * r) / ct


@njit(cache=True, error_model="numpy", _nrt=False)
def arm_frames(p: np.ndarray, th1: float, th2: float, R_b1: np.ndarray, o1_b: np.ndarray,
               R_b2: np.ndarray, o2_b: np.ndarray) -> None:
    """Frames {1} and {2} of the arm in the body frame {B}.

    Writes the rotations ``R_b1``, ``R_b2`` (3, 3) and the origins ``o1_b`` (joint 2)
    and ``o2_b`` (end effector) (3,), from the DH matrices A^B_0 A^0_1 A^1_2.
    """
    L0, L1, L2 = p[P_L0], p[P_L1], p[P_L2]
    c1, s1 = math.cos(th1), math.sin(th1)
    c2, s2 = math.cos(th2), math.sin(th2)
    # R_B0 = [[0,0,1],[-1,0,0],[0,-1,0]];  R_01 = [[c1,0,s1],[s1,0,-c1],[0,1,0]]
    # R_B1 = R_B0 R_01 = [[0,1,0],[-c1,0,-s1],[-s1,0,c1]]
    R_b1[0, 0] = 0.0
    R_b1[0, 1] = 1.0
    R_b1[0, 2] = 0.0
    R_b1[1, 0] = -c1
    R_b1[1, 1] = 0.0
    R_b1[1, 2] = -s1
    R_b1[2, 0] = -s1
    R_b1[2, 1] = 0.0
    R_b1[2, 2] = c1
    o1_b[0] = 0.0
    o1_b[1] = -L1 * c1
    o1_b[2] = -L0 - L1 * s1
    # R_12 = [[c2,-s2,0],[s2,c2,0],[0,0,1]]; R_B2 = R_B1 R_12
    R_b2[0, 0] = s2
    R_b2[0, 1] = c2
    R_b2[0, 2] = 0.0
    R_b2[1, 0] = -c1 * c2
    R_b2[1, 1] = c1 * s2
    R_b2[1, 2] = -s1
    R_b2[2, 0] = -s1 * c2
    R_b2[2, 1] = s1 * s2
    R_b2[2, 2] = c1
    o2_b[0] = o1_b[0] + L2 * R_b2[0, 0]
    o2_b[1] = o1_b[1] + L2 * R_b2[1, 0]
    o2_b[2] = o1_b[2] + L2 * R_b2[2, 0]


@njit(cache=True, error_model="numpy", _nrt=True)
def forward_kinematics_kernel(p: np.ndarray, q: np.ndarray, T: np.ndarray) -> None:
    """Homogeneous transform ``T^I_2`` (4, 4) of the end-effector frame {2} into ``T``.

    Full body rotation (thesis-notes: not only phi = theta = 0):
    ``T^I_2 = [R_IB p_I; 0 1] A^B_0 A^0_1 A^1_2``.
    """
    forward_kinematics_into(p, q, T, np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3)),
                            np.empty(3), np.empty(3))


@njit(cache=True, error_model="numpy", _nrt=False)
def forward_kinematics_into(p: np.ndarray, q: np.ndarray, T: np.ndarray, R_ib: np.ndarray,
                            R_b1: np.ndarray, R_b2: np.ndarray, o1: np.ndarray,
                            o2: np.ndarray) -> None:
    """:func:`forward_kinematics_kernel` with its scratch passed in (``R_ib``, ``R_b1``,
    ``R_b2`` (3, 3), ``o1``, ``o2`` (3,)): a caller evaluating it every step allocates
    nothing (five small arrays were ~0.1 us of each call, measured in the gym step)."""
    rot_zyx(q[3], q[4], q[5], R_ib)
    arm_frames(p, q[6], q[7], R_b1, o1, R_b2, o2)
    for i in range(3):
        for j in range(3):
            s = 0.0
            for k in range(3):
                s += R_ib[i, k] * R_b2[k, j]
            T[i, j] = s
        s = q[i]
        for k in range(3):
            s += R_ib[i, k] * o2[k]
        T[i, 3] = s
        T[3, i] = 0.0
    T[3, 3] = 1.0


@njit(cache=True, error_model="numpy", _nrt=True)
def ee_pose_kernel(p: np.ndarray, q: np.ndarray, out: np.ndarray) -> None:
    """End-effector pose ``[x, y, z, phi, theta, psi]`` (inertial position, ZYX angles)."""
    T = np.empty((4, 4))
    forward_kinematics_kernel(p, q, T)
    ang = np.empty(3)
    euler_zyx(T[:3, :3], ang)
    out[0] = T[0, 3]
    out[1] = T[1, 3]
    out[2] = T[2, 3]
    out[3] = ang[0]
    out[4] = ang[1]
    out[5] = ang[2]


@njit(cache=True, error_model="numpy", _nrt=False, inline="always")
def _ata(Ra, Rb, i, j):
    """Entry ``(i, j)`` of ``Ra^T Rb``."""
    s = 0.0
    for k in range(3):
        s += Ra[k, i] * Rb[k, j]
    return s


@njit(cache=True, error_model="numpy", _nrt=False)
def rotation_angle(Ra: np.ndarray, Rb: np.ndarray) -> float:
    """Angle [rad] of the rotation between frames ``Ra`` and ``Rb``: ``|log(Ra^T Rb)|``.

    The project measures orientation errors this way (thesis-notes: the hanging arm
    sits exactly on the ZYX singularity, so Euler differences mislead).  Computed as
    ``atan2(|vee(E - E^T)| / 2, (tr E - 1) / 2)`` with ``E = Ra^T Rb``, accurate for
    small angles too (``acos`` of the trace loses everything below ~1e-8 rad).
    """
    # the entries of E that are used, each summed as the loop over k did (no scratch
    # array: this runs per sample in the summary's pass, and an array is a malloc and a
    # free each time)
    tr = _ata(Ra, Rb, 0, 0) + _ata(Ra, Rb, 1, 1) + _ata(Ra, Rb, 2, 2)
    wx = _ata(Ra, Rb, 2, 1) - _ata(Ra, Rb, 1, 2)
    wy = _ata(Ra, Rb, 0, 2) - _ata(Ra, Rb, 2, 0)
    wz = _ata(Ra, Rb, 1, 0) - _ata(Ra, Rb, 0, 1)
    return math.atan2(0.5 * math.sqrt(wx * wx + wy * wy + wz * wz), 0.5 * (tr - 1.0))
