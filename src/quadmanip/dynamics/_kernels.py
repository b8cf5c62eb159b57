"""Compiled rigid-body dynamics of the floating quadrotor with its 2-link arm.

Method
------
The thesis (Chapter 4, System Dynamics) runs a recursive Newton-Euler pass over
the arm with the quadrotor's accelerations as inputs and feeds the arm's reaction
back into the quadrotor's equations: an algebraic loop it leaves to Simulink.
Decision (thesis-notes): solve the coupled floating-base system exactly, in one
linear solve, with no step-delayed coupling.

We use Kane's method with the generalised speeds ``nu = [v_b, omega_b, qd]``
(``v_b = R_IB^T v_I``, the body-frame velocity of the body origin, as Pinocchio's
free-flyer uses).  Every body k (quadrotor, link 0, link 1, link 2 + payload) has
CoM velocity ``u_k = A_k nu`` and angular velocity ``w_k = B_k nu`` (body-frame
coordinates) with partial-velocity matrices ``A_k = [I, -[c_k]x, Jv_k]`` and
``B_k = [0, I, Jw_k]``.  Then

    M(q) nu_dot + h(q, nu) = Q,
    M = sum_k m_k A_k^T A_k + B_k^T I_k B_k,
    h = sum_k A_k^T m_k (a0_k - g_b) + B_k^T (I_k alpha0_k + w_k x I_k w_k),

with ``a0_k``, ``alpha0_k`` the inertial accelerations (in {B}) at ``nu_dot = 0``
(the velocity-product terms of the Newton-Euler recursion, Eqs. wii-vcdii), and
``Q = [(0, 0, T), tau_b, tau_j - b qd]``.  The public coordinates of
:mod:`quadmanip.state` use the inertial velocity ``v_I = R_IB v_b``; the results
are converted with ``a_I = R_IB (v_b_dot + omega_b x v_b)``.

Links are slender rods (Eq. Iii); link 2's mass, CoM and inertia with a payload
point mass at its tip follow Eqs. (I22new)-(rc22new), which are exact for a point
mass on a rod whose inertia has no axial part.

All kernels take the flat parameter vector of :mod:`quadmanip.params.layout`.

Generated kernels
-----------------
The entry points (``forward_dynamics_kernel``, ``state_derivative``, ``rk4_step``,
``interaction_wrench_kernel``, ``arm_joint_terms_kernel``, ``mass_bias_kernel``,
``energy_kernel``, at the end of this module) run the straight-line code that
``tools/gen_dynamics.py`` derives symbolically from the same model
(:mod:`._generated`; docs/generated-dynamics.md): 6-8x faster.  The Kane kernels
written out here are kept, as ``*_kane``, as the reference they are tested against.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..kinematics._kernels import euler_rates, rot_zyx
from ..params.layout import (
    P_B1,
    P_B2,
    P_G,
    P_IR,
    P_IX,
    P_IY,
    P_IZ,
    P_L0,
    P_L1,
    P_L2,
    P_M,
    P_M0,
    P_M1,
    P_M2,
)
from . import _generated as _gen

#: Number of bodies of the model: quadrotor, link 0, link 1, link 2 (+ payload).
NBODY = 4
#: First arm body (link 0): the interaction wrench sums bodies ARM0..NBODY-1.
ARM0 = 1


@njit(cache=True, error_model="numpy", _nrt=False, inline="always")
def _cross(a0, a1, a2, b0, b1, b2):
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@njit(cache=True, error_model="numpy", _nrt=False)
def link2_with_payload(m2: float, L2: float, mp: float) -> tuple[float, float, float]:
    """Link 2's mass, CoM distance from joint 2 and transverse inertia with payload ``mp``.

    Eqs. (m2new), (CGnew), (I22new): ``m' = m2 + mp``,
    ``d' = (m2 L2/2 + mp L2) / m'``,
    ``I' = m2 L2^2/12 + m2 (d' - L2/2)^2 + mp (L2 - d')^2``.
    """
    mt = m2 + mp
    d_cg = 0.5 * L2
    d_new = (m2 * d_cg + mp * L2) / mt
    inertia = m2 * L2 * L2 / 12.0 + m2 * (d_new - d_cg) ** 2 + mp * (L2 - d_new) ** 2
    return mt, d_new, inertia


@njit(cache=True, error_model="numpy", _nrt=False)
def body_quantities(p, q, mp, m, c, I, Jv, Jw):
    """Mass ``m`` (4,), CoM ``c`` (4, 3), inertia about CoM ``I`` (4, 3, 3) and the arm
    Jacobians ``Jv``, ``Jw`` (4, 3, 2) of every body, all in the body frame {B}.

    ``Jv[k] qd`` is body k's CoM velocity relative to {B}, ``Jw[k] qd`` its angular
    velocity relative to {B}.
    """
    L0, L1, L2 = p[P_L0], p[P_L1], p[P_L2]
    c1, s1 = math.cos(q[6]), math.sin(q[6])
    c2, s2 = math.cos(q[7]), math.sin(q[7])
    for k in range(NBODY):
        for i in range(3):
            c[k, i] = 0.0
            for j in range(3):
                I[k, i, j] = 0.0
            for j in range(2):
                Jv[k, i, j] = 0.0
                Jw[k, i, j] = 0.0
    # body 0: quadrotor, CoM at the origin of {B}, diagonal inertia (Eq. quad_inertia)
    m[0] = p[P_M]
    I[0, 0, 0] = p[P_IX]
    I[0, 1, 1] = p[P_IY]
    I[0, 2, 2] = p[P_IZ]
    # body 1: link 0, rod along -z_B from the CoM to joint 1
    m[1] = p[P_M0]
    c[1, 2] = -0.5 * L0
    j0 = p[P_M0] * L0 * L0 / 12.0
    I[1, 0, 0] = j0
    I[1, 1, 1] = j0
    # joint 1: origin o0 = (0, 0, -L0), axis z0 = x_B; link 1 along x1 = (0, -c1, -s1)
    x1y, x1z = -c1, -s1
    # body 2: link 1, CoM at mid-length (r_c1 = -L1/2 x1 from frame {1}'s origin)
    m[2] = p[P_M1]
    c[2, 1] = 0.5 * L1 * x1y
    c[2, 2] = -L0 + 0.5 * L1 * x1z
    j1 = p[P_M1] * L1 * L1 / 12.0
    # I = j1 (1 - x1 x1^T): slender rod, no inertia about its own axis
    I[2, 0, 0] = j1
    I[2, 1, 1] = j1 * (1.0 - x1y * x1y)
    I[2, 2, 2] = j1 * (1.0 - x1z * x1z)
    I[2, 1, 2] = -j1 * x1y * x1z
    I[2, 2, 1] = I[2, 1, 2]
    # Jv column 1 = z0 x (c - o0) with z0 = (1, 0, 0): (0, -(cz + L0), cy)
    Jv[2, 1, 0] = -(c[2, 2] + L0)
    Jv[2, 2, 0] = c[2, 1]
    Jw[2, 0, 0] = 1.0
    # joint 2: origin o1, axis z1 = (0, -s1, c1); link 2 along x2
    o1y, o1z = -L1 * c1, -L0 - L1 * s1
    z1y, z1z = -s1, c1
    x2x, x2y, x2z = s2, -c1 * c2, -s1 * c2
    mt, dcg, j2 = link2_with_payload(p[P_M2], L2, mp)
    m[3] = mt
    c[3, 0] = dcg * x2x
    c[3, 1] = o1y + dcg * x2y
    c[3, 2] = o1z + dcg * x2z
    x2 = (x2x, x2y, x2z)
    for i in range(3):
        for j in range(3):
            I[3, i, j] = -j2 * x2[i] * x2[j]
        I[3, i, i] += j2
    Jv[3, 1, 0] = -(c[3, 2] + L0)
    Jv[3, 2, 0] = c[3, 1]
    rx, ry, rz = c[3, 0], c[3, 1] - o1y, c[3, 2] - o1z
    a, b, cc = _cross(0.0, z1y, z1z, rx, ry, rz)
    Jv[3, 0, 1] = a
    Jv[3, 1, 1] = b
    Jv[3, 2, 1] = cc
    Jw[3, 0, 0] = 1.0
    Jw[3, 1, 1] = z1y
    Jw[3, 2, 1] = z1z


@njit(cache=True, error_model="numpy", _nrt=False)
def relative_accelerations(p, q, v, c, arel, alrel):
    """Accelerations of each body relative to {B} at zero joint accelerations.

    ``arel[k]`` is the CoM's (``Jv_dot qd``), ``alrel[k]`` the angular one
    (``Jw_dot qd``), both in {B}: the arm's own centripetal and Coriolis terms.
    """
    L0, L1 = p[P_L0], p[P_L1]
    c1, s1 = math.cos(q[6]), math.sin(q[6])
    qd1, qd2 = v[6], v[7]
    for k in range(NBODY):
        for i in range(3):
            arel[k, i] = 0.0
            alrel[k, i] = 0.0
    # link 1 rotates about z0 = x_B through o0: w1 = qd1 z0
    # a = w1 x (w1 x r) = -qd1^2 * (r projected on the y-z plane)
    r1y, r1z = c[2, 1], c[2, 2] + L0
    arel[2, 1] = -qd1 * qd1 * r1y
    arel[2, 2] = -qd1 * qd1 * r1z
    # link 2: w2 = qd1 z0 + qd2 z1, alpha2 = qd1 qd2 (z0 x z1)
    o1y, o1z = -L1 * c1, -L0 - L1 * s1
    z1y, z1z = -s1, c1
    ao1y = -qd1 * qd1 * o1y
    ao1z = -qd1 * qd1 * (o1z + L0)
    # z0 x z1 = (1,0,0) x (0, z1y, z1z) = (0, -z1z, z1y)
    alx, aly, alz = 0.0, -qd1 * qd2 * z1z, qd1 * qd2 * z1y
    alrel[3, 0] = alx
    alrel[3, 1] = aly
    alrel[3, 2] = alz
    rx, ry, rz = c[3, 0], c[3, 1] - o1y, c[3, 2] - o1z
    wx, wy, wz = qd1, qd2 * z1y, qd2 * z1z
    t0, t1, t2 = _cross(alx, aly, alz, rx, ry, rz)
    u0, u1, u2 = _cross(wx, wy, wz, rx, ry, rz)
    w0, w1, w2 = _cross(wx, wy, wz, u0, u1, u2)
    arel[3, 0] = t0 + w0
    arel[3, 1] = ao1y + t1 + w1
    arel[3, 2] = ao1z + t2 + w2


#: Size of the per-call work buffer: m, c, I, Jv, Jw, arel, alrel and a spare (8,).
WORK_SIZE = NBODY * (1 + 3 + 9 + 6 + 6 + 3 + 3) + 8


@njit(cache=True, error_model="numpy", _nrt=False, inline="always")
def _views(work):
    n = NBODY
    o = 0
    m = work[o:o + n]
    o += n
    c = work[o:o + 3 * n].reshape((n, 3))
    o += 3 * n
    I = work[o:o + 9 * n].reshape((n, 3, 3))
    o += 9 * n
    Jv = work[o:o + 6 * n].reshape((n, 3, 2))
    o += 6 * n
    Jw = work[o:o + 6 * n].reshape((n, 3, 2))
    o += 6 * n
    arel = work[o:o + 3 * n].reshape((n, 3))
    o += 3 * n
    alrel = work[o:o + 3 * n].reshape((n, 3))
    return m, c, I, Jv, Jw, arel, alrel


@njit(cache=True, error_model="numpy", _nrt=True)
def mass_bias_nu(p, q, v_b, omega_b, qd, mp, M, h, g_b):
    """Mass matrix ``M`` (8, 8) and bias ``h`` (8,) in the generalised speeds ``nu``.

    ``nu = [v_b, omega_b, qd]``; ``g_b`` is gravity in {B}.  Gravity is in ``h``.
    Joint friction is not (it is a generalised force, see :func:`forward_dynamics_kane`).
    """
    # one work buffer instead of eight small allocations (this is the hot path)
    work = np.empty(WORK_SIZE)
    m, c, I, Jv, Jw, arel, alrel = _views(work)
    vfull = work[WORK_SIZE - 8:]
    vfull[6] = qd[0]
    vfull[7] = qd[1]
    body_quantities(p, q, mp, m, c, I, Jv, Jw)
    relative_accelerations(p, q, vfull, c, arel, alrel)
    for i in range(8):
        h[i] = 0.0
        for j in range(8):
            M[i, j] = 0.0
    wx, wy, wz = omega_b[0], omega_b[1], omega_b[2]
    mtot = 0.0
    mcx = mcy = mcz = 0.0
    for k in range(NBODY):
        mk = m[k]
        ckx, cky, ckz = c[k, 0], c[k, 1], c[k, 2]
        mtot += mk
        mcx += mk * ckx
        mcy += mk * cky
        mcz += mk * ckz
        # relative CoM velocity and angular velocity
        cdx = Jv[k, 0, 0] * qd[0] + Jv[k, 0, 1] * qd[1]
        cdy = Jv[k, 1, 0] * qd[0] + Jv[k, 1, 1] * qd[1]
        cdz = Jv[k, 2, 0] * qd[0] + Jv[k, 2, 1] * qd[1]
        wkx = wx + Jw[k, 0, 0] * qd[0] + Jw[k, 0, 1] * qd[1]
        wky = wy + Jw[k, 1, 0] * qd[0] + Jw[k, 1, 1] * qd[1]
        wkz = wz + Jw[k, 2, 0] * qd[0] + Jw[k, 2, 1] * qd[1]
        # CoM velocity u = v_b + omega x c + cdot
        t0, t1, t2 = _cross(wx, wy, wz, ckx, cky, ckz)
        ux, uy, uz = v_b[0] + t0 + cdx, v_b[1] + t1 + cdy, v_b[2] + t2 + cdz
        # a0 = omega x cdot + arel + omega x u ; alpha0 = alrel + omega x w_k
        s0, s1, s2 = _cross(wx, wy, wz, cdx, cdy, cdz)
        r0, r1, r2 = _cross(wx, wy, wz, ux, uy, uz)
        fx = mk * (s0 + arel[k, 0] + r0 - g_b[0])
        fy = mk * (s1 + arel[k, 1] + r1 - g_b[1])
        fz = mk * (s2 + arel[k, 2] + r2 - g_b[2])
        a0x, a0y, a0z = _cross(wx, wy, wz, wkx, wky, wkz)
        a0x += alrel[k, 0]
        a0y += alrel[k, 1]
        a0z += alrel[k, 2]
        Iwx = I[k, 0, 0] * wkx + I[k, 0, 1] * wky + I[k, 0, 2] * wkz
        Iwy = I[k, 1, 0] * wkx + I[k, 1, 1] * wky + I[k, 1, 2] * wkz
        Iwz = I[k, 2, 0] * wkx + I[k, 2, 1] * wky + I[k, 2, 2] * wkz
        g0, g1, g2 = _cross(wkx, wky, wkz, Iwx, Iwy, Iwz)
        nx = I[k, 0, 0] * a0x + I[k, 0, 1] * a0y + I[k, 0, 2] * a0z + g0
        ny = I[k, 1, 0] * a0x + I[k, 1, 1] * a0y + I[k, 1, 2] * a0z + g1
        nz = I[k, 2, 0] * a0x + I[k, 2, 1] * a0y + I[k, 2, 2] * a0z + g2
        # h += A^T f + B^T n
        h[0] += fx
        h[1] += fy
        h[2] += fz
        e0, e1, e2 = _cross(ckx, cky, ckz, fx, fy, fz)
        h[3] += e0 + nx
        h[4] += e1 + ny
        h[5] += e2 + nz
        for j in range(2):
            h[6 + j] += (Jv[k, 0, j] * fx + Jv[k, 1, j] * fy + Jv[k, 2, j] * fz
                         + Jw[k, 0, j] * nx + Jw[k, 1, j] * ny + Jw[k, 2, j] * nz)
        # rotational block: I_k + m_k (|c|^2 1 - c c^T)
        cc = ckx * ckx + cky * cky + ckz * ckz
        cv = (ckx, cky, ckz)
        for i in range(3):
            for j in range(3):
                M[3 + i, 3 + j] += I[k, i, j] - mk * cv[i] * cv[j]
            M[3 + i, 3 + i] += mk * cc
        for j in range(2):
            jx, jy, jz = Jv[k, 0, j], Jv[k, 1, j], Jv[k, 2, j]
            M[0, 6 + j] += mk * jx
            M[1, 6 + j] += mk * jy
            M[2, 6 + j] += mk * jz
            d0, d1, d2 = _cross(ckx, cky, ckz, jx, jy, jz)
            M[3, 6 + j] += (mk * d0 + I[k, 0, 0] * Jw[k, 0, j] + I[k, 0, 1] * Jw[k, 1, j]
                               + I[k, 0, 2] * Jw[k, 2, j])
            M[4, 6 + j] += (mk * d1 + I[k, 1, 0] * Jw[k, 0, j] + I[k, 1, 1] * Jw[k, 1, j]
                               + I[k, 1, 2] * Jw[k, 2, j])
            M[5, 6 + j] += (mk * d2 + I[k, 2, 0] * Jw[k, 0, j] + I[k, 2, 1] * Jw[k, 1, j]
                               + I[k, 2, 2] * Jw[k, 2, j])
            for i in range(2):
                s = mk * (Jv[k, 0, i] * jx + Jv[k, 1, i] * jy + Jv[k, 2, i] * jz)
                for a in range(3):
                    for b in range(3):
                        s += Jw[k, a, i] * I[k, a, b] * Jw[k, b, j]
                M[6 + i, 6 + j] += s
    M[0, 0] = mtot
    M[1, 1] = mtot
    M[2, 2] = mtot
    # M[0:3, 3:6] = -[m c]x
    M[0, 4] = mcz
    M[0, 5] = -mcy
    M[1, 3] = -mcz
    M[1, 5] = mcx
    M[2, 3] = mcy
    M[2, 4] = -mcx
    for i in range(8):
        for j in range(i):
            M[i, j] = M[j, i]


@njit(cache=True, error_model="numpy", _nrt=False)
def cholesky_solve(A, b, x):
    """Solve ``A x = b`` for symmetric positive-definite ``A`` (n, n); ``A`` is overwritten."""
    n = A.shape[0]
    for j in range(n):
        s = A[j, j]
        for k in range(j):
            s -= A[j, k] * A[j, k]
        if s <= 0.0:
            # not positive definite: signal with NaN so the caller's guard sees it
            for i in range(n):
                x[i] = math.nan
            return
        d = math.sqrt(s)
        A[j, j] = d
        for i in range(j + 1, n):
            s = A[i, j]
            for k in range(j):
                s -= A[i, k] * A[j, k]
            A[i, j] = s / d
    for i in range(n):
        s = b[i]
        for k in range(i):
            s -= A[i, k] * x[k]
        x[i] = s / A[i, i]
    for i in range(n - 1, -1, -1):
        s = x[i]
        for k in range(i + 1, n):
            s -= A[k, i] * x[k]
        x[i] = s / A[i, i]


@njit(cache=True, error_model="numpy", _nrt=False)
def _kinematic_setup(p, q, v, R, v_b, g_b):
    rot_zyx(q[3], q[4], q[5], R)
    g = p[P_G]
    for i in range(3):
        v_b[i] = R[0, i] * v[0] + R[1, i] * v[1] + R[2, i] * v[2]
        g_b[i] = -g * R[2, i]


@njit(cache=True, error_model="numpy", _nrt=True)
def _terms_nu(p, q, v, mp):
    """Body rotation, ``v_b``, gravity in {B}, and ``M``, ``h`` in ``nu`` (fresh arrays)."""
    R = np.empty((3, 3))
    v_b = np.empty(3)
    g_b = np.empty(3)
    _kinematic_setup(p, q, v, R, v_b, g_b)
    M = np.empty((8, 8))
    h = np.empty(8)
    mass_bias_nu(p, q, v_b, v[3:6], v[6:8], mp, M, h, g_b)
    return R, v_b, g_b, M, h


@njit(cache=True, error_model="numpy", _nrt=True)
def forward_dynamics_kane(p, q, v, u, mp, out):
    """Accelerations ``out`` (8,) = [Xdd, Ydd, Zdd, pdot, qdot, rdot, th1dd, th2dd].

    Parameters
    ----------
    p : (P_SIZE,) flat parameters
    q, v : (8,) state (layout of :mod:`quadmanip.state`)
    u : (6,) ``[T, tau1, tau2, tau3, tau_j1, tau_j2]``: thrust along +z_B [N] at the
        CoM, body torques [N m] about x_B, y_B, z_B, joint torques about z0, z1 [N m]
    mp : payload mass at link 2's tip [kg]
    """
    buf = np.empty(9 + 3 + 3 + 64 + 8 + 8 + 8)
    R = buf[0:9].reshape((3, 3))
    v_b = buf[9:12]
    g_b = buf[12:15]
    M = buf[15:79].reshape((8, 8))
    h = buf[79:87]
    rhs = buf[87:95]
    nud = buf[95:103]
    _kinematic_setup(p, q, v, R, v_b, g_b)
    mass_bias_nu(p, q, v_b, v[3:6], v[6:8], mp, M, h, g_b)
    for i in range(8):
        rhs[i] = -h[i]
    rhs[2] += u[0]
    rhs[3] += u[1]
    rhs[4] += u[2]
    rhs[5] += u[3]
    rhs[6] += u[4] - p[P_B1] * v[6]
    rhs[7] += u[5] - p[P_B2] * v[7]
    cholesky_solve(M, rhs, nud)
    # a_I = R (v_b_dot + omega x v_b)
    t0, t1, t2 = _cross(v[3], v[4], v[5], v_b[0], v_b[1], v_b[2])
    ab0, ab1, ab2 = nud[0] + t0, nud[1] + t1, nud[2] + t2
    for i in range(3):
        out[i] = R[i, 0] * ab0 + R[i, 1] * ab1 + R[i, 2] * ab2
    for i in range(3, 8):
        out[i] = nud[i]


@njit(cache=True, error_model="numpy", _nrt=False)
def mass_bias_kane(p, q, v, mp, M_out, h_out):
    """Mass matrix and bias forces in the public coordinates ``v = [v_I, omega_b, qd]``.

    ``M_out v_dot + h_out = [R_IB (0, 0, T), tau_b, tau_j - b qd]``, with
    ``M_out = S^T M_nu S`` (symmetric), ``S = diag(R_IB^T, 1, 1)``.
    """
    R, v_b, g_b, M, h = _terms_nu(p, q, v, mp)
    public_terms(R, v, v_b, M, h, M_out, h_out)


@njit(cache=True, error_model="numpy", _nrt=True)
def public_terms(R, v, v_b, M, h, M_out, h_out):
    """``M``, ``h`` in ``nu`` (8, 8), (8,) to the public coordinates (``M_out``, ``h_out``)."""
    # h_ours = S^T (h + M[:, :3] (-(omega x v_b)))
    t0, t1, t2 = _cross(v[3], v[4], v[5], v_b[0], v_b[1], v_b[2])
    hh = np.empty(8)
    for i in range(8):
        hh[i] = h[i] - (M[i, 0] * t0 + M[i, 1] * t1 + M[i, 2] * t2)
    # S = blockdiag(R^T, I, I): (M S)[:, :3] = M[:, :3] R^T
    MS = np.empty((8, 8))
    for i in range(8):
        for j in range(3):
            MS[i, j] = M[i, 0] * R[j, 0] + M[i, 1] * R[j, 1] + M[i, 2] * R[j, 2]
        for j in range(3, 8):
            MS[i, j] = M[i, j]
    # S^T (.) : rows 0..2 premultiplied by R
    for j in range(8):
        for i in range(3):
            M_out[i, j] = R[i, 0] * MS[0, j] + R[i, 1] * MS[1, j] + R[i, 2] * MS[2, j]
        for i in range(3, 8):
            M_out[i, j] = MS[i, j]
    for i in range(3):
        h_out[i] = R[i, 0] * hh[0] + R[i, 1] * hh[1] + R[i, 2] * hh[2]
    for i in range(3, 8):
        h_out[i] = hh[i]


@njit(cache=True, error_model="numpy", _nrt=False)
def _nu_dot_from_vdot(R, v, v_b, vdot, nud):
    # v_b_dot = R^T a_I - omega x v_b
    t0, t1, t2 = _cross(v[3], v[4], v[5], v_b[0], v_b[1], v_b[2])
    for i in range(3):
        nud[i] = R[0, i] * vdot[0] + R[1, i] * vdot[1] + R[2, i] * vdot[2]
    nud[0] -= t0
    nud[1] -= t1
    nud[2] -= t2
    for i in range(3, 8):
        nud[i] = vdot[i]


@njit(cache=True, error_model="numpy", _nrt=True)
def interaction_wrench_kane(p, q, v, vdot, mp, out):
    """Wrench of the whole arm (links 0, 1, 2, payload) on the quadrotor body.

    ``out`` (6,) = ``[F_mq (3), M_mq (3)]`` in {B}, moment about the quadrotor's CoM
    (Eq. interact_f_M, with link 0 included: it is welded under the body).  The
    quadrotor alone then obeys ``m a = R (0, 0, T) + m g + R F_mq`` and
    ``I omega_dot + omega x I omega = tau_b + M_mq`` (Eqs. Xdd-epdd).
    ``vdot`` (8,) are the accelerations (public coordinates) at which it is evaluated.
    """
    R = np.empty((3, 3))
    v_b = np.empty(3)
    g_b = np.empty(3)
    _kinematic_setup(p, q, v, R, v_b, g_b)
    nud = np.empty(8)
    _nu_dot_from_vdot(R, v, v_b, vdot, nud)
    m = np.empty(NBODY)
    c = np.empty((NBODY, 3))
    I = np.empty((NBODY, 3, 3))
    Jv = np.empty((NBODY, 3, 2))
    Jw = np.empty((NBODY, 3, 2))
    arel = np.empty((NBODY, 3))
    alrel = np.empty((NBODY, 3))
    body_quantities(p, q, mp, m, c, I, Jv, Jw)
    relative_accelerations(p, q, v, c, arel, alrel)
    wx, wy, wz = v[3], v[4], v[5]
    qd0, qd1 = v[6], v[7]
    for i in range(6):
        out[i] = 0.0
    for k in range(ARM0, NBODY):
        mk = m[k]
        ckx, cky, ckz = c[k, 0], c[k, 1], c[k, 2]
        cdx = Jv[k, 0, 0] * qd0 + Jv[k, 0, 1] * qd1
        cdy = Jv[k, 1, 0] * qd0 + Jv[k, 1, 1] * qd1
        cdz = Jv[k, 2, 0] * qd0 + Jv[k, 2, 1] * qd1
        wkx = wx + Jw[k, 0, 0] * qd0 + Jw[k, 0, 1] * qd1
        wky = wy + Jw[k, 1, 0] * qd0 + Jw[k, 1, 1] * qd1
        wkz = wz + Jw[k, 2, 0] * qd0 + Jw[k, 2, 1] * qd1
        t0, t1, t2 = _cross(wx, wy, wz, ckx, cky, ckz)
        ux, uy, uz = v_b[0] + t0 + cdx, v_b[1] + t1 + cdy, v_b[2] + t2 + cdz
        s0, s1, s2 = _cross(wx, wy, wz, cdx, cdy, cdz)
        r0, r1, r2 = _cross(wx, wy, wz, ux, uy, uz)
        # full acceleration: A nu_dot + a0
        e0, e1, e2 = _cross(nud[3], nud[4], nud[5], ckx, cky, ckz)
        ax = nud[0] + e0 + Jv[k, 0, 0] * nud[6] + Jv[k, 0, 1] * nud[7] + s0 + arel[k, 0] + r0
        ay = nud[1] + e1 + Jv[k, 1, 0] * nud[6] + Jv[k, 1, 1] * nud[7] + s1 + arel[k, 1] + r1
        az = nud[2] + e2 + Jv[k, 2, 0] * nud[6] + Jv[k, 2, 1] * nud[7] + s2 + arel[k, 2] + r2
        fx, fy, fz = mk * (ax - g_b[0]), mk * (ay - g_b[1]), mk * (az - g_b[2])
        a0x, a0y, a0z = _cross(wx, wy, wz, wkx, wky, wkz)
        alx = nud[3] + Jw[k, 0, 0] * nud[6] + Jw[k, 0, 1] * nud[7] + alrel[k, 0] + a0x
        aly = nud[4] + Jw[k, 1, 0] * nud[6] + Jw[k, 1, 1] * nud[7] + alrel[k, 1] + a0y
        alz = nud[5] + Jw[k, 2, 0] * nud[6] + Jw[k, 2, 1] * nud[7] + alrel[k, 2] + a0z
        Iwx = I[k, 0, 0] * wkx + I[k, 0, 1] * wky + I[k, 0, 2] * wkz
        Iwy = I[k, 1, 0] * wkx + I[k, 1, 1] * wky + I[k, 1, 2] * wkz
        Iwz = I[k, 2, 0] * wkx + I[k, 2, 1] * wky + I[k, 2, 2] * wkz
        g0, g1, g2 = _cross(wkx, wky, wkz, Iwx, Iwy, Iwz)
        nx = I[k, 0, 0] * alx + I[k, 0, 1] * aly + I[k, 0, 2] * alz + g0
        ny = I[k, 1, 0] * alx + I[k, 1, 1] * aly + I[k, 1, 2] * alz + g1
        nz = I[k, 2, 0] * alx + I[k, 2, 1] * aly + I[k, 2, 2] * alz + g2
        d0, d1, d2 = _cross(ckx, cky, ckz, fx, fy, fz)
        # the arm's wrench on the body is minus what the body must supply to the arm
        out[0] -= fx
        out[1] -= fy
        out[2] -= fz
        out[3] -= d0 + nx
        out[4] -= d1 + ny
        out[5] -= d2 + nz


@njit(cache=True, error_model="numpy", _nrt=True)
def arm_joint_terms_kane(p, q, v, base_acc, mp, M_arm, N_arm):
    """Joint-space terms of the arm (Eqs. arm1-arm2) given the base's accelerations.

    ``M_arm theta_dd = tau_j + N_arm`` with ``M_arm`` (2, 2) the joint block of the
    mass matrix and ``N_arm`` (2,) every other term (base acceleration coupling,
    Coriolis, centrifugal, gravity, friction): ``N = -(M_jb nu_dot_b + h_j + b qd)``.
    ``base_acc`` (6,) = ``[Xdd, Ydd, Zdd, pdot, qdot, rdot]`` (public coordinates).
    The thesis's scalar ``M_i``, ``N_i`` are ``M_arm[i, i]`` and
    ``N_arm[i] - M_arm[i, j] theta_j_dd``.
    """
    R, v_b, g_b, M, h = _terms_nu(p, q, v, mp)
    vd = np.zeros(8)
    for i in range(6):
        vd[i] = base_acc[i]
    nud = np.empty(8)
    _nu_dot_from_vdot(R, v, v_b, vd, nud)
    for i in range(2):
        s = h[6 + i]
        for j in range(6):
            s += M[6 + i, j] * nud[j]
        N_arm[i] = -s
        M_arm[i, 0] = M[6 + i, 6]
        M_arm[i, 1] = M[6 + i, 7]
    N_arm[0] -= p[P_B1] * v[6]
    N_arm[1] -= p[P_B2] * v[7]


@njit(cache=True, error_model="numpy", _nrt=True)
def energy_kane(p, q, v, mp):
    """Kinetic and potential energy ``(T, V)`` [J] of the system (potential zero at Z = 0)."""
    R, v_b, g_b, M, h = _terms_nu(p, q, v, mp)
    nu = np.empty(8)
    for i in range(3):
        nu[i] = v_b[i]
    for i in range(3, 8):
        nu[i] = v[i]
    kin = 0.0
    for i in range(8):
        for j in range(8):
            kin += 0.5 * nu[i] * M[i, j] * nu[j]
    m = np.empty(NBODY)
    c = np.empty((NBODY, 3))
    I = np.empty((NBODY, 3, 3))
    Jv = np.empty((NBODY, 3, 2))
    Jw = np.empty((NBODY, 3, 2))
    body_quantities(p, q, mp, m, c, I, Jv, Jw)
    pot = 0.0
    g = p[P_G]
    for k in range(NBODY):
        z = q[2] + R[2, 0] * c[k, 0] + R[2, 1] * c[k, 1] + R[2, 2] * c[k, 2]
        pot += m[k] * g * z
    return kin, pot


@njit(cache=True, error_model="numpy", _nrt=False)
def rotor_gyro_torque(p, obar, omega_b, out):
    """Rotor gyroscopic torque on the body (3,) [N m], Eqs. (quad_Phdd)-(quad_thdd):
    ``(-I_r q Omega_bar, +I_r p Omega_bar, 0)`` with ``omega_b = (p, q, r)``."""
    ir = p[P_IR]
    out[0] = -ir * omega_b[1] * obar
    out[1] = ir * omega_b[0] * obar
    out[2] = 0.0


@njit(cache=True, error_model="numpy", _nrt=True)
def state_derivative_kane(p, x, u, mp, obar, xdot):
    """Time derivative of the integrated state ``x = [q, v]`` (16,) into ``xdot``.

    ``q_dot = [v_I, W(phi, theta) omega_b, qd]`` and ``v_dot`` from
    :func:`forward_dynamics_kane` with the rotors' gyroscopic torque
    ``(-I_r q Omega_bar, I_r p Omega_bar, 0)`` (Eqs. quad_Phdd-quad_thdd) added to
    the body torque; ``obar`` is ``Omega_bar`` [rad/s] (0: no rotor gyroscopic term).
    """
    q = x[:8]
    v = x[8:]
    xdot[0] = v[0]
    xdot[1] = v[1]
    xdot[2] = v[2]
    euler_rates(q[3], q[4], v[3:6], xdot[3:6])
    xdot[6] = v[6]
    xdot[7] = v[7]
    if obar != 0.0:
        ug = np.empty(6)
        for i in range(6):
            ug[i] = u[i]
        tg = np.empty(3)
        rotor_gyro_torque(p, obar, v[3:6], tg)
        for i in range(3):
            ug[1 + i] += tg[i]
        forward_dynamics_kane(p, q, v, ug, mp, xdot[8:])
    else:
        forward_dynamics_kane(p, q, v, u, mp, xdot[8:])


@njit(cache=True, error_model="numpy", _nrt=True)
def rk4_step_kane(p, x, u, mp, obar, dt, out):
    """One classical Runge-Kutta 4 step of :func:`state_derivative_kane`, ``u`` and the
    rotor speeds (``obar``) held over the step (zero-order hold)."""
    n = x.shape[0]
    k1 = np.empty(n)
    k2 = np.empty(n)
    k3 = np.empty(n)
    k4 = np.empty(n)
    tmp = np.empty(n)
    state_derivative_kane(p, x, u, mp, obar, k1)
    for i in range(n):
        tmp[i] = x[i] + 0.5 * dt * k1[i]
    state_derivative_kane(p, tmp, u, mp, obar, k2)
    for i in range(n):
        tmp[i] = x[i] + 0.5 * dt * k2[i]
    state_derivative_kane(p, tmp, u, mp, obar, k3)
    for i in range(n):
        tmp[i] = x[i] + dt * k3[i]
    state_derivative_kane(p, tmp, u, mp, obar, k4)
    for i in range(n):
        out[i] = x[i] + dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])


# --------------------------------------------------------------------------------------
# Entry points: the generated straight-line kernels of ._generated (tools/gen_dynamics.py).
# The Kane kernels above (``*_kane``) are the reference they are tested against
# (tests/dynamics/test_generated.py, 1e-12 relative); Pinocchio checks these.
# Measured (benchmarks/bench_dynamics.py, compiled loop): one forward-dynamics
# evaluation ~1.4 us Kane -> ~0.12 us generated; one RK4 step ~5.6 us -> ~0.6 us.
# --------------------------------------------------------------------------------------


@njit(cache=True, error_model="numpy", _nrt=False, inline="always")
def _state(q, v):
    return (q[0], q[1], q[2], q[3], q[4], q[5], q[6], q[7],
            v[0], v[1], v[2], v[3], v[4], v[5], v[6], v[7])


@njit(cache=True, error_model="numpy", _nrt=False, inline="always")
def _state16(x):
    return (x[0], x[1], x[2], x[3], x[4], x[5], x[6], x[7],
            x[8], x[9], x[10], x[11], x[12], x[13], x[14], x[15])


@njit(cache=True, error_model="numpy", _nrt=False, inline="always")
def _inputs(u):
    return (u[0], u[1], u[2], u[3], u[4], u[5])


@njit(cache=True, error_model="numpy", _nrt=False, inline="always")
def _ut(i, j):
    """Position of entry (i, j) of a symmetric 8x8 in its upper triangle, row by row."""
    if i > j:
        i, j = j, i
    return i * 8 - (i * (i - 1)) // 2 + j - i


@njit(cache=True, error_model="numpy", _nrt=False, inline="always")
def _nu_lin(R, v, vb, a0, a1, a2):
    """``v_b_dot = R^T a_I - omega x v_b`` with ``R`` (9-tuple, row by row)."""
    t0, t1, t2 = _cross(v[3], v[4], v[5], vb[0], vb[1], vb[2])
    return (R[0] * a0 + R[3] * a1 + R[6] * a2 - t0,
            R[1] * a0 + R[4] * a1 + R[7] * a2 - t1,
            R[2] * a0 + R[5] * a1 + R[8] * a2 - t2)


@njit(cache=True, error_model="numpy", _nrt=False)
def forward_dynamics_kernel(p, q, v, u, mp, out):
    """Accelerations ``out`` (8,) = [Xdd, Ydd, Zdd, pdot, qdot, rdot, th1dd, th2dd].

    Same contract as :func:`forward_dynamics_kane` (the reference): ``p`` (P_SIZE,)
    flat parameters, ``q``, ``v`` (8,) the state, ``u`` (6,) =
    ``[T, tau1, tau2, tau3, tau_j1, tau_j2]``, ``mp`` the payload mass [kg].
    """
    a = _gen.accel(_gen.body_constants(p, mp), _state(q, v), _inputs(u))
    for i in range(8):
        out[i] = a[i]


@njit(cache=True, error_model="numpy", _nrt=False)
def state_derivative(p, x, u, mp, obar, xdot):
    """Time derivative of ``x = [q, v]`` (16,) into ``xdot``: ``q_dot = [v_I, W(phi,
    theta) omega_b, qd]``, ``v_dot`` the forward dynamics with the rotors' gyroscopic
    torque ``(-I_r q Omega_bar, I_r p Omega_bar, 0)`` (Eqs. quad_Phdd-quad_thdd) added;
    ``obar`` = ``Omega_bar`` [rad/s].  Same contract as :func:`state_derivative_kane`."""
    d = _gen.xdot(_gen.body_constants(p, mp), _state16(x), _inputs(u), obar)
    for i in range(16):
        xdot[i] = d[i]


@njit(cache=True, error_model="numpy", _nrt=False)
def rk4_step(p, x, u, mp, obar, dt, out):
    """One classical Runge-Kutta 4 step of :func:`state_derivative` (``u`` and ``obar``
    held over the step) into ``out`` (may be ``x``).  Same contract as
    :func:`rk4_step_kane`; the parameter-only quantities are computed once per step."""
    r = _gen.rk4(_gen.body_constants(p, mp), _state16(x), _inputs(u), obar, dt)
    for i in range(16):
        out[i] = r[i]


@njit(cache=True, error_model="numpy", _nrt=False)
def arm_terms_kernel(p, q, v, mp):
    """The arm's terms at ``(q, v)``, once: ``(k, Ma, ha, R, v_b)`` (the parameter
    constants, the arm-only mass matrix's upper triangle, bias, ``R_IB`` and ``v_b`` of
    ``_generated.arm_terms``).  They do not depend on the accelerations, so a caller that
    needs the wrench or the joint terms at several accelerations of one state (the FBL
    controller: three, ~0.2 us each) evaluates them once and applies
    :func:`wrench_from_terms` / :func:`joint_terms_from_terms`."""
    k = _gen.body_constants(p, mp)
    Ma, ha, R, vb = _gen.arm_terms(k, _state(q, v))
    return k, Ma, ha, R, vb


@njit(cache=True, error_model="numpy", _nrt=False, inline="always")
def wrench_from_terms(terms, v, vdot, out):
    """``out`` (6,) = ``[F_mq, M_mq]`` in {B} at accelerations ``vdot`` (8,) from
    :func:`arm_terms_kernel`'s ``terms`` (see :func:`interaction_wrench_kernel`)."""
    _k, Ma, ha, R, vb = terms
    n0, n1, n2 = _nu_lin(R, v, vb, vdot[0], vdot[1], vdot[2])
    nud = (n0, n1, n2, vdot[3], vdot[4], vdot[5], vdot[6], vdot[7])
    for i in range(6):
        s = ha[i]
        for j in range(8):
            s += Ma[_ut(i, j)] * nud[j]
        out[i] = -s


