"""Sweep throughput: vehicle-steps per wall second against the number of runs N, per
backend, beside ``mujoco.rollout`` on an MJCF of the same system, in one process.

Prints, for N in ``--n`` (default 1 10 100; issue 10 asks for 1000 too):

* quadmanip, random missions (``quadmanip.sim.missions`` defaults, seed 0, fbl):
  ``inprocess`` (a loop over ``simulate()`` in this process), ``pool`` and ``dask``
  (LocalCluster), each with ``--workers`` processes; the whole sweep is timed
  (chunking, Parquet chunks, the workers' start and their warm numba caches), and the
  CPU seconds of this process and its children, so the parallel efficiency can be
  read per CPU second on a loaded machine;
* ``mujoco.rollout`` (MuJoCo's multithreaded batch): a free-flying body with the
  quadrotor's mass and inertia, the arm's two hinge joints and links (masses and
  lengths of the parameter set), four rotor thrust motors at the arm's ends and the
  two joint motors, RK4 at the same 1.8 ms step, ``--workers`` threads, a constant
  hover control.  It is open loop (no controller, no trajectory, no logging, no
  summaries): quadmanip's step does more work, so the ratio favours MuJoCo.
* RotorPy's batched vehicle (``rotorpy.vehicles.batched_multirotor``) when the
  installed RotorPy has it; it is said when it does not.

Run: ``python benchmarks/bench_sweep.py [--n 1 10 100 1000] [--workers 2]
[--backends inprocess pool dask] [--mujoco-steps 2000]``.  Not a test: no timing is
asserted anywhere.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time

import numpy as np


def _cpu() -> float:
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


def quadmanip_rate(n: int, backend: str, workers: int) -> tuple[float, float, float]:
    """(vehicle-steps per wall second, per CPU second, runs per second)."""
    from quadmanip.sweep import mission_runs, run_sweep

    runs = mission_runs(n, seed=0)
    with tempfile.TemporaryDirectory() as tmp:
        c0, t0 = _cpu(), time.perf_counter()
        out = run_sweep(runs, tmp, backend=backend, workers=workers,
                        chunk_size=max(1, min(8, n // (2 * workers) or 1)))
        wall, cpu = time.perf_counter() - t0, _cpu() - c0
    # children's CPU is only counted once they are reaped (pool, not Dask): per CPU s
    # is then a lower bound of the time spent for Dask
    return out.vehicle_steps / wall, out.vehicle_steps / max(cpu, 1e-9), n / wall


def mjcf(params) -> str:
    """MJCF of the quadrotor with its 2-link arm (same masses, inertia, lengths)."""
    b, a, g = params.body, params.arm, params.environment.g
    d = b.d
    rotors = "".join(f'<site name="r{j}" pos="{x} {y} 0"/>' for j, (x, y) in
                     enumerate(((d, 0), (0, d), (-d, 0), (0, -d))))
    motors = "".join(f'<motor site="r{j}" gear="0 0 1 0 0 {s * 0.01}"/>'
                     for j, s in enumerate((1, -1, 1, -1)))
    nc = 'contype="0" conaffinity="0"'
    return f"""<mujoco model="quadmanip">
  <option timestep="0.0018" integrator="RK4" gravity="0 0 {-g}"/>
  <worldbody>
    <body name="quad" pos="0 0 1">
      <freejoint/>
      <inertial pos="0 0 0" mass="{b.m}" diaginertia="{b.Ix} {b.Iy} {b.Iz}"/>
      {rotors}
      <geom type="capsule" fromto="0 0 0 0 0 {-a.L0}" size="0.005" mass="{a.m0}" {nc}/>
      <body name="link1" pos="0 0 {-a.L0}">
        <joint name="j1" type="hinge" axis="1 0 0"/>
        <geom type="capsule" fromto="0 0 0 0 0 {-a.L1}" size="0.005" mass="{a.m1}" {nc}/>
        <body name="link2" pos="0 0 {-a.L1}">
          <joint name="j2" type="hinge" axis="0 1 0"/>
          <geom type="capsule" fromto="0 0 0 0 0 {-a.L2}" size="0.005" mass="{a.m2}" {nc}/>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>{motors}<motor joint="j1"/><motor joint="j2"/></actuator>
</mujoco>"""


def mujoco_rate(n: int, threads: int, nstep: int) -> float:
    """Vehicle-steps per wall second of ``mujoco.rollout`` (best of 3)."""
    import mujoco
    from mujoco import rollout

    from quadmanip.params import thesis

    p = thesis()
    model = mujoco.MjModel.from_xml_string(mjcf(p))
    data = [mujoco.MjData(model) for _ in range(threads)]
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    x0 = np.empty(mujoco.mj_stateSize(model, spec))
    mujoco.mj_getState(model, data[0], x0, spec)
    hover = p.total_mass * p.environment.g / 4
    ctrl = np.array([[[hover] * 4 + [0.0, 0.0]]])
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
