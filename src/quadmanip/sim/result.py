"""The outcome of a simulation run (:class:`SimResult`), returned by
:func:`quadmanip.sim.simulate`."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np

from ..params import SystemParams
from ..signals import C_NAMES, STATUS_COMMAND, STATUS_TEXT
from ..state import Q_NAMES, V_NAMES
from ..trajectory import PiecewiseQuintic
from .columns import COL, CSV_COLUMNS, LOG_COLUMNS
from .scenario import Scenario
from .sensing import Sensing
from .summary import EventWindow, HoldWindow, summarize, summarize_rig

__all__ = ["SimResult"]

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
