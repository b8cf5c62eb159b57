"""The run's figures of merit, compiled: what ``summary.json`` reports, from the loop's log.

One pass after the loop (:func:`post_run`), in the same compiled world as the loop, so a
batch computes every vehicle's figures inside its one compiled call (``prange`` over
the vehicles: :mod:`quadmanip.sim.batch`) and :func:`~quadmanip.sim.simulate` calls the
same function for its one vehicle.  Python only turns the flat result (``FIGURES``) into
the summary dictionary (:func:`quadmanip.sim.summary.figures_dict`).

Three stages, each declared once:

1. **input rows** (:data:`INPUT`): per sample the configuration, its desired value, the
   end-effector pose and its desired one, the two end-effector errors, the saturation
   flags, the velocities and what the controller was given.  :func:`post_run` makes them
   from the raw full-rate log (``_log.FULL``), with the end effector's forward kinematics
   (:func:`quadmanip.sim._log.ee_row`, the one written for the log's columns);
   :func:`quadmanip.sim.summary.summarize` from a table of columns;
2. **series** (:data:`SERIES`, :func:`series_row`): the per-sample quantities the
   figures reduce -- the 14 tracking errors (angles wrapped to (-pi, pi]), the
   end-effector errors, the flags, the joints, the 9 estimation errors (the attitude
   error a rotation angle: :func:`~quadmanip.kinematics._kernels.rotation_angle`);
3. **reduction** (:func:`reduce_series`): RMS, max, the event and hold windows, the
   saturation counts, the joint-limit violation, written at the offsets of
   :data:`FIGURES` (a header, then :data:`EVENT_FIGURES` per event and
   :data:`HOLD_FIGURES` per hold: :func:`figures_size`).

Sums are numpy's pairwise summation, reproduced (:func:`pairwise_sum`: blocks of up to
128 in 8 accumulators, halves split at multiples of 8), so a mean or an RMS here equals
``np.mean`` / ``np.sqrt(np.mean(x**2))`` of the same values bit for bit
(``tests/sim/test_post.py`` checks the figures against an independent numpy
computation).  Maxima propagate NaN as ``np.max`` does.

The envelope verdict (:func:`quadmanip.sim.envelope.first_exit_scan`) is taken in the
same pass: a lost run's figures stop at the verdict's sample, as its result does.
Measured (``benchmarks/bench_sweep.py`` phases, one core, quiet): the old post-run pass
in Python (``_log.assemble``, the envelope, ``summarize`` in numpy) cost 2.7 us per
sample, 1.5x the loop; this pass costs ~0.3 us (the two forward kinematics are most
of it).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..control.authority import bound_runs
from ..kinematics._kernels import rotation_angle
from ..rotations import rot_zyx
from ..signals import (
    NRV,
    RV_PSI,
    RV_TH1,
    RV_TH2,
    RV_X,
    RV_Y,
    RV_Z,
    STATUS_COMMAND,
    STATUS_OK,
    chain,
)
from ..state import IPHI, IPSI, ITH1, ITH2, ITHETA, IX, IY, IZ, NQ, NU, NV, Q_NAMES
from ._log import (
    F_EST_Q,
    F_EST_V,
    F_PHI_D,
    F_REF_POS,
    F_SAT_ROTOR,
    F_SAT_SERVO,
    F_THETA_D,
    F_X,
    N_EST,
    S_CMD,
    ee_row,
    fk_scratch,
)
from .columns import EE_NAMES
from .envelope import first_exit_scan

__all__ = ["ERR_NAMES", "EST_NAMES_STATS", "EVENT_FIGURES", "EVENT_WINDOW_S", "FIGURES",
           "HOLD_FIGURES", "INPUT", "SERIES", "figures_size", "pairwise_sum", "post_run",
           "reduce_series", "samples_kept", "series_from_inputs", "series_row"]

#: Length of the window after a pick or place in which the peak deviation is taken [s].
EVENT_WINDOW_S = 5.0

#: The tracking errors reported (``errors.<name>``): the configuration, the end effector.
ERR_NAMES: tuple[str, ...] = Q_NAMES + EE_NAMES
N_ERR = len(ERR_NAMES)
_ANGLE_NAMES = {"phi", "theta", "psi", "phi_ee", "theta_ee", "psi_ee"}
#: 1.0 where the error is an angle (wrapped), per ERR_NAMES entry.
ERR_WRAP = np.array([1.0 if n in _ANGLE_NAMES else 0.0 for n in ERR_NAMES])
#: The estimation errors reported (``estimation.<name>``).
EST_NAMES_STATS: tuple[str, ...] = ("phi", "theta", "psi", "attitude", "rates", "altitude",
                                    "horizontal", "vertical_speed", "horizontal_speed")
N_EST_STATS = len(EST_NAMES_STATS)

#: One sample's inputs.
INPUT = chain("summary input", [("q", NQ), ("q_d", NQ), ("ee", 6), ("ee_d", 6),
                                ("ee_pos_err", 1), ("ee_rot_err", 1), ("sat_rotor", 1),
                                ("sat_servo", 1), ("v", NV), ("est_q", N_EST),
                                ("est_v", N_EST)])
IN_Q = INPUT.offset("q")
IN_QD = INPUT.offset("q_d")
IN_EE = INPUT.offset("ee")
IN_EED = INPUT.offset("ee_d")
IN_PE = INPUT.offset("ee_pos_err")
IN_RE = INPUT.offset("ee_rot_err")
IN_SAT_ROTOR = INPUT.offset("sat_rotor")
IN_SAT_SERVO = INPUT.offset("sat_servo")
IN_V = INPUT.offset("v")
IN_EST_Q = INPUT.offset("est_q")
IN_EST_V = INPUT.offset("est_v")
IN_SIZE = INPUT.size
# _log.ee_row's 14 entries land on ee, ee_d, ee_pos_err, ee_rot_err in one copy
assert (IN_EED, IN_PE, IN_RE) == (IN_EE + 6, IN_EE + 12, IN_EE + 13)

#: The per-sample series the figures reduce (rows of a (SE_SIZE, n) array).
SERIES = chain("summary series", [("err", N_ERR), ("ee_pos", 1), ("ee_rot", 1),
                                  ("sat_rotor", 1), ("sat_servo", 1), ("theta1", 1),
                                  ("theta2", 1), ("est", N_EST_STATS), ("t", 1)])
SE_ERR = SERIES.offset("err")
SE_EE_POS = SERIES.offset("ee_pos")
SE_EE_ROT = SERIES.offset("ee_rot")
SE_SAT_ROTOR = SERIES.offset("sat_rotor")
SE_SAT_SERVO = SERIES.offset("sat_servo")
SE_TH1 = SERIES.offset("theta1")
SE_TH2 = SERIES.offset("theta2")
SE_EST = SERIES.offset("est")
SE_T = SERIES.offset("t")
SE_SIZE = SERIES.size

#: The figures of a run, flat: a header, then EVENT_FIGURES per event, HOLD_FIGURES per
#: hold.  ``errors`` and ``estimation`` hold (rms, max) pairs in ERR_NAMES /
#: EST_NAMES_STATS order; ``bounds`` (samples at the bound, longest run) per command
#: entry; ``lost`` (since, k, error) of the envelope's verdict, k = -1 when not lost.
FIGURES = chain("run figures", [("n", 1), ("t_span", 2), ("errors", 2 * N_ERR),
                                ("ee_position", 2), ("ee_orientation", 2),
                                ("sat_counts", 2), ("joint_violation", 1),
                                ("estimation", 2 * N_EST_STATS), ("bounds", 2 * NU),
                                ("stored_rows", 1), ("lost", 3)])
FG_N = FIGURES.offset("n")
FG_T = FIGURES.offset("t_span")
FG_ERR = FIGURES.offset("errors")
FG_EE_POS = FIGURES.offset("ee_position")
FG_EE_ROT = FIGURES.offset("ee_orientation")
FG_SAT = FIGURES.offset("sat_counts")
FG_JOINT = FIGURES.offset("joint_violation")
FG_EST = FIGURES.offset("estimation")
FG_BOUNDS = FIGURES.offset("bounds")
FG_STORED = FIGURES.offset("stored_rows")
FG_LOST = FIGURES.offset("lost")
FG_SIZE = FIGURES.size
#: Per event: samples in its window, peak position and orientation error.
EVENT_FIGURES = chain("event figures", [("n", 1), ("peak_pos", 1), ("peak_rot", 1)])
EV_N = EVENT_FIGURES.offset("n")
EV_PEAK_POS = EVENT_FIGURES.offset("peak_pos")
EV_PEAK_ROT = EVENT_FIGURES.offset("peak_rot")
EV_SIZE = EVENT_FIGURES.size
#: Per hold: samples in it, mean / max / final of the two end-effector errors.
HOLD_FIGURES = chain("hold figures", [("n", 1), ("pos_mean", 1), ("pos_max", 1),
                                      ("rot_mean", 1), ("rot_max", 1), ("pos_final", 1),
                                      ("rot_final", 1)])
HD_N = HOLD_FIGURES.offset("n")
HD_POS_MEAN = HOLD_FIGURES.offset("pos_mean")
HD_POS_MAX = HOLD_FIGURES.offset("pos_max")
HD_ROT_MEAN = HOLD_FIGURES.offset("rot_mean")
HD_ROT_MAX = HOLD_FIGURES.offset("rot_max")
HD_POS_FINAL = HOLD_FIGURES.offset("pos_final")
HD_ROT_FINAL = HOLD_FIGURES.offset("rot_final")
HD_SIZE = HOLD_FIGURES.size


def figures_size(n_events: int, n_holds: int) -> int:
    """Length of the flat figures of a run with ``n_events`` events and ``n_holds`` holds."""
    return FG_SIZE + n_events * EV_SIZE + n_holds * HD_SIZE


# --------------------------------------------------------------------------- reductions
@njit(cache=True, error_model="numpy", _nrt=True, inline="always")
def _leaf_sum(a, lo, n):
    """numpy's pairwise block (n <= 128): a plain loop below 8, else 8 accumulators."""
    if n < 8:
        res = 0.0
        for i in range(lo, lo + n):
            res += a[i]
        return res
    r = np.empty(8)
    for j in range(8):
        r[j] = a[lo + j]
    m = n - n % 8
    i = 8
    while i < m:
        for j in range(8):
            r[j] += a[lo + i + j]
        i += 8
    res = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]))
    while i < n:
        res += a[lo + i]
        i += 1
    return res


