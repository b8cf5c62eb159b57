"""All compiled code of the fuzzy core: the numba kernels, their constants, the loops.

One file on purpose: numba's on-disk cache (``cache=True``) is invalidated per source
file, not per callee, so a kernel compiled here would keep a stale copy of a callee
edited in another file. The public, validating wrappers and the mathematical
description live in :mod:`.membership`, :mod:`.defuzz` and :mod:`.rulebase`; the
kernels are re-exported from :mod:`quadmanip.control.fuzzy`. (A compiled caller in
another package has the same limitation: clear its cache after upgrading this one.)
"""

from __future__ import annotations

import math

import numpy as np

from ._jit import kernel, loop

#: Defuzzifier codes the kernels take: exact centre of gravity, centre of area.
COG = 0
COA = 1

# ------------------------------------------------------------------------ membership

@kernel
def tri_kernel(x: float, a: float, b: float, c: float) -> float:
    """Membership degree of ``x`` in the triangle ``tri(a, b, c)``, ``a <= b <= c``.

    ``tri(a, b, c)`` rises linearly from 0 at ``a`` to 1 at ``b`` and falls to 0 at
    ``c``. A *shoulder* has a vertical edge: ``a == b`` (e.g. the DFLC set
    ``N = tri(-1, -1, 0)``) is 1 at ``x == a`` and 0 left of it; ``b == c`` likewise on
    the right. This is the convention of MATLAB's ``trimf`` and scikit-fuzzy's
    ``trimf``. No saturation is applied here (see :func:`partition_kernel`).

    Parameters
    ----------
    x, a, b, c : float
        Input and the triangle's left foot, peak and right foot (not checked).

    Returns
    -------
    float
        Degree in ``[0, 1]`` (0 for a NaN input).
    """
    if not (a <= x <= c):
        return 0.0  # also NaN
    if x < b:
        return (x - a) / (b - a)
    if x > b:
        return (c - x) / (c - b)
    return 1.0


@kernel
def partition_kernel(x: float, lo: float, hi: float, n: int) -> tuple[int, float, float]:
    """Active sets of ``x`` in the uniform ``n``-set triangular partition of ``[lo, hi]``.

    Set ``i`` (0-based) is ``tri(p_{i-1}, p_i, p_{i+1})`` with peaks
    ``p_i = lo + i (hi - lo) / (n - 1)``; the outer sets are shoulders. ``x`` is first
    saturated to ``[lo, hi]`` (thesis: inputs are normalised to the universe; beyond it
    the outermost set holds degree 1). At most two sets are non-zero: ``i`` and
    ``i + 1``, with degrees summing to one. On a peak, the second degree is exactly 0
    when ``(x - lo) (n - 1) / (hi - lo)`` is an integer in floating point (true for
    ``x`` = 0 and the universe edges of the thesis partitions); callers that need the
    strictly active sets (FMRLC, eq. "learn_mech_mu": ``mu > 0``) test ``mu > 0``.

    Parameters
    ----------
    x : float
        Input, finite or infinite. NaN activates no set (both degrees 0), so a rule
        base fires no rule and defuzzifies to its empty-set output.
    lo, hi : float
        Universe of discourse, ``lo < hi``.
    n : int
        Number of sets, ``n >= 2`` (3 for the DFLC, 11 for the FMRLC).

    Returns
    -------
    i : int
        Index of the left active set, ``0 <= i <= n - 2``.
    mu_i : float
        Degree of set ``i``.
    mu_next : float
        Degree of set ``i + 1`` (``1 - mu_i``).
    """
    if x != x:
        return 0, 0.0, 0.0  # NaN: no set active (compiled callers get no rule, not UB)
    if x <= lo:
        return 0, 1.0, 0.0
    if x >= hi:
        return n - 2, 0.0, 1.0
    # Multiply by the (n-1)/(hi-lo) ratio: exact for the thesis partitions at their
    # centre and edges, so an input on a peak activates one set only.
    s = (x - lo) * ((n - 1) / (hi - lo))
    i = int(np.floor(s))
    if i > n - 2:
        i = n - 2
    elif i < 0:
        i = 0
    t = s - i
    if t > 1.0:
        t = 1.0
    elif t < 0.0:
        t = 0.0
    return i, 1.0 - t, t


@loop
def _tri_loop(x, a, b, c, out):
    for k in range(x.size):
        out[k] = tri_kernel(x[k], a[k], b[k], c[k])


@loop
def _partition_loop(x, lo, hi, n, idx, mu0, mu1):
    for k in range(x.size):
        idx[k], mu0[k], mu1[k] = partition_kernel(x[k], lo, hi, n)


# ------------------------------------------------------------------ defuzzification

