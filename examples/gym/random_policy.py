"""Random-policy rollout of quadmanip/EEReach-v0 (and the VectorEnv).

    python examples/gym/random_policy.py
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np

import quadmanip.gym  # noqa: F401  (registers the environments)
from quadmanip.gym import make_vec


def main() -> None:
    env = gym.make("quadmanip/EEReach-v0", action="attitude", action_repeat=10)
    obs, info = env.reset(seed=0)
    lay = env.unwrapped.layout
    print("observation slices:", {f: (lay.offset(f), lay.width(f)) for f in lay.fields})
    total, steps = 0.0, 0
    while True:
        obs, r, term, trunc, info = env.step(env.action_space.sample())
        total, steps = total + r, steps + 1
        if term or trunc:
            break
    print(f"{steps} steps, return {total:.2f}, status {info['status']}, "
          f"t = {info['t']:.3f} s")
    venv = make_vec("quadmanip/EEReach-v0", 8, action="wrench", action_repeat=10)
    venv.reset(seed=0)
    for _ in range(50):
        obs, r, term, trunc, _ = venv.step(venv.action_space.sample())
    print("vector env: obs", obs.shape, "mean reward", float(np.mean(r)))


if __name__ == "__main__":
    main()
