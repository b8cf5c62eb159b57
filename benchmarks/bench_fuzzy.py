"""Cost of fuzzy inference from compiled code, against scikit-fuzzy and one RK4 step.

Prints, in one process:

* the cost per evaluation, called from a numba loop, of ``dflc_kernel`` (3 x 3 DFLC,
  exact COG and COA) and of ``infer2_centres_kernel`` (11 x 11 FMRLC rule base, with
  random learned centres and with the fuzzy inverse model's table);
* one FMRLC control step as issue 4 sizes it: 6 adaptive loops (fuzzy inverse model,
  knowledge-base modifier, fuzzy controller) + 2 DFLC loops, against one RK4 step of
  the coupled dynamics (target: FMRLC step / RK4 step < 1);
* scikit-fuzzy doing the same DFLC evaluation (its primitives on a sampled universe,
  and its ``control`` API), as ratios, with its error against the exact COG;
* the vectorised public wrapper ``dflc_surface`` per element.

Run: ``python benchmarks/bench_fuzzy.py``
"""

from __future__ import annotations

import time

import numpy as np
from numba import njit

from quadmanip.control.fuzzy import (
    COA,
    COG,
    DFLC_SETS,
    DFLC_TABLE,
    FIM_CENTRES,
    MAX_ACTIVE,
    WORK_SIZE,
    dflc_kernel,
    dflc_surface,
    infer2_centres_kernel,
)


# The timing loops below are compiled fresh in each run (no cache=True): numba's
# cache checks only this file's timestamp, not the package kernels the loops
# inline, so a cached loop can run an older kernel (it did: a stale _ctrl_loop
# ran FMRLC with an old parameter layout and divided by zero).
@njit  # not cached: see the note above the first loop
def _dflc_loop(e, c, method, ai, aj, am, work):
    acc = 0.0
    for k in range(e.size):
        acc += dflc_kernel(e[k], c[k], method, ai, aj, am, work)
    return acc


@njit  # not cached: see the note above the first loop
def _rulebase_loop(x1, x2, centres, method, ai, aj, am, work):
    acc = 0.0
    for k in range(x1.size):
        u, _ = infer2_centres_kernel(x1[k], -1.0, 1.0, x2[k], -1.0, 1.0, centres, 0.2, method,
                                     -1.0, 1.0, ai, aj, am, work)
        acc += u
    return acc


@njit  # not cached: see the note above the first loop
def _fmrlc_steps(x, centres, act, n_act, method, bi, bj, bm, work):
    """``x[k, l, :] = (e, c, y_e, y_c)`` of loop ``l`` at step ``k``; loops 6, 7 are DFLC.

    Per adaptive loop: p = FIM(y_e, y_c); shift the centres of the rules active at the
    previous step by p (eq. "learn_mech_bm"); u = controller(e, c), remembering its
    active rules. ``centres`` is (6, 11, 11), ``act`` (6, 2, 4), ``n_act`` (6,).
    """
    acc = 0.0
    for k in range(x.shape[0]):
        for lp in range(6):
            p, _ = infer2_centres_kernel(x[k, lp, 2], -1.0, 1.0, x[k, lp, 3], -1.0, 1.0,
                                         FIM_CENTRES, 0.2, method, -1.0, 1.0, bi, bj, bm, work)
            cl = centres[lp]
            for r in range(n_act[lp]):
                cl[act[lp, 0, r], act[lp, 1, r]] += 1e-3 * p
            u, n = infer2_centres_kernel(x[k, lp, 0], -1.0, 1.0, x[k, lp, 1], -1.0, 1.0, cl,
                                         0.2, method, -1.0, 1.0, bi, bj, bm, work)
            for r in range(n):
                act[lp, 0, r] = bi[r]
                act[lp, 1, r] = bj[r]
            n_act[lp] = n
            acc += u
        for lp in range(6, 8):
            acc += dflc_kernel(x[k, lp, 0], 3.0 * x[k, lp, 1], method, bi, bj, bm, work)
    return acc


