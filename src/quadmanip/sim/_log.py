"""The log stage: what the loop writes per sample, and the columns made after the run.

Inside the loop (:func:`log_sample`) only raw signals are copied -- no kinematics:

``full`` (n, F_SIZE), every control sample
    the state, the reference and command entries that define the desired
    configuration, what the controller was given and the saturation flags: what the
    summary needs at the full rate, whatever is stored (issue 9: summary figures are
    always computed at the full rate);
``stored`` (ceil(n / every), S_SIZE), every ``every``-th sample (``[sim] log_every``)
    the rest of :data:`~quadmanip.sim.columns.LOG_COLUMNS`: PWM, applied and
    commanded inputs, rotor speeds, payload, sensor counts.

After the run the summary's pass (:func:`quadmanip.sim._post.post_run`, compiled)
makes the end-effector pose, its desired pose and the two errors (:func:`ee_row`) and
the figures from ``full``; when the log is kept, :func:`assemble` builds the
:data:`LOG_COLUMNS` table at the stored samples from ``full``, ``stored`` and those
end-effector columns (or, without them, computes them: :func:`ee_columns`).  Moving
the kinematics out of the loop saved ~1.1 us per sample (two forward kinematics and an
error angle, issue 9); the pass costs ~0.3 us per sample once
(``benchmarks/bench_mission.py``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..kinematics._kernels import euler_zyx, forward_kinematics_into, rotation_angle
from ..params.layout import N_ROTORS
from ..signals import (
    A_PWM,
    A_SAT_ROTOR,
    A_SAT_SERVO,
    A_U,
    C_PHI_D,
    C_THETA_D,
    C_U,
    LM_ACT,
    LM_OMEGA,
    LM_PAYLOAD,
    M_Q,
    M_V,
    NRA,
    NRV,
    REF_ATT,
    REF_POS,
    RV_PSI,
    RV_TH1,
    RV_TH2,
    RV_X,
    RV_Y,
    RV_Z,
    chain,
)
from ..state import IPHI, IPSI, ITH1, ITH2, ITHETA, IX, IY, IZ, NQ, NU, NV, NX
from ._sensing import N_SENSORS, S_ACCEL, ST_COUNT
from .columns import COL, EST_NAMES, LOG_COLUMNS, N_LOG, SENSOR_COUNT_NAMES

__all__ = ["FULL", "STORED", "STORED_ONLY", "assemble", "ee_columns", "ee_position_error",
           "ee_row", "fk_scratch", "full_table", "log_sample"]

#: Number of vehicle entries of ``q`` (and of ``v``) the controller's view logs.
N_EST = len(EST_NAMES) // 2
#: Sensors counted in the log: all but the accelerometer (read with the gyro).
N_COUNTED = len(SENSOR_COUNT_NAMES)
assert N_COUNTED == N_SENSORS - 1

#: Columns written every sample.
FULL = chain("full-rate log", [("x", NX), ("ref_pos", NRV), ("phi_d", 1), ("theta_d", 1),
                               ("ref_att", NRA), ("est_q", N_EST), ("est_v", N_EST),
                               ("sat_rotor", 1), ("sat_servo", 1)])
F_X = FULL.offset("x")
F_REF_POS = FULL.offset("ref_pos")
F_PHI_D = FULL.offset("phi_d")
F_THETA_D = FULL.offset("theta_d")
F_REF_ATT = FULL.offset("ref_att")
F_EST_Q = FULL.offset("est_q")
F_EST_V = FULL.offset("est_v")
F_SAT_ROTOR = FULL.offset("sat_rotor")
F_SAT_SERVO = FULL.offset("sat_servo")
F_SIZE = FULL.size

#: Columns written every ``log_every``-th sample.
STORED = chain("stored log", [("pwm", N_ROTORS), ("u", NU), ("cmd", NU), ("omega", N_ROTORS),
                              ("payload", 1), ("counts", N_COUNTED)])
S_PWM = STORED.offset("pwm")
S_U = STORED.offset("u")
S_CMD = STORED.offset("cmd")
S_OMEGA = STORED.offset("omega")
S_PAYLOAD = STORED.offset("payload")
S_COUNTS = STORED.offset("counts")
S_SIZE = STORED.size


@njit(cache=True, error_model="numpy", _nrt=False, inline="always")
def log_sample(log, k, x, ref, cmd, meas, mem, sensing):
    """Copy sample ``k``'s signals into ``log = (full, stored, every)``."""
    full, stored, every = log
    row = full[k]
    for i in range(NX):
        row[F_X + i] = x[i]
    for i in range(NRV):
        row[F_REF_POS + i] = ref[REF_POS + i]
    row[F_PHI_D] = cmd[C_PHI_D]
    row[F_THETA_D] = cmd[C_THETA_D]
    for i in range(NRA):
        row[F_REF_ATT + i] = ref[REF_ATT + i]
    for i in range(N_EST):
        row[F_EST_Q + i] = meas[M_Q + i]
        row[F_EST_V + i] = meas[M_V + i]
    row[F_SAT_ROTOR] = mem[LM_ACT + A_SAT_ROTOR]
    row[F_SAT_SERVO] = mem[LM_ACT + A_SAT_SERVO]
    if k % every != 0:
        return
    srow = stored[k // every]
    for i in range(N_ROTORS):
        srow[S_PWM + i] = mem[LM_ACT + A_PWM + i]
        srow[S_OMEGA + i] = mem[LM_OMEGA + i]
    for i in range(NU):
        srow[S_U + i] = mem[LM_ACT + A_U + i]
        srow[S_CMD + i] = cmd[C_U + i]
    srow[S_PAYLOAD] = mem[LM_PAYLOAD]
    if sensing is not None:
        _spec, sst, _noise, _rec, _ng = sensing
        j = 0
        for s in range(N_SENSORS):
            if s != S_ACCEL:
                srow[S_COUNTS + j] = sst[ST_COUNT + s]
                j += 1
    else:
        for i in range(N_COUNTED):
            srow[S_COUNTS + i] = 0.0


@njit(cache=True, error_model="numpy", _nrt=True, inline="always")
def fk_scratch():
    """Scratch of :func:`ee_row`: that of
    :func:`~quadmanip.kinematics._kernels.forward_kinematics_into` (``R_ib``, ``R_b1``,
    ``R_b2`` (3, 3), ``o1``, ``o2`` (3,)) and the last desired configuration (NQ,),
    NaN until the first row."""
    return (np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3)), np.empty(3), np.empty(3),
            np.full(NQ, np.nan))


