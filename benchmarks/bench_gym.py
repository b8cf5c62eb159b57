"""Environment steps per second: our Env, gymnasium's SyncVectorEnv of it and
``quadmanip.gym.make_vec``, beside RotorPy's gymnasium environment
(``rotorpy.learning.quadrotor_environments.QuadrotorEnv``, registered as
``Quadrotor-v0``: a batched torch ``VecEnv``), at 1, 64 and 1024 environments.

Like with like: random actions in ``[-1, 1]``, our ``action="wrench"`` (thrust,
torques, joint torques) against RotorPy's ``cmd_motor_speeds``; episodes reset as
each interface does.  One of our steps is one 1.8 ms control sample of the
16-state manipulator; one RotorPy step is 10 ms (its default 100 Hz) of a 13-state
quadrotor with RK4, so simulated seconds per second are printed too.

    nice python benchmarks/bench_gym.py [--sizes 1 64 1024] [--steps 200]
"""

from __future__ import annotations

import argparse
import time

import numpy as np


def _ours_env(steps: int) -> float:
    import gymnasium as gym

    import quadmanip.gym  # noqa: F401

    env = gym.make("quadmanip/EEReach-v0", action="wrench", disable_env_checker=True)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    acts = rng.uniform(-1, 1, (steps, 6)).astype(np.float32)
    env.step(acts[0])
    t = time.perf_counter()
    for a in acts:
        _, _, term, trunc, _ = env.step(a)
        if term or trunc:
            env.reset()
    return steps / (time.perf_counter() - t)


def _ours_vec(kind: str, n: int, steps: int) -> float:
    import gymnasium as gym
    from gymnasium.vector import SyncVectorEnv

    from quadmanip.gym import make_vec

    if kind == "sync":
        venv = SyncVectorEnv([lambda: gym.make("quadmanip/EEReach-v0", action="wrench",
                                               disable_env_checker=True)
                              for _ in range(n)])
    else:
        venv = make_vec("quadmanip/EEReach-v0", n, action="wrench")
    venv.reset(seed=0)
    rng = np.random.default_rng(0)
    acts = rng.uniform(-1, 1, (steps, n, 6)).astype(np.float32)
    venv.step(acts[0])
    t = time.perf_counter()
    for a in acts:
        venv.step(a)
    return n * steps / (time.perf_counter() - t)


def _rotorpy(n: int, steps: int) -> float:
    import torch
    from rotorpy.learning.quadrotor_environments import QuadrotorEnv

    init = {"x": np.zeros((n, 3)), "v": np.zeros((n, 3)),
            "q": np.tile([0.0, 0.0, 0.0, 1.0], (n, 1)), "w": np.zeros((n, 3)),
            "wind": np.zeros((n, 3)), "rotor_speeds": np.full((n, 4), 1788.53)}
    init = {k: torch.from_numpy(v).double() for k, v in init.items()}
    env = QuadrotorEnv(n, init, control_mode="cmd_motor_speeds", render_mode="None")
    env.reset()
    rng = np.random.default_rng(0)
    acts = rng.uniform(-1, 1, (steps, n, 4)).astype(np.float32)
    env.step(acts[0])
    t = time.perf_counter()
    for a in acts:
        env.step(a)
    return n * steps / (time.perf_counter() - t)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", type=int, nargs="+", default=[1, 64, 1024])
    ap.add_argument("--steps", type=int, default=200, help="steps per size (each env)")
    args = ap.parse_args()
    try:
        import torch

        torch.set_num_threads(1)  # like with like: our loop is single-threaded
    except ImportError:  # pragma: no cover
        raise SystemExit("bench_gym needs rotorpy and torch: pip install 'quadmanip[bench]'"
                         ) from None
    dt_ours, dt_rp = 1.8e-3, 1e-2
    env_rate = _ours_env(max(args.steps, 500))
    print(f"quadmanip Env (1 env)            {env_rate:12.0f} env-steps/s "
          f"({env_rate * dt_ours:8.1f} sim-s/s)")
    for n in args.sizes:
        steps = max(5, args.steps // max(1, n // 64))
        rp = _rotorpy(n, steps)
        sy = _ours_vec("sync", n, steps)
        ve = _ours_vec("make_vec", n, steps)
        print(f"n = {n:5d}  rotorpy {rp:10.0f}  SyncVectorEnv {sy:10.0f}  make_vec {ve:10.0f} "
              f"env-steps/s;  make_vec / rotorpy = {ve / rp:6.2f} (sim-s/s ratio "
              f"{ve * dt_ours / (rp * dt_rp):6.2f}), make_vec / Sync = {ve / sy:5.2f}")


if __name__ == "__main__":
    main()
