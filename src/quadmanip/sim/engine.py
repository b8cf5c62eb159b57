"""The one Python driver of the compiled loop (:mod:`quadmanip.sim._loop`).

:class:`Engine` builds one vehicle's bundles from a scenario -- a mission (plant
``"arm"``, reference ``"plan"``, the scenario's controller) or a test rig (plant
``"pivot"``, reference ``"steps"``, controller ``"attitude"``) -- and advances the
loop in chunks (:meth:`Engine.advance`, ~1 simulated second each so a progress
callback can report), or one control sample at a time with a command from outside
(:meth:`Engine.step` with ``external=True``: the ``"external"`` controller kind).
Chunks continue exactly where the last stopped (the loop's memory lives in the
bundles).  :func:`quadmanip.sim.simulate` is ``Engine(scenario).run()``.
``docs/engine.md`` describes the loop, the bundles and the kinds.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.lib.stride_tricks import as_strided

from .._specialise import specialised
from ..allocation import ROTOR_MODELS, OmegaMixer
from ..control import CompiledController, make_controller
from ..control.attitude import AttitudeController
from ..control.external import ExternalController
from ..estimation.registry import estimator_kind
from ..params import SystemParams
from ..params.layout import params_array
from ..sensors.table import SENSOR_ORDER
from ..signals import (
    C_SIZE,
    G_POS,
    G_RATE,
    G_SIZE,
    G_SPEED,
    G_TILT,
    LM_SIZE,
    LM_U,
    NRA,
    STATUS_OK,
)
from ..state import IPHI, ITHETA, IZ, NX, UT
from ..trajectory import PiecewiseQuintic, PoseTarget, mission_plan
from . import _loop
from ._log import (
    F_SIZE,
    S_PAYLOAD,
    S_SIZE,
    STORED_ONLY,
    assemble,
    ee_position_error,
    full_table,
)
from ._sensing import S_ACCEL
from .columns import COL
from .envelope import Envelope, lost_radius
from .plants import PLANT_KINDS, ground_floor, plant_constants, plant_id
from .references import reference_id
from .result import SimResult, divergence, mission_result
from .rig import RIG_AXES, rig_gains
from .scenario import Scenario, ScenarioError, default_scenario
from .sensing import build_sensing
from .summary import EventWindow, HoldWindow

__all__ = ["Engine", "prepare"]

#: The sensors the log counts, in the order of its count columns (all but the
#: accelerometer, read with the gyro: ``sim._log``).
COUNTED_SENSORS: tuple[str, ...] = tuple(n for i, n in enumerate(SENSOR_ORDER) if i != S_ACCEL)


@dataclass
class _Prepared:
    scenario: Scenario
    params: SystemParams
    plan: PiecewiseQuintic
    controller: CompiledController
    events: list[EventWindow]
    holds: list[HoldWindow]
    ev_t: np.ndarray
    ev_m: np.ndarray
    x0: np.ndarray


def prepare(scenario: Scenario, controller: CompiledController | None = None) -> _Prepared:
    """Validate everything a run needs (parameters, IK of every target, gains) before it
    starts; raises :class:`~quadmanip.errors.InputError` naming what is wrong."""
    params = scenario.system_params()
    targets = [PoseTarget(t_arrive=tg.t_arrive, position=tg.position,
                          orientation=tg.orientation, t_start=tg.t_start)
               for tg in scenario.target]
    x0 = np.concatenate([np.asarray(scenario.initial.q, float),
                         np.asarray(scenario.initial.v, float)])
    plan, _ = mission_plan(params, x0[:8], targets)
    ctrl = controller if controller is not None else make_controller(
        scenario.controller, params, scenario.sim.control_period, scenario.controller_gains())
    if abs(ctrl.dt - scenario.sim.control_period) > 1e-12:
        raise ScenarioError(f"controller dt = {ctrl.dt} s differs from sim.control_period = "
                            f"{scenario.sim.control_period} s")
    events: list[EventWindow] = []
    for pl in scenario.payload:
        events.append(EventWindow("pick", pl.pick, pl.mass))
        if pl.place is not None:
            events.append(EventWindow("place", pl.place, pl.mass))
    ev_t = np.array([e.t for e in events], dtype=float)
    ev_m = np.array([e.mass if e.kind == "pick" else 0.0 for e in events], dtype=float)
    holds: list[HoldWindow] = []
    starts = [tg.t_start for tg in scenario.target[1:]] + [None]
    for i, tg in enumerate(scenario.target):
        nxt = starts[i]
        t1 = scenario.duration if (i == len(scenario.target) - 1) else (
            nxt if nxt is not None else tg.t_arrive)
        if t1 > tg.t_arrive:
            holds.append(HoldWindow(i, tg.t_arrive, t1))
    return _Prepared(scenario, params, plan, ctrl, events, holds, ev_t, ev_m, x0)


def _guard_limits(sc: Scenario) -> np.ndarray:
    g = np.empty(G_SIZE)
    g[G_TILT], g[G_POS], g[G_SPEED], g[G_RATE] = (sc.sim.max_tilt, sc.sim.max_position,
                                                  sc.sim.max_speed, sc.sim.max_rate)
    return g


class Engine:
    """One vehicle's simulation: its bundles, the loop's position, and the driver.

    Parameters
    ----------
    scenario : Scenario, optional
        Default :func:`~quadmanip.sim.default_scenario`.
    controller : CompiledController, optional
        A ready controller for a mission (its ``dt`` must equal the control period);
        default: the scenario's ``controller`` with its ``gains``.
    external : bool
        Fly the ``"external"`` controller kind: :meth:`step` takes the command.
    log : bool
        Keep the log (default).  False: the loop's log rows all go into one row, so
        :meth:`result`, :meth:`log_columns` and the lost stop of :meth:`advance` are
        refused; what a run that reads only the state needs (the gym without episode
        summaries).

    Attributes
    ----------
    k : int
        The next control sample to run (``t = k Tc``).
    n_samples : int
        Samples of the scenario (``k Tc <= duration``).
    status : int
        :data:`quadmanip.signals.STATUS_OK` while running.
    """

    def __init__(self, scenario: Scenario | None = None, *,
                 controller: CompiledController | None = None, external: bool = False,
                 log: bool = True) -> None:
        self._setup(scenario, controller, external, log, None)

    def renew(self, scenario: Scenario | None = None, *,
              controller: CompiledController | None = None) -> None:
        """Start over on ``scenario``: the engine ``Engine(scenario, controller=...)``
        with this one's ``external`` and ``log`` would be, in this one's arrays where
        they fit (and with its cached entry point when the kinds are the same).

        Reused: the log buffers when the new run fits (their rows are not cleared:
        every reader of the log -- :meth:`result`, :meth:`log_columns`, the envelope of
        :meth:`advance` -- reads only the rows the loop has written in this run, so the
        result equals a new engine's, ``tests/gym/test_renew.py``) and, for a
        true-state run, the arrays of the bundles the engine owns (state, loop memory,
        guard limits, plant constants, events, reference: refilled in place when the
        shape is the same) and those it shares (the parameter vector and the mixer's
        matrices: kept when the values are equal, never written).  So :meth:`bundles`
        holds the same arrays as before whenever the shapes and shared values are the
        same, and a caller holding them (the gym's vector env: a typed list of every
        env's bundles, whose update was ~50-90 us per reset) has nothing to update.
        What it saves: a new engine allocates and NaN-fills its log (~2.6 MB for a
        9 s mission; page faults and the fill were ~0.4 ms of a ~1.3 ms gym reset,
        measured).  A scenario that fails validation leaves the engine unusable.
        """
        entry, kinds, old = self._entry, self._kinds, self.bundles()
        self._setup(scenario, controller, self._external, self._log_on,
                    (self._full_buf, self._stored_buf, self._full, self._stored))
        if self._kinds == kinds and (self._sense is None) == (old[3] is None):
            self._entry = entry  # the same bundle types: the same entry point
        if self._sense is None and old[3] is None:
            self._keep_arrays(old)

    def _keep_arrays(self, old: tuple[Any, ...]) -> None:
        """:meth:`renew`'s reuse of the previous bundles' arrays ``old``."""
        p, pc, x = self._plant
        op, opc, ox = old[1]
        private = self._private if hasattr(self, "_private") else []
        self._private = []
        self._plant = (self._reuse(op, p, False, private), self._reuse(opc, pc, True, private),
                       self._reuse(ox, x, True, private))
        self._p_true, _, self.x = self._plant
        if len(old[2]) == len(self._events):
            self._events = tuple(self._reuse(o, n, True, private)
                                 for o, n in zip(old[2], self._events, strict=True))
        if len(old[4]) == len(self._reference):
            self._reference = tuple(self._reuse(o, n, True, private)
                                    for o, n in zip(old[4], self._reference, strict=True))
        model, *mix = self._alloc
        self._alloc = (model, *(self._reuse(o, n, False, private)
                                for o, n in zip(old[6][1:], mix, strict=True)))
        self._guard = self._reuse(old[7], self._guard, True, private)
        self.mem = self._reuse(old[8], self.mem, True, private)

    def _reuse(self, old: Any, new: np.ndarray, write: bool, private: list[np.ndarray]
               ) -> np.ndarray:
        """``old`` in place of ``new`` when they have the same shape and dtype: refilled
        with ``new`` (``write``: an array the engine owns) or kept when equal (an array
        it may share, such as the cached parameter vector: never written); else ``new``.

        A frozen ``new`` (the plan's arrays: the loop is compiled for read-only ones, and
        a result of the last run may hold the last plan) is refilled into a frozen
        private copy (``private``: the last renew's), made at the first renew."""
        if not (isinstance(old, np.ndarray) and old.shape == new.shape
                and old.dtype == new.dtype) or old is new:
            return new
        if not write:
            return old if np.array_equal(old, new) else new
        if old.flags.writeable:
            old[...] = new
            return old
        if any(old is q for q in private):
            old.flags.writeable = True
            old[...] = new
        else:
            old = new.copy()
        old.flags.writeable = False
        self._private.append(old)
        return old

    def _setup(self, scenario: Scenario | None, controller: CompiledController | None,
               external: bool, log: bool,
               buffers: tuple[np.ndarray, ...] | None) -> None:
        """Build everything of :meth:`__init__`; ``buffers`` a previous run's log
        buffers and log arrays, reused when large enough (:meth:`renew`)."""
        self._t_start = time.perf_counter()
        self._external = external
        self._log_on = log
        sc = scenario if scenario is not None else default_scenario()
        self.scenario = sc
        sim = sc.sim
        Tc = sim.control_period
        self.Tc = Tc
        self.n_samples = int(np.floor(sc.duration / Tc + 1e-9)) + 1  # k Tc <= duration
        self.plan: PiecewiseQuintic | None = None
        self.events: list[EventWindow] = []
        self.holds: list[HoldWindow] = []
        if sc.is_rig:
            if controller is not None:
                raise ScenarioError("a rig scenario flies the attitude FBL PID: no controller "
                                    "argument")
            params = sc.system_params()
            axis = RIG_AXES[sc.rig]
            body = params.body
            setup = sc.rig_setup
            thrust = setup.thrust if setup.thrust is not None else body.m * params.environment.g
            # only the free axis's loop acts (the thesis tests one controller per rig)
            ctrl: CompiledController = AttitudeController(
                params, Tc, rig_gains(sc), thrust, tuple(i == axis for i in range(NRA)))
            x0 = np.zeros(NX)
            x0[IZ] = setup.height
            x0[IPHI + axis] = setup.initial_angle
            pk = plant_id("pivot")
            pc = plant_constants(axis, (body.Ix, body.Iy, body.Iz)[axis], setup.damping)
            rk = reference_id("steps")
            sp_t = np.array([s.t for s in sc.setpoint], dtype=float)
            sp_att = np.zeros((len(sc.setpoint), NRA))
            sp_att[:, axis] = [s.angle for s in sc.setpoint]
            self._reference: tuple[Any, ...] = (sp_t, sp_att)
            ev = (np.zeros(0), np.zeros(0))
        else:
            prep = prepare(sc, controller)
            params, ctrl, x0 = prep.params, prep.controller, prep.x0.copy()
            self.plan, self.events, self.holds = prep.plan, prep.events, prep.holds
            pk = plant_id("arm")
            pc = plant_constants(z_floor=ground_floor(params, x0, sc.sim.ground,
                                                      sc.sim.ground_clearance))
            rk = reference_id("plan")
            self._reference = (prep.plan.breaks, prep.plan.coeffs)
            ev = (prep.ev_t, prep.ev_m)
        if external:
            ctrl = ExternalController(params, Tc)
        ctrl.reset()
        self.params = params
        self.controller = ctrl
        self._kinds = (pk, rk, ctrl.kind)
        self._has_arm = PLANT_KINDS[pk].has_arm
        x = x0
        assert x.shape == (NX,)
        self.x = x
        p_true = params_array(params)
        self._p_true = p_true
        self._plant = (p_true, pc, x)
        self._events = ev
        mem = np.zeros(LM_SIZE)
        # the inputs "held before t = 0" (the accelerometer's first reading): the thrust
        # that carries the initial weight, as in the hover the thesis mission starts from
        if self._has_arm:
            mem[LM_U + UT] = (params.total_mass * params.environment.g
                              / max(0.1, np.cos(x[IPHI]) * np.cos(x[ITHETA])))
        self.mem = mem
        est_on = estimator_kind(sc.estimator).uses_sensors
        # a true-state run passes None: the loop's sensing branches are pruned at compile;
        # its sensing arrays are not built at all (build_sensing with enabled=False only
        # made empty ones that were dropped: ~0.35 ms of a ~1.3 ms gym reset, measured)
        self.sensing = None
        self._sense = None
        if est_on:
            sensing = build_sensing(sc.sensors.suite(), sc.sensors.seed, sc.duration,
                                    sim.step, sc.nav_gains(), enabled=True,
                                    disabled=sc.sensors.disabled,
                                    preflight=sc.sensors.preflight, x0=x)
            self.sensing = sensing
            self._sense = (sensing.spec, sensing.state, sensing.noise, sensing.rec,
                           sensing.nav_gains)
        mixer = OmegaMixer(params)
        self._alloc = (ROTOR_MODELS[sim.rotor_model], mixer._Einv, mixer._G_pwm_inv,
                       mixer._A_pwm)
        self._ctrl = (ctrl.cparams, ctrl.cstate, ctrl.p_nom)
        self._guard = _guard_limits(sc)
        self._clock = (Tc, sim.substeps)
        self.every = int(getattr(sim, "log_every", 1))
        n_st = -(-self.n_samples // self.every)
        if not log:
            # no log: every sample's row is written into the same one row (stride 0),
            # so the loop runs unchanged and its log writes stay in the cache; nothing
            # can be read back (result() refuses).  A gym episode without a summary
            # needs no log (docs/gym.md: what it saves).  A renewed engine keeps its
            # rows when they are as many (the shape is only for bounds checks)
            if (buffers is not None and buffers[2].strides[0] == 0
                    and buffers[2].shape[0] >= self.n_samples and buffers[3].shape[0] >= n_st):
                full_buf, stored_buf, self._full, self._stored = buffers
            else:
                full_buf = np.full((1, F_SIZE), np.nan)
                stored_buf = np.full((1, S_SIZE), np.nan)
                self._full = as_strided(full_buf, (self.n_samples, F_SIZE), (0, 8))
                self._stored = as_strided(stored_buf, (n_st, S_SIZE), (0, 8))
        elif (buffers is not None and buffers[0].shape[0] >= self.n_samples
              and buffers[1].shape[0] >= n_st and buffers[0].strides[0] != 0):
            # a renewed engine's log: the whole buffers (the readers slice the rows run)
            full_buf, stored_buf = buffers[:2]
            self._full, self._stored = full_buf, stored_buf
        else:
            full_buf = self._full = np.full((self.n_samples, F_SIZE), np.nan)
            stored_buf = self._stored = np.full((n_st, S_SIZE), np.nan)
        self._full_buf, self._stored_buf = full_buf, stored_buf
        self._log = (self._full, self._stored, self.every)
        self.k = 0
        self._entry: Callable[..., tuple[int, int, int]] | None = None
        self.status = STATUS_OK
        self._k_end = -1
        self._var = -1
        # the in-loop envelope guard of run() (missions only; the rigs have no EE)
        self._envelope = (Envelope(lost_radius(sc.sim.lost_radius, sc.estimator),
                                   sc.sim.lost_time, Tc, params)
                          if self._has_arm and not sc.is_rig else None)
        self._env_k = 0  # samples checked by the guard so far
        self.lost_stop = False

    @property
    def t(self) -> float:
        """Time of the next sample [s]."""
        return self.k * self.Tc

    @property
    def done(self) -> bool:
        """True when the scenario's end is reached or the loop stopped."""
        return self.k >= self.n_samples or self.status != STATUS_OK or self.lost_stop

    def advance(self, n: int | None = None, *, chunk: int | None = None,
                progress: Callable[[float], None] | None = None,
                stop_when_lost: bool = False) -> int:
        """Run ``n`` control samples (default: to the end) in chunks of ``chunk``
        samples (default ~1 simulated second); returns the status.  With
        ``stop_when_lost`` the envelope (:mod:`quadmanip.sim.envelope`) is checked after
        every chunk and the run stops at the end of the chunk in which the vehicle is
        lost (:attr:`lost_stop` true; the result is the same as flying on)."""
        stop = self.n_samples if n is None else min(self.n_samples, self.k + int(n))
        chunk = chunk if chunk is not None else max(1, int(round(1.0 / self.Tc)))
        pk, rk, ck = self._kinds
        bundles = self.bundles()
        run = self._entry
        if run is None:
            # typing the bundles to find the entry point costs ~0.6 ms (numba.typeof of
            # nested tuples): 90 % of a one-sample step() in the HIL plant; their types
            # never change, so the entry point is looked up once per engine
            run = self._entry = specialised(_loop.run_chunk, self._kinds, self.k, self.k,
                                            *bundles)
        if stop_when_lost:
            self._need_log("advance(stop_when_lost=True)")
        env = self._envelope if stop_when_lost else None
        while self.k < stop and self.status == STATUS_OK and not self.lost_stop:
            k0 = self.k
            k1 = min(stop, k0 + chunk)
            status, k_end, var = run(pk, rk, ck, k0, k1, *bundles)
            self.finish(status, k_end, var, k1)
            if progress is not None:
                progress(min(1.0, k1 / self.n_samples))
            if status != STATUS_OK:
                break
            if env is not None:
                # the EE error of the samples not yet checked, as the log computes it
                k_env = self._env_k
                err = ee_position_error(self._full[k_env:k1], self._p_true)
                self._env_k = k1
                self.lost_stop = env.first_exit(err, k_env) is not None
        return self.status

    def _need_log(self, what: str) -> None:
        if not self._log_on:
            raise ValueError(f"{what}: this engine was built with log=False (no log kept)")

    def bundles(self) -> tuple[Any, ...]:
        """The vehicle's bundles in :func:`~quadmanip.sim._loop.run_chunk`'s order
        (clock, plant, events, sensing, reference, controller, alloc, guard, mem, log):
        live arrays, which the loop mutates."""
        return (self._clock, self._plant, self._events, self._sense, self._reference,
                self._ctrl, self._alloc, self._guard, self.mem, self._log)

    def finish(self, status: int, k_end: int, var: int, k1: int) -> None:
        """Record what a call of the loop over the bundles up to sample ``k1`` returned
        (:meth:`advance`, or a compiled batch over many engines)."""
        self.status, self._k_end, self._var = status, k_end, var
        if status == STATUS_OK:
            self.k = k1

    def step(self, command: np.ndarray | None = None) -> int:
        """One control sample; with ``external=True`` under ``command`` (C_SIZE,: the
        :data:`~quadmanip.signals.COMMAND` layout, or its first ``NU`` entries)."""
        if command is not None:
            if not isinstance(self.controller, ExternalController):
                raise ValueError("step(command): this engine was built without external=True")
            c = np.zeros(C_SIZE)
            cmd = np.asarray(command, dtype=float).ravel()
            c[:cmd.size] = cmd
            self.controller.set_command(c)
        return self.advance(1)

    def log_columns(self, k0: int = 0, k1: int | None = None) -> dict[str, np.ndarray]:
        """The log columns of samples ``k0 .. k1 - 1`` already run (default: to the
        current sample), at the full rate: what a live view draws while the run goes on.

        Every :data:`~quadmanip.sim.columns.LOG_COLUMNS` entry the full-rate log defines
        (time, state, desired configuration and end-effector pose, the errors,
        estimates, saturation flags) plus ``payload_mass``; the columns only the stored
        log holds (PWM, inputs, rotor speeds, sensor counts) are left out.  One pass of
        the post-run kernel over the rows asked for (~0.3 us per sample), so a viewer
        that asks for the new rows only pays for each sample once.
        """
        self._need_log("log_columns()")
        done = self.k if self.status == STATUS_OK else self._k_end
        k1 = done if k1 is None else min(int(k1), done)
        k0 = max(0, min(int(k0), k1))
        tab = full_table(self._full[k0:k1], self.Tc, self._p_true, self._has_arm)
        tab[:, COL["t"]] = np.arange(k0, k1) * self.Tc  # as the whole run's table has it
        out = {name: tab[:, c] for name, c in COL.items() if name not in STORED_ONLY}
        if self.every == 1:  # the payload carried: stored every sample only then
            out["payload_mass"] = self._stored[k0:k1, S_PAYLOAD].copy()
        return out

    def run(self, progress: Callable[[float], None] | None = None) -> SimResult:
        """Run to the end, or until the vehicle is lost, and return the result."""
        self.advance(progress=progress, stop_when_lost=True)
        return self.result()

    def result(self, post: tuple[Any, ...] | None = None, keep_log: bool = True) -> SimResult:
        """The :class:`SimResult` of the samples run so far (wall time: since the
        engine was built).  A mission's status, figures and log come from the compiled
        pass after the loop (:func:`quadmanip.sim.result.mission_result`: ``post``, its
        bundle when a batch ran the pass already; ``keep_log=False``, no log rows)."""
        self._need_log("result()")
        if self._has_arm and not self.scenario.is_rig:
            return mission_result(self, post, keep_log)
        sc = self.scenario
        if self.status == STATUS_OK:
            status, msg, n_keep = "completed", "", self.k
        else:
            msg, n_keep = divergence(self.status, self._k_end, self._var, self.x, self.Tc)
            status = "diverged"
        log, full = assemble(self._full[:n_keep], self._stored, self.every, self.Tc,
                             self._p_true, self._has_arm)
        wall = time.perf_counter() - self._t_start
        return SimResult(status, msg, log, sc, self.params, self.plan, wall,  # type: ignore[arg-type]
                         self.events, self.holds, self.sensing,
                         None if full is log else full, None)
