"""Sweep throughput: vehicle-steps per wall second against the number of runs N, per
backend, beside ``mujoco.rollout`` on an MJCF of the same system, in one process.

Prints, for N in ``--n`` (default 1 10 100; issue 10 asks for 1000 too):

* quadmanip, random missions (``quadmanip.sim.missions`` defaults, seed 0, fbl):
  ``inprocess`` (a loop over ``simulate()`` in this process), ``pool`` and ``dask``
  (LocalCluster), each with ``--workers`` processes, started and warmed before the
  clock starts (as mujoco.rollout's thread pool); per wall second and per CPU second
  of the workers (``time.process_time`` around each chunk), so the parallel
  efficiency can be read on a loaded machine;
* ``mujoco.rollout`` (MuJoCo's multithreaded batch) on the project's MJCF of the
  same system (:func:`quadmanip.export.export_mjcf`, checked against
  ``forward_dynamics``), RK4 at the same 1.8 ms step, ``--workers`` threads, a
  constant hover thrust.  It is open loop (no controller, no trajectory, no logging, no
  summaries): quadmanip's step does more work, so the ratio favours MuJoCo.
* RotorPy's batched vehicle (``rotorpy.vehicles.batched_multirotor``) when the
  installed RotorPy has it; it is said when it does not.

Run: ``python benchmarks/bench_sweep.py [--n 1 10 100 1000] [--workers 2]
[--backends inprocess pool dask] [--mujoco-steps 2000]``.  Not a test: no timing is
asserted anywhere.
"""

from __future__ import annotations

import argparse
import time

import numpy as np


def timed_rows(runs):
    """The sweep's chunk function, with the CPU seconds the worker spent on it."""
    from quadmanip.sweep.runner import run_rows

    c0 = time.process_time()
    rows = run_rows(runs)
    return rows, time.process_time() - c0


def quadmanip_rate(n: int, backend: str, workers: int) -> tuple[float, float, float]:
    """(vehicle-steps per wall second, per CPU second, runs per second) of N random
    missions on a started, warm backend (its start and warm-up are not timed, as
    mujoco.rollout's thread pool is not)."""
    from quadmanip.sweep import mission_runs
    from quadmanip.sweep.backends import BackendOptions, make_backend

    runs = mission_runs(n, seed=0)
    size = max(1, min(8, n // (2 * workers)))
    chunks = [(c, [(r.index, r.scenario.model_dump()) for r in runs[lo:lo + size]])
              for c, lo in enumerate(range(0, n, size))]
    be = make_backend(backend, BackendOptions(workers=workers))
    try:
        warm = mission_runs(1, seed=99)[0].scenario.model_dump()
        list(be.map(timed_rows, [(-1 - w, [(0, warm)]) for w in range(workers)]))
        t0 = time.perf_counter()
        steps, cpu = 0, 0.0
        for _, (rows, c) in be.map(timed_rows, chunks):
            steps += sum(r["vehicle_steps"] for r in rows)
            cpu += c
        wall = time.perf_counter() - t0
    finally:
        be.close()
    return steps / wall, steps / max(cpu, 1e-9), n / wall


def mujoco_rate(n: int, threads: int, nstep: int) -> float:
    """Vehicle-steps per wall second of ``mujoco.rollout`` (best of 3)."""
    import mujoco
    from mujoco import rollout

    from quadmanip.export import export_mjcf
    from quadmanip.params import thesis

    p = thesis()
    model = mujoco.MjModel.from_xml_string(export_mjcf(p))
    model.opt.timestep = 1.8e-3
    model.opt.integrator = mujoco.mjtIntegrator.mjINT_RK4
    data = [mujoco.MjData(model) for _ in range(threads)]
    data[0].qpos[2] = 1.0
    data[0].qpos[7:9] = (np.pi / 2, 0.0)  # hover, arm hanging (joint angle = DH angle)
    mujoco.mj_forward(model, data[0])
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    x0 = np.empty(mujoco.mj_stateSize(model, spec))
    mujoco.mj_getState(model, data[0], x0, spec)
    ctrl = np.zeros((1, 1, model.nu))
    ctrl[0, 0, 0] = p.total_mass * p.environment.g  # thrust [N]; torques 0
    state = np.empty((n, nstep, x0.size))
    best = np.inf
    with rollout.Rollout(nthread=threads) as r:
        for _ in range(3):
            t0 = time.perf_counter()
            r.rollout(model, data, np.tile(x0, (n, 1)), ctrl, nstep=nstep, state=state)
            best = min(best, time.perf_counter() - t0)
    return n * nstep / best


def rotorpy_batched() -> str:
    try:
        import rotorpy.vehicles.batched_multirotor  # noqa: F401
    except ImportError:
        import rotorpy

        return (f"RotorPy {getattr(rotorpy, '__version__', '(installed)')} has no "
                "batched vehicle (rotorpy.vehicles.batched_multirotor): not measured")
    return "RotorPy batched vehicle present: not wired into this benchmark yet"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, nargs="+", default=[1, 10, 100])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--backends", nargs="+", default=["inprocess", "pool", "dask"])
    ap.add_argument("--mujoco-steps", type=int, default=2000)
    args = ap.parse_args()
    from quadmanip.sweep import mission_runs

    mission_runs(1)  # warm imports and kernels before timing
    from quadmanip.sim import simulate

    simulate(mission_runs(1)[0].scenario)
    print(f"{'N':>6} {'what':<28} {'vehicle-steps/s':>16} {'per CPU s':>12} {'runs/s':>8}")
    single = None
    for n in args.n:
        mj = mujoco_rate(n, args.workers, args.mujoco_steps if n < 1000 else 500)
        print(f"{n:>6} {'mujoco.rollout x' + str(args.workers) + ' threads':<28} "
              f"{mj:>16,.0f}")
        for be in args.backends:
            w = 1 if be == "inprocess" else args.workers
            rate, per_cpu, rps = quadmanip_rate(n, be, w)
            if be == "inprocess" and n == args.n[0]:
                single = rate
            extra = ""
            if single:
                extra += f"  {rate / single:5.2f}x single"
            extra += f"  {rate / mj:5.2f}x mujoco.rollout"
            print(f"{n:>6} {'quadmanip ' + be + ' x' + str(w):<28} {rate:>16,.0f} "
                  f"{per_cpu:>12,.0f} {rps:>8.2f}{extra}")
    print(rotorpy_batched())
    print("simulate_batch (numba prange over vehicles) needs the engine rework (issue 9): "
          "not measured")


if __name__ == "__main__":
    main()
