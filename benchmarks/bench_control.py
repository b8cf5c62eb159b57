"""Cost of one controller step from compiled code, beside the dynamics.

Prints, in one run, per step: each controller's kernel (``fbl``, ``dflc``,
``fmrlc``: 6 adaptive loops + 2 DFLC loops) called from a numba loop through the
simulator's dispatcher, one ``forward_dynamics`` evaluation and one RK4 step of the
coupled dynamics, with ratios.  Target (issue 4): an FMRLC step costs less than one
RK4 step -- set when the RK4 step was the Kane kernel's (~5.4 us); the generated
dynamics (issue 9) made the step ~8x cheaper, so the target is checked against the
Kane reference step it was set against (``rk4_step_kane``, printed) and the ratio to
the generated step is printed beside it (restated: the controller, not the dynamics,
is now the larger part of a sample, ``benchmarks/bench_mission.py``).

Run: ``python benchmarks/bench_control.py``
"""

from __future__ import annotations

import time

import numpy as np
from numba import literally, njit

from quadmanip._specialise import specialised
from quadmanip.control import Measurement, Reference, make_controller
from quadmanip.control.dispatch import controller_step
from quadmanip.dynamics import forward_dynamics_kernel, rk4_step
from quadmanip.dynamics._kernels import rk4_step_kane
from quadmanip.params import thesis
from quadmanip.params.layout import params_array
from quadmanip.signals import C_SIZE
from quadmanip.sim import default_scenario
from quadmanip.trajectory import PoseTarget, mission_plan


# The timing loops below are compiled fresh in each run (no cache=True): numba's
# cache checks only this file's timestamp, not the package kernels the loops
# inline, so a cached loop can run an older kernel (it did: a stale _ctrl_loop
# ran FMRLC with an old parameter layout and divided by zero).
@njit  # not cached: see the note above the first loop
def _ctrl_loop(kind, cp, cs, p, meas, refs, n, cmd):
    literally(kind)
    acc = 0.0
    m = refs.shape[0]
    bundle = (cp, cs, p)
    for i in range(n):
        meas[0] = 1e-6 * (i % 97)  # vary the input a little
        controller_step(kind, bundle, i * 1.8e-3, meas, refs[i % m], cmd)
        acc += cmd[0]
    return acc


@njit  # not cached: see the note above the first loop
def _fd_loop(p, q, v, u, n, out):
    acc = 0.0
    for i in range(n):
        v[7] = 1e-9 * i
        forward_dynamics_kernel(p, q, v, u, 0.0, out)
        acc += out[7]
    return acc


@njit  # not cached: see the note above the first loop
def _rk4_loop(p, x, u, n, out):
    acc = 0.0
    for i in range(n):
        x[15] = 1e-9 * i
        rk4_step(p, x, u, 0.0, 500.0, 1.8e-3, out)
        acc += out[15]
    return acc


@njit  # not cached: see the note above the first loop
def _rk4_kane_loop(p, x, u, n, out):
    acc = 0.0
    for i in range(n):
        x[15] = 1e-9 * i
        rk4_step_kane(p, x, u, 0.0, 500.0, 1.8e-3, out)
        acc += out[15]
    return acc


def best(fn, repeats: int = 5) -> float:
    b = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        b = min(b, time.perf_counter() - t0)
    return b


def main() -> None:
    params = thesis()
    p = params_array(params)
    sc = default_scenario()
    targets = [PoseTarget(t.t_arrive, t.position, t.orientation, t.t_start) for t in sc.target]
    plan, _ = mission_plan(params, np.array(sc.initial.q), targets)
    refs = plan.sample(np.arange(0.0, 60.0, 0.05))
    q0 = np.array(sc.initial.q)
    meas = Measurement(q0, np.zeros(8), np.full(4, 500.0)).as_array()
    n = 100_000
    cmd = np.empty(C_SIZE)
    costs = {}
    for name in ("fbl", "dflc", "fmrlc"):
        ctrl = make_controller(name, params, 1.8e-3)
        ctrl.step(0.0, Measurement(q0, np.zeros(8)), Reference.from_array(refs[0]))
        loop = specialised(_ctrl_loop, (ctrl.kind,), ctrl.cparams, ctrl.cstate, p, meas,
                           refs, n, cmd)
        loop(ctrl.kind, ctrl.cparams, ctrl.cstate, p, meas.copy(), refs, 10, cmd)
        costs[name] = best(lambda c=ctrl, f=loop: f(c.kind, c.cparams, c.cstate, p,
                                                    meas.copy(), refs, n, cmd)) / n
    u = np.array([12.0, 0.01, -0.02, 0.003, 0.1, -0.05])
    out = np.empty(16)
    _fd_loop(p, q0.copy(), np.zeros(8), u, 10, out)
    t_fd = best(lambda: _fd_loop(p, q0.copy(), np.zeros(8), u, n, out)) / n
    x = np.concatenate([q0, np.zeros(8)])
    _rk4_loop(p, x.copy(), u, 10, out)
    t_rk4 = best(lambda: _rk4_loop(p, x.copy(), u, n // 4, out)) / (n // 4)
    _rk4_kane_loop(p, x.copy(), u, 10, out)
    t_kane = best(lambda: _rk4_kane_loop(p, x.copy(), u, n // 8, out)) / (n // 8)
    print("cost per step from compiled code (thesis parameters, thesis mission references)")
    for name, c in costs.items():
        print(f"  {name:6s} controller step : {c * 1e6:7.3f} us   = {c / t_fd:5.2f} x forward "
              f"dynamics, {c / t_rk4:5.2f} x RK4 step")
    print(f"  forward_dynamics        : {t_fd * 1e6:7.3f} us")
    print(f"  RK4 step (4 evaluations): {t_rk4 * 1e6:7.3f} us")
    print(f"  RK4 step, Kane reference: {t_kane * 1e6:7.3f} us")
    print(f"FMRLC step / Kane RK4 step = {costs['fmrlc'] / t_kane:.2f}  (issue 4's target < 1)")
    print(f"FMRLC step / generated RK4 step = {costs['fmrlc'] / t_rk4:.2f}  (for information)")


if __name__ == "__main__":
    main()
