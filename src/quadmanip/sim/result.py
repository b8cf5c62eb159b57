"""The outcome of a simulation run (:class:`SimResult`), returned by
:func:`quadmanip.sim.simulate`."""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from ..control.authority import LOOPS, bound_times_dict, output_bound_limits
from ..params import SystemParams
from ..signals import C_NAMES, STATUS_COMMAND, STATUS_OK, STATUS_TEXT
from ..state import NU, Q_NAMES, V_NAMES
from ..trajectory import PiecewiseQuintic
from . import _post as P
from ._log import S_CMD, S_COUNTS, assemble
from .columns import COL, CSV_COLUMNS, LOG_COLUMNS, N_LOG
from .envelope import Envelope, LostVerdict, lost_cause, lost_radius
from .scenario import Scenario
from .sensing import Sensing
from .summary import EventWindow, HoldWindow, figures_dict, summarize, summarize_rig

if TYPE_CHECKING:
    from .engine import Engine

__all__ = ["SimResult", "mission_result", "post_bundle"]

_X_NAMES = Q_NAMES + V_NAMES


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
        One row per stored control sample (every ``[sim] log_every``-th; default
        every sample), columns :data:`LOG_COLUMNS`.
    scenario : Scenario
    params : SystemParams
    plan : PiecewiseQuintic or None
        The mission's reference (None for a rig).
    wall_time : float
        Seconds of the whole :func:`~quadmanip.sim.simulate` call (set-up, loop and
        post-processing).
    sensing : Sensing or None
        The sensors and estimator of an ``estimator = "dcm"`` run (readings
        recorded: :meth:`sensor_streams`), else None.
    full_log : numpy.ndarray or None
        With ``log_every > 1``: the full-rate table the summary reads (columns of
        :data:`LOG_COLUMNS`; those stored only every ``log_every``-th sample NaN);
        None when ``log`` is already full-rate.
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
    full_log: np.ndarray | None = None
    #: Readings per sensor up to the run's end when it ended before the loop did (a run
    #: judged lost: the readings of its kept samples, from the log's count columns);
    #: None: the sensing state's counts.
    sensor_counts: dict[str, int] | None = None
    #: A mission's figures (:data:`quadmanip.sim._post.FIGURES`, computed by the compiled
    #: pass after the loop) that :meth:`summary` reports; None: computed from the log.
    figures: np.ndarray | None = None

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
        if self.figures is not None and not sc.is_rig:
            every = int(getattr(sc.sim, "log_every", 1))
            fig = self.figures
            out = figures_dict(
                fig, control_period=sc.sim.control_period, events=self.events,
                holds=self.holds, status=self.status, message=self.message,
                wall_time=self.wall_time, duration=sc.duration)
            counts = fig[P.FG_BOUNDS:P.FG_BOUNDS + 2 * NU].reshape(NU, 2)
            # the commands are stored every log_every-th sample: each row stands for that many
            out["output_bound_s"] = bound_times_dict(counts, sc.sim.control_period * every)
            out.update(self._context())
            return out
        tab = self.log if self.full_log is None else self.full_log
        cols = {n: tab[:, i] for i, n in enumerate(LOG_COLUMNS)}
        if sc.is_rig:
            out = summarize_rig(
                cols, rig=sc.rig, setpoints=[(p.t, p.angle) for p in sc.setpoint],
                band_settle=sc.rig_setup.band_settle, control_period=sc.sim.control_period,
                status=self.status, message=self.message, wall_time=self.wall_time,
                duration=sc.duration)
            out.update(self._context())
            return out
        arm = self.params.arm
        out = summarize(
            cols, control_period=self.scenario.sim.control_period, events=self.events,
            holds=self.holds, joint_limits=((arm.theta1_min, arm.theta1_max),
                                            (arm.theta2_min, arm.theta2_max)),
            status=self.status, message=self.message, wall_time=self.wall_time,
            duration=self.scenario.duration)
        from ..control.authority import output_bound_times

        # the commands are stored every log_every-th sample: each row stands for that many
        every = int(getattr(self.scenario.sim, "log_every", 1))
        out["output_bound_s"] = output_bound_times(
            {n: self.log[:, i] for i, n in enumerate(LOG_COLUMNS)}, self.params,
            self.scenario.sim.control_period * every)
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
            out["sensor_readings"] = (self.sensor_counts if self.sensor_counts is not None
                                      else self.sensing.counts())
        return out

    def to_csv(self, path: str | Path) -> None:
        """Write ``timeseries.csv``: exactly :data:`CSV_COLUMNS`, one row per sample."""
        idx = [COL[c] for c in CSV_COLUMNS]
        np.savetxt(path, self.log[:, idx], delimiter=",", header=",".join(CSV_COLUMNS),
                   comments="", fmt="%.10g")

    def provenance(self, **extra: Any) -> dict[str, Any]:
        """The run's provenance record (:func:`quadmanip.atomic.provenance`): package
        version and commit, the resolved scenario and parameter set, the seeds."""
        from ..atomic import provenance

        sc = self.scenario
        seeds = {"sensors": sc.sensors.seed} if sc.estimator == "dcm" else {}
        return provenance(scenario=sc, params=self.params, seeds=seeds, **extra)

    def write_files(self, folder: str | Path, plots: bool = True) -> list[Path]:
        """Write ``timeseries.csv``, ``summary.json`` (strict JSON: NaN as null, see
        :func:`quadmanip.atomic.strict_json`) and the figures into ``folder`` as they are.

        For a folder being built by :func:`quadmanip.atomic.atomic_folder` (the CLI adds
        its own files to the same run folder); :meth:`write` is the atomic form.
        """
        from ..atomic import strict_json

        out = Path(folder)
        out.mkdir(parents=True, exist_ok=True)
        written = [out / "timeseries.csv", out / "summary.json"]
        self.to_csv(written[0])
        written[1].write_text(json.dumps(strict_json(self.summary()), indent=2,
                                         allow_nan=False) + "\n")
        if plots:
            from .plots import plot_result

            written += plot_result(self, out)
        return written

    def write(self, out_dir: str | Path, plots: bool = True) -> list[Path]:
        """Write the run folder atomically: ``timeseries.csv``, ``summary.json``, the
        figures, ``provenance.json`` and the ``COMPLETE`` marker.

        The folder is built beside ``out_dir`` and swapped in when complete
        (:func:`quadmanip.atomic.atomic_folder`): an interrupted write leaves the
        previous results intact, two writers cannot interleave, a full disk is a
        one-line :class:`~quadmanip.errors.InputError`.  Returns the files written
        (their final paths).
        """
        from ..atomic import atomic_folder

        target = Path(out_dir)
        with atomic_folder(target, record=self.provenance()) as staging:
            files = self.write_files(staging, plots=plots)
        return [target / f.relative_to(staging) for f in files]


