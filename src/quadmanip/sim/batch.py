"""Many scenarios in one compiled call: :func:`simulate_batch` (issue 10, item 1).

A vehicle is its :class:`~quadmanip.sim.engine.Engine`'s bundles (plant state, loop
memory, controller memory, sensing state with its own noise draws, log), and
:func:`quadmanip.sim._loop.run_chunk` reads nothing else, so a batch is one compiled
``for v in prange(n): run_chunk(..bundles of v..); post_run(..)`` over a typed list of
the engines' bundles (:func:`_batch_parallel`), each vehicle's whole run and then its
summary figures (:func:`quadmanip.sim._post.post_run`: the end-effector errors, the
envelope's verdict, every ``summary.json`` figure, into a small flat array) in one
call, on the vehicle's thread.  The bundles are built by :class:`Engine`, the figures
by the pass ``simulate()`` runs after its loop, and each result is made by
:meth:`Engine.result` and :meth:`SimResult.summary <quadmanip.sim.SimResult.summary>`
-- the code :func:`~quadmanip.sim.simulate` runs -- so every run of a batch equals
``simulate()`` of its scenario bit for bit (``tests/sim/test_batch.py``: 50 random
missions, every summary figure and the stored log).  Without ``keep_log`` no time
series is assembled at all: Python turns each run's flat figures into its summary
dictionary (~0.1 ms a run).

Grouping.  The loop's kinds (plant, reference, controller) are compile-time literals
and a typed list holds bundles of one numba type, so the scenarios are grouped by
``(kinds, numba type of the bundles)``: a mission with sensors (``estimator = "dcm"``)
and one without, or two controllers, go in different groups, one compiled call each.
Arrays whose lengths differ between scenarios (plan segments, events, the log's
samples, the GPS delay line) need no padding: an array's length is not part of its
numba type.

Waves and memory.  The summary is computed at the full control rate from the
full-rate log block (``_log.FULL``, 41 float64 per sample: ~11 MB for a 60 s
mission; the pass adds ~0.3 KB per sample of its own while it runs) whatever
``[sim] log_every`` stores, so a group is flown in *waves* of at most ``wave_bytes``
of logs (default 128 MiB, at least ``2 threads`` vehicles): only the engines of the
wave being built, the one in flight and the one being reduced are alive, never 1000
vehicles' logs.  Each wave's results are reduced to their summary (and, when asked,
the stored, ``log_every``-decimated log) before the engines are dropped.

Overlap.  The compiled call releases the GIL (``nogil=True``) and runs in a helper
thread, so while wave ``w`` flies on the numba threads this thread builds wave
``w + 1`` and helper threads turn wave ``w - 1``'s figures into summaries (and, with
``keep_log``, assemble its logs).  Engines are built without numpy's huge-page advice
(:func:`_small_pages`: on this project's machine it made each 11 MB log cost 40-58
ms to allocate instead of 5).  Measured per vehicle-step, one core, quiet machine
(``benchmarks/bench_sweep.py --phases``; ``docs/sweeps.md``): before, build 1.7 us,
flight 1.8-2.0 us, assembly + envelope + numpy summary 2.7 us; now build ~0.2 us, the
compiled call (flight and figures) ~2.1 us, summaries ~0.01 us.

Threads.  ``threads`` numba threads (default :func:`numba.config.NUMBA_NUM_THREADS`,
the cores); ``threads=1`` runs the same loop without a parallel region
(:func:`_batch_serial`: safe inside any worker process or thread).  The vehicles are
handed to the threads one at a time (``numba.set_parallel_chunksize(1)``), so
missions of different lengths balance.  The threading layer is numba's choice unless
``NUMBA_THREADING_LAYER`` is set; quadmanip prefers ``workqueue`` (its idle threads
sleep; OpenMP's spin, taking the core the Python thread needs for the overlap) when
nothing chose before the first parallel call (:func:`threading_layer`).  Parallel
calls are serialised by a lock (``workqueue`` refuses concurrent launches).  The
first call compiles the parallel kernel (cached like the loop, ``cache=True``: see
``docs/engine.md`` for the cold-start cost).
"""

from __future__ import annotations

import os
import threading
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import Future, ThreadPoolExecutor
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any

import numba
import numpy as np
from numba import literally, njit, prange
from numba.typed import List

from .._specialise import specialised
from ..control import CompiledController
from ..errors import InputError
from . import _loop
from ._log import F_SIZE, S_SIZE
from ._post import post_run, samples_kept
from .engine import Engine
from .result import post_bundle
from .scenario import Scenario

__all__ = ["BatchRun", "iter_batch", "simulate_batch", "threading_layer"]

