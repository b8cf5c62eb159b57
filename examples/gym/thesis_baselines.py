"""The thesis's controllers as Env policies: residual mode with a zero residual flies
exactly ``simulate()`` of the episode's scenario with that controller, so these are the
baselines a learned policy (a non-zero residual, or another action mode) must beat.

    python examples/gym/thesis_baselines.py [--episodes 5]
"""

from __future__ import annotations

import argparse

import gymnasium as gym
import numpy as np

import quadmanip.gym  # noqa: F401


def evaluate(controller: str, env_id: str, episodes: int, seed: int) -> list[float]:
    env = gym.make(env_id, action="residual", controller=controller, action_repeat=10)
    returns = []
    for ep in range(episodes):
        env.reset(seed=seed + ep)
        total = 0.0
        while True:
            _, r, term, trunc, info = env.step(np.zeros(6, dtype=np.float32))
            total += r
            if term or trunc:
                break
        hold = info["summary"]["final_hold"] or {}
        print(f"  {controller:6s} episode {ep}: return {total:9.2f}, status "
              f"{info['status']}, final-hold EE error "
              f"{hold.get('ee_position_error_mean', float('nan')):.4f} m")
        returns.append(total)
    return returns


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--episodes", type=int, default=3)
    ap.add_argument("--env", default="quadmanip/EEReach-v0")
    ap.add_argument("--seed", type=int, default=1000, help="held-out seeds start here")
    args = ap.parse_args()
    for c in ("fbl", "dflc", "fmrlc"):
        r = evaluate(c, args.env, args.episodes, args.seed)
        print(f"{c}: median return {np.median(r):.2f}, worst {np.min(r):.2f}")


if __name__ == "__main__":
    main()