@njit(cache=True, error_model="numpy", _nrt=False, inline="always")
def joint_terms_from_terms(terms, v, base_acc, M_arm, N_arm):
    """``M_arm``, ``N_arm`` of :func:`arm_joint_terms_kernel` at the base accelerations
    ``base_acc`` (6,) from :func:`arm_terms_kernel`'s ``terms``."""
    k, Ma, ha, R, vb = terms
    n0, n1, n2 = _nu_lin(R, v, vb, base_acc[0], base_acc[1], base_acc[2])
    nud = (n0, n1, n2, base_acc[3], base_acc[4], base_acc[5])
    for i in range(2):
        s = ha[6 + i]
        for j in range(6):
            s += Ma[_ut(6 + i, j)] * nud[j]
        N_arm[i] = -s
        M_arm[i, 0] = Ma[_ut(6 + i, 6)]
        M_arm[i, 1] = Ma[_ut(6 + i, 7)]
    N_arm[0] -= k[_gen.K_B1] * v[6]
    N_arm[1] -= k[_gen.K_B2] * v[7]


@njit(cache=True, error_model="numpy", _nrt=False)
def interaction_wrench_kernel(p, q, v, vdot, mp, out):
    """Wrench ``out`` (6,) = ``[F_mq, M_mq]`` in {B} of the arm (links 0, 1, 2, payload)
    on the quadrotor at the accelerations ``vdot`` (8,), public coordinates (Eq.
    interact_f_M); same contract as :func:`interaction_wrench_kane`.

    It is minus the arm-only rows 0..5 of ``M_a nu_dot + h_a``.
    """
    wrench_from_terms(arm_terms_kernel(p, q, v, mp), v, vdot, out)