def divergence(status: int, k_end: int, var: int, x: np.ndarray, Tc: float) -> tuple[str, int]:
    """The message of a run the loop stopped at sample ``k_end`` with ``status`` on
    variable ``var``, and the number of samples to keep."""
    t_fail = (k_end + 1) * Tc
    if status == STATUS_COMMAND:
        what = f"{STATUS_TEXT[status]} ({C_NAMES[var]})"
        n_keep = k_end
        t_fail = k_end * Tc
    else:
        what = f"{STATUS_TEXT[status]}: {_X_NAMES[var]} = {x[var]:.6g}"
        n_keep = k_end + 1
    return f"diverged at t = {t_fail:.4f} s: {what}", n_keep


def post_bundle(e: Engine, keep_log: bool = True) -> tuple[Any, ...]:
    """The post bundle of a mission engine ``e`` (:func:`quadmanip.sim._post.post_run`):
    its windows, limits and envelope, and the arrays the pass writes (the figures; with
    ``keep_log`` the log's end-effector columns)."""
    sc = e.scenario
    arm = e.params.arm
    ev_a = np.array([ev.t for ev in e.events], dtype=float)
    ev_b = np.array([ev.t + P.EVENT_WINDOW_S for ev in e.events], dtype=float)
    h0 = np.array([h.t0 for h in e.holds], dtype=float)
    h1 = np.array([h.t1 for h in e.holds], dtype=float)
    jl = np.array(((arm.theta1_min, arm.theta1_max), (arm.theta2_min, arm.theta2_max)))
    env = Envelope(lost_radius(sc.sim.lost_radius, sc.estimator), sc.sim.lost_time, e.Tc,
                   e.params)
    lo, hi = output_bound_limits(e.params)
    assert len(LOOPS) == NU
    fig = np.empty(P.figures_size(len(e.events), len(e.holds)))
    ee = np.empty((e.n_samples if keep_log else 0, 14))
    return (e._p_true, e.Tc, (ev_a, ev_b, h0, h1), jl, (float(env.radius), int(env.n_hold)),
            (lo, hi), fig, ee)