@njit(cache=True, error_model="numpy", _nrt=False, inline="always")
def ee_row(p, q, q_level, T, Td, ang, row, fk):
    """``row`` (14,) = the end-effector pose (x, y, z, phi, theta, psi) at ``q``, the
    desired one at ``q_level`` (the planned, level configuration), the position error
    [m] and the rotation angle between the two frames [rad] (thesis-notes: not Euler
    differences); ``T``, ``Td`` (4, 4), ``ang`` (3,) and ``fk`` (:func:`fk_scratch`)
    scratch: it allocates nothing (it runs per sample).  One forward kinematics
    per configuration (``ee_pose_kernel`` is the same transform and ZYX angles): the one
    place the log's end-effector columns are made (:func:`ee_columns`, and the summary's
    pass :func:`quadmanip.sim._post.post_run`).

    Rows are made in order with the same ``T``, ``Td``, ``row`` and ``fk``: when
    ``q_level`` equals the previous row's entry for entry (a hold: most of a mission),
    ``Td`` and the desired pose ``row[6:12]`` are the previous row's, not evaluated
    again (the same numbers: the same function of the same inputs).
    """
    R_ib, R_b1, R_b2, o1, o2, q_last = fk
    same = True
    for i in range(NQ):
        if q_level[i] != q_last[i]:  # NaN (the first row) is never equal
            same = False
    if not same:
        forward_kinematics_into(p, q_level, Td, R_ib, R_b1, R_b2, o1, o2)
        for i in range(3):
            row[6 + i] = Td[i, 3]
        euler_zyx(Td[:3, :3], ang)
        for i in range(3):
            row[9 + i] = ang[i]
        for i in range(NQ):
            q_last[i] = q_level[i]
    forward_kinematics_into(p, q, T, R_ib, R_b1, R_b2, o1, o2)
    for i in range(3):
        row[i] = T[i, 3]
    euler_zyx(T[:3, :3], ang)
    for i in range(3):
        row[3 + i] = ang[i]
    row[12] = math.sqrt((T[0, 3] - Td[0, 3]) ** 2 + (T[1, 3] - Td[1, 3]) ** 2
                        + (T[2, 3] - Td[2, 3]) ** 2)
    row[13] = rotation_angle(T[:3, :3], Td[:3, :3])


# nogil: a batch assembles its runs on several threads
@njit(cache=True, error_model="numpy", _nrt=True, nogil=True)
def ee_columns(p, q, q_level, ee, ee_d, pos_err, rot_err):
    """End-effector pose of each row of ``q`` (n, 8) and of ``q_level`` (the planned,
    level configuration), the position error [m] and the rotation angle between the
    two frames [rad] (:func:`ee_row`)."""
    T = np.empty((4, 4))
    Td = np.empty((4, 4))
    ang = np.empty(3)
    row = np.empty(14)
    fk = fk_scratch()
    for k in range(q.shape[0]):
        ee_row(p, q[k], q_level[k], T, Td, ang, row, fk)
        for i in range(6):
            ee[k, i] = row[i]
            ee_d[k, i] = row[6 + i]
        pos_err[k] = row[12]
        rot_err[k] = row[13]


#: The stored log's blocks: (first LOG_COLUMNS name, offset in ``stored``, width).
STORED_BLOCKS: tuple[tuple[str, int, int], ...] = (
    ("u1", S_PWM, N_ROTORS), ("T", S_U, NU), ("T_cmd", S_CMD, NU),
    ("omega1", S_OMEGA, N_ROTORS), ("payload_mass", S_PAYLOAD, 1),
    (SENSOR_COUNT_NAMES[0], S_COUNTS, N_COUNTED))