#: Firing strengths at or below this count as "not fired" in every defuzzifier, so
#: areas and moments (a strength times powers of lengths) stay far from underflow. A
#: complete partition's strongest rule fires at >= 1/2: only degenerate calls see it.
H_MIN = 1e-200
#: An aggregated output set whose area in the universe is below this fraction of its
#: fired sets' own (unclipped) area is empty (its centroid is the empty-set output).
#: Exact area 0 is not a stable test: a set that only touches the universe's edge
#: (support [1, 1.4] in [-1, 1]) keeps a sliver of width ~1e-16 from rounding in one
#: algorithm and none in the other, and the centroid of that sliver is the edge:
#: outputs 1.0 vs 0.0 for the same input (found by hypothesis,
#: tests/control/fuzzy/test_fuzzy_defuzz.py).  Relative, so weakly fired sets (down to
#: H_MIN) keep their centroid; flights are bit-equal with it.
AREA_REL = 1e-12

# Per-triangle record in the scratch of cog_kernel (fields of one valid triangle).
_F_A = 0  # left foot a
_F_XL = 1  # left clip point a + h (b - a)
_F_XR = 2  # right clip point c - h (c - b)
_F_C = 3  # right foot c
_F_W1 = 4  # rising width b - a (0: vertical left edge)
_F_W2 = 5  # falling width c - b (0: vertical right edge)
_F_S = 6  # rising slope 1 / (b - a) (0 if vertical)
_F_T = 7  # falling slope magnitude 1 / (c - b) (0 if vertical)
_F_H = 8  # clip level min(h, 1)
_NF = 9
#: Slope standing in for a vertical edge in the branch-free evaluation (finite, so
#: ``(x - a) * _STEEP`` is never NaN; it exceeds any clip level off the edge).
_STEEP = 1e300
#: Crossings of two clipped triangles' pieces tested per pair (at most one each).
_CROSS_PER_PAIR = 8


