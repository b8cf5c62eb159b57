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

import json
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np

from ..allocation import ROTOR_MODELS, OmegaMixer
from ..control import CompiledController, make_controller
from ..params import SystemParams
from ..params.layout import params_array
from ..state import NX, Q_NAMES, V_NAMES
from ..trajectory import PiecewiseQuintic, PoseTarget, mission_plan
from . import _loop
from .columns import COL, CSV_COLUMNS, LOG_COLUMNS, N_LOG
from .envelope import Envelope, lost_radius
from .scenario import (
    BUILTIN_SCENARIOS,
    Scenario,
    ScenarioError,
    default_scenario,
    load_scenario,
)
from .sensing import Sensing, build_sensing
from .summary import EventWindow, HoldWindow, summarize, summarize_rig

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

_STATUS_TEXT = {
    _loop.ST_NONFINITE: "state is not finite",
    _loop.ST_TILT: "attitude beyond the guard |phi|, |theta| <= max_tilt",
    _loop.ST_POSITION: "position beyond the guard max_position",
    _loop.ST_SPEED: "speed beyond the guard max_speed",
    _loop.ST_RATE: "rate beyond the guard max_rate",
    _loop.ST_COMMAND: "controller output is not finite",
}
_X_NAMES = Q_NAMES + V_NAMES
_CMD_NAMES = ("T", "tau1", "tau2", "tau3", "tau_j1", "tau_j2", "phi_d", "theta_d")


