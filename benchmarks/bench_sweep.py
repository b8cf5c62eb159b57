"""Sweep throughput: vehicle-steps per second against the number of runs N, for
:func:`quadmanip.sim.simulate_batch` beside ``mujoco.rollout`` on an MJCF of the same
system, RotorPy's batched vehicle and the sweep's process backends, in one process.

For N in ``--n`` (default 1 10 100 1000), each on random missions
(``quadmanip.sim.missions`` defaults, seed 0, fbl, true state):

* ``batch xT``: ``simulate_batch(missions, threads=T)`` end to end (engines built,
  flown, assembled, summarised: what a sweep pays), T = 1 and ``--threads``;
* ``batch loop xT``: the compiled call alone (``quadmanip.sim.batch._fly_wave`` over
  the engines of min(N, ``--loop-max``) missions, built beforehand): the flights and
  each vehicle's figures (the summary's compiled pass, ``quadmanip.sim._post``), the
  batch loop's own rate (the issue's 0.9e6 vehicle-steps/s target is about this);
* ``phases`` (``--phases``): CPU microseconds per vehicle-step of each stage of the end
  to end path at one thread -- engines built, the compiled call, the results turned
  into summaries (``Engine.result`` + ``SimResult.summary``, no log kept);
* ``mujoco.rollout xT``: MuJoCo's multithreaded batch on the project's MJCF of the
  same system (:func:`quadmanip.export.export_mjcf`), RK4 at the same 1.8 ms step,
  ``--threads`` threads, constant hover thrust, ``mjcb_time`` set to NULL as in
  ``bench_mission.py`` (the Python bindings' timer callback costs ~3 us a step).  It
  is open loop (no controller, trajectory, logging or summary): the ratio favours it;
* RotorPy's batched vehicle (``rotorpy.vehicles.multirotor.BatchedMultirotor``,
  torch on the CPU, RK4, 1.8 ms, Crazyflie parameters, motor-speed commands at hover):
  also open loop, and a quadrotor without arm;
* ``pool xT`` / ``dask xT`` (for N <= ``--backends-max-n``): the sweep's process
  backends (each chunk a one-thread batch in a warm worker process).

Every row gives vehicle-steps per wall second and per CPU second of this process
(``time.process_time``: all its threads; the pool and Dask rows count their workers'
CPU), so the parallel efficiency can be read on a shared, loaded machine; the load
average (``os.getloadavg``) is printed before and after each row.  Ratios: against
the same N at one thread (parallel efficiency) and against ``mujoco.rollout``.

Run: ``python benchmarks/bench_sweep.py [--n 1 10 100 1000] [--threads 2]
[--backends pool dask] [--backends-max-n 100] [--serial-max-n 100]``.  Not a test:
no timing is asserted anywhere.
"""

from __future__ import annotations

import argparse
import os
import time
from collections.abc import Callable
from typing import Any

import numpy as np

STEP = 1.8e-3


def _load() -> str:
    return "/".join(f"{x:.1f}" for x in os.getloadavg())


def timed(fn: Callable[[], Any]) -> tuple[Any, float, float]:
    """(result, wall s, CPU s of this process)."""
    c0, t0 = time.process_time(), time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t0, time.process_time() - c0


def batch_rate(scs: list, threads: int) -> tuple[float, float]:
    """simulate_batch end to end: (vehicle-steps / wall s, / CPU s)."""
    from quadmanip.sim import simulate_batch

    runs, wall, cpu = timed(lambda: simulate_batch(scs, threads=threads))
    steps = sum(r.vehicle_steps for r in runs)
    return steps / wall, steps / cpu


def loop_rate(scs: list, threads: int) -> tuple[float, float]:
    """The compiled call alone over prebuilt engines: (steps / wall s, / CPU s)."""
    from quadmanip.sim import Engine
    from quadmanip.sim.batch import _fly_wave, _Wave

    engs = [(i, Engine(sc)) for i, sc in enumerate(scs)]
    wave = _Wave(None, engs)
    _, wall, cpu = timed(lambda: _fly_wave(wave, threads))
    assert wave.out is not None and not wave.out[0].any(), "a run stopped early"
    steps = sum(e.n_samples * e.scenario.sim.substeps for _, e in engs)
    return steps / wall, steps / cpu


