"""Environment steps per second: our Env, gymnasium's SyncVectorEnv of it and
``quadmanip.gym.make_vec``, beside RotorPy's gymnasium environment
(``rotorpy.learning.quadrotor_environments.QuadrotorEnv``, registered as
``Quadrotor-v0``: a batched torch ``VecEnv``), at 1, 64 and 1024 environments.

Like with like: random actions in ``[-1, 1]``; our ``action="wrench"`` (collective
thrust, body torques, joint torques, no controller in the loop) beside RotorPy's
``cmd_ctbm`` (collective thrust and body moments: the same abstraction) and its
``cmd_motor_speeds`` (its cheapest mode); the ratio is against the faster of the two
at each size (the strongest peer).  Episodes reset as each interface does (counted).
One of our steps is one 1.8 ms control sample of the 16-state manipulator (RK4
substeps, the full-rate log the episode summary needs); one RotorPy step is 10 ms
(its default 100 Hz) of a 13-state quadrotor with RK4, so simulated seconds per
second are printed too.  The machine may be shared: each rate is given per wall
second and per CPU second of this process (``time.process_time``, all threads), with
the load average.  Our envs run with ``info_summary=False`` (no per-episode summary
in ``info``: RotorPy's env returns none either; ``--info-summary`` puts it back), and a
``make_vec serial (info_summary)`` line shows what the summary costs.  ``--burn``
steps every env (untimed, both sides) first, so the timed window is past the start
where random-action episodes rarely end yet.

``--floors`` adds, per size, the CPU time of a bare RK4 step of the coupled dynamics and
of the engine's control sample of the same vehicles (no observation, reward, reset or
Python): what no environment step on this engine can go below.

    nice python benchmarks/bench_gym.py [--sizes 1 64 1024] [--steps 2000] [--burn 0]
                                        [--repeat 3] [--floors]
"""

from __future__ import annotations

import argparse
import os
import time
from collections.abc import Callable

import numpy as np
from numba import literally, njit

from quadmanip._specialise import specialised
from quadmanip.dynamics import rk4_step as _rk4
from quadmanip.signals import LM_OMEGA_BAR, LM_PAYLOAD, LM_U
from quadmanip.sim._loop import run_chunk as _run_chunk

DT_OURS, DT_RP = 1.8e-3, 1e-2


# The floors below are compiled fresh in each run (no cache=True: numba's cache checks
# only this file's timestamp, not the package kernels they inline; bench_mission.py).
@njit
def _rk4_floor(p, xs, us, mo, dt, out):
    """One bare RK4 step of the coupled dynamics per row of ``xs``, ``us`` and ``mo``
    (payload mass, rotor-speed sum)."""
    acc = 0.0
    for k in range(xs.shape[0]):
        _rk4(p, xs[k], us[k], mo[k, 0], mo[k, 1], dt, out)
        acc += out[0]
    return acc


@njit
def _engine_floor(pk, rk, ck, bundles, cmds, k, x0, mem0):
    """The engine's control sample of every vehicle of ``bundles`` under its row of
    ``cmds`` (the external kind's command), a vehicle the guard stops put back at
    ``x0``, ``mem0``: what an environment step cannot go below (no observation,
    reward, reset or Python)."""
    literally(pk)
    literally(rk)
    literally(ck)
    for i in range(len(bundles)):
        clock, plant, events, sense, reference, ctrl, alloc, guard, mem, log = bundles[i]
        c = ctrl[0]
        for j in range(cmds.shape[1]):
            c[j] = cmds[i, j]
        st, _, _ = _run_chunk(pk, rk, ck, k, k + 1, clock, plant, events, sense,
                              reference, ctrl, alloc, guard, mem, log)
        if st != 0:
            plant[2][:] = x0
            mem[:] = mem0


#: Timed windows per measurement (``--repeat``): the median is reported.  One window of
#: 200 steps at 64 envs (~0.1 s) varied by 1.5x between two runs of the same build
#: (2026-12-24: make_vec serial 181k then 109k env-steps/s).
REPEAT = [3]


def _timed(step: Callable[[np.ndarray], int], acts: np.ndarray, burn: int = 0
           ) -> tuple[float, float, int]:
    """(env-steps per wall s, per CPU s: the medians over :data:`REPEAT` windows of
    ``acts``; episodes ended per window) of ``step`` after ``1 + burn`` untimed steps
    (warm: compilation, first-call paths)."""
    n = acts.shape[1] if acts.ndim == 3 else 1
    for j in range(1 + burn):
        step(acts[j % len(acts)])
    ends = 0
    walls, cpus = [], []
    for _ in range(REPEAT[0]):
        w, c = time.perf_counter(), time.process_time()
        for a in acts:
            ends += step(a)
        walls.append(n * len(acts) / (time.perf_counter() - w))
        cpus.append(n * len(acts) / (time.process_time() - c))
    return float(np.median(walls)), float(np.median(cpus)), round(ends / REPEAT[0])