@njit(cache=True, error_model="numpy", _nrt=True, nogil=True)
def pairwise_sum(a, lo, n):
    """``sum(a[lo:lo + n])`` in numpy's pairwise order
    (``numpy/_core/src/umath/loops_utils.h.src``: blocks of at most 128, a longer range
    split in halves at a multiple of 8), equal to ``np.sum`` of the same contiguous
    values bit for bit.  The recursion runs on an explicit stack: numba cannot load a
    recursive function from its cache (an unresolved symbol at link time)."""
    if n <= 128:
        return _leaf_sum(a, lo, n)
    f_lo = np.empty(64, dtype=np.int64)  # depth <= log2(n / 128) + 1
    f_n = np.empty(64, dtype=np.int64)
    f_stage = np.empty(64, dtype=np.int64)
    f_left = np.empty(64)
    sp = 0
    f_lo[0], f_n[0], f_stage[0] = lo, n, 0
    ret = 0.0
    while True:
        L, N, stage = f_lo[sp], f_n[sp], f_stage[sp]
        n2 = N // 2
        n2 -= n2 % 8
        if stage == 0:  # the left half
            f_stage[sp] = 1
            if n2 <= 128:
                ret = _leaf_sum(a, L, n2)
            else:
                sp += 1
                f_lo[sp], f_n[sp], f_stage[sp] = L, n2, 0
        elif stage == 1:  # ret is the left half's sum; the right half
            f_left[sp] = ret
            f_stage[sp] = 2
            if N - n2 <= 128:
                ret = _leaf_sum(a, L + n2, N - n2)
            else:
                sp += 1
                f_lo[sp], f_n[sp], f_stage[sp] = L + n2, N - n2, 0
        else:  # ret is the right half's sum
            ret = f_left[sp] + ret
            sp -= 1
            if sp < 0:
                return ret