@kernel
def cog_workspace_size(m: int) -> int:
    """Length of the float64 scratch :func:`cog_kernel` needs for ``m`` triangles.

    A 9-field record and 4 breakpoints per triangle, plus at most 8 piece crossings
    per pair of triangles (``13 m + 4 m (m - 1)``; 100 for the 4 rules of a
    2-input rule base).
    """
    return (_NF + 4) * m + _CROSS_PER_PAIR * (m * (m - 1) // 2)


@kernel
def _push_if_within(xs, n, x, lo1, hi1, lo2, hi2):
    """Append crossing ``x`` if it lies on both pieces ``[lo1, hi1]``, ``[lo2, hi2]``."""
    if lo1 <= x <= hi1 and lo2 <= x <= hi2:
        xs[n] = x
        return n + 1
    return n


@kernel
def _crossings(w, k, j, xs, n):
    """Append the crossings of the pieces of clipped triangles ``k`` and ``j``.

    Pieces: rising ``(x - a) S`` on ``[a, xl]``, flat ``h`` on ``[xl, xr]``, falling
    ``(c - x) T`` on ``[xr, c]``. Flat-flat pieces never cross; a rising (falling)
    edge meets a lower flat top at ``a + h' (b - a)`` (``c - h' (c - b)``).
    """
    rk = k * _NF
    rj = j * _NF
    ak, xlk, xrk, ck = w[rk + _F_A], w[rk + _F_XL], w[rk + _F_XR], w[rk + _F_C]
    aj, xlj, xrj, cj = w[rj + _F_A], w[rj + _F_XL], w[rj + _F_XR], w[rj + _F_C]
    if ck <= aj or cj <= ak:
        return n  # disjoint supports
    w1k, w2k, sk, tk, hk = (w[rk + _F_W1], w[rk + _F_W2], w[rk + _F_S], w[rk + _F_T],
                            w[rk + _F_H])
    w1j, w2j, sj, tj, hj = (w[rj + _F_W1], w[rj + _F_W2], w[rj + _F_S], w[rj + _F_T],
                            w[rj + _F_H])
    # an edge of the taller one meets the flat top of the lower one
    if hj < hk:
        if w1k > 0.0:
            n = _push_if_within(xs, n, ak + hj * w1k, xlj, xrj, ak, xlk)
        if w2k > 0.0:
            n = _push_if_within(xs, n, ck - hj * w2k, xlj, xrj, xrk, ck)
    elif hk < hj:
        if w1j > 0.0:
            n = _push_if_within(xs, n, aj + hk * w1j, xlk, xrk, aj, xlj)
        if w2j > 0.0:
            n = _push_if_within(xs, n, cj - hk * w2j, xlk, xrk, xrj, cj)
    # rising of one meets falling of the other: (x - a) S = (c' - x) T'
    if sk > 0.0 and tj > 0.0:
        n = _push_if_within(xs, n, (ak * sk + cj * tj) / (sk + tj), ak, xlk, xrj, cj)
    if sj > 0.0 and tk > 0.0:
        n = _push_if_within(xs, n, (aj * sj + ck * tk) / (sj + tk), aj, xlj, xrk, ck)
    # two rising (falling) edges of different slopes
    if sk > 0.0 and sj > 0.0 and sk != sj:
        n = _push_if_within(xs, n, (ak * sk - aj * sj) / (sk - sj), ak, xlk, aj, xlj)
    if tk > 0.0 and tj > 0.0 and tk != tj:
        n = _push_if_within(xs, n, (ck * tk - cj * tj) / (tk - tj), xrk, ck, xrj, cj)
    return n


@kernel
def cog_kernel(
    a: np.ndarray,
    b: np.ndarray,
    c: np.ndarray,
    h: np.ndarray,
    m: int,
    lo: float,
    hi: float,
    work: np.ndarray,
) -> float:
    """Exact centre of gravity of ``max_k min(h_k, tri(a_k, b_k, c_k))`` on ``[lo, hi]``.

    Thesis: "center of gravity method for defuzzification" (Sections "Direct Fuzzy
    Logic Control", "Adaptive Fuzzy Logic Control"); computed analytically (see
    :mod:`quadmanip.control.fuzzy.defuzz`): breakpoints (feet, clip points, piece
    crossings), then one straight line per interval. Triangles with ``h_k <= H_MIN``
    or zero width contribute nothing; ``h_k > 1`` is treated as 1.

    Parameters
    ----------
    a, b, c : numpy.ndarray
        Feet and peaks of the output triangles, ``a_k <= b_k <= c_k`` (not checked);
        only the first ``m`` entries are read.
    h : numpy.ndarray
        Firing strengths (clip levels) in ``[0, 1]``.
    m : int
        Number of triangles.
    lo, hi : float
        Output universe (``lo < hi``; infinite bounds allowed).
    work : numpy.ndarray
        Float64 scratch of length ``>= cog_workspace_size(m)`` (overwritten), so the
        kernel allocates nothing.

    Returns
    -------
    float
        The centroid, or ``(lo + hi) / 2`` (0 if a bound is infinite) when the
        aggregated set has no area in ``[lo, hi]``.
    """
    # 1. records of the valid (fired, non-degenerate) triangles, and their corners as
    # the first breakpoints (stored after the m records)
    xs = work[_NF * m:]
    nv = 0
    n = 0
    scale = 0.0
    for k in range(m):
        hk = h[k]
        ak = a[k]
        bk = b[k]
        ck = c[k]
        if not (hk > H_MIN and ck > ak):
            continue
        if hk > 1.0:
            hk = 1.0
        scale += hk * (ck - ak)
        r = nv * _NF
        w1 = bk - ak
        w2 = ck - bk
        xl = ak + hk * w1
        xr = ck - hk * w2
        work[r + _F_A] = ak
        work[r + _F_XL] = xl
        work[r + _F_XR] = xr
        work[r + _F_C] = ck
        work[r + _F_W1] = w1
        work[r + _F_W2] = w2
        work[r + _F_S] = 1.0 / w1 if w1 > 0.0 else 0.0
        work[r + _F_T] = 1.0 / w2 if w2 > 0.0 else 0.0
        work[r + _F_H] = hk
        xs[n] = ak
        xs[n + 1] = xl
        xs[n + 2] = xr
        xs[n + 3] = ck
        n += 4
        nv += 1
    if nv == 0:
        return _empty_output(lo, hi)
    # 2. pairwise crossings
    for k in range(1, nv):
        for j in range(k):
            n = _crossings(work, k, j, xs, n)
    # 3. clamp to the universe (its edges become breakpoints), insertion sort (n <= 64)
    for i in range(n):
        if xs[i] < lo:
            xs[i] = lo
        elif xs[i] > hi:
            xs[i] = hi
    for i in range(1, n):
        x = xs[i]
        j = i - 1
        while j >= 0 and xs[j] > x:
            xs[j + 1] = xs[j]
            j -= 1
        xs[j + 1] = x
    # 4. exact integration: mu is one line v + s (x - xm) on each interval
    area = 0.0
    moment = 0.0
    for i in range(n - 1):
        xa = xs[i]
        xb = xs[i + 1]
        if not xb > xa:
            continue
        xm = 0.5 * (xa + xb)
        v = 0.0
        s = 0.0
        for k in range(nv):
            # branch-free: min(h, rising, falling), a vertical edge as a steep line
            r = k * _NF
            sr = work[r + _F_S]
            sf = work[r + _F_T]
            sr = sr if sr > 0.0 else _STEEP
            sf = sf if sf > 0.0 else _STEEP
            rise = (xm - work[r + _F_A]) * sr
            fall = (work[r + _F_C] - xm) * sf
            hk = work[r + _F_H]
            vk = rise if rise < hk else hk
            vk = fall if fall < vk else vk
            sk = sr if vk == rise else (-sf if vk == fall else 0.0)
            better = vk > v
            v = vk if better else v
            s = sk if better else s
        if v > 0.0:
            length = xb - xa
            area += length * v
            moment += length * (v * xm + s * length * length / 12.0)
    if not area > AREA_REL * scale:
        return _empty_output(lo, hi)
    return _clamp(moment / area, lo, hi)


@kernel
def _clamp(x, lo, hi):
    # The exact centroid lies in [lo, hi]; guard the last ulp of rounding.
    if x < lo:
        return lo
    if x > hi:
        return hi
    return x


@kernel
def _segment(x0, x1, y0, y1):
    """Area and first moment of the straight segment from ``(x0, y0)`` to ``(x1, y1)``."""
    d = x1 - x0
    return 0.5 * d * (y0 + y1), d * (x0 * (2.0 * y0 + y1) + x1 * (y0 + 2.0 * y1)) / 6.0


@kernel
def _tent_integrals(mid, p, q, w, inv_w, lo, hi):
    """Area and first moment on ``[lo, hi]`` of ``max(0, min(q, p - |x - mid| / w))``.

    In ``u = x - mid`` the tent is linear on ``[-R, -t]``, ``[-t, t]`` and ``[t, R]``
    (``R = p w`` its half base, ``t = (p - q) w`` the half top); each piece's overlap
    with ``[lo, hi]`` is integrated from its end values (heights ``(R - |u|) / w``,
    differences of nearby numbers, so a sliver at the universe's edge keeps full
    relative accuracy).
    """
    if q > p:
        q = p
    big_r = p * w
    t = (p - q) * w
    u0 = max(lo - mid, -big_r)
    u1 = min(hi - mid, big_r)
    area = 0.0
    mom = 0.0
    if not u1 > u0:
        return 0.0, 0.0
    # rising side [-R, -t]
    xa = u0
    xb = min(u1, -t)
    if xb > xa:
        da, dm = _segment(xa, xb, (big_r + xa) * inv_w, (big_r + xb) * inv_w)
        area += da
        mom += dm
    # flat top [-t, t]
    xa = max(u0, -t)
    xb = min(u1, t)
    if xb > xa:
        area += q * (xb - xa)
        mom += 0.5 * q * (xb - xa) * (xb + xa)
    # falling side [t, R]
    xa = max(u0, t)
    xb = u1
    if xb > xa:
        da, dm = _segment(xa, xb, (big_r - xa) * inv_w, (big_r - xb) * inv_w)
        area += da
        mom += dm
    return area, mom + mid * area


@kernel
def cog_sym_kernel(
    b: np.ndarray, h: np.ndarray, m: int, half_width: float, lo: float, hi: float
) -> float:
    """Exact COG for symmetric triangles of one half-width (the FMRLC's output sets).

    Same result as :func:`cog_kernel` with ``a = b - w``, ``c = b + w``, by a shorter
    route. With a common slope ``1/w`` the minimum of any subset ``S`` of the clipped
    triangles is again a clipped symmetric "tent": centred at
    ``(min b_S + max b_S) / 2``, peak ``1 - (max b_S - min b_S) / (2 w)``, clipped at
    ``min h_S``. Inclusion-exclusion,
    ``max_k f_k = sum_{S != {}} (-1)^(|S|+1) min_{k in S} f_k``, turns the area and
    moment of the union into ``2^m - 1`` closed-form tent integrals on
    ``[lo, hi]`` (15 for the 4 rules of a 2-input rule base): no breakpoints, no
    sort. Cost grows as ``2^m``: meant for ``m <= 4`` (use :func:`cog_kernel` beyond).

    The DFLC's sets are of this kind too: on ``[-1, 1]``, ``N = tri(-1, -1, 0)`` is
    the tent ``tri(-2, -1, 0)`` truncated at ``-1`` (``w = 1``).

    Parameters
    ----------
    b : numpy.ndarray
        Centres (peaks) of the output triangles ``tri(b_k - w, b_k, b_k + w)``.
    h : numpy.ndarray
        Firing strengths in ``[0, 1]`` (``<= H_MIN``: not fired; ``> 1`` taken as 1).
    m : int
        Number of triangles (first ``m`` entries read).
    half_width : float
        ``w > 0`` (0.2 for the thesis's base width 0.4).
    lo, hi : float
        Output universe; infinite bounds allowed.

    Returns
    -------
    float
        The centroid, or the empty-set output of :func:`cog_kernel`.
    """
    inv_w = 1.0 / half_width
    area = 0.0
    moment = 0.0
    scale = 0.0
    for k in range(m):
        hk = h[k]
        scale += (hk if hk < 1.0 else 1.0) * half_width if hk > H_MIN else 0.0
    for mask in range(1, 1 << m):
        bmin = np.inf
        bmax = -np.inf
        q = 1.0
        sign = -1.0
        for k in range(m):
            # selects, not branches: the subset pattern defeats branch prediction
            inside = (mask >> k) & 1 == 1
            bk = b[k]
            hk = h[k]
            bmin = bk if (inside and bk < bmin) else bmin
            bmax = bk if (inside and bk > bmax) else bmax
            q = hk if (inside and hk < q) else q
            sign = -sign if inside else sign
        p = 1.0 - 0.5 * (bmax - bmin) * inv_w
        if not (q > H_MIN and p > 0.0):
            continue
        mid = 0.5 * (bmin + bmax)
        big_r = p * half_width
        if mid - big_r >= lo and mid + big_r <= hi:
            # whole tent inside the universe: trapezoid of height q' = min(q, p)
            qq = q if q < p else p
            da = half_width * qq * (2.0 * p - qq)
            dm = mid * da
        else:
            da, dm = _tent_integrals(mid, p, q, half_width, inv_w, lo, hi)
        area += sign * da
        moment += sign * dm
    if not area > AREA_REL * scale:
        return _empty_output(lo, hi)
    return _clamp(moment / area, lo, hi)


@kernel
def _empty_output(lo, hi):
    if math.isinf(lo) or math.isinf(hi):
        return 0.0
    return 0.5 * (lo + hi)


@kernel
def coa_kernel(a: np.ndarray, b: np.ndarray, c: np.ndarray, h: np.ndarray, m: int) -> float:
    """Centre of area (Passino's FMRLC form): ``sum b_k A_k / sum A_k``.

    ``A_k = (c_k - a_k)(h_k - h_k^2/2)`` is the area of ``tri(a_k, b_k, c_k)`` clipped
    at ``h_k``, and ``b_k`` its peak (:mod:`quadmanip.control.fuzzy.defuzz`). Returns 0
    (the centre of the normalised universe) when no rule has area.

    Parameters
    ----------
    a, b, c, h : numpy.ndarray
        As in :func:`cog_kernel`; the first ``m`` entries are read.
    m : int
        Number of rules (each rule its own term: overlaps are counted twice).

    Returns
    -------
    float
        The crisp output.
    """
    num = 0.0
    den = 0.0
    for k in range(m):
        hk = h[k]
        if not hk > H_MIN:
            continue
        if hk > 1.0:
            hk = 1.0
        ak = (c[k] - a[k]) * (hk - 0.5 * hk * hk)
        num += b[k] * ak
        den += ak
    if not den > 0.0:
        return 0.0
    return num / den


@kernel
def defuzz_kernel(
    a: np.ndarray,
    b: np.ndarray,
    c: np.ndarray,
    h: np.ndarray,
    m: int,
    method: int,
    lo: float,
    hi: float,
    work: np.ndarray,
) -> float:
    """Defuzzify with ``method`` = :data:`COG` (exact, on ``[lo, hi]``) or :data:`COA`.

    Arguments as in :func:`cog_kernel`; ``lo``, ``hi`` and ``work`` are unused by COA.
    """
    if method == COA:
        return coa_kernel(a, b, c, h, m)
    return cog_kernel(a, b, c, h, m, lo, hi, work)


@loop
def _defuzz_loop(a, b, c, h, method, lo, hi, out):
    m = a.shape[1]
    work = np.empty(cog_workspace_size(m))
    for r in range(a.shape[0]):
        out[r] = defuzz_kernel(a[r], b[r], c[r], h[r], m, method, lo, hi, work)


# ----------------------------------------------------------------------- rule bases

#: At most this many rules of a 2-input uniform-partition rule base fire at once.
MAX_ACTIVE = 4
#: Length of the float64 scratch ``work`` the 2-input kernels need (4 triangles).
#: (16 for the clipped triangles + ``cog_workspace_size(4)`` = 100 for the general COG.)
WORK_SIZE = 4 * MAX_ACTIVE + 13 * MAX_ACTIVE + 8 * (MAX_ACTIVE * (MAX_ACTIVE - 1) // 2)

#: FMRLC: 11 sets per input (thesis, "11 symmetric triangular-shaped functions").
FMRLC_N_SETS = 11
#: FMRLC output sets: symmetric triangles of base width 0.4, i.e. half-width 0.2.
FMRLC_HALF_WIDTH = 0.2

#: Table "rulebasefuzzyinverse" (Knowledge-Base Array for the Fuzzy Inverse Model),
#: transcribed verbatim: row ``k + 5`` is ``Y_e^k``, column ``s + 5`` is ``Y_c^s``,
#: ``k, s = -5..5``; entries are the centres ``c_{k,s}`` of output triangles of base
#: width 0.4 on the normalised universe. (It equals ``clip(0.2 (k + s), -1, 1)``.)
FIM_CENTRES = np.array(
    [
        [-1, -1, -1, -1, -1, -1, -0.8, -0.6, -0.4, -0.2, 0],
        [-1, -1, -1, -1, -1, -0.8, -0.6, -0.4, -0.2, 0, 0.2],
        [-1, -1, -1, -1, -0.8, -0.6, -0.4, -0.2, 0, 0.2, 0.4],
        [-1, -1, -1, -0.8, -0.6, -0.4, -0.2, 0, 0.2, 0.4, 0.6],
        [-1, -1, -0.8, -0.6, -0.4, -0.2, 0, 0.2, 0.4, 0.6, 0.8],
        [-1, -0.8, -0.6, -0.4, -0.2, 0, 0.2, 0.4, 0.6, 0.8, 1],
        [-0.8, -0.6, -0.4, -0.2, 0, 0.2, 0.4, 0.6, 0.8, 1, 1],
        [-0.6, -0.4, -0.2, 0, 0.2, 0.4, 0.6, 0.8, 1, 1, 1],
        [-0.4, -0.2, 0, 0.2, 0.4, 0.6, 0.8, 1, 1, 1, 1],
        [-0.2, 0, 0.2, 0.4, 0.6, 0.8, 1, 1, 1, 1, 1],
        [0, 0.2, 0.4, 0.6, 0.8, 1, 1, 1, 1, 1, 1],
    ],
    dtype=np.float64,
)
FIM_CENTRES.setflags(write=False)

#: DFLC output sets N, Z, P as rows ``(a, b, c)`` of ``tri(a, b, c)`` on ``u``.
#: Decision (the thesis's Figure "DFLC_MSFs" is missing): N = tri(-1, -1, 0),
#: Z = tri(-1, 0, 1), P = tri(0, 1, 1); the same shapes partition ``e`` on [-1, 1]
#: and, scaled by 3, ``c`` on [-3, 3].
DFLC_SETS = np.array([[-1.0, -1.0, 0.0], [-1.0, 0.0, 1.0], [0.0, 1.0, 1.0]])
DFLC_SETS.setflags(write=False)
#: Table "rule base FLC": row = e (N, Z, P), column = c (N, Z, P), entry = output set
#: index (0 = N, 1 = Z, 2 = P).
DFLC_TABLE = np.array([[0, 0, 1], [0, 1, 2], [1, 2, 2]], dtype=np.int64)
DFLC_TABLE.setflags(write=False)
#: DFLC universes (thesis: e normalised to [-1, 1], c to [-3, 3]; output [-1, 1]).
DFLC_E_UNIVERSE = (-1.0, 1.0)
DFLC_C_UNIVERSE = (-3.0, 3.0)
DFLC_U_UNIVERSE = (-1.0, 1.0)

#: The DFLC rule base in the FMRLC form: on the output universe [-1, 1] the sets
#: N, Z, P are the symmetric triangles of half-width 1 centred at -1, 0, 1, truncated
#: (N = tri(-1, -1, 0) is tri(-2, -1, 0) cut at -1), so entry (i, j) is the centre of
#: the output set of Table "rule base FLC".
DFLC_CENTRES = DFLC_SETS[DFLC_TABLE, 1].copy()
DFLC_CENTRES.setflags(write=False)

# numba freezes module-level arrays into compiled code as constants.
_DFLC_A = np.ascontiguousarray(DFLC_SETS[:, 0])
_DFLC_B = np.ascontiguousarray(DFLC_SETS[:, 1])
_DFLC_C = np.ascontiguousarray(DFLC_SETS[:, 2])
_DFLC_TABLE = np.array(DFLC_TABLE)
_DFLC_CENTRES = np.array(DFLC_CENTRES)


@kernel
def rules2_kernel(
    x1: float,
    lo1: float,
    hi1: float,
    n1: int,
    x2: float,
    lo2: float,
    hi2: float,
    n2: int,
    act_i: np.ndarray,
    act_j: np.ndarray,
    act_mu: np.ndarray,
) -> int:
    """Rules of an ``n1 x n2`` uniform-partition rule base that fire, with degrees.

    Rule ``(i, j)`` fires with ``min(mu_i(x1), mu_j(x2))`` (Mamdani AND = min). Only
    degrees ``> 0`` are reported (the FMRLC "active set", eq. "learn_mech_mu").

    Parameters
    ----------
    x1, x2 : float
        Inputs; saturated to their universes.
    lo1, hi1, lo2, hi2 : float
        Universes of the two inputs.
    n1, n2 : int
        Numbers of sets (>= 2).
    act_i, act_j : numpy.ndarray of int64
        Outputs (length >= 4): set indices of the active rules.
    act_mu : numpy.ndarray of float64
        Output (length >= 4): their firing strengths.

    Returns
    -------
    int
        Number of active rules, 1 to 4 (0 for a NaN input), stored in the first
        entries of the outputs.
    """
    i, mi0, mi1 = partition_kernel(x1, lo1, hi1, n1)
    j, mj0, mj1 = partition_kernel(x2, lo2, hi2, n2)
    n = 0
    for di in range(2):
        mi = mi0 if di == 0 else mi1
        if not mi > 0.0:
            continue
        for dj in range(2):
            mj = mj0 if dj == 0 else mj1
            mu = min(mi, mj)
            if mu > 0.0:
                act_i[n] = i + di
                act_j[n] = j + dj
                act_mu[n] = mu
                n += 1
    return n


@kernel
def _add_triangle(ta, tb, tc, th, m, a, b, c, mu, merge):
    """Append a clipped triangle; with ``merge`` an identical one keeps the max clip."""
    if merge:
        for k in range(m):
            if ta[k] == a and tb[k] == b and tc[k] == c:
                if mu > th[k]:
                    th[k] = mu
                return m
    ta[m] = a
    tb[m] = b
    tc[m] = c
    th[m] = mu
    return m + 1


@kernel
def infer2_centres_kernel(
    x1: float,
    lo1: float,
    hi1: float,
    x2: float,
    lo2: float,
    hi2: float,
    centres: np.ndarray,
    half_width: float,
    method: int,
    ulo: float,
    uhi: float,
    act_i: np.ndarray,
    act_j: np.ndarray,
    act_mu: np.ndarray,
    work: np.ndarray,
) -> tuple[float, int]:
    """Mamdani output of the rule base "IF x1 is E^i AND x2 is CE^j THEN u is centred at b_ij".

    The FMRLC fuzzy controller and fuzzy inverse model (thesis Section "Adaptive Fuzzy
    Logic Control"): 11 x 11 rules, each output a symmetric triangle
    ``tri(b_ij - w, b_ij, b_ij + w)`` (base width 0.4: ``w = 0.2``).

    Parameters
    ----------
    x1, lo1, hi1, x2, lo2, hi2 : float
        Inputs and their universes (``[-1, 1]`` after the FMRLC's scaling gains).
    centres : numpy.ndarray
        ``(n1, n2)`` float64 output centres ``b_ij`` (learned, or :data:`FIM_CENTRES`).
    half_width : float
        ``w > 0``.
    method : int
        :data:`~quadmanip.control.fuzzy.COG` or :data:`~quadmanip.control.fuzzy.COA`.
    ulo, uhi : float
        Output universe for COG (``-1, 1`` in the thesis; ``-inf, inf`` for none).
    act_i, act_j, act_mu : numpy.ndarray
        Outputs (length >= 4): the active rules, as in :func:`rules2_kernel`.
    work : numpy.ndarray
        Float64 scratch, length >= :data:`WORK_SIZE`.

    Returns
    -------
    u : float
        Crisp output.
    n_active : int
        Number of active rules written to ``act_*``.
    """
    n_act = rules2_kernel(
        x1, lo1, hi1, centres.shape[0], x2, lo2, hi2, centres.shape[1], act_i, act_j, act_mu
    )
    ta = work[0:4]
    tb = work[4:8]
    tc = work[8:12]
    th = work[12:16]
    merge = method != COA  # max aggregation: identical sets are one set for COG
    m = 0
    for r in range(n_act):
        bc = centres[act_i[r], act_j[r]]
        m = _add_triangle(ta, tb, tc, th, m, bc - half_width, bc, bc + half_width,
                          act_mu[r], merge)
    if method == COA:
        return coa_kernel(ta, tb, tc, th, m), n_act
    # equal symmetric triangles: the inclusion-exclusion form of the exact COG
    return cog_sym_kernel(tb, th, m, half_width, ulo, uhi), n_act


@kernel
def infer2_sets_kernel(
    x1: float,
    lo1: float,
    hi1: float,
    x2: float,
    lo2: float,
    hi2: float,
    table: np.ndarray,
    set_a: np.ndarray,
    set_b: np.ndarray,
    set_c: np.ndarray,
    method: int,
    ulo: float,
    uhi: float,
    act_i: np.ndarray,
    act_j: np.ndarray,
    act_mu: np.ndarray,
    work: np.ndarray,
) -> tuple[float, int]:
    """Mamdani output of a rule table of output-set indices (the DFLC form).

    Rule ``(i, j)`` outputs ``tri(set_a[m], set_b[m], set_c[m])`` with
    ``m = table[i, j]``. For COG, rules sharing an output set are aggregated by max
    first (the union is the same); for COA each rule is its own term.

    Parameters
    ----------
    x1, lo1, hi1, x2, lo2, hi2 : float
        Inputs and their universes.
    table : numpy.ndarray
        ``(n1, n2)`` int64 output-set index of each rule.
    set_a, set_b, set_c : numpy.ndarray
        Output triangles, ``set_a <= set_b <= set_c``.
    method, ulo, uhi, act_i, act_j, act_mu, work
        As in :func:`infer2_centres_kernel`.

    Returns
    -------
    u : float
        Crisp output.
    n_active : int
        Number of active rules written to ``act_*``.
    """
    n_act = rules2_kernel(
        x1, lo1, hi1, table.shape[0], x2, lo2, hi2, table.shape[1], act_i, act_j, act_mu
    )
    ta = work[0:4]
    tb = work[4:8]
    tc = work[8:12]
    th = work[12:16]
    merge = method != COA
    m = 0
    for r in range(n_act):
        s = table[act_i[r], act_j[r]]
        m = _add_triangle(ta, tb, tc, th, m, set_a[s], set_b[s], set_c[s], act_mu[r], merge)
    u = defuzz_kernel(ta, tb, tc, th, m, method, ulo, uhi, work[16:])
    return u, n_act


@kernel
def dflc_kernel(
    e: float, c: float, method: int, act_i: np.ndarray, act_j: np.ndarray,
    act_mu: np.ndarray, work: np.ndarray
) -> float:
    """Normalised DFLC output ``u(e, c)`` (Table "rule base FLC", Mamdani min-max).

    ``e`` in ``[-1, 1]`` and ``c`` in ``[-3, 3]`` (beyond saturate); sets
    :data:`DFLC_SETS`; output on ``[-1, 1]``. Scaling by ``K_e``, ``K_c``, ``K_u``
    (Table "DFLC Parameters") is the caller's. The exact COG goes through
    :func:`infer2_centres_kernel` with :data:`DFLC_CENTRES` (on ``[-1, 1]`` the sets
    are truncated tents of half-width 1, so :func:`cog_sym_kernel` applies); the COA
    through :func:`infer2_sets_kernel` on the declared sets (each rule one term).

    Parameters
    ----------
    e, c : float
        Normalised error and error rate.
    method : int
        ``COG`` (thesis: centre of gravity) or ``COA``.
    act_i, act_j, act_mu, work : numpy.ndarray
        As in :func:`infer2_sets_kernel`; receive the active DFLC rules (rows e,
        columns c of Table "rule base FLC").

    Returns
    -------
    float
        ``u``; with COG, ``|u| <= 2/3`` (the centroid of P alone).
    """
    if method == COA:
        # Passino's centre of area on the sets as declared (shoulder areas are halves)
        u, _ = infer2_sets_kernel(
            e, -1.0, 1.0, c, -3.0, 3.0, _DFLC_TABLE, _DFLC_A, _DFLC_B, _DFLC_C, COA,
            -1.0, 1.0, act_i, act_j, act_mu, work,
        )
        return u
    # exact COG: the same union, as truncated equal tents (fast path)
    u, _ = infer2_centres_kernel(
        e, -1.0, 1.0, c, -3.0, 3.0, _DFLC_CENTRES, 1.0, COG, -1.0, 1.0,
        act_i, act_j, act_mu, work,
    )
    return u


@loop
def _dflc_loop(e, c, method, out):
    act_i = np.empty(MAX_ACTIVE, dtype=np.int64)
    act_j = np.empty(MAX_ACTIVE, dtype=np.int64)
    act_mu = np.empty(MAX_ACTIVE)
    work = np.empty(WORK_SIZE)
    for k in range(e.size):
        out[k] = dflc_kernel(e[k], c[k], method, act_i, act_j, act_mu, work)


@loop
def _mamdani2_loop(x1, lo1, hi1, x2, lo2, hi2, centres, w, method, ulo, uhi, out):
    act_i = np.empty(MAX_ACTIVE, dtype=np.int64)
    act_j = np.empty(MAX_ACTIVE, dtype=np.int64)
    act_mu = np.empty(MAX_ACTIVE)
    work = np.empty(WORK_SIZE)
    for k in range(x1.size):
        out[k], _ = infer2_centres_kernel(
            x1[k], lo1, hi1, x2[k], lo2, hi2, centres, w, method, ulo, uhi,
            act_i, act_j, act_mu, work,
        )
