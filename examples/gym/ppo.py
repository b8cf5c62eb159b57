"""A short stable-baselines3 PPO run on quadmanip/EEReach-v0 (needs ``quadmanip[rl]``;
not run in CI; the result is recorded in docs/gym.md).

Residual mode on FMRLC: the policy learns a correction to the thesis controller.
Training runs on the batched ``quadmanip.gym.make_vec`` (same-step autoreset, behind
the small stable-baselines3 adapter below); evaluation is on held-out seeds (from
10 000, disjoint from training's) against the zero residual of FMRLC and of FBL on
the same seeds: the return and the final-hold end-effector error per episode.

    nice python examples/gym/ppo.py [--steps 100000] [--envs 16] [--eval 20]
                                    [--log-std-init 0] [--normalize]
"""

from __future__ import annotations

import argparse
import time
from typing import Any

import gymnasium as gym
import numpy as np

import quadmanip.gym
from quadmanip.gym import QuadmanipVectorEnv

try:
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecEnv, VecNormalize
except ImportError as err:  # pragma: no cover
    raise SystemExit("examples/gym/ppo.py needs stable-baselines3: "
                     "pip install 'quadmanip[rl]'") from err

ENV = "quadmanip/EEReach-v0"
OPTS: dict[str, Any] = {"action": "residual", "controller": "fmrlc", "action_repeat": 10}


class SB3Vec(VecEnv):
    """stable-baselines3's ``VecEnv`` over a same-step-autoreset
    :class:`~quadmanip.gym.QuadmanipVectorEnv` (its ``final_obs`` becomes SB3's
    ``terminal_observation``)."""

    def __init__(self, venv: QuadmanipVectorEnv, seed: int) -> None:
        self.venv, self._seed = venv, seed
        super().__init__(venv.num_envs, venv.single_observation_space,
                         venv.single_action_space)

    def reset(self) -> np.ndarray:
        obs, _ = self.venv.reset(seed=self._seed)
        self._seed += self.num_envs
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = actions

    def step_wait(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict[str, Any]]]:
        obs, rew, term, trunc, info = self.venv.step(self._actions)
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        for i in np.flatnonzero(info.get("_final_obs", np.zeros(self.num_envs, bool))):
            infos[i] = {"terminal_observation": info["final_obs"][i],
                        "TimeLimit.truncated": bool(trunc[i] and not term[i])}
        return obs, rew.astype(np.float32), term | trunc, infos

    def close(self) -> None:
        self.venv.close()

    def get_attr(self, attr_name: str, indices: Any = None) -> list[Any]:
        return [getattr(e, attr_name) for e in self.venv.envs]

    def set_attr(self, attr_name: str, value: Any, indices: Any = None) -> None:
        for e in self.venv.envs:
            setattr(e, attr_name, value)

    def env_method(self, method_name: str, *args: Any, indices: Any = None,
                   **kwargs: Any) -> list[Any]:
        return [getattr(e, method_name)(*args, **kwargs) for e in self.venv.envs]

    def env_is_wrapped(self, wrapper_class: type, indices: Any = None) -> list[bool]:
        return [False] * self.num_envs


def episode(policy: PPO | None, seed: int, controller: str,
            norm: VecNormalize | None = None) -> tuple[float, float, str]:
    """Return, final-hold mean EE error [m] and status of one held-out episode (the
    observation normalised by training's statistics ``norm`` where given)."""
    env = gym.make(ENV, **(OPTS | {"controller": controller}))
    obs, _ = env.reset(seed=seed)
    total = 0.0
    while True:
        o = obs if norm is None else norm.normalize_obs(obs)
        a = (np.zeros(6, np.float32) if policy is None
             else policy.predict(o, deterministic=True)[0])
        obs, r, term, trunc, info = env.step(a)
        total += float(r)
        if term or trunc:
            hold = info["summary"].get("final_hold") or {}
            return total, float(hold.get("ee_position_error_mean", np.nan)), info["status"]


def report(name: str, rows: list[tuple[float, float, str]]) -> None:
    r = np.array([x[0] for x in rows])
    e = np.array([x[1] for x in rows]) * 1e3
    ok = sum(x[2] == "ok" for x in rows)
    print(f"{name:22s} return median {np.median(r):8.2f} p5 {np.percentile(r, 5):8.2f} "
          f"worst {r.min():8.2f} | final-hold EE error [mm] median {np.nanmedian(e):6.2f} "
          f"p95 {np.nanpercentile(e, 95):6.2f} worst {np.nanmax(e):6.2f} | ok {ok}/{len(rows)}")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=100_000)
    ap.add_argument("--envs", type=int, default=16)
    ap.add_argument("--eval", type=int, default=20)
    ap.add_argument("--log-std-init", type=float, default=0.0,
                    help="initial log std of the Gaussian policy (SB3's default 0: a "
                         "residual noise of the whole residual range)")
    ap.add_argument("--normalize", action="store_true",
                    help="VecNormalize observations and rewards (the end-effector error "
                         "is mm against positions of m)")
    args = ap.parse_args()
    torch.set_num_threads(1)
    venv = quadmanip.gym.make_vec(ENV, args.envs, autoreset_mode="same_step", **OPTS)
    train: VecEnv = SB3Vec(venv, seed=0)
    norm = VecNormalize(train) if args.normalize else None
    model = PPO("MlpPolicy", norm or train, n_steps=256, batch_size=256, seed=0,
                verbose=0, policy_kwargs={"log_std_init": args.log_std_init})
    t0 = time.perf_counter()
    model.learn(total_timesteps=args.steps)
    if norm is not None:
        norm.training = False
    print(f"PPO {args.steps} steps on {args.envs} batched envs ({OPTS}, log_std_init "
          f"{args.log_std_init}, normalize {args.normalize}): "
          f"{time.perf_counter() - t0:.0f} s wall")
    seeds = range(10_000, 10_000 + args.eval)
    report("FBL (zero residual)", [episode(None, s, "fbl") for s in seeds])
    report("FMRLC (zero residual)", [episode(None, s, "fmrlc") for s in seeds])
    report("FMRLC + PPO residual", [episode(model, s, "fmrlc", norm) for s in seeds])


if __name__ == "__main__":
    main()