@njit(cache=True, error_model="numpy", inline="always")
def _max(a, n, absolute):
    """``np.max`` (of ``abs`` with ``absolute``) of ``a[:n]``: NaN if any is NaN."""
    m = -math.inf
    for i in range(n):
        x = abs(a[i]) if absolute else a[i]
        if x != x:
            return math.nan
        if x > m:
            m = x
    return m


@njit(cache=True, error_model="numpy", inline="always")
def _stats(a, n, sq, out, o):
    """``out[o], out[o + 1] = rms, max |.|`` of ``a[:n]`` (NaN, NaN when empty); ``sq``
    (n,) scratch for the squares (``np.sqrt(np.mean(a**2))``)."""
    if n == 0:
        out[o] = math.nan
        out[o + 1] = math.nan
    else:
        for i in range(n):
            sq[i] = a[i] * a[i]
        out[o] = math.sqrt(pairwise_sum(sq, 0, n) / n)
        out[o + 1] = _max(a, n, True)


@njit(cache=True, error_model="numpy", inline="always")
def _wrap(e):
    if e == 0.0:
        return e  # atan2(sin(+-0), cos(+-0)) = +-0: the estimate errors of a true-state run
    return math.atan2(math.sin(e), math.cos(e))


@njit(cache=True, error_model="numpy", _nrt=False, nogil=True)
def series_row(r, S, k, has_est, Ra, Rb):
    """Column ``k`` of the series ``S`` (SERIES rows) from the input row ``r`` (INPUT);
    ``Ra``, ``Rb`` (3, 3) scratch."""
    for i in range(NQ):
        e = r[IN_QD + i] - r[IN_Q + i]
        S[SE_ERR + i, k] = _wrap(e) if ERR_WRAP[i] > 0.0 else e
    for i in range(6):
        e = r[IN_EED + i] - r[IN_EE + i]
        S[SE_ERR + NQ + i, k] = _wrap(e) if ERR_WRAP[NQ + i] > 0.0 else e
    S[SE_EE_POS, k] = r[IN_PE]
    S[SE_EE_ROT, k] = r[IN_RE]
    S[SE_SAT_ROTOR, k] = r[IN_SAT_ROTOR]
    S[SE_SAT_SERVO, k] = r[IN_SAT_SERVO]
    S[SE_TH1, k] = r[IN_Q + ITH1]
    S[SE_TH2, k] = r[IN_Q + ITH2]
    if not has_est:
        return
    q, qe, v, ve = IN_Q, IN_EST_Q, IN_V, IN_EST_V
    for i in range(3):  # phi, theta, psi
        S[SE_EST + i, k] = _wrap(r[qe + IPHI + i] - r[q + IPHI + i])
    if (r[qe + IPHI] == r[q + IPHI] and r[qe + ITHETA] == r[q + ITHETA]
            and r[qe + IPSI] == r[q + IPSI]):
        # the same attitude (a run on the true state): the angle below is exactly 0.0
        # (E = R^T R has E_ij and E_ji summed from the same products, so the vee part
        # is 0, and atan2(0, (tr E - 1) / 2 ~ 1) = +0), without two rotations and an
        # atan2 per sample
        S[SE_EST + 3, k] = 0.0
    else:
        rot_zyx(r[q + IPHI], r[q + ITHETA], r[q + IPSI], Ra)
        rot_zyx(r[qe + IPHI], r[qe + ITHETA], r[qe + IPSI], Rb)
        S[SE_EST + 3, k] = rotation_angle(Ra, Rb)
    rates = 0.0
    for i in range(3):  # p, q, r follow Xd, Yd, Zd in v
        d = r[ve + 3 + i] - r[v + 3 + i]
        rates += d * d
    S[SE_EST + 4, k] = math.sqrt(rates)
    S[SE_EST + 5, k] = r[qe + IZ] - r[q + IZ]
    S[SE_EST + 6, k] = math.hypot(r[qe + IX] - r[q + IX], r[qe + IY] - r[q + IY])
    S[SE_EST + 7, k] = r[ve + 2] - r[v + 2]
    S[SE_EST + 8, k] = math.hypot(r[ve] - r[v], r[ve + 1] - r[v + 1])


