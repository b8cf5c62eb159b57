"""Run a sweep in chunks on a backend; one Parquet row per run; resumable.

Layout of the output folder::

    DIR/sweep.json                  what the sweep is (digest of its runs, chunk size)
    DIR/chunks/chunk-000012.parquet the rows of chunk 12 (written atomically)
    DIR/runs.parquet                every row, by run (written atomically at the end)
    DIR/summary.md, DIR/*.png       the summary table and figures (quadmanip.sweep.report)

A row holds ``run``, ``cell`` (the grid cell), the swept keys as written (a list value
as JSON text), ``status`` (``completed``, ``diverged``, whatever the simulator
reports, or ``error`` when the run raised), ``message``, ``vehicle_steps`` (RK4
steps integrated) and every figure of the run's ``summary.json`` under its dotted
path (``errors.ee_position.max``, ``holds.1.ee_position_error_max``, ...), plus
``worst_hold.ee_position_error_max`` / ``worst_hold.ee_orientation_error_max`` (the
largest over the run's holds; derived here).  Only ``wall_time_s`` and
``realtime_factor`` depend on the machine; every other figure is the same whatever the
backend and the number of workers.

An interrupted sweep keeps its finished chunks; ``resume=True`` runs only the others
(the folder's ``sweep.json`` must describe the same runs).
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from ..atomic import atomic_path, write_json
from ..errors import InputError
from .backends import BackendOptions, Chunk, make_backend
from .spec import Run, runs_digest

__all__ = ["MACHINE_DEPENDENT", "SweepOutcome", "collect", "default_chunk_size", "flatten",
           "run_rows", "run_sweep", "summary_row"]

#: Summary figures that depend on the machine, not on the run.
MACHINE_DEPENDENT: tuple[str, ...] = ("wall_time_s", "realtime_factor")
_MANIFEST = "sweep.json"


def flatten(d: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """``{"a": {"b": 1}, "l": [{"c": 2}]}`` -> ``{"a.b": 1, "l.0.c": 2}``."""
    out: dict[str, Any] = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, Mapping):
            out.update(flatten(v, key + "."))
        elif isinstance(v, list | tuple):
            for i, item in enumerate(v):
                if isinstance(item, Mapping):
                    out.update(flatten(item, f"{key}.{i}."))
                else:
                    out[f"{key}.{i}"] = item
        else:
            out[key] = v
    return out


def summary_row(index: int, summary: Mapping[str, Any], step: float) -> dict[str, Any]:
    """The row of run ``index`` from its ``summary.json`` dictionary (``step``: the RK4
    step [s], for ``vehicle_steps``).  One place for a row's layout, whichever way the
    run was flown (:func:`run_rows` flies them in compiled batches)."""
    s = summary
    # from the simulated time, not the log's rows (a decimated log has fewer)
    steps = int(round(float(s.get("sim_time_s", 0.0)) / step))
    row: dict[str, Any] = {"run": index, "status": s["status"], "message": s["message"],
                           "vehicle_steps": steps}
    row.update({k: v for k, v in flatten(s).items() if k not in ("status", "message")})
    for what in ("position", "orientation"):
        vals = [h[f"ee_{what}_error_max"] for h in s.get("holds", [])]
        row[f"worst_hold.ee_{what}_error_max"] = max(vals) if vals else math.nan
    return row


def default_chunk_size(backend: str, workers: int) -> int:
    """Runs per chunk: 16 per thread in this process (a chunk is one compiled batch:
    enough vehicles that the threads balance missions of different lengths and the
    waves overlap, ``quadmanip.sim.batch``), 4 per task of a pool or Dask worker."""
    return 16 * max(1, workers) if backend == "inprocess" else 4


#: Key of a row that carries its decimated time series from a worker to the parent.
_SERIES = "_series"


def run_rows(runs: list[tuple[int, dict[str, Any]]], timeseries_every: int = 0,
             threads: int = 1) -> list[dict[str, Any]]:
    """The rows of a chunk of runs ``(index, scenario.model_dump())`` (the function the
    backends ship to their workers), flown in one :func:`quadmanip.sim.simulate_batch`
    call over ``threads`` numba threads; with ``timeseries_every = n > 0`` each row also
    carries every n-th logged sample of the timeseries.csv columns.  A run that cannot
    be built is a row with status ``error``."""
    from ..sim.batch import simulate_batch
    from ..sim.columns import COL, CSV_COLUMNS
    from ..sim.scenario import Scenario

    rows: dict[int, dict[str, Any]] = {}
    todo: list[tuple[int, Scenario]] = []
    for index, sc_data in runs:
        try:
            todo.append((index, Scenario.model_validate(sc_data)))
        except Exception as exc:  # noqa: BLE001 - a run's failure is recorded
            rows[index] = _error_row(index, exc)
    if todo:
        batch = simulate_batch([sc for _, sc in todo], threads=threads,
                               keep_log=bool(timeseries_every), errors="record")
        for (index, sc), b in zip(todo, batch, strict=True):
            if b.status == "error":
                rows[index] = {"run": index, "status": "error", "message": b.message}
                continue
            row = summary_row(index, b.summary, sc.sim.step)
            if timeseries_every and b.log is not None:
                # the columns of timeseries.csv (export-log --format parquet), every n-th row
                row[_SERIES] = {c: np.ascontiguousarray(b.log[::timeseries_every, COL[c]])
                                for c in CSV_COLUMNS}
            rows[index] = row
    return [rows[i] for i, _ in runs]


def _error_row(index: int, exc: Exception) -> dict[str, Any]:
    return {"run": index, "status": "error",
            "message": " ".join(f"{type(exc).__name__}: {exc}".split())}


def _write_series(rows: list[dict[str, Any]], path: Path, origin: str, every: int) -> None:
    """One Parquet file of the chunk's time series (``run`` column first), with the
    viz-export writer and schema (``quadmanip.logs.write_timeseries_parquet``)."""
    from ..logs import write_timeseries_parquet

    parts = [(r["run"], r.pop(_SERIES)) for r in rows if _SERIES in r]
    if not parts:
        return
    names = list(parts[0][1])
    cols = {n: np.concatenate([p[n] for _, p in parts]) for n in names}
    run = np.concatenate([np.full(len(p[names[0]]), i, dtype=np.int64) for i, p in parts])
    write_timeseries_parquet(path, cols, run=run,
                             metadata={"sweep": origin, "every_nth_logged_sample": every})


@dataclass(frozen=True)
class SweepOutcome:
    """What a sweep did: where, how many runs, how many were already done, statuses."""

    out_dir: Path
    runs_path: Path
    n_runs: int
    n_resumed: int
    status_counts: dict[str, int]
    wall_time: float
    vehicle_steps: int


def _atomic_parquet(df: Any, path: Path) -> None:
    with atomic_path(path) as tmp:
        df.to_parquet(tmp, index=False, engine="pyarrow")


def _cell_value(v: Any) -> Any:
    return json.dumps(v) if isinstance(v, list | tuple | dict) else v


def _frame(rows: list[dict[str, Any]]) -> Any:
    import pandas as pd

    return pd.DataFrame.from_records(rows)


def run_sweep(runs: Sequence[Run], out_dir: str | Path, *, backend: str = "inprocess",
              workers: int = 1, scheduler: str | None = None, chunk_size: int | None = None,
              resume: bool = False, origin: str = "", timeseries_every: int = 0,
              progress: Callable[[int, int, int, float], None] | None = None,
              ) -> SweepOutcome:
    """Run every run (chunks of ``chunk_size``) on ``backend`` and write the results.

    Parameters
    ----------
    runs : sequence of Run
        From :meth:`~quadmanip.sweep.spec.SweepSpec.runs` or
        :func:`~quadmanip.sweep.spec.mission_runs`.
    out_dir : path
    backend : {"inprocess", "pool", "dask"}
    workers : int
        numba threads of the in-process batch, or processes of the pool or of the
        Dask LocalCluster.
    chunk_size : int, optional
        Runs per chunk (the unit of work, progress and resume); default
        :func:`default_chunk_size`.
    scheduler : str, optional
        A Dask scheduler address (backend "dask").
    resume : bool
        Continue the sweep already in ``out_dir`` (same runs required).
    timeseries_every : int
        0: no time series; n > 0: ``DIR/timeseries/chunk-*.parquet`` (a Parquet
        dataset: ``pandas.read_parquet("DIR/timeseries")``) with a ``run`` column and
        the timeseries.csv columns at every n-th logged sample.
    progress : callable, optional
        ``progress(runs_done, n_runs, vehicle_steps_this_call, elapsed_s)`` after each
        chunk.

    Raises
    ------
    InputError
        Bad options, a folder holding another sweep, or ``resume`` without one; all
        before any run.
    """
    import pandas as pd  # noqa: F401 - the [sweep] extra, checked before any run

    if not runs:
        raise InputError("sweep: no runs")
    if chunk_size is None:
        chunk_size = default_chunk_size(backend, workers)
    if isinstance(chunk_size, bool) or not isinstance(chunk_size, int) or chunk_size < 1:
        raise InputError(f"--chunk-size {chunk_size!r}: must be an integer >= 1")
    if (isinstance(timeseries_every, bool) or not isinstance(timeseries_every, int)
            or timeseries_every < 0):
        raise InputError(f"--timeseries {timeseries_every!r}: must be an integer >= 1 (every "
                         "n-th logged sample)")
    out = Path(out_dir)
    chunk_dir = out / "chunks"
    manifest = {"format": 1, "origin": origin, "n_runs": len(runs), "chunk_size": chunk_size,
                "digest": runs_digest(runs), "timeseries_every": timeseries_every}
    mpath = out / _MANIFEST
    if mpath.is_file():
        old = json.loads(mpath.read_text())
        if not resume:
            raise InputError(f"--out {str(out)!r} holds a sweep already: pass --resume to "
                             "continue it, or choose another --out")
        if old.get("digest") != manifest["digest"]:
            raise InputError(f"--resume: the sweep in {str(out)!r} has other runs "
                             f"({old.get('n_runs')} runs from {old.get('origin')!r}); choose "
                             "another --out")
        if old.get("timeseries_every", 0) != timeseries_every:
            raise InputError(f"--resume: the sweep in {str(out)!r} was started with "
                             f"--timeseries {old.get('timeseries_every', 0)} (got "
                             f"{timeseries_every}): resume it with the same option")
        chunk_size = int(old["chunk_size"])
        manifest["chunk_size"] = chunk_size
    elif resume:
        raise InputError(f"--resume: no sweep in {str(out)!r} to resume ({_MANIFEST} missing)")
    chunks: list[Chunk] = []
    for cid, lo in enumerate(range(0, len(runs), chunk_size)):
        chunks.append((cid, [(r.index, r.scenario.model_dump())
                             for r in runs[lo:lo + chunk_size]]))
    done = {cid for cid, _ in chunks if (chunk_dir / f"chunk-{cid:06d}.parquet").is_file()}
    todo = [c for c in chunks if c[0] not in done]
    be = make_backend(backend, BackendOptions(workers=workers, scheduler=scheduler))
    chunk_dir.mkdir(parents=True, exist_ok=True)
    series_dir = out / "timeseries"
    if timeseries_every:
        series_dir.mkdir(exist_ok=True)
    fn = partial(run_rows, timeseries_every=timeseries_every, threads=be.threads)
    write_json(mpath, manifest)
    by_index = {r.index: r for r in runs}
    n_done = sum(len(c[1]) for c in chunks if c[0] in done)
    n_resumed = n_done
    steps = 0
    t0 = time.perf_counter()
    if progress is not None:
        progress(n_done, len(runs), 0, 0.0)
    try:
        for cid, rows in be.map(fn, todo):
            # the series first: a chunk counts as done once its rows are written
            _write_series(rows, series_dir / f"chunk-{cid:06d}.parquet", origin,
                          timeseries_every)
            for row in rows:
                r = by_index[row["run"]]
                row["cell"] = r.cell
                row.update({k: _cell_value(v) for k, v in r.values.items()})
                steps += int(row.get("vehicle_steps") or 0)
            _atomic_parquet(_frame(rows), chunk_dir / f"chunk-{cid:06d}.parquet")
            n_done += len(rows)
            if progress is not None:
                progress(n_done, len(runs), steps, time.perf_counter() - t0)
    finally:
        be.close()
    wall = time.perf_counter() - t0
    df = collect(out)
    keys = list(dict.fromkeys(k for r in runs for k in r.values))
    first = ["run", "cell", *keys, "status", "message", "vehicle_steps"]
    df = df[[c for c in first if c in df.columns] + [c for c in df.columns if c not in first]]
    runs_path = out / "runs.parquet"
    _atomic_parquet(df, runs_path)
    counts = {str(k): int(v) for k, v in df["status"].value_counts().items()}
    return SweepOutcome(out, runs_path, len(runs), n_resumed, counts, wall, steps)


def collect(out_dir: str | Path) -> Any:
    """Every finished chunk of the sweep in ``out_dir`` as one DataFrame, by run."""
    import pandas as pd

    files = sorted((Path(out_dir) / "chunks").glob("chunk-*.parquet"))
    if not files:
        raise InputError(f"{str(out_dir)!r}: no finished runs")
    df = pd.concat([pd.read_parquet(f) for f in files], ignore_index=True, sort=False)
    return df.sort_values("run", kind="stable").reset_index(drop=True)
