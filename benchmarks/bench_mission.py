"""The engine's speed (issue 9), in one run: per-sample cost split, MuJoCo, C floor,
RotorPy, cold start.

Prints:

* per control sample of the thesis mission (80 s, 1.8 ms control period = RK4 step,
  true state) for ``fbl``, ``dflc``, ``fmrlc``: the whole compiled loop, split into
  **dynamics** (the RK4 steps on the logged states and inputs), **controller** (its
  kernel on the logged measurements and references), **log** (the loop's log stage
  on the same signals) and **rest** (events, measurement, reference, allocation,
  guard, Python: the difference), each timed in its own compiled loop over the
  run's own data; and the whole ``simulate()`` call per sample (set-up and the
  post-run end-effector columns included);
* MuJoCo's RK4 ``mj_step`` at the same step on the MJCF of the same system
  (:func:`quadmanip.export.export_mjcf`) with a trivial controller (constant hover
  thrust) through ``mujoco.rollout`` on one thread, with the Python bindings' timer
  callback ``mjcb_time`` as installed and set to NULL through ctypes (every pipeline
  stage calls it);
* the generated-C floor of one RK4 step (``tools/gen_dynamics.py``'s C, gcc -O3)
  when gcc and sympy are present (:func:`bench_dynamics.c_floor`);
* RotorPy (PyPI ``rotorpy``): its Crazyflie hover with ``SE3Control`` at a 1 ms step,
  simulated seconds per wall second, and our ratio;
* cold start: a fresh process with an empty ``NUMBA_CACHE_DIR`` until the first
  simulated second of the thesis mission is done (import, set-up, compile, run).

Targets (issue 9): per sample <= 2 us with fbl; >= 2x faster than MuJoCo's RK4 step;
>= 1000x RotorPy's simulated seconds per wall second; cold start <= 15 s.

Run: ``python benchmarks/bench_mission.py [--controllers fbl dflc fmrlc]
[--rotorpy-seconds 2] [--no-rotorpy] [--no-cold] [--cold-controllers fbl]``.
Timings are best of several repeats (the machine is shared); no timing is asserted
anywhere.
"""

from __future__ import annotations

import argparse
import ctypes
import glob
import importlib.util
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from numba import literally, njit

from quadmanip._specialise import specialised
from quadmanip.control.dispatch import controller_step
from quadmanip.dynamics import rk4_step
from quadmanip.signals import C_SIZE, M_OMEGA, M_SIZE
from quadmanip.sim import Engine, default_scenario
from quadmanip.sim._log import log_sample
from quadmanip.state import NU, NX

HERE = Path(__file__).resolve().parent

_COLD_CHILD = """
import time, sys
t0 = time.perf_counter()
from quadmanip.sim import Engine, default_scenario
sc = default_scenario().with_controller(sys.argv[1])
e = Engine(sc)
st = e.advance(int(round(1.0 / sc.sim.control_period)))
print(time.perf_counter() - t0, st)
"""


def best(fn, repeats: int = 5) -> float:
    b = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        b = min(b, time.perf_counter() - t0)
    return b


# The timing loops below are compiled fresh in each run (no cache=True): numba's
# cache checks only this file's timestamp, not the package kernels the loops
# inline, so a cached loop can run an older kernel (it did: a stale _ctrl_loop
# ran FMRLC with an old parameter layout and divided by zero).
@njit  # not cached: see the note above the first loop
def _dyn_loop(p, xs, us, mps, obs, dt, n_sub, out):
    acc = 0.0
    x = np.empty(NX)
    for k in range(xs.shape[0]):
        for i in range(NX):
            x[i] = xs[k, i]
        for _ in range(n_sub):
            rk4_step(p, x, us[k], mps[k], obs[k], dt, out)
            for i in range(NX):
                x[i] = out[i]
        acc += x[0]
    return acc