@njit(cache=True, error_model="numpy", _nrt=True, nogil=True)
def series_from_inputs(inp, has_est, S):
    """The series ``S`` (SE_SIZE, n) of the input rows ``inp`` (n, IN_SIZE); ``S[SE_T]``
    is left to the caller."""
    Ra = np.empty((3, 3))
    Rb = np.empty((3, 3))
    for k in range(inp.shape[0]):
        series_row(inp[k], S, k, has_est, Ra, Rb)


@njit(cache=True, error_model="numpy", inline="always")
def _gather(S, row, t, n, a, b, buf):
    """``S[row, :n]`` where ``a <= t <= b`` into ``buf``; returns the count."""
    m = 0
    for k in range(n):
        if t[k] >= a and t[k] <= b:
            buf[m] = S[row, k]
            m += 1
    return m


@njit(cache=True, error_model="numpy", _nrt=True, nogil=True)
def reduce_series(S, n, ev_a, ev_b, h_t0, h_t1, joint_lim, has_joint, has_est, fig):
    """The figures of the first ``n`` samples of ``S`` into ``fig`` (FIGURES): events in
    the windows ``[ev_a, ev_b]``, holds ``[h_t0, h_t1]`` [s] (times ``S[SE_T]``),
    ``joint_lim`` ((lo1, hi1), (lo2, hi2)) [rad] when ``has_joint``."""
    t = S[SE_T]
    fig[FG_N] = n
    fig[FG_T] = t[0] if n > 0 else math.nan
    fig[FG_T + 1] = t[n - 1] if n > 0 else math.nan
    pos = np.empty(n)
    rot = np.empty(n)
    for j in range(N_ERR):
        _stats(S[SE_ERR + j], n, pos, fig, FG_ERR + 2 * j)
    _stats(S[SE_EE_POS], n, pos, fig, FG_EE_POS)
    _stats(S[SE_EE_ROT], n, pos, fig, FG_EE_ROT)
    for j, row in enumerate((SE_SAT_ROTOR, SE_SAT_SERVO)):
        c = 0
        for k in range(n):
            if S[row, k] > 0.0:
                c += 1
        fig[FG_SAT + j] = c
    viol = 0.0
    if has_joint:
        for j, row in enumerate((SE_TH1, SE_TH2)):
            lo, hi = joint_lim[j, 0], joint_lim[j, 1]
            m = 0.0  # np.max(np.maximum(lo - x, x - hi), initial=0.0), NaN propagating
            for k in range(n):
                x = S[row, k]
                d = max(lo - x, x - hi) if x == x else math.nan
                if d != d or m != m:
                    m = math.nan
                elif d > m:
                    m = d
            if m > viol:  # Python's max(viol, m): a NaN m leaves viol
                viol = m
    fig[FG_JOINT] = viol
    if has_est:
        for j in range(N_EST_STATS):
            _stats(S[SE_EST + j], n, pos, fig, FG_EST + 2 * j)
    else:
        fig[FG_EST:FG_EST + 2 * N_EST_STATS] = math.nan
    o = FG_SIZE
    for i in range(ev_a.shape[0]):
        m = _gather(S, SE_EE_POS, t, n, ev_a[i], ev_b[i], pos)
        _gather(S, SE_EE_ROT, t, n, ev_a[i], ev_b[i], rot)
        fig[o + EV_N] = m
        fig[o + EV_PEAK_POS] = _max(pos, m, False) if m > 0 else math.nan
        fig[o + EV_PEAK_ROT] = _max(rot, m, False) if m > 0 else math.nan
        o += EV_SIZE
    for i in range(h_t0.shape[0]):
        m = _gather(S, SE_EE_POS, t, n, h_t0[i], h_t1[i], pos)
        _gather(S, SE_EE_ROT, t, n, h_t0[i], h_t1[i], rot)
        fig[o + HD_N] = m
        if m > 0:
            fig[o + HD_POS_MEAN] = pairwise_sum(pos, 0, m) / m
            fig[o + HD_POS_MAX] = _max(pos, m, False)
            fig[o + HD_ROT_MEAN] = pairwise_sum(rot, 0, m) / m
            fig[o + HD_ROT_MAX] = _max(rot, m, False)
            fig[o + HD_POS_FINAL] = pos[m - 1]
            fig[o + HD_ROT_FINAL] = rot[m - 1]
        else:
            fig[o + 1:o + HD_SIZE] = math.nan
        o += HD_SIZE


