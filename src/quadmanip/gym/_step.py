"""The compiled environment step: one implementation for ``Env.step`` and the batch.

:func:`env_step` is everything one environment step does after the action has been
checked for shape and finiteness: clip it, map it to the physical inputs (affine per
entry, ``QuadmanipEnv.action_map``) written into the controller's command bundle,
run the engine's chunk
(:func:`quadmanip.sim._loop.run_chunk`), observe (:func:`~quadmanip.gym._obs.observe`)
with the last-finite fallback, the flags and the weighted reward.
:func:`batch_step` is ``prange`` over environments of :func:`env_step` (each
environment owns its bundles, so the iterations share nothing they write);
:func:`batch_step_serial` the same source compiled without threads.

The loop's position of each environment lives in a small int row (:data:`TRACK`)
instead of the :class:`~quadmanip.sim.engine.Engine` attributes, so the compiled call
reads and writes it; the engine is synced from it where Python needs it (episode
end, summary).  Measured (CPU time, ``docs/gym.md``): the Python bookkeeping this
replaced was ~45 us per env-step; now the compiled call is ~5 us per env-step at 64
envs (the simulation itself), Python ~16 us per step at 64 envs, ~30 us at 1.
"""

from __future__ import annotations

import math
import types

import numpy as np
from numba import literally, njit, prange

from ..signals import STATUS_OK, enum
from ..sim import _loop
from ._obs import observe

__all__ = ["F_LOST", "F_TERM", "F_TRUNC", "TRACK", "batch_step", "batch_step_serial",
           "env_step"]

#: One environment's loop position (int64 row): next sample, the episode's sample
#: limit, the engine status and ``run_chunk``'s sample and variable of a stop.
TRACK = enum("track", ("k", "limit", "status", "k_end", "var"))
T_K, T_LIMIT, T_STATUS, T_KEND, T_VAR = (TRACK.offset(f) for f in TRACK.fields)
#: Bits of the step's flags: terminated, truncated, terminated by the envelope (lost).
F_TERM, F_TRUNC, F_LOST = 1, 2, 4
#: Reward terms in the order of ``REWARD_TERMS`` (env.py): the weight vector's order.
R_POS, R_ORI, R_ACT, R_ALIVE, R_CRASH = range(5)


@njit(cache=True, error_model="numpy")
def env_step(pk, rk, ck, b, a, track, cfg, obs64, obs32, last32, work):
    """One environment step of the engine with bundles ``b`` under action ``a``.

    Parameters
    ----------
    pk, rk, ck : int
        The engine's plant, reference and controller kinds (literals).
    b : tuple
        The engine's bundles (``run_chunk``'s order).
    a : (m,) float64
        The normalised action (finite: checked before), clipped to ``[-1, 1]`` here and
        mapped to the first ``m`` command entries as ``offset + gain * a`` (the rest
        zeroed when ``zero_rest``): every action mode is affine per entry
        (``QuadmanipEnv.action_map``).
    track : (TRACK.size,) int64
        The loop position (:data:`TRACK`), updated.
    cfg : tuple
        ``(Tc, action_repeat, lost_distance, horizons, offsets, weights, offset, gain,
        zero_rest)``.
    obs64, obs32, last32 : (size,) arrays
        Scratch, the observation written, the last finite observation (updated).
    work : (OBS_WORK,) float64
        :func:`~quadmanip.gym._obs.observe`'s scratch.

    Returns
    -------
    reward : float
    ep, er : float
        ``|ee_pos_err|``, ``|ee_rot_err|`` (``inf`` when the state is not finite).
    flags : int
        :data:`F_TERM` | :data:`F_TRUNC` | :data:`F_LOST`.
    """
    literally(pk)
    literally(rk)
    literally(ck)
    tc, repeat, lost_distance, horizons, off, w, offset, gain, zero_rest = cfg
    clock, plant, events, sense, reference, ctrl, alloc, guard, mem, log = b
    c = ctrl[0]
    m = a.shape[0]
    act = 0.0
    for j in range(m):
        aj = min(1.0, max(-1.0, a[j]))
        act += aj * aj
        c[j] = offset[j] + gain[j] * aj
    act = -act / m
    if zero_rest:
        for j in range(m, c.shape[0]):
            c[j] = 0.0
    k0 = track[T_K]
    k = k0
    if track[T_STATUS] == STATUS_OK and k0 < track[T_LIMIT]:
        k1 = min(k0 + repeat, track[T_LIMIT])
        st, ke, vr = _loop.run_chunk(pk, rk, ck, k0, k1, clock, plant, events, sense,
                                     reference, ctrl, alloc, guard, mem, log)
        track[T_STATUS], track[T_KEND], track[T_VAR] = st, ke, vr
        if st == STATUS_OK:
            k = k1
            track[T_K] = k1
    ep, er = observe(plant[0], plant[2], reference[0], reference[1], k * tc, horizons, off,
                     obs64, work)
    finite = True
    for j in range(obs64.shape[0]):
        v = np.float32(obs64[j])
        obs32[j] = v
        if not np.isfinite(v):
            finite = False
    if finite:
        last32[:] = obs32
    else:
        obs32[:] = last32
        ep = er = math.inf
    flags = 0
    if track[T_STATUS] != STATUS_OK:
        flags = F_TERM
    elif ep > lost_distance:
        flags = F_TERM | F_LOST
    elif track[T_K] >= track[T_LIMIT]:
        flags = F_TRUNC
    pos = -ep if math.isfinite(ep) else -lost_distance
    ori = -er if math.isfinite(er) else -math.pi
    crash = -1.0 if flags & F_TERM else 0.0
    r = (w[R_POS] * pos + w[R_ORI] * ori + w[R_ACT] * act + w[R_ALIVE] * 1.0
         + w[R_CRASH] * crash)
    return r, ep, er, flags