def mission_result(e: Engine, post: tuple[Any, ...] | None = None,
                   keep_log: bool = True) -> SimResult:
    """The :class:`SimResult` of mission engine ``e``'s samples run so far.

    ``post``: its post bundle after :func:`~quadmanip.sim._post.post_run` over them
    (a batch runs it inside its compiled call); None: run here.  The status: diverged
    when the loop stopped, lost when the envelope's verdict (taken by the pass) says so,
    the log and figures then cut at the verdict.  ``keep_log=False``: the log has no
    rows (the summary needs none: :attr:`SimResult.figures`).
    """
    sc = e.scenario
    Tc = e.Tc
    if e.status == STATUS_OK:
        status, msg, n_keep = "completed", "", e.k
    else:
        msg, n_keep = divergence(e.status, e._k_end, e._var, e.x, Tc)
        status = "diverged"
    if post is None:
        post = post_bundle(e, keep_log)
        P.post_run(post, e._log, n_keep)
    fig, ee = post[6], post[7]
    k_lost = int(fig[P.FG_LOST + 1])
    every = e.every
    stored = e._stored
    if k_lost >= 0:
        since = int(fig[P.FG_LOST])
        # the commands of the lost window: the stored rows in it, each standing for
        # `every` samples
        j0, j1 = -(-since // every), k_lost // every + 1
        u = stored[j0:j1, S_CMD:S_CMD + NU]
        c0 = COL["T_cmd"]  # the NU command columns, in the stored block's order
        cause = lost_cause({LOG_COLUMNS[c0 + i]: u[:, i] for i in range(NU)}, e.params,
                           Tc * every)
        status = "lost"
        msg = LostVerdict(k=k_lost, t=float(k_lost * Tc), since=float(since * Tc),
                          error=float(fig[P.FG_LOST + 2]), cause=cause).message
    full: np.ndarray | None = None
    if keep_log:
        log, full = assemble(e._full[:n_keep], stored, every, Tc, e._p_true, True,
                             ee[:n_keep] if ee.shape[0] else None)
        if k_lost >= 0:
            same = full is log
            log = log[log[:, COL["t"]] <= k_lost * Tc + 1e-9 * Tc].copy()
            full = log if same else full[:k_lost + 1].copy()
    else:
        log = np.empty((0, N_LOG))
    sensor_counts: dict[str, int] | None = None
    if k_lost >= 0 and e.sensing is not None:
        # the readings of the kept samples, not of however far the loop ran past the
        # verdict (simulate() stops at the next chunk, a batch at the mission's end)
        from .engine import COUNTED_SENSORS

        counts = e.sensing.counts()
        last = stored[k_lost // every]
        for j, name in enumerate(COUNTED_SENSORS):
            counts[name] = int(last[S_COUNTS + j])
        counts["accel"] = counts["gyro"]  # read with the gyro
        sensor_counts = counts
    wall = time.perf_counter() - e._t_start
    return SimResult(status, msg, log, sc, e.params, e.plan, wall,  # type: ignore[arg-type]
                     e.events, e.holds, e.sensing, None if full is log else full,
                     sensor_counts, fig)