# --------------------------------------------------------------------------- a run
@njit(cache=True, error_model="numpy", inline="always")
def samples_kept(status, k_end, k1):
    """Samples of a run to keep after the loop returned ``(status, k_end, .)`` for
    samples up to ``k1 - 1`` (:func:`quadmanip.sim.result.divergence`'s count)."""
    if status == STATUS_OK:
        return k1
    if status == STATUS_COMMAND:
        return k_end
    return k_end + 1


# Why a function of its own with ``_nrt=False``: the per-sample work allocates nothing
# (its scratch comes in), so it runs without numba's reference counting of the row
# views and kernel arguments (``quadmanip.sim._loop``); ``post_run`` allocates.
@njit(cache=True, error_model="numpy", _nrt=False, nogil=True)
def _series(p, Tc, full, n, S, ee, scratch):
    """The series ``S`` of the first ``n`` rows of the full-rate log ``full``, the
    end-effector columns into ``ee`` (its first rows) on the way."""
    r, q_level, T, Td, ang, Ra, Rb, row, fk = scratch
    keep_ee = ee.shape[0] > 0
    for k in range(n):
        f = full[k]
        for i in range(NQ):
            r[IN_Q + i] = f[F_X + i]
            r[IN_V + i] = f[F_X + NQ + i]
        ref = f[F_REF_POS:F_REF_POS + NRV]
        # the desired configuration: the plan with the controller's phi_d, theta_d
        r[IN_QD + IX] = ref[RV_X]
        r[IN_QD + IY] = ref[RV_Y]
        r[IN_QD + IZ] = ref[RV_Z]
        r[IN_QD + IPSI] = ref[RV_PSI]
        r[IN_QD + ITH1] = ref[RV_TH1]
        r[IN_QD + ITH2] = ref[RV_TH2]
        r[IN_QD + IPHI] = f[F_PHI_D]
        r[IN_QD + ITHETA] = f[F_THETA_D]
        # the desired end effector: the planned, level configuration (as IK solved it)
        q_level[IX] = ref[RV_X]
        q_level[IY] = ref[RV_Y]
        q_level[IZ] = ref[RV_Z]
        q_level[IPSI] = ref[RV_PSI]
        q_level[ITH1] = ref[RV_TH1]
        q_level[ITH2] = ref[RV_TH2]
        ee_row(p, f[F_X:F_X + NQ], q_level, T, Td, ang, row, fk)
        for i in range(14):
            r[IN_EE + i] = row[i]  # ee, ee_d, pos_err, rot_err follow each other
        if keep_ee and k < ee.shape[0]:
            for i in range(14):
                ee[k, i] = row[i]
        r[IN_SAT_ROTOR] = f[F_SAT_ROTOR]
        r[IN_SAT_SERVO] = f[F_SAT_SERVO]
        for i in range(N_EST):
            r[IN_EST_Q + i] = f[F_EST_Q + i]
            r[IN_EST_V + i] = f[F_EST_V + i]
        series_row(r, S, k, True, Ra, Rb)
        S[SE_T, k] = k * Tc


