"""The project's one Parquet time-series format (pyarrow): runs and sweeps share it.

Layout: one row per sample; an optional integer ``run`` column first (a sweep's run
index), then the given columns in order, each a 1-D numeric array (float64 for the
simulation log, the names of :mod:`quadmanip.sim.columns`).  Free-form metadata is
stored as JSON under the schema-metadata key ``quadmanip`` with the format version.
Files are zstd-compressed and written atomically (temp file beside, then rename).
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .._atomic import atomic_path
from ..errors import InputError

#: Schema-metadata key holding the JSON metadata.
METADATA_KEY = b"quadmanip"
#: Name of the optional run-index column (sweeps).
RUN_COLUMN = "run"
#: Format version written in the metadata (bump on a breaking layout change).
FORMAT_VERSION = 1


def _pyarrow() -> Any:
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        raise InputError("Parquet needs pyarrow: pip install 'quadmanip[viz]'") from None
    return pa, pq


@dataclass(frozen=True)
class TimeSeries:
    """What :func:`read_timeseries_parquet` returns.

    Attributes
    ----------
    columns : dict of str to numpy.ndarray
        The data columns in file order (without ``run``).
    run : numpy.ndarray or None
        The run-index column (int64), if the file has one.
    metadata : dict
        The metadata given to the writer (plus ``format_version``).
    """

    columns: dict[str, np.ndarray]
    run: np.ndarray | None = None
    metadata: dict[str, Any] = field(default_factory=dict)


def _check(columns: Mapping[str, np.ndarray], run: np.ndarray | None
           ) -> tuple[int, dict[str, np.ndarray]]:
    if not columns:
        raise InputError("columns is empty: give at least one column")
    out: dict[str, np.ndarray] = {}
    n: int | None = None
    for name, col in columns.items():
        if not isinstance(name, str) or not name:
            raise InputError(f"column name {name!r}: must be a non-empty string")
        if name == RUN_COLUMN:
            raise InputError(f"column name {RUN_COLUMN!r} is reserved: pass it as run=")
        arr = np.asarray(col)
        if arr.ndim != 1:
            raise InputError(f"column {name!r} has shape {arr.shape}: must be 1-D")
        if arr.dtype.kind not in "fiub":
            raise InputError(f"column {name!r} has dtype {arr.dtype}: must be numeric or bool")
        if n is None:
            n = arr.shape[0]
        elif arr.shape[0] != n:
            raise InputError(f"column {name!r} has {arr.shape[0]} rows: the others have {n}")
        out[name] = arr
    assert n is not None
    if run is not None:
        r = np.asarray(run)
        if r.shape != (n,) or r.dtype.kind not in "iu":
            raise InputError(f"run has shape {r.shape}, dtype {r.dtype}: must be ({n},) integers")
    return n, out


def write_timeseries_parquet(path: str | Path, columns: Mapping[str, np.ndarray], *,
                             run: np.ndarray | None = None,
                             metadata: Mapping[str, Any] | None = None) -> Path:
    """Write a time series (one row per sample) to a Parquet file, atomically.

    Parameters
    ----------
    path : str or Path
        Target file; its folder must exist.
    columns : mapping of str to numpy.ndarray
        Equal-length 1-D numeric columns, written in this order.
    run : numpy.ndarray, optional
        Integer run index per row (sweeps: several runs in one file); written first, as
        ``run`` (int64).
    metadata : mapping, optional
        JSON-serialisable values stored in the schema metadata (scenario, parameters...).

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    InputError
        Empty or ragged columns, a non-numeric column, a bad ``run``, or pyarrow missing.
    """
    pa, pq = _pyarrow()
    _, cols = _check(columns, run)
    meta = {"format_version": FORMAT_VERSION, **dict(metadata or {})}
    try:
        meta_json = json.dumps(meta, allow_nan=True)
    except TypeError as exc:
        raise InputError(f"metadata is not JSON-serialisable: {exc}") from None
    arrays = []
    names = []
    if run is not None:
        arrays.append(pa.array(np.asarray(run, dtype=np.int64)))
        names.append(RUN_COLUMN)
    for name, arr in cols.items():
        arrays.append(pa.array(arr))
        names.append(name)
    table = pa.Table.from_arrays(arrays, names=names)
    table = table.replace_schema_metadata({METADATA_KEY: meta_json.encode()})
    target = Path(path)
    with atomic_path(target) as tmp:
        pq.write_table(table, tmp, compression="zstd")
    return target


def read_timeseries_parquet(path: str | Path) -> TimeSeries:
    """Read a file written by :func:`write_timeseries_parquet`.

    Raises
    ------
    InputError
        The file does not exist or is not Parquet.
    """
    pa, pq = _pyarrow()
    p = Path(path)
    if not p.is_file():
        raise InputError(f"{str(p)!r}: no such file")
    try:
        table = pq.read_table(p)
    except (pa.ArrowInvalid, OSError) as exc:
        raise InputError(f"{str(p)!r}: not a Parquet file ({exc})") from None
    raw = (table.schema.metadata or {}).get(METADATA_KEY)
    meta = json.loads(raw) if raw else {}
    cols = {name: table.column(name).to_numpy() for name in table.column_names}
    run = cols.pop(RUN_COLUMN, None)
    return TimeSeries(columns=cols, run=run, metadata=meta)