def best_of(fn, repeats: int = 7) -> float:
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def _rk4_step_cost() -> float | None:
    """Seconds per RK4 step of the project's coupled dynamics (None if unavailable)."""
    try:
        from quadmanip.dynamics._kernels import rk4_step
        from quadmanip.params import thesis
        from quadmanip.params.layout import params_array
    except ImportError:
        return None

    @njit
    def loop(p, x, u, mp, ob, dt, xn, n):
        acc = 0.0
        for i in range(n):
            x[0] = 1e-9 * i
            rk4_step(p, x, u, mp, ob, dt, xn)
            acc += xn[2]
        return acc

    p = params_array(thesis())
    x = np.zeros(16)
    x[6] = np.pi / 2  # arm hanging (theta_1 = pi/2), rest at the origin
    u = np.array([11.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    xn = np.empty(16)
    n = 20_000
    try:
        loop(p, x, u, 0.15, 0.0, 0.0018, xn, 10)
    except Exception:  # noqa: BLE001 - someone else's kernel; report, do not fail
        return None
    return best_of(lambda: loop(p, x, u, 0.15, 0.0, 0.0018, xn, n)) / n


def _skfuzzy_primitives(n_universe: int):
    import skfuzzy as fuzz

    xe = np.linspace(-1, 1, 2001)
    xc = np.linspace(-3, 3, 2001)
    xu = np.linspace(-1, 1, n_universe)
    se = [fuzz.trimf(xe, list(s)) for s in DFLC_SETS]
    sc = [fuzz.trimf(xc, [3 * v for v in s]) for s in DFLC_SETS]
    su = [fuzz.trimf(xu, list(s)) for s in DFLC_SETS]

    def evaluate(e: float, c: float) -> float:
        e, c = min(max(e, -1.0), 1.0), min(max(c, -3.0), 3.0)
        de = [fuzz.interp_membership(xe, s, e) for s in se]
        dc = [fuzz.interp_membership(xc, s, c) for s in sc]
        agg = np.zeros_like(xu)
        for i in range(3):
            for j in range(3):
                agg = np.fmax(agg, np.fmin(min(de[i], dc[j]), su[DFLC_TABLE[i, j]]))
        return float(fuzz.defuzz(xu, agg, "centroid"))

    return evaluate


def _skfuzzy_control():
    import skfuzzy as fuzz
    from skfuzzy import control as ctrl

    e = ctrl.Antecedent(np.linspace(-1, 1, 201), "e")
    c = ctrl.Antecedent(np.linspace(-3, 3, 201), "c")
    u = ctrl.Consequent(np.linspace(-1, 1, 201), "u", defuzzify_method="centroid")
    names = ("N", "Z", "P")
    for k, s in enumerate(DFLC_SETS):
        e[names[k]] = fuzz.trimf(e.universe, list(s))
        c[names[k]] = fuzz.trimf(c.universe, [3 * v for v in s])
        u[names[k]] = fuzz.trimf(u.universe, list(s))
    rules = [ctrl.Rule(e[names[i]] & c[names[j]], u[names[DFLC_TABLE[i, j]]])
             for i in range(3) for j in range(3)]
    sim = ctrl.ControlSystemSimulation(ctrl.ControlSystem(rules))

    def evaluate(ev: float, cv: float) -> float:
        sim.input["e"] = ev
        sim.input["c"] = cv
        sim.compute()
        return float(sim.output["u"])

    return evaluate


def main() -> None:
    rng = np.random.default_rng(0)
    n = 200_000
    e = rng.uniform(-1.1, 1.1, n)
    c = rng.uniform(-3.3, 3.3, n)
    x1 = rng.uniform(-1.0, 1.0, n)
    x2 = rng.uniform(-1.0, 1.0, n)
    ai = np.empty(MAX_ACTIVE, dtype=np.int64)
    aj = np.empty(MAX_ACTIVE, dtype=np.int64)
    am = np.empty(MAX_ACTIVE)
    work = np.empty(WORK_SIZE)
    learned = rng.uniform(-1.0, 1.0, (11, 11))
    fim = np.array(FIM_CENTRES)

    res = {}
    for name, method in (("COG", COG), ("COA", COA)):
        _dflc_loop(e[:10], c[:10], method, ai, aj, am, work)
        _rulebase_loop(x1[:10], x2[:10], learned, method, ai, aj, am, work)
        res["dflc", name] = best_of(lambda m=method: _dflc_loop(e, c, m, ai, aj, am, work)) / n
        res["learned", name] = best_of(
            lambda m=method: _rulebase_loop(x1, x2, learned, m, ai, aj, am, work)) / n
        res["fim", name] = best_of(
            lambda m=method: _rulebase_loop(x1, x2, fim, m, ai, aj, am, work)) / n

    steps = 20_000
    xs = rng.uniform(-1.0, 1.0, (steps, 8, 4))
    centres = np.zeros((6, 11, 11))
    act = np.zeros((6, 2, 4), dtype=np.int64)
    n_act = np.zeros(6, dtype=np.int64)
    _fmrlc_steps(xs[:10], centres, act, n_act, COG, ai, aj, am, work)
    t_fmrlc = {}
    for name, method in (("COG", COG), ("COA", COA)):
        # learned centres from a warm-up pass, so the controller's rules are distinct
        centres[:] = rng.uniform(-0.5, 0.5, centres.shape)
        t_fmrlc[name] = best_of(
            lambda m=method: _fmrlc_steps(xs, centres, act, n_act, m, ai, aj, am, work)) / steps
    t_rk4 = _rk4_step_cost()

    # scikit-fuzzy: cost and error of the same DFLC evaluation
    pts = list(zip(rng.uniform(-1, 1, 200), rng.uniform(-3, 3, 200), strict=True))
    exact = np.array([float(dflc_surface(a, b)) for a, b in pts])
    sk_err = {}
    for nu in (101, 1001, 10001):
        ev = _skfuzzy_primitives(nu)
        sk_err[nu] = max(abs(ev(a, b) - u) for (a, b), u in zip(pts, exact, strict=True))
    ev = _skfuzzy_primitives(1001)
    m_sk = 300
    t_sk = best_of(lambda: [ev(a, b) for a, b in pts[:m_sk]], 3) / min(m_sk, len(pts))
    try:  # skfuzzy.control needs networkx, not a dependency of the project
        ev_ctrl = _skfuzzy_control()
    except ImportError:
        ev_ctrl = None
    if ev_ctrl is not None:
        ctrl_err = max(abs(ev_ctrl(a, b) - u) for (a, b), u in zip(pts[:50], exact, strict=True))
        t_ctrl = best_of(lambda: [ev_ctrl(a, b) for a, b in pts[:50]], 3) / 50

    big_e = rng.uniform(-1, 1, 1_000_000)
    big_c = rng.uniform(-3, 3, 1_000_000)
    dflc_surface(big_e[:10], big_c[:10])
    t_vec = best_of(lambda: dflc_surface(big_e, big_c), 3) / big_e.size

    ns = 1e9
    print("fuzzy inference from compiled code, per evaluation (ns)")
    for key, label in (("dflc", "DFLC 3x3 (dflc_kernel)"),
                       ("learned", "11x11, learned centres"),
                       ("fim", "11x11, fuzzy inverse model")):
        cog_ns, coa_ns = res[key, "COG"] * ns, res[key, "COA"] * ns
        print(f"  {label:30s} exact COG {cog_ns:7.1f}   COA {coa_ns:7.1f}")
    print("FMRLC step (6 adaptive loops: FIM + modifier + controller; 2 DFLC loops)")
    for name in ("COG", "COA"):
        line = f"  {name}: {t_fmrlc[name] * 1e6:6.3f} us"
        if t_rk4 is not None:
            line += f"   ratio to one RK4 step {t_fmrlc[name] / t_rk4:5.2f}  (target < 1)"
        print(line)
    if t_rk4 is not None:
        print(f"  RK4 step of the coupled dynamics: {t_rk4 * 1e6:6.3f} us (baseline)")
    print("scikit-fuzzy, same DFLC evaluation, from Python")
    print(f"  primitives, 1001-point universe : {t_sk * 1e6:9.1f} us   ratio to dflc_kernel "
          f"{t_sk / res['dflc', 'COG']:9.0f}")
    if ev_ctrl is not None:
        print(f"  control API, 201-point universe : {t_ctrl * 1e6:9.1f} us   ratio to "
              f"dflc_kernel {t_ctrl / res['dflc', 'COG']:9.0f}   max error {ctrl_err:.1e}")
    else:
        print("  control API: skipped (skfuzzy.control needs networkx)")
    for nu, err in sk_err.items():
        print(f"  max |skfuzzy - exact COG|, {nu:5d}-point universe: {err:.1e}")
    print(f"public dflc_surface on 1e6 points: {t_vec * ns:6.1f} ns per element")


if __name__ == "__main__":
    main()
