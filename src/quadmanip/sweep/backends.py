"""Where the chunks of a sweep run: in this process, a local process pool, or Dask.

A backend takes chunks of runs (``(run index, scenario as a dict)`` pairs) and yields
``(chunk id, rows)`` as chunks finish, in any order; the rows are the same whatever
the backend and the number of workers (each run is a deterministic function of its
scenario).  Every backend flies a chunk's scenarios in one
:func:`quadmanip.sim.simulate_batch` call (:func:`quadmanip.sweep.runner.run_rows`):
in this process with ``workers`` numba threads (:attr:`Backend.threads`), in a pool or
Dask worker process with one thread (the processes are the parallelism there).

Dask: ``dask scheduler`` on one machine (port 8786), ``dask worker tcp://HOST:8786
--nworkers K --nthreads 1`` on each machine with quadmanip installed, then
``quadmanip sweep ... --scheduler tcp://HOST:8786`` (see docs/sweeps.md).
"""

from __future__ import annotations

import uuid
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

from ..errors import InputError

__all__ = ["BACKENDS", "Backend", "BackendOptions", "Chunk", "make_backend"]

#: A chunk: its id and its runs ``(index, scenario.model_dump())``.
Chunk = tuple[int, list[tuple[int, dict[str, Any]]]]
ChunkFn = Callable[[list[tuple[int, dict[str, Any]]]], list[dict[str, Any]]]


@dataclass(frozen=True)
class BackendOptions:
    """``workers``: numba threads of the in-process batch, or processes (pool,
    LocalCluster); ``scheduler``: a Dask scheduler address (``tcp://host:8786``), None
    for a LocalCluster."""

    workers: int = 1
    scheduler: str | None = None


class Backend(Protocol):
    """Runs chunks; yields ``(chunk id, rows)`` as they complete."""

    name: str
    #: numba threads of each chunk's :func:`~quadmanip.sim.simulate_batch` call.
    threads: int

    def map(self, fn: ChunkFn, chunks: Sequence[Chunk]) -> Iterator[tuple[int, list[dict]]]:
        """Run ``fn`` on every chunk's runs."""
        ...

    def close(self) -> None:
        """Release the workers."""
        ...


class InProcess:
    """Runs the chunks one after the other in this process, each a compiled batch over
    ``workers`` numba threads."""

    name = "inprocess"

    def __init__(self, opts: BackendOptions) -> None:
        self.opts = opts
        self.threads = opts.workers

    def map(self, fn: ChunkFn, chunks: Sequence[Chunk]) -> Iterator[tuple[int, list[dict]]]:
        for cid, runs in chunks:
            yield cid, fn(runs)

    def close(self) -> None:
        pass


class ProcessPool:
    """A local pool of ``workers`` processes (spawned: no forked numba or thread state)."""

    name = "pool"
    threads = 1

    def __init__(self, opts: BackendOptions) -> None:
        import multiprocessing as mp
        from concurrent.futures import ProcessPoolExecutor

        self.ex = ProcessPoolExecutor(max_workers=opts.workers,
                                      mp_context=mp.get_context("spawn"))

    def map(self, fn: ChunkFn, chunks: Sequence[Chunk]) -> Iterator[tuple[int, list[dict]]]:
        from concurrent.futures import as_completed

        futs = {self.ex.submit(fn, runs): cid for cid, runs in chunks}
        for f in as_completed(futs):
            yield futs[f], f.result()

    def close(self) -> None:
        self.ex.shutdown(wait=False, cancel_futures=True)


class DaskBackend:
    """A Dask ``distributed`` client: to ``opts.scheduler`` or a LocalCluster of
    ``workers`` single-threaded worker processes."""

    name = "dask"
    threads = 1

    def __init__(self, opts: BackendOptions) -> None:
        try:
            from distributed import Client, LocalCluster
        except ImportError:
            raise InputError("the dask backend needs dask[distributed]: pip install "
                             "'quadmanip[sweep]'") from None
        self.cluster = None
        if opts.scheduler is None:
            self.cluster = LocalCluster(n_workers=opts.workers, threads_per_worker=1,
                                        processes=True, dashboard_address=":0")  # any free port
            self.client = Client(self.cluster)
        else:
            try:
                self.client = Client(opts.scheduler, timeout=10)
            except (OSError, TimeoutError) as err:
                raise InputError(f"--scheduler {opts.scheduler!r}: no Dask scheduler "
                                 f"answered ({err})") from None

    def map(self, fn: ChunkFn, chunks: Sequence[Chunk]) -> Iterator[tuple[int, list[dict]]]:
        from distributed import as_completed

        tag = uuid.uuid4().hex[:12]  # a key per sweep: never another sweep's result
        futs = {self.client.submit(fn, runs, pure=False, key=f"quadmanip-{tag}-{cid}"): cid
                for cid, runs in chunks}
        for f in as_completed(futs):
            yield futs[f], f.result()

    def close(self) -> None:
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()


#: Backend registry: name -> constructor.
BACKENDS: dict[str, Callable[[BackendOptions], Backend]] = {
    "inprocess": InProcess, "pool": ProcessPool, "dask": DaskBackend}


def make_backend(name: str, opts: BackendOptions) -> Backend:
    """The backend ``name`` of :data:`BACKENDS`; raises InputError for another name or
    ``workers < 1``."""
    if name not in BACKENDS:
        raise InputError(f"--backend {name!r}: allowed values are {', '.join(BACKENDS)}")
    if isinstance(opts.workers, bool) or not isinstance(opts.workers, int) or opts.workers < 1:
        raise InputError(f"--workers {opts.workers!r}: must be an integer >= 1")
    return BACKENDS[name](opts)
