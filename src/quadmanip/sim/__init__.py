"""The simulator: it wires trajectory, control, allocation and dynamics in one compiled loop.

>>> from quadmanip.sim import default_scenario, simulate
>>> result = simulate(default_scenario())            # doctest: +SKIP
>>> result.status, result.summary()["stable"]        # doctest: +SKIP
('completed', True)

The order of the stages within a sample is documented in
:mod:`quadmanip.sim._loop`.  The run is split into chunks of about one simulated
second so a progress callback can report; chunks continue exactly where the last
stopped (the loop's memory lives in arrays).

A diverging run stops with the time and the variable named in
:attr:`SimResult.message` and keeps everything computed up to the last good sample.

``estimator = "dcm"`` flies every controller on the estimate from the simulated
sensors (:mod:`quadmanip.sim.sensing`); ``rig = "roll" | "pitch" | "yaw"`` runs a
test rig instead of a mission (:mod:`quadmanip.sim.rig`, ``docs/rigs.md``).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..allocation import ROTOR_MODELS, OmegaMixer
from ..control import CompiledController, make_controller
from ..params import SystemParams
from ..params.layout import params_array
from ..signals import STATUS_OK
from ..state import NX
from ..trajectory import PiecewiseQuintic, PoseTarget, mission_plan
from . import _loop
from .columns import CSV_COLUMNS, LOG_COLUMNS, N_LOG
from .result import SimResult, _diverged
from .scenario import (
    BUILTIN_SCENARIOS,
    Scenario,
    ScenarioError,
    default_scenario,
    load_scenario,
)
from .sensing import Sensing, build_sensing
from .summary import EventWindow, HoldWindow

__all__ = [
    "BUILTIN_SCENARIOS",
    "CSV_COLUMNS",
    "LOG_COLUMNS",
    "Scenario",
    "ScenarioError",
    "Sensing",
    "SimResult",
    "default_scenario",
    "load_scenario",
    "prepare",
    "simulate",
]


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


def simulate(scenario: Scenario | None = None, *, controller: CompiledController | None = None,
             progress: Callable[[float], None] | None = None) -> SimResult:
    """Fly ``scenario`` (default: the thesis mission) and return the :class:`SimResult`.

    Parameters
    ----------
    scenario : Scenario, optional
        Default :func:`default_scenario`.
    controller : CompiledController, optional
        A ready controller (its ``dt`` must equal the scenario's control period);
        default: the scenario's ``controller`` with its ``gains``.
    progress : callable, optional
        Called with the completed fraction after every chunk (~1 simulated second).
    """
    sc = scenario if scenario is not None else default_scenario()
    if sc.is_rig:
        if controller is not None:
            raise ScenarioError("a rig scenario flies the attitude FBL PID: no controller "
                                "argument")
        from .rig import simulate_rig

        return simulate_rig(sc, progress=progress)
    prep = prepare(sc, controller)
    ctrl = prep.controller
    ctrl.reset()
    sim = sc.sim
    Tc = sim.control_period
    n_samples = int(np.floor(sc.duration / Tc + 1e-9)) + 1  # samples at k Tc <= duration
    log = np.full((n_samples, N_LOG), np.nan)
    x = prep.x0.copy()
    assert x.shape == (NX,)
    mem = np.zeros(_loop.S_SIZE)
    # the inputs "held before t = 0" (the accelerometer's first reading): the thrust that
    # carries the initial weight, as in the hover the thesis mission starts from
    mem[_loop.S_U] = (prep.params.total_mass * prep.params.environment.g
                      / max(0.1, np.cos(x[3]) * np.cos(x[4])))
    omega_r = np.zeros(4)
    est_on = sc.estimator == "dcm"
    sensing = build_sensing(sc.sensors.suite(), sc.sensors.seed, sc.duration, sim.step,
                            sc.nav_gains(), enabled=est_on, disabled=sc.sensors.disabled,
                            preflight=sc.sensors.preflight, x0=x)
    p_true = params_array(prep.params)
    # a true-state run passes None: the loop's sensing branches are pruned at compile time
    sense_args = ((sensing.spec, sensing.state, sensing.noise, sensing.rec, sensing.nav_gains)
                  if est_on else (None,) * 5)
    mixer = OmegaMixer(prep.params)
    guard = np.array([sim.max_tilt, sim.max_position, sim.max_speed, sim.max_rate])
    chunk = max(1, int(round(1.0 / Tc)))
    status, k_end, var = STATUS_OK, n_samples - 1, -1
    wall = 0.0
    k = 0
    while k < n_samples:
        k1 = min(n_samples, k + chunk)
        t0 = time.perf_counter()
        status, k_end, var = _loop.run_chunk(
            k, k1, x, mem, ctrl.cstate, omega_r, p_true, ctrl.p_nom,
            ROTOR_MODELS[sim.rotor_model], mixer._Einv, mixer._G_pwm_inv, mixer._A_pwm,
            ctrl.kind, ctrl.cparams, prep.plan.breaks, prep.plan.coeffs, prep.ev_t, prep.ev_m,
            Tc, sim.substeps, guard, *sense_args, log)
        wall += time.perf_counter() - t0
        if progress is not None:
            progress(min(1.0, k1 / n_samples))
        if status != STATUS_OK:
            break
        k = k1
    sens = sensing if est_on else None
    if status == STATUS_OK:
        return SimResult("completed", "", log, sc, prep.params, prep.plan, wall, prep.events,
                         prep.holds, sens)
    return _diverged(status, k_end, var, x, Tc, log, sc, prep.params, prep.plan, wall,
                     prep.events, prep.holds, sens)
