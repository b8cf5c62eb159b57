"""The end-effector environments (gymnasium ``Env``) on the compiled engine.

See :class:`QuadmanipEnv` for the observation's slice table, the action modes and the
options (``docs/gym.md``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np

from .._specialise import specialised
from ..control import CompiledController, make_controller
from ..control.external import ExternalController
from ..control.residual import residual_for
from ..control.setpoint import SP_SIZE, SetpointController
from ..errors import InputError
from ..params import load_params
from ..signals import STATUS_OK, STATUS_TEXT
from ..sim.engine import Engine
from ..sim.missions import MissionKnobs, random_mission
from ..sim.scenario import Scenario
from ..state import NU
from ..sweep.spec import SweepError, _check_value, _Dist, _dist, apply_values
from ._obs import OBS_WORK, ActionLimits, observation_layout, observe
from ._step import (
    F_LOST,
    F_TERM,
    F_TRUNC,
    T_K,
    T_KEND,
    T_LIMIT,
    T_STATUS,
    T_VAR,
    TRACK,
    env_step,
)

__all__ = ["ACTIONS", "REWARD_TERMS", "EEPickPlaceEnv", "EEReachEnv", "QuadmanipEnv"]

#: Action modes and their sizes.
ACTIONS: dict[str, int] = {"wrench": NU, "attitude": SP_SIZE, "residual": NU}
#: Reward terms (per environment step) and their default weights.
REWARD_TERMS: dict[str, float] = {
    "position": 1.0,      # -|p_ee_d - p_ee| [m]
    "orientation": 0.3,   # -|rotation vector of R_ee^T R_ee_d| [rad]
    "action": 0.01,       # -mean(a^2) of the normalised action
    "alive": 0.0,         # +1 per step
    "crash": 10.0,        # -1 on the step that terminates
}
#: Status reported when the end effector leaves the envelope (see ``lost_distance``).
LOST = "lost"


def _err(msg: str) -> InputError:
    return InputError(msg)


class QuadmanipEnv(gym.Env[np.ndarray, np.ndarray]):
    """An end-effector task of the aerial manipulator as a gymnasium ``Env``.

    Each episode is a random mission (:func:`quadmanip.sim.missions.random_mission`,
    drawn from the task's :class:`~quadmanip.sim.missions.MissionKnobs`) flown by
    :class:`quadmanip.sim.engine.Engine`; one control sample is the simulator's
    control period (1.8 ms), one environment step is ``action_repeat`` samples.

    Observation (flat ``Box``, float32; slices declared once in
    :func:`quadmanip.gym._obs.observation_layout`, ``env.layout.slice(name)``):

    ===============  =====================  ==========================================
    slice            size                   content
    ===============  =====================  ==========================================
    ``position``     3                      body CoM ``X, Y, Z`` in {I} [m]
    ``attitude_6d``  6                      first two columns of ``R_IB`` (6-D)
    ``velocity``     3                      inertial CoM velocity [m/s]
    ``omega_b``      3                      body angular velocity in {B} [rad/s]
    ``joints``       2                      ``theta1, theta2`` [rad]
    ``joint_rates``  2                      [rad/s]
    ``ee_pos_err``   3                      ``p_ee_d - p_ee`` in {I} [m]
    ``ee_rot_err``   3                      rotation vector of ``R_ee^T R_ee_d`` [rad]
    ``ref_ahead``    6 x len(horizon)       reference ``X, Y, Z`` minus the body's,
                                            ``psi`` (wrapped), ``theta1, theta2`` minus
                                            the state's, at ``t + h`` for each ``h``
    ===============  =====================  ==========================================

    The observation is of the true state (the estimator and sensor noise act on the
    residual's inner controller only).  It stays finite after termination: a step
    whose state is not finite returns the last finite observation.

    Actions (flat ``Box`` in ``[-1, 1]``, float32; values outside are clipped,
    NaN or a wrong shape raise :class:`~quadmanip.errors.InputError`):

    ``"wrench"`` (6)
        thrust over ``[T(pwm_min), T(pwm_max)]``, body torques over their authority,
        joint torques over the servo limits (:class:`~quadmanip.gym._obs.ActionLimits`).
    ``"attitude"`` (6)
        thrust as above, ``phi_d, theta_d`` over ``+-max_tilt_d``, ``psi_d`` over
        ``+-pi``, joint set-points over the joint limits, through the inner loops of
        :class:`quadmanip.control.setpoint.SetpointController`.
    ``"residual"`` (6)
        ``a * residual_scale * half-range`` added to the command of ``controller``
        (``fbl``, ``dflc``, ``fmrlc``) by :mod:`quadmanip.control.residual`; a zero
        residual flies exactly ``simulate()`` of the same scenario.

    Reward: ``sum_i w_i r_i`` over :data:`REWARD_TERMS` (weights by name in
    ``reward_weights``), evaluated after each step.  ``terminated``: the engine
    stopped (diverged: any non-OK status of :data:`quadmanip.signals.STATUS_TEXT`) or
    the end effector is ``lost`` (``|p_ee_d - p_ee| > lost_distance``: the gym's own
    envelope check).  ``truncated``: the mission's end or ``time_limit``.  ``info``:
    ``t``, ``ee_pos_err``, ``ee_rot_err``, ``status`` and, at the episode's end,
    ``summary`` (:meth:`quadmanip.sim.SimResult.summary` without the wall time and
    real-time factor) unless ``info_summary=False``.

    Parameters (``gymnasium.make`` keyword arguments)
    ----------
    action : {"wrench", "attitude", "residual"}
    controller : {"fbl", "dflc", "fmrlc"}
        The residual's inner controller (default ``"fmrlc"``).
    reward_weights : mapping of str to float
        Weights of :data:`REWARD_TERMS` by name (others keep their default).
    action_repeat : int
        Control samples per environment step (default 1).
    randomize : mapping of str to distribution
        Dotted scenario keys (``quadmanip.sweep.spec``: ``body.m``,
        ``payload.0.mass``, ``rotors.1.K_F``, ``sensors.gyro.noise_density``, ``estimator``,
        ...) to ``{"uniform": [lo, hi]}``, ``{"normal": [mean, std]}`` or
        ``{"choice": [...]}``, drawn at each reset from the env's seeded generator.
    time_limit : float
        Episode length [s] (default: the mission's duration).
    knobs : mapping
        :class:`~quadmanip.sim.missions.MissionKnobs` overrides of the task's missions.
    horizon : sequence of float
        Look-ahead times of ``ref_ahead`` [s].
    residual_scale : float
        Residual range as a fraction of each input's half-range (default 0.2).
    max_tilt_d : float
        Attitude set-point range [rad] (default 0.5).
    lost_distance : float
        The envelope [m] (default 5).
    info_summary : bool
        Put the episode's ``summary`` in the last step's ``info`` (default True).
        False leaves it out: ``info`` then holds only what the step computes anyway
        (``t``, ``ee_pos_err``, ``ee_rot_err``, ``status``), observations, rewards and
        flags are unchanged, and an episode's end costs nothing extra (the summary is
        ~1.7 ms of CPU per episode, ``docs/gym.md``); what a learner that reads no
        infos wants, and what RotorPy's env returns (no summary).
    render_mode : str, optional
        Accepted for wrappers; nothing is rendered (``quadmanip animate`` renders an
        episode's log).
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": []}
    #: The task's mission knobs (subclasses).
    task_knobs: ClassVar[dict[str, Any]] = {}
    _OPTIONS: ClassVar[tuple[str, ...]] = (
        "action", "controller", "reward_weights", "action_repeat", "randomize", "time_limit",
        "knobs", "horizon", "residual_scale", "max_tilt_d", "lost_distance", "info_summary",
        "render_mode")

    def __init__(self, action: str = "wrench", controller: str = "fmrlc",
                 reward_weights: Mapping[str, float] | None = None, action_repeat: int = 1,
                 randomize: Mapping[str, Any] | None = None, time_limit: float | None = None,
                 knobs: Mapping[str, Any] | None = None,
                 horizon: Sequence[float] = (0.1, 0.5, 1.0), residual_scale: float = 0.2,
                 max_tilt_d: float = 0.5, lost_distance: float = 5.0,
                 info_summary: bool = True, render_mode: str | None = None,
                 **unknown: Any) -> None:
        if unknown:
            raise _err(f"{type(self).__name__}: unknown option {next(iter(unknown))!r} "
                       f"(allowed: {', '.join(self._OPTIONS)})")
        if action not in ACTIONS:
            raise _err(f"action = {action!r}: allowed {', '.join(ACTIONS)}")
        if controller not in ("fbl", "dflc", "fmrlc"):
            raise _err(f"controller = {controller!r}: allowed fbl, dflc, fmrlc")
        # no render modes (``quadmanip animate`` renders an episode's log); a mode asked
        # for by a wrapper (stable-baselines3 asks for "rgb_array") is accepted and
        # render() returns None
        w = dict(REWARD_TERMS)
        for k, v in (reward_weights or {}).items():
            if k not in REWARD_TERMS:
                raise _err(f"reward_weights: unknown term {k!r} (allowed: "
                           f"{', '.join(REWARD_TERMS)})")
            if not (isinstance(v, int | float) and math.isfinite(v)):
                raise _err(f"reward_weights.{k} = {v!r}: must be a finite number")
            w[k] = float(v)
        if isinstance(action_repeat, bool) or not isinstance(action_repeat, int) \
                or action_repeat < 1:
            raise _err(f"action_repeat = {action_repeat!r}: must be an integer >= 1")
        for name, val in (("residual_scale", residual_scale), ("max_tilt_d", max_tilt_d),
                          ("lost_distance", lost_distance)):
            if not (isinstance(val, int | float) and math.isfinite(val) and val > 0):
                raise _err(f"{name} = {val!r}: must be a finite number > 0")
        if time_limit is not None and not (isinstance(time_limit, int | float)
                                           and math.isfinite(time_limit) and time_limit > 0):
            raise _err(f"time_limit = {time_limit!r}: must be a finite number > 0 [s]")
        if not isinstance(info_summary, bool | np.bool_):
            raise _err(f"info_summary = {info_summary!r}: must be True or False")
        hz = np.asarray(horizon, dtype=float).ravel()
        if hz.size < 1 or not np.all(np.isfinite(hz)) or np.any(hz < 0):
            raise _err(f"horizon = {horizon!r}: a non-empty list of look-ahead times >= 0 [s]")
        self.action_mode = action
        self.controller_name = controller
        self.weights = w
        self.action_repeat = action_repeat
        self.time_limit = None if time_limit is None else float(time_limit)
        self.residual_scale = float(residual_scale)
        self.max_tilt_d = float(max_tilt_d)
        self.lost_distance = float(lost_distance)
        self.render_mode = render_mode
        self.info_summary = bool(info_summary)
        self.knobs = MissionKnobs.make(**(self.task_knobs | dict(knobs or {})
                                          | {"controller": controller}))
        self.params = load_params(self.knobs.params)
        self.limits = ActionLimits(self.params)
        self._scale = self.limits.scale() * self.residual_scale
        self.horizons = hz
        self.layout = observation_layout(hz.size)
        self._off = np.array(self.layout.offsets, dtype=np.int64)
        self.randomize = self._parse_randomize(randomize or {})
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (self.layout.size,),
                                                np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (ACTIONS[action],), np.float32)
        # the loop position, scratch and last finite observation: rows of a
        # QuadmanipVectorEnv's arrays when this env is one of its (``attach``)
        self.attach(np.zeros(TRACK.size, dtype=np.int64), np.zeros(self.layout.size),
                    np.zeros(self.layout.size, dtype=np.float32), np.zeros(OBS_WORK))
        self._obs32 = np.zeros(self.layout.size, dtype=np.float32)
        self.weight_vector = np.array([w[k] for k in REWARD_TERMS])
        #: ``env_step``'s constants (``quadmanip.gym._step``; ``Tc`` set at reset).
        self.step_config = (0.0, action_repeat, self.lost_distance, hz, self._off,
                            self.weight_vector, *self.action_map(), action == "wrench")
        self.engine: Engine | None = None
        self.scenario: Scenario | None = None
        self._k_limit = 0
        self._draws: dict[str, Any] = {}
        self._controller: CompiledController | None = None
        self._entries: dict[Any, Any] = {}

    # ------------------------------------------------------------------ options
    def _parse_randomize(self, spec: Mapping[str, Any]) -> dict[str, _Dist]:
        base = random_mission(np.random.default_rng(0), self.knobs, params=self.params)
        out = {}
        for key, d in spec.items():
            try:
                dist = _dist(key, d)
                probe = dist.args[0] if dist.kind == "choice" else float(dist.args[0])
                _check_value(base, key, probe, f"randomize {key!r}")
            except SweepError as err:
                msg = str(err).replace("sweep.random.", "randomize ").replace("sweep key",
                                                                              "randomize key")
                raise InputError(msg) from None
            out[key] = dist
        return out

    def render(self) -> None:
        """Nothing to render (module docstring)."""
        return None

    # ------------------------------------------------------------------ episode
    def _build(self, rng: np.random.Generator) -> Engine:
        sc = random_mission(rng, self.knobs, name=f"{type(self).__name__} episode",
                            params=self.params)
        self._draws = {k: d.draw(rng) for k, d in self.randomize.items()}
        if self._draws:
            sc = apply_values(sc, self._draws, "randomize")
        self.scenario = sc
        ctrl = self._controller_for(sc)
        eng = self.engine
        if eng is None:
            # the log only for the episode's summary (Engine's log=False: nothing kept)
            eng = Engine(sc, controller=ctrl, log=self.info_summary)
        else:  # the last episode's engine refilled: no new log buffers (Engine.renew)
            eng.renew(sc, controller=ctrl)
        self.step_config = (eng.Tc,) + self.step_config[1:]
        n = eng.n_samples
        if self.time_limit is not None:
            n = min(n, int(math.floor(self.time_limit / eng.Tc + 1e-9)))
        self._k_limit = max(1, n)
        return eng

    def _controller_for(self, sc: Scenario) -> CompiledController:
        """The episode's controller: built once and reused (the engine resets its
        memory) unless randomisation may change the parameters; ~1 ms of a ~3 ms reset
        for FMRLC's tables (measured)."""
        if self._controller is not None and not self.randomize:
            return self._controller
        par, tc = sc.system_params(), sc.sim.control_period
        ctrl: CompiledController
        if self.action_mode == "residual":
            ctrl = residual_for(make_controller(sc.controller, par, tc, sc.controller_gains()))
        elif self.action_mode == "attitude":
            ctrl = SetpointController(par, tc)
        else:  # the engine's external kind, passed as the controller: prepare() then
            # skips building the scenario's own controller (unused here)
            ctrl = ExternalController(par, tc)
        self._controller = ctrl
        return ctrl

    def attach(self, track: np.ndarray, obs64: np.ndarray, last_obs: np.ndarray,
               work: np.ndarray) -> None:
        """Keep the loop position (``quadmanip.gym._step.TRACK``), the observation
        scratch, the last finite observation and the observation kernel's scratch
        (``OBS_WORK``) in these arrays (rows of a vector env's, so its compiled batch and
        this env's ``step`` share them)."""
        self._track, self._obs64, self._last_obs, self._work = track, obs64, last_obs, work

    def bundles(self) -> tuple[Any, ...]:
        """The engine's bundles in ``run_chunk``'s order."""
        e = self.engine
        assert e is not None
        return e.bundles()

    def sync_engine(self) -> Engine:
        """Write the loop position kept in the track row into the engine's attributes
        (the compiled step updates only the row) and return the engine."""
        eng = self.engine
        assert eng is not None
        tr = self._track
        eng.k, eng.status = int(tr[T_K]), int(tr[T_STATUS])
        eng._k_end, eng._var = int(tr[T_KEND]), int(tr[T_VAR])
        return eng

    def _observe(self) -> tuple[np.ndarray, float, float]:
        eng = self.engine
        assert eng is not None and eng.plan is not None
        ep, er = observe(eng._p_true, eng.x, eng.plan.breaks, eng.plan.coeffs, eng.t,
                         self.horizons, self._off, self._obs64, self._work)
        obs = self._obs64.astype(np.float32)
        if not np.all(np.isfinite(obs)):
            return self._last_obs.copy(), math.inf, math.inf
        self._last_obs[:] = obs
        return obs, ep, er

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start an episode on a new random mission (``seed`` seeds the generator)."""
        super().reset(seed=seed)
        if options:
            raise _err(f"reset(options=...): unknown option {next(iter(options))!r} (the "
                       "environment takes its options at gymnasium.make)")
        self.engine = self._build(self.np_random)
        tr = self._track
        tr[T_K], tr[T_LIMIT], tr[T_STATUS], tr[T_KEND], tr[T_VAR] = (
            0, self._k_limit, STATUS_OK, -1, -1)
        obs, ep, er = self._observe()
        return obs, {"t": 0.0, "ee_pos_err": ep, "ee_rot_err": er, "status": "ok",
                     "randomized": dict(self._draws)}

    def action_map(self) -> tuple[np.ndarray, np.ndarray]:
        """``(offset, gain)`` (m,) of the action mode: the input is ``offset + gain * a``
        for the clipped normalised action ``a`` (class docstring; applied in the
        compiled step, ``quadmanip.gym._step.env_step``)."""
        lim = self.limits
        t0, t1 = lim.thrust
        half = 0.5 * (t1 - t0)
        if self.action_mode == "residual":
            return np.zeros(NU), self._scale.copy()
        if self.action_mode == "wrench":
            return (np.array([t0 + half, 0, 0, 0, 0, 0], dtype=float),
                    np.concatenate([[half], lim.torque, lim.joint_torque]))
        lo, hi = lim.joints[:, 0], lim.joints[:, 1]
        return (np.concatenate([[t0 + half, 0.0, 0.0, 0.0], 0.5 * (lo + hi)]),
                np.concatenate([[half, self.max_tilt_d, self.max_tilt_d, math.pi],
                                0.5 * (hi - lo)]))

    def _entry(self) -> Any:
        """``env_step``'s compiled entry for this engine's kinds and bundle types."""
        eng = self.engine
        assert eng is not None
        key = (eng._kinds, eng._sense is None)
        fn = self._entries.get(key)
        if fn is None:
            fn = specialised(env_step, eng._kinds, self.bundles(), self._obs64[:6],
                             self._track, self.step_config, self._obs64, self._obs32,
                             self._last_obs, self._work)
            self._entries[key] = fn
        return fn

    def summary(self, status: str) -> dict[str, Any]:
        """The episode's summary figures for ``info`` (:class:`QuadmanipEnv`)."""
        summ = self.sync_engine().result().summary()
        for k in ("wall_time_s", "realtime_factor"):  # not reproducible
            summ.pop(k, None)
        summ["status"] = status if status == LOST else summ.get("status")
        return summ

    def check_action(self, action: Any) -> np.ndarray:
        """The action as float64 clipped to ``[-1, 1]``; :class:`InputError` naming a
        wrong shape or a non-finite entry."""
        a = np.asarray(action, dtype=np.float64)
        n = self.action_space.shape[0]  # type: ignore[index]
        if a.shape != (n,):
            raise _err(f"action: shape {a.shape}, expected ({n},) for action = "
                       f"{self.action_mode!r}")
        if not np.all(np.isfinite(a)):
            i = int(np.flatnonzero(~np.isfinite(a))[0])
            raise _err(f"action[{i}] = {a[i]}: must be finite (normalised to [-1, 1])")
        return np.clip(a, -1.0, 1.0)

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Hold ``action`` for ``action_repeat`` control samples."""
        eng = self.engine
        if eng is None:
            raise _err("step() before reset()")
        a = self.check_action(action)
        pk, rk, ck = eng._kinds
        reward, ep, er, flags = self._entry()(
            pk, rk, ck, self.bundles(), a, self._track, self.step_config, self._obs64,
            self._obs32, self._last_obs, self._work)
        tr = self._track
        self.sync_engine()  # ~1 us; the vector env syncs only at episode ends
        terminated, truncated = bool(flags & F_TERM), bool(flags & F_TRUNC)
        code = int(tr[T_STATUS])
        st = (LOST if flags & F_LOST else "ok" if code == STATUS_OK
              else STATUS_TEXT.get(code, str(code)))
        info: dict[str, Any] = {"t": eng.t, "ee_pos_err": ep,
                                "ee_rot_err": er, "status": st}
        if (terminated or truncated) and self.info_summary:
            info["summary"] = self.summary(st)
        return self._obs32.copy(), reward, terminated, truncated, info


class EEReachEnv(QuadmanipEnv):
    """Reach and hold one end-effector pose (``quadmanip/EEReach-v0``).

    One target 0-3 m away horizontally, end effector at 0.5-5 m altitude, a 3-6 s
    hold after arrival, no payload.  Options, observation and actions:
    :class:`QuadmanipEnv`.
    """

    task_knobs: ClassVar[dict[str, Any]] = {
        "targets": (1, 1), "payloads": (0, 0), "distance": (0.0, 3.0),
        "altitude": (0.5, 5.0), "hold": (3.0, 6.0)}


class EEPickPlaceEnv(QuadmanipEnv):
    """Carry a payload through a pick and a place (``quadmanip/EEPickPlace-v0``).

    Two targets 0-5 m apart horizontally: the payload (0.05-0.25 kg, not in the
    observation: unknown to the policy) is picked in the first hold and placed in
    the second.  Options, observation and actions: :class:`QuadmanipEnv`.
    """

    task_knobs: ClassVar[dict[str, Any]] = {
        "targets": (2, 2), "payloads": (1, 1), "distance": (0.0, 5.0),
        "altitude": (0.5, 5.0)}