def _batch(pk, rk, ck, bundles, run, a, track, cfg, out):
    """:func:`env_step` of every environment ``i`` with ``run[i]`` (``prange``).

    ``a`` ``(n, m)``, ``track`` ``(n, TRACK.size)``, ``out = (obs64, obs32, last32,
    reward, ep, er, terminated, truncated, lost, work)`` (rows per environment).  Rows not
    run get reward 0 and no flags; their observation and errors are left as they are
    (the caller resets those environments).
    """
    literally(pk)
    literally(rk)
    literally(ck)
    n = len(bundles)
    # ``out[j][i]`` written in place, not through names unpacked from the tuple:
    # numba 0.68 loses those prange writes (seen: the rewards stayed zero)
    for j in prange(n):
        i = np.int64(j)
        if run[i]:
            r, e1, e2, f = env_step(pk, rk, ck, bundles[i], a[i], track[i], cfg,
                                    out[0][i], out[1][i], out[2][i], out[9][i])
            out[3][i] = r
            out[4][i] = e1
            out[5][i] = e2
            out[6][i] = (f & F_TERM) != 0
            out[7][i] = (f & F_TRUNC) != 0
            out[8][i] = (f & F_LOST) != 0
        else:
            out[3][i] = 0.0
            out[6][i] = False
            out[7][i] = False
            out[8][i] = False


#: The batch over the environments' threads (numba's, ``NUMBA_NUM_THREADS``) and
#: serially: one source, two compilations (``prange`` is ``range`` in the second).
#: A parallel launch costs ~10 us and, with the cores shared, a preempted worker
#: stalls the whole step (measured ~9 ms per step at 64 envs, load 9 on 2 cores).
#: The two are compiled from two function objects with their own names: numba's cache
#: files are named by the function's qualified name and line and its index does not
#: record ``parallel``, so one function compiled twice made the second load the first's
#: machine code from the cache (the "parallel" step ran on one thread: CPU time equal to
#: wall time at 1024 environments, numba's threading layer never started).
batch_step = njit(cache=True, error_model="numpy", parallel=True)(_batch)
_batch_serial = types.FunctionType(_batch.__code__, _batch.__globals__, "_batch_serial",
                                   _batch.__defaults__, _batch.__closure__)
_batch_serial.__qualname__ = "_batch_serial"
batch_step_serial = njit(cache=True, error_model="numpy")(_batch_serial)
