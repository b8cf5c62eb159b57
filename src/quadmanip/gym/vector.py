"""A batched ``VectorEnv`` of the end-effector environments (:func:`make_vec`).

Autoreset as gymnasium specifies by default (``AutoresetMode.NEXT_STEP``): the step
after an episode ends resets that environment, returning its first observation with
reward 0 and neither flag set, and ignores its action.  Its results equal
:class:`gymnasium.vector.SyncVectorEnv` of the same environments
(``tests/gym/test_vector.py``).

Two paths, same results: ``batched=True`` (default) makes one compiled call per step,
:func:`quadmanip.gym._step.batch_step` (``prange`` over the environments of the same
:func:`~quadmanip.gym._step.env_step` that ``QuadmanipEnv.step`` calls: inputs into
each controller's command, the engine's chunk, observation, flags, reward), around it
whole-array numpy only (action check and map, infos).  Each environment's loop
position and last finite observation are rows of this env's arrays
(``QuadmanipEnv.attach``), so nothing is copied per environment; Python per
environment runs only at an episode's end (its summary; none with the env option
``info_summary=False``) and at its autoreset (a new mission and engine).  An
environment flying the estimator (its sensing bundle has other types) makes the step
use the loop over the environments' own ``step`` (``batched=False`` forces it).
Threads: numba's (``NUMBA_NUM_THREADS``).
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space
from numba.typed import List

from .._specialise import specialised
from ..errors import InputError
from ..signals import STATUS_OK, STATUS_TEXT
from ._obs import OBS_WORK
from ._step import T_K, T_STATUS, TRACK, batch_step, batch_step_serial
from .env import LOST, QuadmanipEnv

__all__ = ["PARALLEL_FROM", "QuadmanipVectorEnv", "make_vec"]

#: Default of ``parallel``: numba threads from this many environments (docs/gym.md).
PARALLEL_FROM = 256


def _same(a: Any, b: Any) -> bool:
    """Whether bundles ``a`` and ``b`` hold the same arrays (by identity) and scalars."""
    if isinstance(a, tuple):
        return (isinstance(b, tuple) and len(a) == len(b)
                and all(_same(x, y) for x, y in zip(a, b, strict=True)))
    if isinstance(a, np.ndarray) or a is None:
        return a is b
    return type(a) is type(b) and a == b


class QuadmanipVectorEnv(VectorEnv):
    """``num_envs`` copies of one environment, stepped together (module docstring).

    Parameters
    ----------
    envs : list of QuadmanipEnv
        The environments (same options).
    batched : bool
        Step all engines in one compiled call (module docstring).
    parallel : bool, optional
        That call over numba's threads (default: from :data:`PARALLEL_FROM` envs).
    autoreset_mode : {"next_step", "same_step"}
        Gymnasium's autoreset modes: ``next_step`` (default, module docstring) or
        ``same_step`` (an ending env is reset in the same step; its last observation
        and info are in ``infos["final_obs"]`` and ``infos["final_info"]``, as
        :class:`~gymnasium.vector.SyncVectorEnv` does; what stable-baselines3 expects).
    """

    def __init__(self, envs: list[QuadmanipEnv], batched: bool = True,
                 parallel: bool | None = None,
                 autoreset_mode: str | AutoresetMode = AutoresetMode.NEXT_STEP) -> None:
        modes = {m.name.lower(): m for m in (AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP)}
        modes |= {m.value: m for m in modes.values()}
        mode: Any = (autoreset_mode if isinstance(autoreset_mode, AutoresetMode)
                else modes.get(str(autoreset_mode)))
        if mode not in modes.values():
            raise InputError(f"autoreset_mode = {autoreset_mode!r}: allowed next_step, "
                             "same_step (or gymnasium's AutoresetMode of those)")
        self.autoreset_mode = mode
        self.metadata = {"autoreset_mode": mode}
        self.batched = batched
        # numba's threads over the environments pay from a few hundred envs (module
        # docstring: measured); below, the serial compilation of the same batch
        self.parallel = len(envs) >= PARALLEL_FROM if parallel is None else bool(parallel)
        self._list: Any = None
        self._held: list[tuple[Any, ...]] = []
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
        n, size = self.num_envs, e0.layout.size
        self._autoreset = np.zeros(n, dtype=np.bool_)
        # per-environment state the compiled batch reads and writes (rows attached to
        # the environments: QuadmanipEnv.attach)
        self._track = np.zeros((n, TRACK.size), dtype=np.int64)
        self._obs64 = np.zeros((n, size))
        self._last = np.zeros((n, size), dtype=np.float32)
        self._work = np.zeros((n, OBS_WORK))
        for i, env in enumerate(envs):
            env.attach(self._track[i], self._obs64[i], self._last[i], self._work[i])
        self._plain = np.zeros(n, dtype=np.bool_)  # no sensing bundle: batchable
        self._ok = np.full(n, "ok", dtype=object)
        self._entry: Any = None

    def _reset_env(self, i: int, seed: int | None, obs: np.ndarray, infos: dict[str, Any]
                   ) -> dict[str, Any]:
        """Reset env ``i`` into row ``i`` of ``obs``; returns the infos with its info."""
        env = self.envs[i]
        obs[i], info = env.reset(seed=seed)
        eng = env.engine
        assert eng is not None
        self._plain[i] = eng._sense is None
        # an env flying the estimator keeps its stale entry (other bundle types): the
        # batch is not used until it is back on the true state.  A renewed engine
        # (Engine.renew) mostly keeps its arrays: the typed list's entry (~50-90 us to
        # replace, measured) is replaced only when one of them is new
        if self._list is not None and self._plain[i]:
            b = env.bundles()
            if not _same(b, self._held[i]):
                self._list[i] = b
                self._held[i] = b
        return self._add_info(infos, info, i)

    def _arrays(self) -> tuple[np.ndarray, ...]:
        """Fresh ``obs, reward, terminated, truncated`` (returned to the caller as they
        are: nothing of a step is overwritten by the next)."""
        n = self.num_envs
        return (np.empty((n, self.envs[0].layout.size), dtype=np.float32), np.zeros(n),
                np.zeros(n, dtype=np.bool_), np.zeros(n, dtype=np.bool_))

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
        self._autoreset[:] = False
        self._list = None
        obs = self._arrays()[0]
        infos: dict[str, Any] = {}
        for i, s in enumerate(seeds):
            infos = self._reset_env(i, s, obs, infos)
        return obs, infos

    def _check(self, actions: Any) -> np.ndarray:
        a = np.asarray(actions, dtype=np.float64)
        shape = self.action_space.shape
        if a.shape != shape:
            raise InputError(f"actions: shape {a.shape}, expected {shape}")
        # one reduction: a NaN or inf makes the sum non-finite (an overflow of finite
        # entries too: the element-wise check then finds nothing); the clip to [-1, 1]
        # is env_step's (and Env.step's on the loop path)
        if not math.isfinite(float(a.sum())) and not np.all(np.isfinite(a)):
            i, j = (int(v[0]) for v in np.nonzero(~np.isfinite(a)))
            raise InputError(f"actions[{i}, {j}] = {a[i, j]}: must be finite (normalised "
                             "to [-1, 1])")
        return a

    def step(self, actions: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray,
                                          dict[str, Any]]:
        """Step every environment with its row of ``actions`` (num_envs, n)."""
        a = self._check(actions)
        if self.batched and self._plain.all():
            if self._list is None:  # built once every env is on the true state
                self._held = [e.bundles() for e in self.envs]  # what the list holds
                self._list = List(self._held)
                # typed List's __setitem__ (an autoreset's new bundles) compiles at its
                # first use in a process, uncached: ~0.4 s measured; paid here, on the
                # first step, not at the first episode's end
                self._list[0] = self._list[0]
                self._entry = None
            return self._step_batched(a)
        obs, reward, term, trunc = self._arrays()
        infos: dict[str, Any] = {}
        same = self.autoreset_mode == AutoresetMode.SAME_STEP
        for i, env in enumerate(self.envs):
            if self._autoreset[i]:
                infos = self._reset_env(i, None, obs, infos)
                continue
            obs[i], reward[i], term[i], trunc[i], info = env.step(a[i])
            if same and (term[i] or trunc[i]):
                infos = self._add_info(infos, {"final_obs": obs[i].copy(),
                                               "final_info": info}, i)
                infos = self._reset_env(i, None, obs, infos)
            else:
                infos = self._add_info(infos, info, i)
        if not same:
            self._autoreset = term | trunc
        return obs, reward, term, trunc, infos

    def _step_batched(self, a: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                   np.ndarray, dict[str, Any]]:
        """One compiled call for every engine (module docstring); same results as the
        loop over ``env.step``."""
        e0 = self.envs[0]
        eng0 = e0.engine
        assert eng0 is not None
        n = self.num_envs
        reset = self._autoreset
        run = ~reset
        obs, reward, term, trunc = self._arrays()  # written by the compiled call
        ep, er, lost = np.empty(n), np.empty(n), np.empty(n, dtype=np.bool_)
        out = (self._obs64, obs, self._last, reward, ep, er, term, trunc, lost, self._work)
        kinds = eng0._kinds
        if self._entry is None:
            # the literal kinds' entry point, once (calling the dispatcher re-types the
            # literally() call each time: ~90 ms; typing the arguments: ~50 us)
            fn = batch_step if self.parallel else batch_step_serial
            self._entry = specialised(fn, kinds, self._list, run, a, self._track,
                                      e0.step_config, out)
        self._entry(*kinds, self._list, run, a, self._track, e0.step_config, out)
        code = self._track[:, T_STATUS]
        status_txt = self._ok.copy()  # (np.full of an object array: ~37 us at 1024 envs)
        for i in np.flatnonzero(run & (code != STATUS_OK)):  # rare: stopped engines
            st = int(code[i])
            status_txt[i] = STATUS_TEXT.get(st, str(st))
        status_txt[lost] = LOST
        infos: dict[str, Any] = {}
        for i in np.flatnonzero(reset):  # autoreset: a new mission and engine
            infos = self._reset_env(int(i), None, obs, infos)
        t = self._track[:, T_K] * eng0.Tc  # (Engine.t = k Tc)
        mask = np.ones(n, dtype=np.bool_)
        for key, arr in (("t", t), ("ee_pos_err", ep), ("ee_rot_err", er),
                         ("status", status_txt)):
            if key in infos:  # reset rows are filled already
                infos[key][run] = arr[run]
                infos[f"_{key}"][run] = True
            else:
                infos[key] = arr
                infos[f"_{key}"] = mask.copy()
        ended = np.flatnonzero(term | trunc)
        summ = e0.info_summary  # the same options in every env
        if self.autoreset_mode == AutoresetMode.NEXT_STEP:
            for i in ended if summ else ():
                infos = self._add_info(infos, {"summary": self.envs[i].summary(
                    LOST if lost[i] else "ok")}, int(i))
            self._autoreset = term | trunc
            return obs, reward, term, trunc, infos
        for i in ended:  # same-step autoreset: as SyncVectorEnv's (final_obs, final_info)
            info = {"t": float(t[i]), "ee_pos_err": float(ep[i]), "ee_rot_err": float(er[i]),
                    "status": status_txt[i]}
            if summ:
                info["summary"] = self.envs[i].summary(LOST if lost[i] else "ok")
            infos = self._add_info(infos, {"final_obs": obs[i].copy(), "final_info": info},
                                   int(i))
            infos = self._reset_env(int(i), None, obs, infos)
        return obs, reward, term, trunc, infos

    def close_extras(self, **kwargs: Any) -> None:
        """Close every environment."""
        for env in self.envs:
            env.close()


def make_vec(env_id: str, num_envs: int, batched: bool = True,
             parallel: bool | None = None,
             autoreset_mode: str | AutoresetMode = AutoresetMode.NEXT_STEP,
             **kwargs: Any) -> QuadmanipVectorEnv:
    """``num_envs`` environments ``env_id`` (options as :func:`gymnasium.make`'s keyword
    arguments) as a :class:`QuadmanipVectorEnv` (``batched``: one compiled call per step;
    ``parallel``: over numba's threads, default from :data:`PARALLEL_FROM` envs;
    ``autoreset_mode``: gymnasium's ``next_step`` (default) or ``same_step``).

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
    return QuadmanipVectorEnv(envs, batched, parallel, autoreset_mode)