@njit(cache=True, error_model="numpy", _nrt=False)
def arm_joint_terms_kernel(p, q, v, base_acc, mp, M_arm, N_arm):
    """Joint-space terms (Eqs. arm1-arm2): ``M_arm theta_dd = tau_j + N_arm`` given the
    base's accelerations ``base_acc`` (6,) (public coordinates); same contract as
    :func:`arm_joint_terms_kane`.  ``N = -(M_jb nu_dot_b + h_j + b qd)``."""
    joint_terms_from_terms(arm_terms_kernel(p, q, v, mp), v, base_acc, M_arm, N_arm)


@njit(cache=True, error_model="numpy", _nrt=False)
def _system_terms(p, q, v, mp, M, h, R, v_b):
    """Whole-system ``M`` (8, 8), ``h`` (8,) in ``nu`` from the generated arm terms plus
    the quadrotor body; ``R_IB`` (3, 3) and ``v_b`` (3,) beside.  Returns the constants."""
    k = _gen.body_constants(p, mp)
    Ma, ha, Rt, vb = _gen.arm_terms(k, _state(q, v))
    for i in range(8):
        for j in range(i, 8):
            M[i, j] = Ma[_ut(i, j)]
            M[j, i] = M[i, j]
        h[i] = ha[i]
    for i in range(3):
        v_b[i] = vb[i]
        for j in range(3):
            R[i, j] = Rt[3 * i + j]
    mb = k[_gen.K_MB]
    inertia = (k[_gen.K_IX], k[_gen.K_IY], k[_gen.K_IZ])
    g = k[_gen.K_G]
    w0, w1, w2 = v[3], v[4], v[5]
    c0, c1, c2 = _cross(w0, w1, w2, vb[0], vb[1], vb[2])
    g1, g2, g3 = _cross(w0, w1, w2, inertia[0] * w0, inertia[1] * w1, inertia[2] * w2)
    cw = (c0, c1, c2)
    gw = (g1, g2, g3)
    for i in range(3):
        M[i, i] += mb
        M[3 + i, 3 + i] += inertia[i]
        h[i] += mb * (cw[i] + g * R[2, i])  # m (omega x v_b - g_b), g_b = -g R^T e3
        h[3 + i] += gw[i]
    return k