#: Default bound on the logs of one wave [bytes].
WAVE_BYTES = 128 * 2**20

_LAUNCH = threading.Lock()


@njit(cache=True, error_model="numpy", inline="always")
def _fly(pk, rk, ck, b, k1):
    """Vehicle bundles ``b`` from sample 0 to ``k1 - 1``: :func:`run_chunk`'s return."""
    (clock, plant, events, sense, reference, ctrl, alloc, guard, mem, log) = b
    return _loop.run_chunk(pk, rk, ck, 0, k1, clock, plant, events, sense, reference, ctrl,
                           alloc, guard, mem, log)


@njit(cache=True, error_model="numpy", inline="always")
def _vehicle(pk, rk, ck, b, post, k1, v, status, k_end, var):
    """Vehicle ``v``: its flight, then its figures (the summary's pass over the samples
    it keeps, :func:`~quadmanip.sim._post.post_run`, what ``simulate()`` runs after it)."""
    st, ke, vr = _fly(pk, rk, ck, b, k1)
    status[v] = st
    k_end[v] = ke
    var[v] = vr
    post_run(post, b[9], samples_kept(st, ke, k1))


@njit(cache=True, error_model="numpy", parallel=True, nogil=True)
def _batch_parallel(pk, rk, ck, bundles, posts, k1, status, k_end, var):
    """Every vehicle of ``bundles`` (a typed list of Engine bundles) over its ``k1[v]``
    samples and its figures into ``posts[v]`` (post bundles), vehicles across the numba
    threads; ``status``, ``k_end``, ``var`` per vehicle as
    :func:`~quadmanip.sim._loop.run_chunk` returns them."""
    literally(pk)
    literally(rk)
    literally(ck)
    for j in prange(len(bundles)):
        v = np.int64(j)  # prange's index is unsigned; the typed list takes a signed one
        _vehicle(pk, rk, ck, bundles[v], posts[v], k1[v], v, status, k_end, var)


@njit(cache=True, error_model="numpy", nogil=True)
def _batch_serial(pk, rk, ck, bundles, posts, k1, status, k_end, var):
    """:func:`_batch_parallel` on the calling thread (no parallel region)."""
    literally(pk)
    literally(rk)
    literally(ck)
    for v in range(len(bundles)):
        _vehicle(pk, rk, ck, bundles[v], posts[v], k1[v], v, status, k_end, var)


@contextmanager
def _small_pages() -> Iterator[None]:
    """numpy's ``madvise(MADV_HUGEPAGE)`` on large arrays off while an engine allocates
    its logs (numpy's default on Linux).  Measured on this project's machine
    (transparent huge pages in ``madvise`` mode, ``defrag = madvise``; ``AnonHugePages``
    stays 0 kB: the kernel compacts and fails): ``np.full`` of a 60 s mission's 11 MB
    full-rate log on fresh memory costs 40-58 ms with the advice, 5 ms without it --
    1.7 of the 1.9 us per vehicle-step that building the engines cost.  Only a hint to
    the kernel: the arrays are the same either way."""
    setter = getattr(np._core.multiarray, "_set_madvise_hugepage", None)
    if setter is None:  # a numpy without the switch: nothing to turn off
        yield
        return
    before = setter(False)
    try:
        yield
    finally:
        setter(before)


def threading_layer() -> str:
    """The numba threading layer a parallel batch uses: ``NUMBA_THREADING_LAYER`` when
    set, else ``workqueue`` (module docstring) unless numba already launched a layer."""
    if "NUMBA_THREADING_LAYER" in os.environ:
        return str(numba.config.THREADING_LAYER)
    try:
        return str(numba.threading_layer())  # a layer is running already: keep it
    except ValueError:
        numba.config.THREADING_LAYER = "workqueue"
        return "workqueue"


@dataclass
class BatchRun:
    """One run of a batch: what :func:`~quadmanip.sim.simulate` would give, reduced.

    Attributes
    ----------
    index : int
        Position of the scenario in the batch.
    scenario : Scenario
    status : str
        ``completed``, ``diverged``, ``lost`` or (``errors="record"``) ``error``.
    message : str
    summary : dict
        ``simulate(scenario).summary()`` (empty for an ``error``).
    log : numpy.ndarray or None
        With ``keep_log=True``: ``simulate(scenario).log`` (the stored samples, every
        ``[sim] log_every``-th), else None.
    vehicle_steps : int
        RK4 steps integrated.
    """

    index: int
    scenario: Scenario
    status: str
    message: str
    summary: dict[str, Any] = field(default_factory=dict)
    log: np.ndarray | None = None
    vehicle_steps: int = 0


