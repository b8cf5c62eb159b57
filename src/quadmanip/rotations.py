"""Rotations, written once: the ZYX Euler matrix, the SO(3) exponential, quaternions
(numba kernels + vectorised wrappers).  Every stage uses these (kinematics, sensors,
estimation, the summaries); ``quadmanip.estimation.rotations`` re-exports them.

Conventions (shared with :mod:`quadmanip.state`):

* ``R_ib`` rotates body vectors into the inertial frame {I}: ``x_i = R_ib @ x_b``.
* ZYX Euler angles, ``R_ib = Rz(psi) @ Ry(theta) @ Rx(phi)``; the thesis writes the
  transpose ``R^B_I`` (Eq. ``rot_mat``).
* Quaternions are ``(w, x, y, z)``, Hamilton product, and represent the same
  body-to-inertial rotation as ``R_ib`` (``x_i = q * x_b * q^-1``).

The ``@njit`` kernels work on flat float64 arrays and write into ``out`` arguments
so that a compiled simulator loop allocates nothing per step.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .errors import InputError

__all__ = [
    "rot_zyx",
    "rot_zyx_batch",
    "so3_exp_coefficients",
    "to_body",
    "zyx_entries",
    "euler_from_matrix",
    "euler_to_quat",
    "matrix_from_euler",
    "matrix_from_quat",
    "quat_conj",
    "quat_from_matrix",
    "quat_mul",
    "so3_exp",
    "to_euler",
    "quat_multiply",
    "quat_inverse",
    "quat_to_matrix",
    "matrix_to_quat",
]


# --------------------------------------------------------------------------- kernels
@njit(cache=True, error_model="numpy", _nrt=False, inline="always")
def zyx_entries(phi: float, theta: float, psi: float):
    """The nine entries (row-major) of ``R_ib = Rz(psi) Ry(theta) Rx(phi)``: the one
    place the ZYX rotation is written (transpose of thesis Eq. rot_mat)."""
    cf = math.cos(phi)
    sf = math.sin(phi)
    ct = math.cos(theta)
    st = math.sin(theta)
    cp = math.cos(psi)
    sp = math.sin(psi)
    return (cp * ct, cp * st * sf - sp * cf, cp * st * cf + sp * sf,
            sp * ct, sp * st * sf + cp * cf, sp * st * cf - cp * sf,
            -st, ct * sf, ct * cf)


@njit(cache=True, error_model="numpy", _nrt=False)
def rot_zyx(phi: float, theta: float, psi: float, R: np.ndarray) -> None:
    """``R = R_ib = Rz(psi) Ry(theta) Rx(phi)`` (3, 3)."""
    e = zyx_entries(phi, theta, psi)
    R[0, 0], R[0, 1], R[0, 2] = e[0], e[1], e[2]
    R[1, 0], R[1, 1], R[1, 2] = e[3], e[4], e[5]
    R[2, 0], R[2, 1], R[2, 2] = e[6], e[7], e[8]


@njit(cache=True, error_model="numpy", _nrt=False)
def rot_zyx_batch(phi: np.ndarray, theta: np.ndarray, psi: np.ndarray,
                  out: np.ndarray) -> None:
    """``out[k] = rot_zyx(phi[k], theta[k], psi[k])``, ``out`` (n, 3, 3)."""
    for k in range(phi.shape[0]):
        rot_zyx(phi[k], theta[k], psi[k], out[k])


@njit(cache=True, error_model="numpy", _nrt=False, inline="always")
def to_body(phi: float, theta: float, psi: float, x: float, y: float, z: float):
    """``R_ib^T (x, y, z)``: an inertial vector in the body frame."""
    e = zyx_entries(phi, theta, psi)
    return (e[0] * x + e[3] * y + e[6] * z,
            e[1] * x + e[4] * y + e[7] * z,
            e[2] * x + e[5] * y + e[8] * z)


@njit(cache=True, error_model="numpy", _nrt=False, inline="always")
def so3_exp_coefficients(th2: float):
    """``(a, b)`` of ``exp([w]x) = I + a [w]x + b [w]x^2`` for ``th2 = |w|^2`` (Rodrigues:
    ``a = sin th / th``, ``b = (1 - cos th) / th^2``; Taylor series below 1e-4 rad,
    error < 1e-17)."""
    if th2 < 1e-8:
        return 1.0 - th2 / 6.0 + th2 * th2 / 120.0, 0.5 - th2 / 24.0 + th2 * th2 / 720.0
    th = math.sqrt(th2)
    return math.sin(th) / th, (1.0 - math.cos(th)) / th2


@njit(cache=True, error_model="numpy", _nrt=False)
def so3_exp(theta_b: np.ndarray, out: np.ndarray) -> None:
    """Exponential map of SO(3): ``out = exp([theta_b]x)`` (Rodrigues), ``out`` (3, 3).

    ``theta_b`` (3,) is a rotation vector [rad].  Exact for any angle; below
    1e-4 rad the coefficients use their Taylor series (error < 1e-17).
    """
    wx = theta_b[0]
    wy = theta_b[1]
    wz = theta_b[2]
    th2 = wx * wx + wy * wy + wz * wz
    a, b = so3_exp_coefficients(th2)
    # out = I + a K + b K^2, K = [theta]x, K^2 = theta theta^T - th2 I
    out[0, 0] = 1.0 + b * (wx * wx - th2)
    out[0, 1] = -a * wz + b * wx * wy
    out[0, 2] = a * wy + b * wx * wz
    out[1, 0] = a * wz + b * wx * wy
    out[1, 1] = 1.0 + b * (wy * wy - th2)
    out[1, 2] = -a * wx + b * wy * wz
    out[2, 0] = -a * wy + b * wx * wz
    out[2, 1] = a * wx + b * wy * wz
    out[2, 2] = 1.0 + b * (wz * wz - th2)


@njit(cache=True, error_model="numpy", _nrt=False)
def matrix_from_euler(phi: float, theta: float, psi: float, out: np.ndarray) -> None:
    """``out = R_ib = Rz(psi) Ry(theta) Rx(phi)`` (3, 3); transpose of thesis Eq. (rot_mat).
    (:func:`rot_zyx` under the estimation stage's name.)"""
    rot_zyx(phi, theta, psi, out)


@njit(cache=True, error_model="numpy", _nrt=False)
def euler_from_matrix(R: np.ndarray, out: np.ndarray) -> None:
    """ZYX angles ``out = (phi, theta, psi)`` of ``R_ib``; theta in [-pi/2, pi/2].

    At the singularity (|theta| = pi/2) phi is set to 0 and psi carries the rest.
    """
    s = -R[2, 0]
    if s > 1.0:
        s = 1.0
    elif s < -1.0:
        s = -1.0
    theta = math.asin(s)
    if abs(s) < 1.0 - 1e-12:
        out[0] = math.atan2(R[2, 1], R[2, 2])
        out[2] = math.atan2(R[1, 0], R[0, 0])
    else:
        out[0] = 0.0
        out[2] = math.atan2(-R[0, 1], R[1, 1])
    out[1] = theta


@njit(cache=True, error_model="numpy", _nrt=False)
def quat_from_matrix(R: np.ndarray, out: np.ndarray) -> None:
    """Unit quaternion ``out = (w, x, y, z)`` of a rotation matrix (Shepperd), ``w >= 0``."""
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    if tr > 0.0:
        s = 2.0 * math.sqrt(1.0 + tr)
        w = 0.25 * s
        x = (R[2, 1] - R[1, 2]) / s
        y = (R[0, 2] - R[2, 0]) / s
        z = (R[1, 0] - R[0, 1]) / s
    elif R[0, 0] > R[1, 1] and R[0, 0] > R[2, 2]:
        s = 2.0 * math.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2])
        w = (R[2, 1] - R[1, 2]) / s
        x = 0.25 * s
        y = (R[0, 1] + R[1, 0]) / s
        z = (R[0, 2] + R[2, 0]) / s
    elif R[1, 1] > R[2, 2]:
        s = 2.0 * math.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2])
        w = (R[0, 2] - R[2, 0]) / s
        x = (R[0, 1] + R[1, 0]) / s
        y = 0.25 * s
        z = (R[1, 2] + R[2, 1]) / s
    else:
        s = 2.0 * math.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1])
        w = (R[1, 0] - R[0, 1]) / s
        x = (R[0, 2] + R[2, 0]) / s
        y = (R[1, 2] + R[2, 1]) / s
        z = 0.25 * s
    n = math.sqrt(w * w + x * x + y * y + z * z)
    if w < 0.0:
        n = -n
    out[0] = w / n
    out[1] = x / n
    out[2] = y / n
    out[3] = z / n


