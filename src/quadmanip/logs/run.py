"""A logged run as the exporters and viewers read it: columns, parameters, events, targets.

Two sources give the same :class:`RunLog`: a run folder written by ``quadmanip
simulate`` (``timeseries.csv``, ``summary.json``: :func:`load_run`) and a
:class:`~quadmanip.sim.SimResult` still in memory (:func:`run_from_result`, which has
the extra columns too: velocities, estimates, commands before saturation).
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import InputError
from ..params import SystemParams, load_params, thesis
from ..sim.columns import CSV_COLUMNS, EE_NAMES
from ..state import Q_NAMES

if TYPE_CHECKING:
    from ..sim import SimResult

#: Columns a run must have to be drawn or exported.
REQUIRED_COLUMNS: tuple[str, ...] = ("t",) + Q_NAMES
#: Reference end-effector pose columns (targets are where they hold still).
EE_REF_NAMES: tuple[str, ...] = tuple(f"{n}_d" for n in EE_NAMES)
#: A reference pose held this long [s] is drawn as a target.
TARGET_HOLD_S = 0.5


@dataclass(frozen=True)
class RunEvent:
    """A payload event: ``kind`` ("pick" or "place") at ``t`` [s] of ``mass`` [kg]."""

    kind: str
    t: float
    mass: float


@dataclass(frozen=True)
class RunLog:
    """One run's time series and context.

    Attributes
    ----------
    name : str
        Label (the run folder's name or the scenario's).
    columns : dict of str to numpy.ndarray
        Equal-length float64 columns, at least :data:`REQUIRED_COLUMNS`.
    params : SystemParams
        The parameters the run was flown with (lengths for drawing, kinematics).
    params_source : str
        Where ``params`` came from (for messages).
    events : tuple of RunEvent
    summary : dict
        ``summary.json`` (empty if absent).
    """

    name: str
    columns: dict[str, np.ndarray]
    params: SystemParams
    params_source: str
    events: tuple[RunEvent, ...] = ()
    summary: dict[str, Any] = field(default_factory=dict)

    @property
    def t(self) -> np.ndarray:
        """Sample times [s]."""
        return self.columns["t"]

    @property
    def n(self) -> int:
        """Number of samples."""
        return int(self.columns["t"].shape[0])

    def q(self) -> np.ndarray:
        """Configurations (n, 8) in :mod:`quadmanip.state`'s order."""
        return np.stack([self.columns[c] for c in Q_NAMES], axis=1)

    def has(self, *names: str) -> bool:
        """True when every column in ``names`` is present."""
        return all(c in self.columns for c in names)

    def targets(self) -> np.ndarray:
        """End-effector pose targets (k, 6): where the reference pose holds still.

        The mission's references are rest-to-rest quintics (Chapter 5), exactly constant
        while a target is held, so every stretch of at least :data:`TARGET_HOLD_S` with an
        unchanged reference is one target (the hover start included).  Empty when the
        run has no reference columns (a rig).
        """
        if not self.has(*EE_REF_NAMES):
            return np.zeros((0, 6))
        ref = np.stack([self.columns[c] for c in EE_REF_NAMES], axis=1)
        t = self.t
        out: list[np.ndarray] = []
        start = 0
        for k in range(1, self.n + 1):
            if k == self.n or np.max(np.abs(ref[k] - ref[start])) > 1e-9:
                if t[k - 1] - t[start] >= TARGET_HOLD_S:
                    out.append(ref[start])
                start = k
        return np.array(out) if out else np.zeros((0, 6))

    def index_at(self, time: float) -> int:
        """Index of the last sample at or before ``time`` (clamped to the run)."""
        return int(np.clip(np.searchsorted(self.t, time, side="right") - 1, 0, self.n - 1))


def _resolve_params(summary: Mapping[str, Any], params: SystemParams | str | Path | None
                    ) -> tuple[SystemParams, str]:
    if isinstance(params, SystemParams):
        return params, params.name
    if params is not None:
        return load_params(params), str(params)
    # A run folder does not record its parameters: a built-in scenario named in
    # summary.json gives them; anything else falls back to the thesis set (say so).
    name = summary.get("scenario")
    if isinstance(name, str):
        from ..sim import BUILTIN_SCENARIOS, load_scenario

        for builtin in BUILTIN_SCENARIOS:
            sc = load_scenario(builtin)
            if sc.name == name:
                return sc.system_params(), f"scenario {builtin!r}"
    return thesis(), "thesis (default: the run folder names no built-in scenario)"


