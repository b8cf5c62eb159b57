"""A short stable-baselines3 PPO run on quadmanip/EEReach-v0 (needs ``quadmanip[rl]``;
not run in CI; the result is recorded in docs/gym.md).

Residual mode on FMRLC: the policy learns a correction to the thesis controller.
Training seeds and evaluation seeds are disjoint (evaluation from seed 10_000).

    python examples/gym/ppo.py [--steps 50000]
"""

from __future__ import annotations

import argparse

import gymnasium as gym
import numpy as np

import quadmanip.gym  # noqa: F401

try:
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env
except ImportError as err:  # pragma: no cover
    raise SystemExit("examples/gym/ppo.py needs stable-baselines3: "
                     "pip install 'quadmanip[rl]'") from err

ENV = "quadmanip/EEReach-v0"
OPTS = {"action": "residual", "controller": "fmrlc", "action_repeat": 10}


def episode_return(model: PPO | None, seed: int) -> float:
    env = gym.make(ENV, **OPTS)
    obs, _ = env.reset(seed=seed)
    total = 0.0
    while True:
        a = (np.zeros(6, np.float32) if model is None
             else model.predict(obs, deterministic=True)[0])
        obs, r, term, trunc, _ = env.step(a)
        total += r
        if term or trunc:
            return total


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=50_000)
    ap.add_argument("--eval", type=int, default=10)
    args = ap.parse_args()
    venv = make_vec_env(ENV, n_envs=4, seed=0, env_kwargs=OPTS)
    model = PPO("MlpPolicy", venv, n_steps=512, batch_size=256, seed=0, verbose=0)
    model.learn(total_timesteps=args.steps)
    seeds = range(10_000, 10_000 + args.eval)
    base = [episode_return(None, s) for s in seeds]
    ppo = [episode_return(model, s) for s in seeds]
    for name, r in (("FMRLC (zero residual)", base), ("FMRLC + PPO residual", ppo)):
        print(f"{name:24s} median {np.median(r):9.2f}  p5 {np.percentile(r, 5):9.2f}  "
              f"worst {np.min(r):9.2f}")


if __name__ == "__main__":
    main()