@njit(cache=True, error_model="numpy", _nrt=True)
def mass_bias_kernel(p, q, v, mp, M_out, h_out):
    """Mass matrix and bias forces in the public coordinates ``v = [v_I, omega_b, qd]``
    (same contract as :func:`mass_bias_kane`)."""
    M = np.empty((8, 8))
    h = np.empty(8)
    R = np.empty((3, 3))
    v_b = np.empty(3)
    _system_terms(p, q, v, mp, M, h, R, v_b)
    public_terms(R, v, v_b, M, h, M_out, h_out)


@njit(cache=True, error_model="numpy", _nrt=True)
def energy_kernel(p, q, v, mp):
    """Kinetic and potential energy ``(T, V)`` [J] (potential zero at Z = 0); same
    contract as :func:`energy_kane`.  ``V = g (m_tot Z + e3^T R_IB sum_k m_k c_k)``,
    the first moment ``sum m_k c_k`` read off ``M[0:3, 3:6] = -[m c]x``."""
    M = np.empty((8, 8))
    h = np.empty(8)
    R = np.empty((3, 3))
    v_b = np.empty(3)
    k = _system_terms(p, q, v, mp, M, h, R, v_b)
    nu = (v_b[0], v_b[1], v_b[2], v[3], v[4], v[5], v[6], v[7])
    kin = 0.0
    for i in range(8):
        for j in range(8):
            kin += 0.5 * nu[i] * M[i, j] * nu[j]
    mc = (M[1, 5], -M[0, 5], M[0, 4])
    pot = k[_gen.K_G] * (M[0, 0] * q[2] + R[2, 0] * mc[0] + R[2, 1] * mc[1] + R[2, 2] * mc[2])
    return kin, pot