@njit(cache=True, error_model="numpy", _nrt=True, nogil=True)
def post_run(post, log, n):
    """The figures of a mission's first ``n`` logged samples into the post bundle.

    ``post = (p, Tc, windows, joint_lim, envelope, bounds, fig, ee)`` (built by
    :func:`quadmanip.sim.result.post_bundle`): the parameter vector, the control period,
    ``windows = (ev_a, ev_b, h_t0, h_t1)``, the joint limits (2, 2), ``envelope =
    (radius, n_hold)``, ``bounds = (lo, hi)`` per command entry (the output bounds of
    :func:`quadmanip.control.authority.output_bound_times`), the figures (written) and
    ``ee`` (m, 14): the log's end-effector columns (pose, desired pose, the two errors)
    of the first ``min(m, n)`` samples (``m = 0`` when no log is kept).  ``log = (full,
    stored, every)`` is the loop's.
    """
    p, Tc, windows, joint_lim, envelope, bounds, fig, ee = post
    full, stored, every = log
    ev_a, ev_b, h_t0, h_t1 = windows
    radius, n_hold = envelope
    S = np.empty((SE_SIZE, n))
    scratch = (np.zeros(IN_SIZE), np.zeros(NQ), np.empty((4, 4)), np.empty((4, 4)),
               np.empty(3), np.empty((3, 3)), np.empty((3, 3)), np.empty(14), fk_scratch())
    _series(p, Tc, full, n, S, ee, scratch)
    since, k_lost, _streak = first_exit_scan(S[SE_EE_POS, :n], 0, radius, n_hold, -1)
    n_eff = n
    fig[FG_LOST] = -1.0
    fig[FG_LOST + 1] = -1.0
    fig[FG_LOST + 2] = math.nan
    if k_lost >= 0:
        n_eff = k_lost + 1
        fig[FG_LOST] = since
        fig[FG_LOST + 1] = k_lost
        fig[FG_LOST + 2] = S[SE_EE_POS, k_lost]
    reduce_series(S, n_eff, ev_a, ev_b, h_t0, h_t1, joint_lim, True, True, fig)
    # the stored rows the result keeps: every every-th of the n_eff samples
    m = (n_eff + every - 1) // every
    fig[FG_STORED] = m
    lo, hi = bounds
    counts = np.zeros((NU, 2), dtype=np.int64)
    bound_runs(stored[:m, S_CMD:S_CMD + NU], lo, hi, counts)
    for i in range(NU):
        fig[FG_BOUNDS + 2 * i] = counts[i, 0]
        fig[FG_BOUNDS + 2 * i + 1] = counts[i, 1]
