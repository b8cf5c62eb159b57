"""A batched ``VectorEnv`` of the end-effector environments (:func:`make_vec`).

Autoreset as gymnasium specifies by default (``AutoresetMode.NEXT_STEP``): the step
after an episode ends resets that environment, returning its first observation with
reward 0 and neither flag set, and ignores its action.  Its results equal
:class:`gymnasium.vector.SyncVectorEnv` of the same environments
(``tests/gym/test_vector.py``).

Two paths, same results: ``batched=True`` (default) advances every environment's
engine and writes every observation in one compiled call per step
(:func:`batch_step`: ``run_chunk`` of each engine's bundles, then
:func:`~quadmanip.gym._obs.observe`), with the action map, rewards, flags and infos
done on whole arrays; the Python per-environment work left is writing each
command and the engine's position.  An environment flying the estimator (its
sensing bundle has other types) makes the step use the loop over the environments'
own ``step`` (``batched=False``).
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space
from numba import literally, njit
from numba.typed import List

from .._specialise import specialised
from ..errors import InputError
from ..signals import STATUS_OK, STATUS_TEXT
from ..sim import _loop
from ..state import NU
from ._obs import observe
from .env import LOST, QuadmanipEnv

__all__ = ["QuadmanipVectorEnv", "make_vec"]


@njit(cache=True)
def batch_step(pk, rk, ck, bundles, k0, k1, horizons, off, tc, status, k_end, var, obs,
               ep, er):
    """Advance engine ``i`` (bundles ``bundles[i]``) over samples ``k0[i] .. k1[i] - 1``
    and write its observation at the sample reached into ``obs[i]``; ``status``,
    ``k_end``, ``var`` as :func:`~quadmanip.sim._loop.run_chunk` returns them, ``ep``,
    ``er`` the end-effector errors.  Rows with ``k0[i] < 0`` are skipped."""
    literally(pk)
    literally(rk)
    literally(ck)
    for i in range(len(bundles)):
        if k0[i] < 0:
            continue
        (clock, plant, events, sense, reference, ctrl, alloc, guard, mem, log) = bundles[i]
        st, ke, vr = _loop.run_chunk(pk, rk, ck, k0[i], k1[i], clock, plant, events, sense,
                                     reference, ctrl, alloc, guard, mem, log)
        status[i] = st
        k_end[i] = ke
        var[i] = vr
        k = k1[i] if st == 0 else k0[i]
        e1, e2 = observe(plant[0], plant[2], reference[0], reference[1], k * tc, horizons,
                         off, obs[i])
        ep[i] = e1
        er[i] = e2


def _bundles(env: QuadmanipEnv) -> tuple[Any, ...]:
    e = env.engine
    assert e is not None
    return e.bundles()


class QuadmanipVectorEnv(VectorEnv):
    """``num_envs`` copies of one environment, stepped together (module docstring).

    Parameters
    ----------
    envs : list of QuadmanipEnv
        The environments (same options).
    batched : bool
        Step all engines in one compiled call (module docstring).
    """

    metadata: dict[str, Any] = {"autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, envs: list[QuadmanipEnv], batched: bool = True) -> None:
        self.batched = batched
        self._list: Any = None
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
        if self.batched:
            self._list = List([_bundles(e) for e in self.envs])
        return self._obs.copy(), infos

    def step(self, actions: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray,
                                          dict[str, Any]]:
        """Step every environment with its row of ``actions`` (num_envs, n)."""
        a = np.asarray(actions, dtype=np.float64)
        shape = self.action_space.shape
        if a.shape != shape:
            raise InputError(f"actions: shape {a.shape}, expected {shape}")
        if self.batched and self._list is not None and all(
                e.engine is not None and e.engine._sense is None for e in self.envs):
            return self._step_batched(a)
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

    def _step_batched(self, a: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                   np.ndarray, dict[str, Any]]:
        """One compiled call for every engine (module docstring); same results as the
        loop over ``env.step``."""
        n = self.num_envs
        e0 = self.envs[0]
        if not np.all(np.isfinite(a)):
            i, j = (int(v[0]) for v in np.nonzero(~np.isfinite(a)))
            raise InputError(f"actions[{i}, {j}] = {a[i, j]}: must be finite (normalised "
                             "to [-1, 1])")
        a = np.clip(a, -1.0, 1.0)
        reset = self._autoreset.copy()
        infos: dict[str, Any] = {}
        # the inputs of every stepping env, on whole arrays (as QuadmanipEnv._apply)
        mode = e0.action_mode
        if mode == "wrench":
            lim = e0.limits
            t0, t1 = lim.thrust
            cmd = np.empty((n, NU))
            cmd[:, 0] = t0 + 0.5 * (a[:, 0] + 1.0) * (t1 - t0)
            cmd[:, 1:4] = a[:, 1:4] * lim.torque
            cmd[:, 4:6] = a[:, 4:6] * lim.joint_torque
        elif mode == "residual":
            cmd = a * e0._scale
        else:
            cmd = None
        k0 = np.full(n, -1, dtype=np.int64)
        k1 = np.zeros(n, dtype=np.int64)
        for i, env in enumerate(self.envs):
            if reset[i]:
                continue
            eng = env.engine
            assert eng is not None
            if cmd is not None:
                c = eng.controller.cparams
                c[:NU] = cmd[i]
                if mode == "wrench":
                    c[NU:] = 0.0
            else:
                env._apply(a[i])
            k0[i] = eng.k if eng.status == STATUS_OK else -1
            k1[i] = min(eng.k + e0.action_repeat, env._k_limit)
            if k0[i] >= 0 and k1[i] <= k0[i]:
                k0[i] = -1
        status = np.zeros(n, dtype=np.int64)
        k_end = np.zeros(n, dtype=np.int64)
        var = np.zeros(n, dtype=np.int64)
        obs64 = np.zeros((n, e0.layout.size))
        ep = np.zeros(n)
        er = np.zeros(n)
        pk, rk, ck = e0.engine._kinds  # type: ignore[union-attr]
        args = (pk, rk, ck, self._list, k0, k1, e0.horizons, e0._off,
                e0.engine.Tc, status, k_end, var, obs64, ep, er)  # type: ignore[union-attr]
        # the entry point of the literal kinds' specialisation: calling the dispatcher
        # re-types the literally() call every time (~90 ms measured)
        specialised(batch_step, (pk, rk, ck), *args[3:])(*args)
        stepped = ~reset
        ran = k0 >= 0
        obs32 = obs64.astype(np.float32)
        fin = np.all(np.isfinite(obs32), axis=1)
        eng_status = np.zeros(n, dtype=np.int64)
        ks = np.zeros(n, dtype=np.int64)
        for i, env in enumerate(self.envs):
            if reset[i]:
                continue
            eng = env.engine
            assert eng is not None
            if ran[i]:
                eng.status, eng._k_end, eng._var = int(status[i]), int(k_end[i]), int(var[i])
                if status[i] == STATUS_OK:
                    eng.k = int(k1[i])
                if fin[i]:
                    env._last_obs = obs32[i].copy()
                else:
                    obs32[i] = env._last_obs
                    ep[i] = er[i] = np.inf
            else:  # nothing to run (stopped engine, or at the limit): observe as it is
                obs32[i], ep[i], er[i] = env._observe()
            eng_status[i] = eng.status
            ks[i] = eng.k
        status_txt = np.full(n, "ok", dtype=object)
        for i in np.flatnonzero(eng_status != STATUS_OK):
            st = int(eng_status[i])
            status_txt[i] = STATUS_TEXT.get(st, str(st))
        eng_ok = eng_status == STATUS_OK
        limits = np.array([e._k_limit for e in self.envs])
        w = e0.weights
        term = stepped & ~eng_ok
        lost = stepped & eng_ok & (ep > e0.lost_distance)
        status_txt[lost] = LOST
        term |= lost
        trunc = stepped & ~term & (ks >= limits)
        pos = np.where(np.isfinite(ep), -ep, -e0.lost_distance)
        ori = np.where(np.isfinite(er), -er, -np.pi)
        act = -np.mean(a * a, axis=1)  # the same sums, in the same order, as per row
        crash = np.where(term, -1.0, 0.0)
        reward = (((((0 + w["position"] * pos) + w["orientation"] * ori)
                    + w["action"] * act) + w["alive"] * 1.0) + w["crash"] * crash)
        reward[reset] = 0.0
        for i in np.flatnonzero(reset):
            obs32[i], info = self.envs[i].reset()
            self._list[i] = _bundles(self.envs[i])
            infos = self._add_info(infos, info, i)
        mask = np.ones(n, dtype=np.bool_)
        t = ks * e0.engine.Tc  # type: ignore[union-attr]  (Engine.t = k Tc)
        for key, arr in (("t", t), ("ee_pos_err", ep), ("ee_rot_err", er),
                         ("status", status_txt)):
            if key in infos:  # reset rows are filled already
                infos[key][stepped] = arr[stepped]
                infos[f"_{key}"][stepped] = True
            else:
                infos[key] = arr
                infos[f"_{key}"] = mask.copy()
        for i in np.flatnonzero(term | trunc):
            summ = self.envs[i].engine.result().summary()  # type: ignore[union-attr]
            for k in ("wall_time_s", "realtime_factor"):
                summ.pop(k, None)
            summ["status"] = LOST if lost[i] else summ.get("status")
            infos = self._add_info(infos, {"summary": summ}, int(i))
        self._obs[:] = obs32
        self._rewards[:] = reward
        self._terms[:] = term
        self._truncs[:] = trunc
        self._autoreset = self._terms | self._truncs
        return (self._obs.copy(), self._rewards.copy(), self._terms.copy(),
                self._truncs.copy(), infos)

    def close_extras(self, **kwargs: Any) -> None:
        """Close every environment."""
        for env in self.envs:
            env.close()


def make_vec(env_id: str, num_envs: int, batched: bool = True, **kwargs: Any
             ) -> QuadmanipVectorEnv:
    """``num_envs`` environments ``env_id`` (options as :func:`gymnasium.make`'s keyword
    arguments) as a :class:`QuadmanipVectorEnv` (``batched``: one compiled call per step).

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
    return QuadmanipVectorEnv(envs, batched)