@dataclass
class SimResult:
    """Outcome of a run: status, the logged time series and the run's context.

    Attributes
    ----------
    status : {"completed", "diverged", "lost"}
    message : str
        Empty when completed; otherwise the time and the variable that stopped it (or,
        for ``"lost"``, the time, the envelope and the loops at their output bound:
        :mod:`quadmanip.sim.envelope`).
    log : numpy.ndarray (n, N_LOG)
        One row per control sample, columns :data:`LOG_COLUMNS`.
    scenario : Scenario
    params : SystemParams
    plan : PiecewiseQuintic or None
        The mission's reference (None for a rig).
    wall_time : float
        Seconds spent in the compiled loop.
    sensing : Sensing or None
        The sensors and estimator of an ``estimator = "dcm"`` run (readings
        recorded: :meth:`sensor_streams`), else None.
    """

    status: Literal["completed", "diverged", "lost"]
    message: str
    log: np.ndarray
    scenario: Scenario
    params: SystemParams
    plan: PiecewiseQuintic | None
    wall_time: float
    events: list[EventWindow] = field(default_factory=list)
    holds: list[HoldWindow] = field(default_factory=list)
    sensing: Sensing | None = None

    def sensor_streams(self) -> Any:
        """The sensor readings of the run (:class:`~quadmanip.sensors.SensorStreams`);
        raises ``ValueError`` for a run without sensors."""
        if self.sensing is None:
            raise ValueError("this run had no sensors (estimator = \"none\")")
        return self.sensing.streams()

    @property
    def t(self) -> np.ndarray:
        """Sample times [s]."""
        return self.log[:, COL["t"]]

    def __getitem__(self, name: str) -> np.ndarray:
        """Column ``name`` of the log (see :data:`LOG_COLUMNS`)."""
        try:
            return self.log[:, COL[name]]
        except KeyError:
            raise KeyError(f"no column {name!r}; columns: {', '.join(LOG_COLUMNS)}") from None

    @property
    def columns(self) -> dict[str, np.ndarray]:
        """All columns by name."""
        return {n: self.log[:, i] for i, n in enumerate(LOG_COLUMNS)}

    @property
    def stable(self) -> bool:
        """True when the run reached its end without tripping the guard."""
        return self.status == "completed"

    def summary(self) -> dict[str, Any]:
        """Figures of merit (:func:`quadmanip.sim.summary.summarize`, or
        :func:`~quadmanip.sim.summary.summarize_rig` for a rig)."""
        sc = self.scenario
        if sc.is_rig:
            out = summarize_rig(
                self.columns, rig=sc.rig, setpoints=[(p.t, p.angle) for p in sc.setpoint],
                band_settle=sc.rig_setup.band_settle, control_period=sc.sim.control_period,
                status=self.status, message=self.message, wall_time=self.wall_time,
                duration=sc.duration)
            out.update(self._context())
            return out
        arm = self.params.arm
        out = summarize(
            self.columns, control_period=self.scenario.sim.control_period, events=self.events,
            holds=self.holds, joint_limits=((arm.theta1_min, arm.theta1_max),
                                            (arm.theta2_min, arm.theta2_max)),
            status=self.status, message=self.message, wall_time=self.wall_time,
            duration=self.scenario.duration)
        from ..control.authority import output_bound_times

        out["output_bound_s"] = output_bound_times(self.columns, self.params,
                                                   self.scenario.sim.control_period)
        out.update(self._context())
        return out

    def _context(self) -> dict[str, Any]:
        sc = self.scenario
        out: dict[str, Any] = {
            "scenario": sc.name, "controller": sc.controller, "rig": sc.rig,
            "rotor_model": sc.sim.rotor_model, "control_period_s": sc.sim.control_period,
            "step_s": sc.sim.step, "estimator": sc.estimator}
        if self.sensing is not None:
            out["sensor_seed"] = sc.sensors.seed
            out["sensor_readings"] = self.sensing.counts()
        return out

    def to_csv(self, path: str | Path) -> None:
        """Write ``timeseries.csv``: exactly :data:`CSV_COLUMNS`, one row per sample."""
        idx = [COL[c] for c in CSV_COLUMNS]
        np.savetxt(path, self.log[:, idx], delimiter=",", header=",".join(CSV_COLUMNS),
                   comments="", fmt="%.10g")

    def write(self, out_dir: str | Path, plots: bool = True) -> list[Path]:
        """Write ``timeseries.csv``, ``summary.json`` and (optionally) the figures."""
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        written = [out / "timeseries.csv", out / "summary.json"]
        self.to_csv(written[0])
        written[1].write_text(json.dumps(self.summary(), indent=2, allow_nan=True) + "\n")
        if plots:
            from .plots import plot_result

            written += plot_result(self, out)
        return written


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
    status, k_end, var = _loop.ST_OK, n_samples - 1, -1
    wall = 0.0
    k = 0
    envelope = Envelope(lost_radius(sim.lost_radius, sc.estimator), sim.lost_time, Tc,
                        prep.params)
    verdict = None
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
        if status != _loop.ST_OK:
            break
        verdict = envelope.update(log, k, k1)
        if verdict is not None:
            break
        k = k1
    sens = sensing if est_on else None
    if verdict is not None:
        return SimResult("lost", verdict.message, log[:verdict.k + 1].copy(), sc, prep.params,
                         prep.plan, wall, prep.events, prep.holds, sens)
    if status == _loop.ST_OK:
        return SimResult("completed", "", log, sc, prep.params, prep.plan, wall, prep.events,
                         prep.holds, sens)
    return _diverged(status, k_end, var, x, Tc, log, sc, prep.params, prep.plan, wall,
                     prep.events, prep.holds, sens)


def _diverged(status: int, k_end: int, var: int, x: np.ndarray, Tc: float, log: np.ndarray,
              sc: Scenario, params: SystemParams, plan: PiecewiseQuintic | None, wall: float,
              events: list[EventWindow], holds: list[HoldWindow],
              sensing: Sensing | None) -> SimResult:
    t_fail = (k_end + 1) * Tc
    if status == _loop.ST_COMMAND:
        what = f"{_STATUS_TEXT[status]} ({_CMD_NAMES[var]})"
        n_keep = k_end
        t_fail = k_end * Tc
    else:
        what = f"{_STATUS_TEXT[status]}: {_X_NAMES[var]} = {x[var]:.6g}"
        n_keep = k_end + 1
    msg = f"diverged at t = {t_fail:.4f} s: {what}"
    return SimResult("diverged", msg, log[:n_keep].copy(), sc, params, plan, wall, events,
                     holds, sensing)
