"""Cost of the forward dynamics and of one RK4 step: Kane reference, generated, C floor, Pinocchio.

Prints, in one run and on the same state (thesis parameters, 150 g payload, rotor
gyroscopic term on):

* per forward-dynamics evaluation and per RK4 step (4 evaluations), called from
  compiled code (a numba loop around the kernel entry point the simulation loop
  calls): the Kane reference (``*_kane``) and the generated kernels
  (``tools/gen_dynamics.py``);
* the arithmetic floor: the generator's same CSE'd statements emitted as C, built
  with ``gcc -O3`` (and ``-O3 -march=native``; numba also compiles for the host CPU)
  in a temporary folder and timed by a loop inside C (ctypes calls it once);
  skipped with a message when gcc or sympy (extra ``[gen]``) is missing;
* ``pinocchio.aba`` called from Python: the only way its bindings offer, so its cost
  includes the binding's call overhead and an RK4 step of it is 4 such calls plus
  NumPy arithmetic, which is not like with like (compiled loop vs Python loop); the
  per-call figure is what there is;
* the public ``forward_dynamics`` call from Python (validation included).

Ratios are printed against the generated kernel and the C floor.

Run: ``python benchmarks/bench_dynamics.py``
"""

from __future__ import annotations

import ctypes
import importlib.util
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from numba import njit

from quadmanip.dynamics import _generated as gen
from quadmanip.dynamics import forward_dynamics
from quadmanip.dynamics._kernels import (
    forward_dynamics_kane,
    forward_dynamics_kernel,
    rk4_step,
    rk4_step_kane,
)
from quadmanip.params import thesis
from quadmanip.params.layout import params_array

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "dynamics"))
from test_dynamics_vs_pinocchio import build_model, pin, to_pin  # noqa: E402

DT = 0.0018
OBAR = 300.0


# The timing loops below are compiled fresh in each run (no cache=True): numba's
# cache checks only this file's timestamp, not the package kernels the loops
# inline, so a cached loop can run an older kernel (it did: a stale _ctrl_loop
# ran FMRLC with an old parameter layout and divided by zero).
@njit  # not cached: see the note above the first loop
def _fd_gen(p, x, u, mp, n):
    out = np.empty(8)
    q = x[:8].copy()
    v = x[8:].copy()
    acc = 0.0
    for i in range(n):
        v[7] = x[15] + 1e-9 * i  # perturb so the compiler cannot hoist the call
        forward_dynamics_kernel(p, q, v, u, mp, out)
        acc += out[7]
    return acc


@njit  # not cached: see the note above the first loop
def _fd_kane(p, x, u, mp, n):
    out = np.empty(8)
    q = x[:8].copy()
    v = x[8:].copy()
    acc = 0.0
    for i in range(n):
        v[7] = x[15] + 1e-9 * i
        forward_dynamics_kane(p, q, v, u, mp, out)
        acc += out[7]
    return acc


@njit  # not cached: see the note above the first loop
def _rk4_gen(p, x, u, mp, n):
    xx = x.copy()
    out = np.empty(16)
    acc = 0.0
    for i in range(n):
        xx[15] = x[15] + 1e-9 * i
        rk4_step(p, xx, u, mp, OBAR, DT, out)
        acc += out[15]
    return acc


@njit  # not cached: see the note above the first loop
def _rk4_kane(p, x, u, mp, n):
    xx = x.copy()
    out = np.empty(16)
    acc = 0.0
    for i in range(n):
        xx[15] = x[15] + 1e-9 * i
        rk4_step_kane(p, xx, u, mp, OBAR, DT, out)
        acc += out[15]
    return acc