def _events(summary: Mapping[str, Any]) -> tuple[RunEvent, ...]:
    out = []
    for ev in summary.get("events", []) or []:
        try:
            out.append(RunEvent(str(ev["kind"]), float(ev["t"]), float(ev.get("mass", 0.0))))
        except (KeyError, TypeError, ValueError):
            continue
    return tuple(out)


def read_timeseries_csv(path: str | Path) -> dict[str, np.ndarray]:
    """Columns of a ``timeseries.csv`` by name (float64).

    Raises
    ------
    InputError
        Missing file, empty file, a header without :data:`REQUIRED_COLUMNS`, or rows that
        are not numbers.
    """
    p = Path(path)
    if not p.is_file():
        raise InputError(f"{str(p)!r}: no such file (a run folder holds timeseries.csv, "
                         "written by quadmanip simulate)")
    with p.open(encoding="utf-8") as fh:
        header = fh.readline().strip().split(",")
    missing = [c for c in REQUIRED_COLUMNS if c not in header]
    if missing:
        raise InputError(f"{str(p)!r}: columns {missing} missing (header has "
                         f"{len(header)} columns; expected those of quadmanip simulate)")
    try:
        data = np.loadtxt(p, delimiter=",", skiprows=1, ndmin=2)
    except ValueError as exc:
        raise InputError(f"{str(p)!r}: not a numeric CSV ({exc})") from None
    if data.shape[0] == 0:
        raise InputError(f"{str(p)!r}: no rows")
    if data.shape[1] != len(header):
        raise InputError(f"{str(p)!r}: {data.shape[1]} values per row, header has "
                         f"{len(header)}")
    return {name: np.ascontiguousarray(data[:, i]) for i, name in enumerate(header)}


def load_run(run_dir: str | Path, params: SystemParams | str | Path | None = None) -> RunLog:
    """Read a run folder written by ``quadmanip simulate``.

    Parameters
    ----------
    run_dir : str or Path
        Folder with ``timeseries.csv`` (required) and ``summary.json`` (optional).
    params : SystemParams, name or TOML path, optional
        Parameters of the run; default: those of the built-in scenario named in
        ``summary.json``, else ``thesis``.

    Raises
    ------
    InputError
        The folder or its ``timeseries.csv`` is missing or unreadable.
    """
    d = Path(run_dir)
    if not d.is_dir():
        raise InputError(f"RUN_DIR {str(d)!r}: no such folder")
    csv = d / "timeseries.csv"
    if not csv.is_file():
        raise InputError(f"RUN_DIR {str(d)!r}: no timeseries.csv in it (run quadmanip "
                         "simulate --out DIR first)")
    summary: dict[str, Any] = {}
    sfile = d / "summary.json"
    if sfile.is_file():
        try:
            summary = json.loads(sfile.read_text(encoding="utf-8"))
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            raise InputError(f"{str(sfile)!r}: not JSON ({exc})") from None
    p, src = _resolve_params(summary, params)
    cols = read_timeseries_csv(csv)
    return RunLog(name=d.resolve().name, columns=cols, params=p, params_source=src,
                  events=_events(summary), summary=summary)


def run_from_result(result: SimResult, name: str | None = None) -> RunLog:
    """The :class:`RunLog` of a simulation still in memory (all log columns)."""
    summary = result.summary()
    return RunLog(name=name or result.scenario.name, columns=dict(result.columns),
                  params=result.params, params_source="the run's scenario",
                  events=_events(summary), summary=summary)


def csv_columns(run: RunLog) -> dict[str, np.ndarray]:
    """The run's columns of ``timeseries.csv`` (:data:`CSV_COLUMNS`), in that order.

    A run read back from a folder whose CSV has other columns keeps them, after these.
    """
    out = {c: run.columns[c] for c in CSV_COLUMNS if c in run.columns}
    if run.params_source != "the run's scenario":  # from a folder: the file's own columns
        out.update({c: v for c, v in run.columns.items() if c not in out})
    return out