def _ours_env(steps: int, summary: bool, burn: int) -> tuple[float, float, int]:
    import gymnasium as gym

    import quadmanip.gym  # noqa: F401

    env = gym.make("quadmanip/EEReach-v0", action="wrench", info_summary=summary,
                   disable_env_checker=True)
    env.reset(seed=0)

    def step(a: np.ndarray) -> int:
        _, _, term, trunc, _ = env.step(a)
        if term or trunc:
            env.reset()
            return 1
        return 0

    acts = np.random.default_rng(0).uniform(-1, 1, (steps, 6)).astype(np.float32)
    return _timed(step, acts, burn)


def _ours_vec(kind: str, n: int, steps: int, summary: bool, burn: int
              ) -> tuple[float, float, int]:
    import gymnasium as gym
    from gymnasium.vector import SyncVectorEnv

    from quadmanip.gym import make_vec

    if kind == "sync":
        venv = SyncVectorEnv([lambda: gym.make("quadmanip/EEReach-v0", action="wrench",
                                               info_summary=summary,
                                               disable_env_checker=True)
                              for _ in range(n)])
    else:
        venv = make_vec("quadmanip/EEReach-v0", n, parallel=kind == "parallel",
                        action="wrench", info_summary=summary)
    venv.reset(seed=0)

    def step(a: np.ndarray) -> int:
        _, _, term, trunc, _ = venv.step(a)
        return int(np.sum(term | trunc))

    acts = np.random.default_rng(0).uniform(-1, 1, (steps, n, 6)).astype(np.float32)
    out = _timed(step, acts, burn)
    venv.close()
    return out


def _floors(n: int, steps: int) -> tuple[float, float]:
    """(seconds per bare RK4 step, per engine sample of ``n`` vehicles stepped together)
    in CPU time, on the states of a random-action flight."""
    import gymnasium as gym
    from numba.typed import List

    import quadmanip.gym  # noqa: F401

    env = gym.make("quadmanip/EEReach-v0", action="wrench", info_summary=False,
                   disable_env_checker=True).unwrapped
    rng = np.random.default_rng(1)
    env.reset(seed=1)
    offset, gain = env.action_map()
    xs, us, mo = [], [], []
    while len(xs) < 2000:  # in-flight states and inputs of random actions
        _, _, term, trunc, _ = env.step(rng.uniform(-1, 1, 6))
        eng = env.sync_engine()
        xs.append(eng.x.copy())
        us.append(eng.mem[LM_U:LM_U + 6].copy())
        mo.append((eng.mem[LM_PAYLOAD], eng.mem[LM_OMEGA_BAR]))
        if term or trunc:
            env.reset()
    xs_a, us_a, mo_a = np.array(xs), np.array(us), np.array(mo)
    out = np.empty(xs_a.shape[1])
    dt = env.engine.Tc
    p = env.engine._p_true
    _rk4_floor(p, xs_a[:2], us_a[:2], mo_a[:2], dt, out)
    c = time.process_time()
    for _ in range(5):
        _rk4_floor(p, xs_a, us_a, mo_a, dt, out)
    t_rk4 = (time.process_time() - c) / (5 * len(xs_a))
    envs = [gym.make("quadmanip/EEReach-v0", action="wrench", info_summary=False,
                     disable_env_checker=True).unwrapped for _ in range(n)]
    for i, e in enumerate(envs):
        e.reset(seed=i)
    eng = envs[0].engine
    x0, mem0 = eng.x.copy(), eng.mem.copy()
    bundles = List([e.bundles() for e in envs])
    cmds = offset + gain * rng.uniform(-1, 1, (steps, n, 6))
    pk, rk, ck = eng._kinds
    # the literal kinds' entry point (the dispatcher re-types literally() per call)
    floor = specialised(_engine_floor, eng._kinds, bundles, cmds[0], 0, x0, mem0)
    floor(pk, rk, ck, bundles, cmds[0], 0, x0, mem0)
    c = time.process_time()
    for k in range(1, steps):
        floor(pk, rk, ck, bundles, cmds[k], k, x0, mem0)
    t_eng = (time.process_time() - c) / ((steps - 1) * n)
    return t_rk4, t_eng


