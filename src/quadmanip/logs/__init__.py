"""Logs other tools open: MCAP (Foxglove, PlotJuggler) and Parquet time series.

>>> from quadmanip.logs import load_run, write_mcap, write_timeseries_parquet  # doctest: +SKIP
>>> run = load_run("runs/thesis-pick-and-place-fbl")                         # doctest: +SKIP
>>> write_mcap("flight.mcap", run)                                             # doctest: +SKIP

One Parquet layout (:mod:`.parquet`) serves runs and sweeps (a ``run`` column); the
MCAP channels and schemas are listed in :mod:`.mcap`.  Both need the ``[viz]`` extra
(pyarrow; mcap, mcap-protobuf-support, foxglove-schemas-protobuf).
"""

from __future__ import annotations

from pathlib import Path

from ..errors import InputError
from .parquet import TimeSeries, read_timeseries_parquet, write_timeseries_parquet
from .run import RunEvent, RunLog, csv_columns, load_run, read_timeseries_csv, run_from_result

__all__ = [
    "LOG_FORMATS",
    "RunEvent",
    "RunLog",
    "TimeSeries",
    "csv_columns",
    "export_log",
    "load_run",
    "read_timeseries_csv",
    "read_timeseries_parquet",
    "require_format",
    "run_from_result",
    "write_mcap",
    "write_timeseries_parquet",
]

#: Formats of :func:`export_log`.
LOG_FORMATS: tuple[str, ...] = ("mcap", "parquet")


def write_mcap(path: str | Path, run: RunLog):  # noqa: ANN201 - McapInfo, imported lazily
    """Write ``run`` as MCAP (:func:`quadmanip.logs.mcap.write_mcap`)."""
    from .mcap import write_mcap as _write

    return _write(path, run)


def require_format(fmt: str) -> None:
    """Check, before any work, that ``fmt``'s packages are installed.

    Raises
    ------
    InputError
        Unknown format, or a missing package (naming the extra to install).
    """
    if fmt == "mcap":
        from .mcap import _mcap_modules

        _mcap_modules()
    elif fmt == "parquet":
        from .parquet import _pyarrow

        _pyarrow()
    else:
        raise InputError(f"--format {fmt!r}: allowed values are {', '.join(LOG_FORMATS)}")


def export_log(run: RunLog, fmt: str, path: str | Path) -> Path:
    """Write ``run`` as ``fmt`` (``"mcap"`` or ``"parquet"``) to ``path``, atomically.

    Raises
    ------
    InputError
        Unknown format, or the format's packages are missing (names the extra).
    """
    if fmt == "mcap":
        return write_mcap(path, run).path
    if fmt == "parquet":
        meta = {"run": run.name, "params": run.params.name, "source": "quadmanip",
                "events": [e.__dict__ for e in run.events]}
        return write_timeseries_parquet(path, csv_columns(run), metadata=meta)
    raise InputError(f"--format {fmt!r}: allowed values are {', '.join(LOG_FORMATS)}")
