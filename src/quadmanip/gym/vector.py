"""A batched ``VectorEnv`` of the end-effector environments (:func:`make_vec`).

Autoreset as gymnasium specifies by default (``AutoresetMode.NEXT_STEP``): the step
after an episode ends resets that environment, returning its first observation with
reward 0 and neither flag set, and ignores its action.  This first version steps
the environments in a loop over their engines (each one compiled call per step), so
its results equal :class:`gymnasium.vector.SyncVectorEnv` of the same environments
(``tests/gym/test_vector.py``); batching the engines into one compiled call is the
follow-up the sweep's batch engine makes possible (``docs/gym.md``).
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from ..errors import InputError
from .env import QuadmanipEnv

__all__ = ["QuadmanipVectorEnv", "make_vec"]


class QuadmanipVectorEnv(VectorEnv):
    """``num_envs`` copies of one environment, stepped together (module docstring).

    Parameters
    ----------
    envs : list of QuadmanipEnv
        The environments (same spaces).
    """

    metadata: dict[str, Any] = {"autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, envs: list[QuadmanipEnv]) -> None:
        if not envs:
            raise InputError("num_envs = 0: must be >= 1")
        self.envs = envs
        self.num_envs = len(envs)
        e0 = envs[0]
        self.single_observation_space = e0.observation_space
        self.single_action_space = e0.action_space
        self.observation_space = batch_space(e0.observation_space, self.num_envs)
        self.action_space = batch_space(e0.action_space, self.num_envs)
        self.render_mode = None
        self.spec = e0.spec
        self._obs = np.zeros((self.num_envs, e0.layout.size), dtype=np.float32)
        self._rewards = np.zeros(self.num_envs)
        self._terms = np.zeros(self.num_envs, dtype=np.bool_)
        self._truncs = np.zeros(self.num_envs, dtype=np.bool_)
        self._autoreset = np.zeros(self.num_envs, dtype=np.bool_)

    def reset(self, *, seed: int | list[int | None] | None = None,
              options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        """Reset every environment (``seed`` an int gives ``seed + i`` to env ``i``)."""
        if seed is None:
            seeds: list[int | None] = [None] * self.num_envs
        elif isinstance(seed, int):
            seeds = [seed + i for i in range(self.num_envs)]
        else:
            seeds = list(seed)
        if len(seeds) != self.num_envs:
            raise InputError(f"reset(seed=...): {len(seeds)} seeds for num_envs = "
                             f"{self.num_envs}")
        if options:
            raise InputError(f"reset(options=...): unknown option {next(iter(options))!r}")
        self._terms[:] = False
        self._truncs[:] = False
        self._autoreset[:] = False
        infos: dict[str, Any] = {}
        for i, (env, s) in enumerate(zip(self.envs, seeds, strict=True)):
            self._obs[i], info = env.reset(seed=s)
            infos = self._add_info(infos, info, i)
        return self._obs.copy(), infos

    def step(self, actions: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray,
                                          dict[str, Any]]:
        """Step every environment with its row of ``actions`` (num_envs, n)."""
        a = np.asarray(actions, dtype=np.float64)
        shape = self.action_space.shape
        if a.shape != shape:
            raise InputError(f"actions: shape {a.shape}, expected {shape}")
        infos: dict[str, Any] = {}
        for i, env in enumerate(self.envs):
            if self._autoreset[i]:
                self._obs[i], info = env.reset()
                self._rewards[i] = 0.0
                self._terms[i] = False
                self._truncs[i] = False
            else:
                (self._obs[i], self._rewards[i], self._terms[i], self._truncs[i],
                 info) = env.step(a[i])
            infos = self._add_info(infos, info, i)
        self._autoreset = self._terms | self._truncs
        return (self._obs.copy(), self._rewards.copy(), self._terms.copy(),
                self._truncs.copy(), infos)

    def close_extras(self, **kwargs: Any) -> None:
        """Close every environment."""
        for env in self.envs:
            env.close()


def make_vec(env_id: str, num_envs: int, **kwargs: Any) -> QuadmanipVectorEnv:
    """``num_envs`` environments ``env_id`` (options as :func:`gymnasium.make`'s keyword
    arguments) as a :class:`QuadmanipVectorEnv`.

    Raises
    ------
    InputError
        Unknown ``env_id`` (naming the registered ones) or ``num_envs < 1``.
    """
    from . import ENV_IDS

    if env_id not in ENV_IDS:
        raise InputError(f"make_vec: unknown id {env_id!r} (allowed: {', '.join(ENV_IDS)})")
    if isinstance(num_envs, bool) or not isinstance(num_envs, int) or num_envs < 1:
        raise InputError(f"make_vec: num_envs = {num_envs!r}: must be an integer >= 1")
    envs = []
    for _ in range(num_envs):
        env = gym.make(env_id, disable_env_checker=True, **kwargs).unwrapped
        assert isinstance(env, QuadmanipEnv)
        envs.append(env)
    return QuadmanipVectorEnv(envs)