def phases(scs: list) -> dict[str, float]:
    """CPU us per vehicle-step of building the engines, the compiled call (one thread)
    and turning its output into summaries (no log kept)."""
    from quadmanip.sim import Engine
    from quadmanip.sim.batch import _finish, _fly_wave, _small_pages, _Wave

    def build() -> list:
        with _small_pages():  # as simulate_batch builds them
            return [(i, Engine(sc)) for i, sc in enumerate(scs)]

    engs, _, c_build = timed(build)
    wave = _Wave(None, engs)
    _, _, c_fly = timed(lambda: _fly_wave(wave, 1))
    assert wave.out is not None
    st, ke, vr = wave.out

    def finish() -> list:
        return [_finish(i, e, (int(st[j]), int(ke[j]), int(vr[j])), wave.posts[j], False)
                for j, (i, e) in enumerate(engs)]

    runs, _, c_fin = timed(finish)
    steps = sum(r.vehicle_steps for r in runs)
    return {"build": c_build / steps * 1e6, "compiled call": c_fly / steps * 1e6,
            "summaries": c_fin / steps * 1e6}


def backend_rate(scs_runs: list, backend: str, workers: int) -> tuple[float, float]:
    """A warm pool / Dask LocalCluster (started and warmed before the clock, as
    mujoco.rollout's thread pool is): (steps / wall s, / CPU s of the workers)."""
    from quadmanip.sweep import mission_runs
    from quadmanip.sweep.backends import BackendOptions, make_backend

    n = len(scs_runs)
    size = max(1, min(8, n // (2 * workers)))
    chunks = [(c, [(r.index, r.scenario.model_dump()) for r in scs_runs[lo:lo + size]])
              for c, lo in enumerate(range(0, n, size))]
    be = make_backend(backend, BackendOptions(workers=workers))
    try:
        warm = mission_runs(1, seed=99)[0].scenario.model_dump()
        list(be.map(_timed_rows, [(-1 - w, [(0, warm)]) for w in range(workers)]))
        t0 = time.perf_counter()
        steps, cpu = 0, 0.0
        for _, (rows, c) in be.map(_timed_rows, chunks):
            steps += sum(r["vehicle_steps"] for r in rows)
            cpu += c
        wall = time.perf_counter() - t0
    finally:
        be.close()
    return steps / wall, steps / max(cpu, 1e-9)


def _timed_rows(runs: list) -> tuple[list, float]:
    from quadmanip.sweep.runner import run_rows

    c0 = time.process_time()
    rows = run_rows(runs)
    return rows, time.process_time() - c0


def mujoco_rate(n: int, threads: int, nstep: int) -> tuple[float, float]:
    """``mujoco.rollout`` (best of 3): (steps / wall s, / CPU s)."""
    import mujoco
    from mujoco import rollout

    from quadmanip.export import export_mjcf
    from quadmanip.params import thesis

    mujoco.set_mjcb_time(None)  # as bench_mission.py: the bindings' timer costs ~3 us
    p = thesis()
    model = mujoco.MjModel.from_xml_string(export_mjcf(p))
    model.opt.timestep = STEP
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
    best = (np.inf, np.inf)
    with rollout.Rollout(nthread=threads) as r:
        for _ in range(3):
            _, wall, cpu = timed(lambda: r.rollout(model, data, np.tile(x0, (n, 1)), ctrl,
                                                   nstep=nstep, state=state))
            best = min(best, (wall, cpu))
    return n * nstep / best[0], n * nstep / best[1]


def rotorpy_rate(n: int, nstep: int) -> tuple[float, float] | str:
    """RotorPy's batched vehicle (torch, CPU): (steps / wall s, / CPU s), or why not."""
    try:
        import torch
        from rotorpy.vehicles.crazyflie_params import quad_params
        from rotorpy.vehicles.multirotor import BatchedMultirotor, BatchedMultirotorParams
    except ImportError as err:
        return f"RotorPy's batched vehicle not available ({err})"
    dev = torch.device("cpu")
    params = BatchedMultirotorParams([quad_params] * n, n, dev)
    w_hover = float(np.sqrt(quad_params["mass"] * 9.81 / (4 * quad_params["k_eta"])))
    z = torch.zeros((n, 3), dtype=torch.double)
    init = {"x": z.clone(), "v": z.clone(), "w": z.clone(), "wind": z.clone(),
            "q": torch.tensor([[0.0, 0.0, 0.0, 1.0]] * n, dtype=torch.double),
            "rotor_speeds": torch.full((n, 4), w_hover, dtype=torch.double)}
    veh = BatchedMultirotor(params, n, init, dev, control_abstraction="cmd_motor_speeds",
                            integrator="rk4")
    ctrl = {"cmd_motor_speeds": torch.full((n, 4), w_hover, dtype=torch.double)}

    def fly() -> None:
        state = {k: v.clone() for k, v in init.items()}
        for _ in range(nstep):
            state = veh.step(state, ctrl, STEP)

    fly()  # warm
    _, wall, cpu = timed(fly)
    return n * nstep / wall, n * nstep / cpu


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, nargs="+", default=[1, 10, 100, 1000])
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--backends", nargs="*", default=["pool", "dask"])
    ap.add_argument("--backends-max-n", type=int, default=100)
    ap.add_argument("--serial-max-n", type=int, default=100,
                    help="largest N also flown at one thread (the efficiency reference)")
    ap.add_argument("--loop-max", type=int, default=64,
                    help="most engines alive for the loop-only rows (memory)")
    ap.add_argument("--phases", action="store_true",
                    help="also the CPU cost per vehicle-step of each end-to-end stage")
    ap.add_argument("--mujoco-steps", type=int, default=2000)
    ap.add_argument("--rotorpy-steps", type=int, default=50)
    args = ap.parse_args()
    import numba

    from quadmanip.sim import simulate_batch
    from quadmanip.sim.batch import threading_layer
    from quadmanip.sweep import mission_runs

    T = args.threads
    print(f"cores {os.cpu_count()}, numba threads {numba.config.NUMBA_NUM_THREADS}, "
          f"layer {threading_layer()}, load average {_load()} (1/5/15 min)")
    warm = [r.scenario for r in mission_runs(4, seed=99)]
    _, w1, _ = timed(lambda: simulate_batch(warm, threads=T))  # compile / load caches
    simulate_batch(warm, threads=1)
    print(f"warm-up (caches loaded, threads started): {w1:.1f} s")
    hdr = f"{'N':>5} {'what':<22} {'steps/s wall':>13} {'per CPU s':>11}  ratios  [load]"
    print(hdr)

    def row(n: int, what: str, rate: tuple[float, float], ref: tuple[float, float] | None,
            mj: tuple[float, float] | None) -> None:
        extra = ""
        if ref is not None:
            extra += f"  {rate[0] / ref[0]:4.2f}x x1 (per CPU s {rate[1] / ref[1]:4.2f}x)"
        if mj is not None:
            extra += f"  {rate[0] / mj[0]:5.2f}x mujoco"
        print(f"{n:>5} {what:<22} {rate[0]:>13,.0f} {rate[1]:>11,.0f}{extra}  [{_load()}]",
              flush=True)

    for n in args.n:
        runs = mission_runs(n, seed=0)
        scs = [r.scenario for r in runs]
        mj = mujoco_rate(n, T, args.mujoco_steps if n < 1000 else 500)
        row(n, f"mujoco.rollout x{T}", mj, None, None)
        rp = rotorpy_rate(n, args.rotorpy_steps)
        if isinstance(rp, str):
            print(f"{n:>5} {rp}")
        else:
            row(n, "rotorpy batched (torch)", rp, None, mj)
        ln = scs[:args.loop_max]
        l1 = loop_rate(ln, 1) if n <= args.serial_max_n else None
        if l1 is not None:
            row(len(ln), "batch loop x1", l1, None, mj)
        row(len(ln), f"batch loop x{T}", loop_rate(ln, T), l1, mj)
        b1 = batch_rate(scs, 1) if n <= args.serial_max_n else None
        if b1 is not None:
            row(n, "batch x1", b1, None, mj)
        row(n, f"batch x{T}", batch_rate(scs, T), b1, mj)
        if args.phases:
            ph = phases(scs[:args.loop_max])
            print(f"{min(n, args.loop_max):>5} phases, CPU us per vehicle-step: " + ", ".join(
                f"{k} {v:.3f}" for k, v in ph.items()) + f"  [{_load()}]", flush=True)
        if n <= args.backends_max_n:
            for be in args.backends:
                row(n, f"{be} x{T}", backend_rate(runs, be, T), b1, mj)


if __name__ == "__main__":
    main()