@njit  # not cached: see the note above the first loop
def _ctrl_loop(kind, bundle, Tc, meas, refs, cmd):
    literally(kind)
    acc = 0.0
    for k in range(meas.shape[0]):
        controller_step(kind, bundle, k * Tc, meas[k], refs[k], cmd)
        acc += cmd[0]
    return acc


@njit  # not cached: see the note above the first loop
def _log_loop(log, xs, refs, cmds, meas, mem):
    for k in range(xs.shape[0]):
        log_sample(log, k, xs[k], refs[k], cmds[k], meas[k], mem, None)


def per_sample(controller: str) -> dict[str, float]:
    """Seconds per control sample: loop, dynamics, controller, log, rest, simulate()."""
    sc = default_scenario().with_controller(controller)
    Engine(sc).run()  # compile / load the cache
    n = Engine(sc).n_samples

    # the loop alone: engines built beforehand (set-up is in simulate(), timed apart)
    engines = [Engine(sc) for _ in range(5)]
    it = iter(engines)
    t_loop = best(lambda: next(it).advance(), 5) / n
    t_sim = best(lambda: Engine(sc).run(), 3) / n
    res = Engine(sc).run()
    tab = res.log
    from quadmanip.sim.columns import COL

    xs = np.ascontiguousarray(np.concatenate([tab[:, COL["X"]:COL["X"] + 8],
                                              tab[:, COL["Xd"]:COL["Xd"] + 8]], axis=1))
    us = np.ascontiguousarray(tab[:, COL["T"]:COL["T"] + NU])
    om = tab[:, COL["omega1"]:COL["omega1"] + 4]
    obs = np.ascontiguousarray(om[:, 0] - om[:, 1] + om[:, 2] - om[:, 3])
    mps = np.ascontiguousarray(tab[:, COL["payload_mass"]])
    e = Engine(sc)
    p = e._p_true
    Tc, n_sub = e._clock
    out = np.empty(NX)
    _dyn_loop(p, xs[:10], us, mps, obs, Tc / n_sub, n_sub, out)
    t_dyn = best(lambda: _dyn_loop(p, xs, us, mps, obs, Tc / n_sub, n_sub, out)) / n
    meas = np.zeros((n, M_SIZE))
    meas[:, :NX] = xs
    meas[1:, M_OMEGA:M_OMEGA + 4] = om[:-1]
    refs = np.ascontiguousarray(res.plan.sample(np.arange(n) * Tc))
    cmd = np.empty(C_SIZE)
    ctrl = e.controller
    kind = ctrl.kind

    bundle = (ctrl.cparams, ctrl.cstate, ctrl.p_nom)
    ctrl_loop = specialised(_ctrl_loop, (kind,), bundle, Tc, meas, refs, cmd)

    def run_ctrl():
        ctrl.reset()
        ctrl_loop(kind, bundle, Tc, meas, refs, cmd)

    run_ctrl()
    t_ctrl = best(run_ctrl) / n
    cmds = np.zeros((n, C_SIZE))
    log = (np.empty_like(e._full), np.empty_like(e._stored), 1)
    _log_loop(log, xs[:10], refs, cmds, meas, e.mem)
    t_log = best(lambda: _log_loop(log, xs, refs, cmds, meas, e.mem)) / n
    return {"loop": t_loop, "dynamics": t_dyn, "controller": t_ctrl, "log": t_log,
            "rest": t_loop - t_dyn - t_ctrl - t_log, "simulate": t_sim,
            "sim_s_per_wall_s": sc.duration / (t_loop * n)}


def _mjcb_time_null() -> bool:
    """Set MuJoCo's global ``mjcb_time`` to NULL (the bindings install a Python-side
    timer every pipeline stage calls); True when done."""
    import mujoco

    libs = sorted(glob.glob(os.path.join(os.path.dirname(mujoco.__file__), "libmujoco.so*")))
    if not libs:
        return False
    lib = ctypes.CDLL(libs[0])  # the already loaded library: same globals
    ptr = ctypes.c_void_p.in_dll(lib, "mjcb_time")
    ptr.value = None
    return ctypes.c_void_p.in_dll(lib, "mjcb_time").value is None