def _samples(sc: Scenario) -> int:
    return int(np.floor(sc.duration / sc.sim.control_period + 1e-9)) + 1


def _log_bytes(sc: Scenario) -> int:
    n = _samples(sc)
    return 8 * (n * F_SIZE + -(-n // int(sc.sim.log_every)) * S_SIZE)


@dataclass
class _Wave:
    key: Any
    engines: list[tuple[int, Engine]]
    out: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
    keep_log: bool = False
    posts: list[tuple[Any, ...]] = field(default_factory=list)


def _fly_wave(wave: _Wave, threads: int) -> None:
    """The compiled call of one wave (run in the helper thread: releases the GIL)."""
    engs = [e for _, e in wave.engines]
    n = len(engs)
    bl = List([e.bundles() for e in engs])
    wave.posts = [post_bundle(e, wave.keep_log) for e in engs]
    pl = List(wave.posts)
    k1 = np.array([e.n_samples for e in engs], dtype=np.int64)
    status = np.zeros(n, dtype=np.int64)
    k_end = np.zeros(n, dtype=np.int64)
    var = np.zeros(n, dtype=np.int64)
    kinds = engs[0]._kinds
    if threads > 1 and n > 1:
        fn = specialised(_batch_parallel, kinds, bl, pl, k1, status, k_end, var)
        with _LAUNCH:
            # both settings are per launching thread (numba docs)
            numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
            numba.set_parallel_chunksize(1)
            fn(*kinds, bl, pl, k1, status, k_end, var)
    else:
        specialised(_batch_serial, kinds, bl, pl, k1, status, k_end, var)(
            *kinds, bl, pl, k1, status, k_end, var)
    wave.out = (status, k_end, var)


def _finish(i: int, e: Engine, out: tuple[int, int, int], post: tuple[Any, ...],
            keep_log: bool) -> BatchRun:
    """Engine ``e``'s result as :meth:`Engine.run` ends it (the one result assembly),
    its figures already made by the compiled call (``post``)."""
    e.finish(*out, e.n_samples)
    res = e.result(post, keep_log)
    summ = res.summary()
    steps = int(round(float(summ.get("sim_time_s", 0.0)) / e.scenario.sim.step))
    return BatchRun(i, e.scenario, res.status, res.message, summ,
                    res.log if keep_log else None, steps)


def iter_batch(scenarios: Sequence[Scenario], *, threads: int | None = None,
               keep_log: bool = False, errors: str = "raise", wave_bytes: int = WAVE_BYTES,
               controllers: Sequence[CompiledController | None] | None = None,
               ) -> Iterator[BatchRun]:
    """:func:`simulate_batch` as a generator: the runs as their waves finish (grouped
    by kinds, so not in input order; :attr:`BatchRun.index` says which)."""
    n = len(scenarios)
    if n == 0:
        raise InputError("simulate_batch: no scenarios (give at least one)")
    threads = numba.config.NUMBA_NUM_THREADS if threads is None else threads
    if isinstance(threads, bool) or not isinstance(threads, int) or threads < 1:
        raise InputError(f"simulate_batch: threads = {threads!r}: must be an integer >= 1")
    if errors not in ("raise", "record"):
        raise InputError(f"simulate_batch: errors = {errors!r}: allowed 'raise', 'record'")
    if controllers is not None and len(controllers) != n:
        raise InputError(f"simulate_batch: {len(controllers)} controllers for {n} scenarios")
    for i, sc in enumerate(scenarios):
        if not isinstance(sc, Scenario):
            raise InputError(f"simulate_batch: scenarios[{i}] is a {type(sc).__name__}, "
                             "expected a quadmanip.sim.Scenario")
        if sc.is_rig:
            raise InputError(f"simulate_batch: scenarios[{i}] ({sc.name!r}) is a rig: the "
                             "batch flies missions (use simulate)")
    if threads > 1:
        threading_layer()
    ctrls = list(controllers) if controllers is not None else [None] * n

    def build(i: int) -> Engine | BatchRun:
        try:
            with _small_pages():
                return Engine(scenarios[i], controller=ctrls[i])
        except Exception as exc:  # noqa: BLE001 - recorded, or raised with the run named
            if errors == "raise":
                if isinstance(exc, InputError):
                    raise InputError(f"simulate_batch: scenarios[{i}]: {exc}") from None
                raise
            return BatchRun(i, scenarios[i], "error",
                            " ".join(f"{type(exc).__name__}: {exc}".split()))

    if errors == "raise":
        # every scenario prepared (parameters, IK, gains) before any run flies
        from .engine import prepare

        for i, sc in enumerate(scenarios):
            try:
                prepare(sc, ctrls[i])
            except InputError as exc:
                raise InputError(f"simulate_batch: scenarios[{i}]: {exc}") from None
    floor = 2 * threads

    def waves() -> Iterator[_Wave | BatchRun]:
        # vehicles join the open wave of their group until its logs reach wave_bytes
        open_: dict[Any, tuple[_Wave, int]] = {}
        for i in range(n):
            e = build(i)
            if isinstance(e, BatchRun):
                yield e
                continue
            key = (e._kinds, numba.typeof(e.bundles()))
            w, size = open_.get(key, (_Wave(key, [], keep_log=keep_log), 0))
            w.engines.append((i, e))
            size += _log_bytes(e.scenario)
            if size >= wave_bytes and len(w.engines) >= floor:
                open_.pop(key, None)
                yield w
            else:
                open_[key] = (w, size)
        yield from (w for w, _ in open_.values())

    # three stages overlap: this thread builds wave w + 1 while wave w flies (one
    # helper thread in the compiled, GIL-free call) and wave w - 1 is assembled and
    # summarised on `threads` helper threads (numpy and ee_columns release the GIL);
    # at most those three waves' logs are alive
    fly = ThreadPoolExecutor(1, thread_name_prefix="quadmanip-fly")
    post = ThreadPoolExecutor(threads, thread_name_prefix="quadmanip-post")
    posting: deque[tuple[int, Future[BatchRun]]] = deque()
    flying: tuple[int, _Wave, Future[None]] | None = None

    def land(fl: tuple[int, _Wave, Future[None]]) -> Iterator[BatchRun]:
        """Wait for a flying wave and hand its engines to the post threads; yield the
        runs of waves older than the one before it."""
        w, wave, fut = fl
        fut.result()
        assert wave.out is not None
        status, k_end, var = wave.out
        while posting and posting[0][0] < w - 1:
            yield posting.popleft()[1].result()
        for j, (i, e) in enumerate(wave.engines):
            out = (int(status[j]), int(k_end[j]), int(var[j]))
            posting.append((w, post.submit(_finish, i, e, out, wave.posts[j], keep_log)))
        wave.engines = []
        wave.posts = []

    try:
        w = 0
        for item in waves():
            if isinstance(item, BatchRun):
                yield item
                continue
            if flying is not None:
                yield from land(flying)
            flying = (w, item, fly.submit(_fly_wave, item, threads))
            w += 1
            while posting and posting[0][1].done():
                yield posting.popleft()[1].result()
        if flying is not None:
            yield from land(flying)
        while posting:
            yield posting.popleft()[1].result()
    finally:
        fly.shutdown(wait=True, cancel_futures=True)
        post.shutdown(wait=True, cancel_futures=True)


def simulate_batch(scenarios: Sequence[Scenario], *, threads: int | None = None,
                   keep_log: bool = False, errors: str = "raise",
                   wave_bytes: int = WAVE_BYTES,
                   controllers: Sequence[CompiledController | None] | None = None,
                   progress: Callable[[int, int], None] | None = None) -> list[BatchRun]:
    """Fly every scenario (missions) in compiled batches, vehicles across ``threads``
    cores; each :class:`BatchRun` equals :func:`~quadmanip.sim.simulate` of its scenario
    (module docstring: grouping, waves, threads).

    Parameters
    ----------
    scenarios : sequence of Scenario
        Missions (a rig is refused: it has its own plant kind; use ``simulate``).
    threads : int, optional
        numba threads for the vehicles (default: every core numba sees); 1 flies them
        one after the other in one compiled call.
    keep_log : bool
        Keep each run's stored log (``[sim] log_every`` decimates it); the summary is
        computed at the full control rate either way.
    errors : {"raise", "record"}
        ``raise``: every scenario is prepared (parameters, inverse kinematics, gains)
        before any run and the first bad one raises InputError naming its index;
        ``record``: a scenario that cannot be built is a run with status ``error``.
    wave_bytes : int
        Bound on the logs alive per wave [bytes] (module docstring).
    controllers : sequence, optional
        A ready controller per scenario (None: the scenario's own), as
        ``simulate(controller=...)``.
    progress : callable, optional
        ``progress(runs_done, n)`` after each finished run.

    Returns
    -------
    list of BatchRun
        In the order of ``scenarios``.
    """
    n = len(scenarios)
    out: list[BatchRun | None] = [None] * n
    done = 0
    for r in iter_batch(scenarios, threads=threads, keep_log=keep_log, errors=errors,
                        wave_bytes=wave_bytes, controllers=controllers):
        out[r.index] = r
        done += 1
        if progress is not None:
            progress(done, n)
    assert all(r is not None for r in out)
    return out  # type: ignore[return-value]