def best_of(fn, repeats: int = 7) -> float:
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def c_floor(k: np.ndarray, x: np.ndarray, u: np.ndarray, n: int, ref_rk4: np.ndarray):
    """``{flags: (s per evaluation, s per RK4 step, max |C - numba| of one step)}`` or a reason."""
    if shutil.which("gcc") is None:
        return "gcc not found"
    if importlib.util.find_spec("sympy") is None:
        return "sympy not installed (pip install -e .[gen])"
    spec = importlib.util.spec_from_file_location("gen_dynamics",
                                                  ROOT / "tools" / "gen_dynamics.py")
    g = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(g)
    src = g.generate_c()
    dbl = ctypes.POINTER(ctypes.c_double)
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        (Path(tmp) / "fd.c").write_text(src)
        for flags in (("-O3",), ("-O3", "-march=native")):
            so = Path(tmp) / f"fd{len(out)}.so"
            subprocess.run(["gcc", *flags, "-shared", "-fPIC", "-o", str(so),
                            str(Path(tmp) / "fd.c"), "-lm"], check=True)
            lib = ctypes.CDLL(str(so))
            lib.bench_accel.restype = ctypes.c_double
            lib.bench_accel.argtypes = [dbl, dbl, dbl, ctypes.c_long]
            lib.bench_rk4.restype = ctypes.c_double
            lib.bench_rk4.argtypes = [dbl, dbl, dbl, ctypes.c_double, ctypes.c_double,
                                      ctypes.c_long]
            lib.rk4.restype = None
            lib.rk4.argtypes = [dbl, dbl, dbl, ctypes.c_double, ctypes.c_double, dbl]
            kp, xp, up = (a.ctypes.data_as(dbl) for a in (k, x, u))
            one = np.empty(16)
            lib.rk4(kp, xp, up, OBAR, DT, one.ctypes.data_as(dbl))
            t_e = best_of(lambda: lib.bench_accel(kp, xp, up, n)) / n  # noqa: B023
            t_s = best_of(lambda: lib.bench_rk4(kp, xp, up, OBAR, DT, n // 4)) / (n // 4)  # noqa: B023
            out[" ".join(flags)] = (t_e, t_s, float(np.max(np.abs(one - ref_rk4))))
    return out


def main() -> None:
    params = thesis()
    p = params_array(params)
    rng = np.random.default_rng(0)
    q = np.array([0.3, -0.2, 1.0, 0.1, -0.2, 0.4, 1.2, 0.3])
    v = rng.uniform(-1, 1, 8)
    x = np.concatenate([q, v])
    u = np.array([12.0, 0.01, -0.02, 0.003, 0.1, -0.05])
    mp = 0.15
    n = 200_000

    rows = {}
    for name, fn, nn in (("fd_kane", _fd_kane, n // 4), ("fd_gen", _fd_gen, n),
                         ("rk4_kane", _rk4_kane, n // 16), ("rk4_gen", _rk4_gen, n // 4)):
        fn(p, x, u, mp, 10)  # compile / load the cache
        rows[name] = best_of(lambda fn=fn, nn=nn: fn(p, x, u, mp, nn)) / nn

    ref_rk4 = np.empty(16)
    rk4_step(p, x, u, mp, OBAR, DT, ref_rk4)
    k = np.array(gen.body_constants(p, mp))
    floor = c_floor(k, x, u, n, ref_rk4)

    n_py = 20_000
    forward_dynamics(params, q, v, u[0], u[1:4], u[4:6], mp)
    t_py = best_of(lambda: [forward_dynamics(params, q, v, u[0], u[1:4], u[4:6], mp)
                            for _ in range(n_py)], 5) / n_py
    model, data = build_model(params, mp)
    q_pin, v_pin, _, _ = to_pin(q, v)
    tau = np.concatenate([[0, 0, u[0]], u[1:4], u[4:6]])
    t_pin = best_of(lambda: [pin.aba(model, data, q_pin, v_pin, tau)
                             for _ in range(n_py)], 5) / n_py

    g_e, g_s = rows["fd_gen"], rows["rk4_gen"]
    print("forward dynamics (thesis parameters, 150 g payload, Omega_bar = 300 rad/s)")
    print(f"{'':38s}{'per evaluation':>16s}{'per RK4 step':>15s}"
          f"{'eval / gen':>12s}{'step / gen':>12s}")

    def row(label, te, ts):
        s_ts = f"{ts * 1e9:12.0f} ns" if ts is not None else f"{'-':>15s}"
        s_rs = f"{ts / g_s:12.2f}" if ts is not None else f"{'-':>12s}"
        print(f"  {label:36s}{te * 1e9:13.0f} ns{s_ts}{te / g_e:12.2f}{s_rs}")

    row("Kane reference, compiled loop", rows["fd_kane"], rows["rk4_kane"])
    row("generated (numba), compiled loop", g_e, g_s)
    if isinstance(floor, str):
        print(f"  generated C floor: skipped ({floor})")
    else:
        for flags, (te, ts, _diff) in floor.items():
            row(f"generated C, gcc {flags}", te, ts)
        worst = max(d for _, _, d in floor.values())
        print(f"  (C and numba RK4 step agree to {worst:.1e})")
    row("pinocchio.aba from Python (*)", t_pin, 4 * t_pin)
    row("public forward_dynamics from Python", t_py, None)
    print("  (*) per call through the Python bindings; its 'RK4 step' is 4 calls, a lower "
          "bound of a Python RK4 and not like with like")
    if not isinstance(floor, str):
        # the floor is the fastest build (numba, too, compiles for the host CPU)
        te = min(v[0] for v in floor.values())
        ts = min(v[1] for v in floor.values())
        print(f"generated numba / C floor: {g_e / te:.2f} per evaluation, "
              f"{g_s / ts:.2f} per RK4 step (target: RK4 step <= 1 us, within 2x of the floor)")
    print(f"Kane / generated: {rows['fd_kane'] / g_e:.1f}x per evaluation, "
          f"{rows['rk4_kane'] / g_s:.1f}x per RK4 step;  "
          f"pinocchio.aba (Python) / generated: {t_pin / g_e:.1f}x")


if __name__ == "__main__":
    main()