@njit(cache=True, error_model="numpy", _nrt=False)
def matrix_from_quat(q: np.ndarray, out: np.ndarray) -> None:
    """Rotation matrix ``out`` (3, 3) of a quaternion ``q = (w, x, y, z)`` (normalised here)."""
    n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    w = q[0] / n
    x = q[1] / n
    y = q[2] / n
    z = q[3] / n
    out[0, 0] = 1.0 - 2.0 * (y * y + z * z)
    out[0, 1] = 2.0 * (x * y - w * z)
    out[0, 2] = 2.0 * (x * z + w * y)
    out[1, 0] = 2.0 * (x * y + w * z)
    out[1, 1] = 1.0 - 2.0 * (x * x + z * z)
    out[1, 2] = 2.0 * (y * z - w * x)
    out[2, 0] = 2.0 * (x * z - w * y)
    out[2, 1] = 2.0 * (y * z + w * x)
    out[2, 2] = 1.0 - 2.0 * (x * x + y * y)


@njit(cache=True, error_model="numpy", _nrt=False)
def quat_mul(a: np.ndarray, b: np.ndarray, out: np.ndarray) -> None:
    """Hamilton product ``out = a * b`` of (w, x, y, z) quaternions."""
    w = a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3]
    x = a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2]
    y = a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1]
    z = a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0]
    out[0] = w
    out[1] = x
    out[2] = y
    out[3] = z