def _rotorpy(n: int, steps: int, mode: str, burn: int) -> tuple[float, float, int]:
    import torch
    from rotorpy.learning.quadrotor_environments import QuadrotorEnv

    init = {"x": np.zeros((n, 3)), "v": np.zeros((n, 3)),
            "q": np.tile([0.0, 0.0, 0.0, 1.0], (n, 1)), "w": np.zeros((n, 3)),
            "wind": np.zeros((n, 3)), "rotor_speeds": np.full((n, 4), 1788.53)}
    init_t = {k: torch.from_numpy(v).double() for k, v in init.items()}
    env = QuadrotorEnv(n, init_t, control_mode=mode, render_mode="None")
    env.reset()

    def step(a: np.ndarray) -> int:
        _, _, dones, _ = env.step(a)
        return int(np.sum(dones))

    acts = np.random.default_rng(0).uniform(-1, 1, (steps, n, 4)).astype(np.float32)
    return _timed(step, acts, burn)


def _fmt(r: tuple[float, float, int], n: int, steps: int) -> str:
    return f"{r[0]:9.0f} ({r[1]:9.0f}/cpu-s, {r[2]} ends: {1e3 * r[2] / (n * steps):.2f}/1000)"


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", type=int, nargs="+", default=[1, 64, 1024])
    ap.add_argument("--steps", type=int, default=2000,
                    help="steps of each env at 1 env (fewer at larger sizes: n * steps "
                         "~ 64 * steps / 4, at least 200)")
    ap.add_argument("--repeat", type=int, default=3,
                    help="timed windows per measurement; the median is printed")
    ap.add_argument("--burn", type=int, default=0,
                    help="untimed steps of every env before the timed ones (both sides)")
    ap.add_argument("--info-summary", action="store_true",
                    help="our envs put the episode summary in info (default: not)")
    ap.add_argument("--floors", action="store_true",
                    help="also time the bare RK4 step and the engine's sample of the same "
                         "vehicles (no observation, reward, reset or Python): the floor")
    args = ap.parse_args()
    summ, burn = args.info_summary, args.burn
    REPEAT[0] = max(1, args.repeat)
    try:
        import numba
        import torch

        torch.set_num_threads(1)  # RotorPy's batch on one thread, as our serial batch
    except ImportError:  # pragma: no cover
        raise SystemExit("bench_gym needs rotorpy and torch: pip install 'quadmanip[bench]'"
                         ) from None
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs; numba threads "
          f"{numba.get_num_threads()}; ours with info_summary={summ}; burn-in {burn} "
          f"steps; env-steps per wall second (per CPU second, episodes ended per window), "
          f"median of {REPEAT[0]} windows")
    env = _ours_env(args.steps, summ, burn)
    print(f"quadmanip Env (1 env)  {_fmt(env, 1, args.steps)}  "
          f"({env[0] * DT_OURS:.1f} sim-s/s)")
    for n in args.sizes:
        steps = max(200, args.steps * 16 // n // 4) if n > 1 else args.steps // 4
        rp = {m: _rotorpy(n, steps, m, burn) for m in ("cmd_ctbm", "cmd_motor_speeds")}
        ours = {"SyncVectorEnv": _ours_vec("sync", n, steps, summ, burn),
                "make_vec serial": _ours_vec("serial", n, steps, summ, burn)}
        if n >= 64:
            ours["make_vec parallel"] = _ours_vec("parallel", n, steps, summ, burn)
            if not summ:
                ours["make_vec serial (info_summary)"] = _ours_vec("serial", n, steps, True,
                                                                   burn)
        print(f"n = {n}  ({steps} steps, load {os.getloadavg()[0]:.1f})")
        for m, r in rp.items():
            print(f"  rotorpy {m:17s} {_fmt(r, n, steps)}")
        best = max(rp.values(), key=lambda r: r[0])
        best_cpu = max(rp.values(), key=lambda r: r[1])
        for k, r in ours.items():
            print(f"  {k:30s} {_fmt(r, n, steps)}   / rotorpy: {r[0] / best[0]:7.1f}x wall, "
                  f"{r[1] / best_cpu[1]:7.1f}x per cpu-s (sim-s ratio "
                  f"{r[0] * DT_OURS / (best[0] * DT_RP):6.2f}x)")
        if args.floors:
            t_rk4, t_eng = _floors(n, steps)
            cores = os.cpu_count() or 1
            print(f"  floors (CPU time): bare RK4 step {1e6 * t_rk4:.2f} us; engine sample "
                  f"of {n} vehicles {1e6 * t_eng:.2f} us/vehicle = {1 / t_eng:9.0f} "
                  f"env-steps per cpu-s ({1 / t_eng / best_cpu[1]:.1f}x rotorpy per cpu-s, "
                  f"{cores / t_eng / best[0]:.1f}x its wall rate on {cores} ideal cores); "
                  f"100x rotorpy = {100 * best[0]:.0f}/s wall = "
                  f"{1e6 * cores / (100 * best[0]):.2f} us CPU per env-step on {cores} cores")


if __name__ == "__main__":
    main()