def mujoco_step(nstep: int) -> dict[str, float] | str:
    """Seconds per RK4 ``mj_step`` through ``mujoco.rollout`` (one thread), with the
    bindings' timer callback and with it NULL."""
    try:
        import mujoco
        from mujoco import rollout
    except ImportError:
        return "mujoco not installed"
    from quadmanip.export import export_mjcf
    from quadmanip.params import thesis

    params = thesis()
    model = mujoco.MjModel.from_xml_string(export_mjcf(params))
    assert model.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
    assert abs(model.opt.timestep - default_scenario().sim.step) < 1e-15
    data = mujoco.MjData(model)
    mujoco.mj_resetData(model, data)
    data.qpos[7] = np.pi / 2  # the arm hanging, as the thesis mission starts
    mujoco.mj_forward(model, data)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    x0 = np.empty(mujoco.mj_stateSize(model, spec))
    mujoco.mj_getState(model, data, x0, spec)
    ctrl = np.zeros((1, nstep, model.nu))
    ctrl[..., 0] = params.total_mass * params.environment.g  # trivial controller: hover
    state = np.empty((1, nstep, x0.size))
    out: dict[str, float] = {}

    def go():
        rollout.rollout(model, data, x0[None, :], ctrl, nstep=nstep, state=state)

    go()
    out["with bindings' mjcb_time"] = best(go) / nstep
    if _mjcb_time_null():
        go()
        out["mjcb_time = NULL"] = best(go) / nstep
    return out


def c_floor_rk4() -> dict[str, float] | str:
    """Seconds per RK4 step of the generated C (``benchmarks/bench_dynamics.py``)."""
    spec = importlib.util.spec_from_file_location("bench_dynamics", HERE / "bench_dynamics.py")
    bd = importlib.util.module_from_spec(spec)
    sys.path.insert(0, str(HERE))
    try:
        spec.loader.exec_module(bd)
    except Exception as err:  # noqa: BLE001 - a missing optional piece (pinocchio, sympy)
        return f"bench_dynamics not importable: {err}"
    from quadmanip.dynamics import _generated as gen
    from quadmanip.params import thesis
    from quadmanip.params.layout import params_array

    p = params_array(thesis())
    x = np.concatenate([[0.3, -0.2, 1.0, 0.1, -0.2, 0.4, 1.2, 0.3],
                        np.random.default_rng(0).uniform(-1, 1, 8)])
    u = np.array([12.0, 0.01, -0.02, 0.003, 0.1, -0.05])
    ref = np.empty(16)
    rk4_step(p, x, u, 0.15, bd.OBAR, bd.DT, ref)
    floor = bd.c_floor(np.array(gen.body_constants(p, 0.15)), x, u, 200_000, ref)
    if isinstance(floor, str):
        return floor
    return {flags: v[1] for flags, v in floor.items()}


def rotorpy_rate(seconds: float) -> float | str:
    try:
        from rotorpy.controllers.quadrotor_control import SE3Control
        from rotorpy.environments import Environment
        from rotorpy.trajectories.hover_traj import HoverTraj
        from rotorpy.vehicles.crazyflie_params import quad_params
        from rotorpy.vehicles.multirotor import Multirotor
    except ImportError:
        return "rotorpy not installed"
    env = Environment(vehicle=Multirotor(quad_params), controller=SE3Control(quad_params),
                      trajectory=HoverTraj(), sim_rate=1000, imu=None, mocap=None,
                      estimator=None, world=None, safety_margin=0.25)
    t0 = time.perf_counter()
    env.run(t_final=seconds, use_mocap=False, terminate=False, plot=False,
            animate_bool=False, verbose=False)
    return seconds / (time.perf_counter() - t0)


