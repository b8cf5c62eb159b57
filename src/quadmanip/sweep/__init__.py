"""Sweeps and Monte Carlo: many runs per call, Parquet results, Dask for many machines.

>>> from quadmanip.sweep import load_sweep, run_sweep     # doctest: +SKIP
>>> spec = load_sweep("pick_map.toml")                    # a scenario with [sweep]
>>> outcome = run_sweep(spec.runs(), "runs/pick-map", workers=2)  # a batch on 2 threads

* :mod:`quadmanip.sweep.spec`: the ``[sweep]`` table (grid, random, seeds) and the
  random-mission runs (:func:`mission_runs`, from :mod:`quadmanip.sim.missions`);
* :mod:`quadmanip.sweep.backends`: in-process, local process pool, Dask (a Protocol
  and one registry);
* :mod:`quadmanip.sweep.runner`: chunks, ``runs.parquet``, resume;
* :mod:`quadmanip.sweep.report`: the summary table and figures.

Needs the ``[sweep]`` extra (pyarrow, pandas, dask[distributed]).  See docs/sweeps.md.
"""

from __future__ import annotations

from .backends import BACKENDS, Backend, BackendOptions, make_backend
from .runner import MACHINE_DEPENDENT, SweepOutcome, collect, flatten, run_sweep
from .spec import Run, SweepError, SweepSpec, apply_values, load_sweep, mission_runs

__all__ = ["BACKENDS", "MACHINE_DEPENDENT", "Backend", "BackendOptions", "Run", "SweepError",
           "SweepOutcome", "SweepSpec", "apply_values", "collect", "flatten", "load_sweep",
           "make_backend", "mission_runs", "run_sweep"]