@njit(cache=True, error_model="numpy", _nrt=False)
def quat_conj(a: np.ndarray, out: np.ndarray) -> None:
    """Conjugate (the inverse of a unit quaternion)."""
    out[0] = a[0]
    out[1] = -a[1]
    out[2] = -a[2]
    out[3] = -a[3]


# --------------------------------------------------------------------------- wrappers
def _as_quats(q: np.ndarray, name: str = "q") -> np.ndarray:
    arr = np.asarray(q, dtype=np.float64)
    if arr.ndim == 1:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != 4:
        raise InputError(f"{name}: shape {np.shape(q)}; expected (4,) or (N, 4) quaternions")
    return arr


def quat_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise Hamilton product of (N, 4) or (4,) quaternion arrays (numpy, broadcasting)."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    return np.stack(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ],
        axis=-1,
    )


def quat_inverse(q: np.ndarray) -> np.ndarray:
    """Inverse of unit quaternions (the conjugate), same shape as ``q``."""
    out = np.array(q, dtype=np.float64, copy=True)
    out[..., 1:] *= -1.0
    return out


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """(N, 4) quaternions to (N, 3, 3) matrices ``R_ib`` (each normalised first)."""
    arr = _as_quats(q)
    out = np.empty((arr.shape[0], 3, 3))
    for k in range(arr.shape[0]):
        matrix_from_quat(arr[k], out[k])
    return out


def matrix_to_quat(R: np.ndarray) -> np.ndarray:
    """(N, 3, 3) (or (3, 3)) rotation matrices to (N, 4) quaternions with ``w >= 0``."""
    arr = np.asarray(R, dtype=np.float64)
    if arr.ndim == 2:
        arr = arr[None]
    out = np.empty((arr.shape[0], 4))
    for k in range(arr.shape[0]):
        quat_from_matrix(arr[k], out[k])
    return out


def to_euler(q: np.ndarray) -> np.ndarray:
    """ZYX Euler angles ``(phi, theta, psi)`` [rad] of (N, 4) (or (4,)) quaternions.

    ``R_ib = Rz(psi) Ry(theta) Rx(phi)`` as in :mod:`quadmanip.state`; phi and psi in
    (-pi, pi], theta in [-pi/2, pi/2].  Returns (N, 3), or (3,) for one quaternion.
    """
    single = np.ndim(q) == 1
    arr = _as_quats(q)
    n = np.linalg.norm(arr, axis=1, keepdims=True)
    if np.any(~np.isfinite(n)) or np.any(n == 0.0):
        raise InputError("q: contains zero or non-finite quaternions")
    w, x, y, z = (arr / n).T
    phi = np.arctan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    theta = np.arcsin(np.clip(2.0 * (w * y - x * z), -1.0, 1.0))
    psi = np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    out = np.stack([phi, theta, psi], axis=1)
    return out[0] if single else out


def euler_to_quat(euler: np.ndarray) -> np.ndarray:
    """(N, 3) (or (3,)) ZYX angles ``(phi, theta, psi)`` to (N, 4) quaternions (w, x, y, z)."""
    e = np.asarray(euler, dtype=np.float64)
    single = e.ndim == 1
    e = np.atleast_2d(e)
    if e.shape[1] != 3:
        raise InputError(f"euler: shape {np.shape(euler)}; expected (3,) or (N, 3)")
    cf, sf = np.cos(e[:, 0] / 2), np.sin(e[:, 0] / 2)
    ct, st = np.cos(e[:, 1] / 2), np.sin(e[:, 1] / 2)
    cp, sp = np.cos(e[:, 2] / 2), np.sin(e[:, 2] / 2)
    q = np.stack(
        [
            cp * ct * cf + sp * st * sf,
            cp * ct * sf - sp * st * cf,
            cp * st * cf + sp * ct * sf,
            sp * ct * cf - cp * st * sf,
        ],
        axis=1,
    )
    return q[0] if single else q