#: LOG_COLUMNS names only the stored log holds (every other column is full-rate).
STORED_ONLY: frozenset[str] = frozenset(
    LOG_COLUMNS[COL[name] + i] for name, _off, width in STORED_BLOCKS for i in range(width))


def _ee_from_full(full: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, ...]:
    """``(ee, ee_d, pos_err, rot_err)`` of the rows of ``full``: the end effector, the
    desired one (the planned, level configuration, as inverse kinematics) and the
    errors between them."""
    n = full.shape[0]
    ref = full[:, F_REF_POS:F_REF_POS + NRV]
    q_level = np.zeros((n, NQ))
    for i, j in ((IX, RV_X), (IY, RV_Y), (IZ, RV_Z), (IPSI, RV_PSI), (ITH1, RV_TH1),
                 (ITH2, RV_TH2)):
        q_level[:, i] = ref[:, j]
    ee = np.empty((n, 6))
    ee_d = np.empty((n, 6))
    pe = np.empty(n)
    re = np.empty(n)
    ee_columns(p, np.ascontiguousarray(full[:, F_X:F_X + NQ]), q_level, ee, ee_d, pe, re)
    return ee, ee_d, pe, re


def ee_position_error(full: np.ndarray, p: np.ndarray) -> np.ndarray:
    """The end-effector position error of the rows of ``full`` (the ``ee_pos_err``
    column, bit for bit): what the envelope guard checks chunk by chunk."""
    return _ee_from_full(full, p)[2]


def full_table(full: np.ndarray, Tc: float, p: np.ndarray, has_arm: bool,
               ee: np.ndarray | None = None) -> np.ndarray:
    """The full-rate columns of LOG_COLUMNS that derive from ``full`` (others NaN);
    ``ee`` (n, 14): the end-effector columns already made (:func:`ee_row`'s, by the
    summary's pass), else they are made here."""
    n = full.shape[0]
    out = np.full((n, N_LOG), np.nan)
    out[:, COL["t"]] = np.arange(n) * Tc
    x = full[:, F_X:F_X + NX]
    qcol, vcol, qd = COL["X"], COL["Xd"], COL["X_d"]
    out[:, qcol:qcol + NQ] = x[:, :NQ]
    out[:, vcol:vcol + NV] = x[:, NQ:]
    ref = full[:, F_REF_POS:F_REF_POS + NRV]
    est = COL[EST_NAMES[0]]
    out[:, est:est + N_EST] = full[:, F_EST_Q:F_EST_Q + N_EST]
    out[:, est + N_EST:est + 2 * N_EST] = full[:, F_EST_V:F_EST_V + N_EST]
    out[:, COL["sat_rotor"]] = full[:, F_SAT_ROTOR]
    out[:, COL["sat_servo"]] = full[:, F_SAT_SERVO]
    if has_arm:
        # desired configuration: the plan with the controller's phi_d, theta_d
        for i, j in ((IX, RV_X), (IY, RV_Y), (IZ, RV_Z), (IPSI, RV_PSI), (ITH1, RV_TH1),
                     (ITH2, RV_TH2)):
            out[:, qd + i] = ref[:, j]
        out[:, qd + IPHI] = full[:, F_PHI_D]
        out[:, qd + ITHETA] = full[:, F_THETA_D]
        if ee is not None:
            ee, ee_d, pe, re = ee[:n, :6], ee[:n, 6:12], ee[:n, 12], ee[:n, 13]
        else:
            ee, ee_d, pe, re = _ee_from_full(full, p)
        e0, e1 = COL["x_ee"], COL["x_ee_d"]
        out[:, e0:e0 + 6] = ee
        out[:, e1:e1 + 6] = ee_d
        out[:, COL["ee_pos_err"]] = pe
        out[:, COL["ee_rot_err"]] = re
    else:
        # the rig: the arm is absent (joints NaN), the pivot holds X, Y, Z where they are
        for i in (ITH1, ITH2):
            out[:, qcol + i] = np.nan
            out[:, vcol + i] = np.nan
        for i in (IX, IY, IZ):
            out[:, qd + i] = x[:, i]
        for i in range(NRA):
            out[:, qd + IPHI + i] = full[:, F_REF_ATT + i]
    return out


def assemble(full: np.ndarray, stored: np.ndarray, every: int, Tc: float, p: np.ndarray,
             has_arm: bool, ee: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """``(log, full_table)``: the LOG_COLUMNS table at the stored samples (every
    ``every``-th of the ``len(full)`` samples) and the full-rate table (the stored
    columns NaN between stored samples); ``ee`` as :func:`full_table`."""
    tab = full_table(full, Tc, p, has_arm, ee)
    # every sample stored: the table itself (a copy of it cost ~10 % of the post-run pass)
    log = tab if every == 1 else tab[::every].copy()
    m = log.shape[0]
    s = stored[:m]
    for name, off, width in STORED_BLOCKS:
        c = COL[name]
        log[:, c:c + width] = s[:, off:off + width]
    if every == 1:
        return log, log
    return log, tab