def cold_start(controller: str) -> tuple[float, float, str]:
    """Wall and CPU seconds of a fresh process with an empty numba cache to the first
    simulated second, and its status (CPU time is the less load-dependent figure on a
    shared machine)."""
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        out = subprocess.run([sys.executable, "-c", _COLD_CHILD, controller], env=env,
                             capture_output=True, text=True, check=True)
        wall = time.perf_counter() - t0
        r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
    return wall, cpu, out.stdout.split()[-1]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--controllers", nargs="+", default=["fbl", "dflc", "fmrlc"])
    ap.add_argument("--rotorpy-seconds", type=float, default=2.0)
    ap.add_argument("--no-rotorpy", action="store_true")
    ap.add_argument("--no-cold", action="store_true")
    ap.add_argument("--cold-controllers", nargs="+", default=["fbl"])
    ap.add_argument("--mujoco-steps", type=int, default=20_000)
    args = ap.parse_args()
    us = 1e6
    print("thesis mission, per control sample (1.8 ms, one RK4 step), true state [us]")
    print(f"  {'':8s}{'loop':>8s}{'dynamics':>10s}{'controller':>12s}{'log':>8s}{'rest':>8s}"
          f"{'simulate()':>12s}{'sim s / wall s':>16s}")
    rates = {}
    costs = {}
    for c in args.controllers:
        r = per_sample(c)
        costs[c] = r
        rates[c] = r["sim_s_per_wall_s"]
        print(f"  {c:8s}{r['loop'] * us:8.3f}{r['dynamics'] * us:10.3f}"
              f"{r['controller'] * us:12.3f}{r['log'] * us:8.3f}{r['rest'] * us:8.3f}"
              f"{r['simulate'] * us:12.3f}{r['sim_s_per_wall_s']:16.0f}")
    ref = costs.get("fbl", next(iter(costs.values())))
    if "fbl" in costs:
        print(f"  fbl per sample {ref['loop'] * us:.3f} us (target <= 2 us)")
    mj = mujoco_step(args.mujoco_steps)
    if isinstance(mj, str):
        print(f"MuJoCo: skipped ({mj})")
    else:
        print("MuJoCo mj_step, RK4 at 1.8 ms, MJCF of the same system "
              "(quadmanip.export), hover thrust, mujoco.rollout one thread")
        for how, t in mj.items():
            print(f"  {how:28s}: {t * us:8.3f} us per step;  our fbl sample is "
                  f"{t / ref['loop']:5.2f}x faster (target >= 2x), our RK4 step "
                  f"{t / ref['dynamics']:5.2f}x")
    floor = c_floor_rk4()
    if isinstance(floor, str):
        print(f"generated-C floor: skipped ({floor})")
    else:
        for flags, t in floor.items():
            print(f"generated-C RK4 step ({flags}): {t * us:7.3f} us;  our in-loop RK4 step "
                  f"{ref['dynamics'] / t:5.2f}x the floor (target <= 2x)")
    if not args.no_rotorpy:
        rp = rotorpy_rate(args.rotorpy_seconds)
        if isinstance(rp, str):
            print(f"RotorPy: skipped ({rp})")
        else:
            print(f"RotorPy Crazyflie hover, SE3Control, 1 ms step: {rp:.3f} sim s / wall s")
            for c, r in rates.items():
                print(f"  ratio quadmanip ({c}) / RotorPy: {r / rp:8.0f}x  (target >= 1000x)")
    if not args.no_cold:
        for c in args.cold_controllers:
            wall, cpu, st = cold_start(c)
            print(f"cold start ({c}): empty NUMBA_CACHE_DIR, fresh process -> first simulated "
                  f"second: {wall:6.1f} s wall, {cpu:6.1f} s CPU (status {st}; target <= 15 s)")
        print(f"  machine load (1, 5, 15 min): {os.getloadavg()}")


if __name__ == "__main__":
    main()
