"""Reading IMU recordings (CSV, BROAD HDF5, x-io CSV) and writing attitude CSVs.

Formats
-------
``csv``
    Header with ``t, gx, gy, gz, ax, ay, az`` and optionally ``mx, my, mz``
    (case-insensitive, any column order, extra columns ignored); t [s], gyro
    [rad/s], accelerometer [m/s^2], magnetometer any unit.  Empty cells are NaN.
``broad``
    A BROAD benchmark HDF5 file (Laidig et al., Data 6(7):72, 2021, CC BY 4.0):
    ``imu_gyr`` [rad/s], ``imu_acc`` [m/s^2], ``imu_mag`` [uT], attribute
    ``sampling_rate`` [Hz]; ``opt_quat`` and ``movement`` are kept as reference.
``xio``
    The x-io Technologies Fusion example layout: ``Time (s)``, ``Gyroscope X
    (deg/s)`` ..., ``Accelerometer X (g)`` ..., ``Magnetometer X (uT)`` ...;
    converted to rad/s and m/s^2 (1 g = 9.80665 m/s^2) here, at the edge.

Units and sanity checks (issue 16)
----------------------------------
A plain CSV may be in other units: ``time_unit`` (``s``, ``ms``, ``us``),
``gyro_unit`` (``rad/s``, ``deg/s``) and ``accel_unit`` (``auto``, ``m/s^2``,
``g``, ``mg``) convert it at the edge (CLI ``--time-unit``, ``--gyro-unit``,
``--accel-unit``).  :func:`check_units` then refuses data that only make sense
in another unit, naming the likely unit and the flag: time steps above 0.5 s
(milliseconds), a gyro beyond the +-34.9 rad/s (2000 deg/s) of MEMS parts, or a
gyro whose rotation about the horizontal axes is ~57 times the tilt change the
accelerometer sees (deg/s).  An accelerometer whose norm at rest is ~1 (g) or
~1000 (mg) is converted with a note, not refused.

The CSV is parsed once, with pyarrow (a 1,000,000-row file: 16-18 s and 2 GB
before, when it was parsed twice into Python lists); a file pyarrow cannot take
(ragged rows, stray text) is re-read by the row-by-row reader for an exact
message naming row and column.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import InputError

__all__ = ["ACCEL_UNITS", "FORMATS", "GYRO_UNITS", "TIME_UNITS", "ImuRecording", "check_units",
           "read_recording", "write_attitude_csv"]

FORMATS: tuple[str, ...] = ("auto", "csv", "broad", "xio")
G0 = 9.80665
#: Time units of a CSV's ``t`` column, factor to seconds.
TIME_UNITS: dict[str, float] = {"s": 1.0, "ms": 1e-3, "us": 1e-6}
#: Gyro units of a CSV, factor to rad/s.
GYRO_UNITS: dict[str, float] = {"rad/s": 1.0, "deg/s": math.pi / 180.0}
#: Accelerometer units of a CSV, factor to m/s^2 (``auto``: from the norm at rest).
ACCEL_UNITS: dict[str, float | None] = {"auto": None, "m/s^2": 1.0, "g": G0, "mg": G0 / 1000}
#: Full scale of the widest MEMS gyros (2000 deg/s) [rad/s].
GYRO_FULL_SCALE = 2000.0 * math.pi / 180.0
_XIO = {
    "t": "time (s)",
    "gx": "gyroscope x (deg/s)", "gy": "gyroscope y (deg/s)", "gz": "gyroscope z (deg/s)",
    "ax": "accelerometer x (g)", "ay": "accelerometer y (g)", "az": "accelerometer z (g)",
    "mx": "magnetometer x (ut)", "my": "magnetometer y (ut)", "mz": "magnetometer z (ut)",
}
_REQUIRED = ("t", "gx", "gy", "gz", "ax", "ay", "az")
_MAG = ("mx", "my", "mz")


@dataclass
class ImuRecording:
    """One recording in SI units: ``t`` (N,), ``gyro``/``accel`` (N, 3), ``mag`` (N, 3) or None.

    ``notes`` lists conversions made on the way in (an accelerometer in g).
    """

    t: np.ndarray
    gyro: np.ndarray
    accel: np.ndarray
    mag: np.ndarray | None
    source: str
    reference: dict[str, np.ndarray] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)


def _header(path: Path) -> tuple[list[str], int]:
    """The header cells and the number of lines before the first data line."""
    try:
        with path.open("rb") as fh:
            head = fh.read(65536)
    except OSError as exc:
        raise InputError(f"{path}: cannot read ({exc.strerror or exc})") from None
    if b"\x00" in head:
        raise InputError(f"{path}: a binary file (NUL bytes), not a text CSV file")
    try:
        with path.open(newline="", encoding="utf-8-sig") as fh:
            for k, row in enumerate(csv.reader(fh)):
                if row and any(c.strip() for c in row):
                    return [c.strip() for c in row], k + 1
    except UnicodeDecodeError:
        raise InputError(f"{path}: not a text CSV file (not UTF-8)") from None
    except csv.Error as exc:
        raise InputError(f"{path}: not a CSV file ({exc})") from None
    raise InputError(f"{path}: empty file")


def _read_table(path: Path) -> tuple[list[str], list[list[str]]]:
    """Row-by-row reader: slow, used only to name the bad cell of a file pyarrow refused."""
    try:
        with path.open(newline="", encoding="utf-8-sig") as fh:
            rows = list(csv.reader(fh))
    except UnicodeDecodeError:
        raise InputError(f"{path}: not a text CSV file") from None
    except csv.Error as exc:
        raise InputError(f"{path}: not a CSV file ({exc})") from None
    rows = [r for r in rows if r and any(c.strip() for c in r)]
    if not rows:
        raise InputError(f"{path}: empty file")
    return [c.strip() for c in rows[0]], rows[1:]


def _pick(path: Path, header: list[str], names: dict[str, str]) -> dict[str, int]:
    """Column index by key; ``names`` maps key -> header label (lower case)."""
    index: dict[str, int] = {}
    for i, h in enumerate(header):
        index.setdefault(h.lower(), i)
    missing = [names[k] for k in _REQUIRED if names[k] not in index]
    if missing:
        raise InputError(
            f"{path}: missing column(s) {', '.join(missing)}; found {', '.join(header) or 'none'} "
            f"(required: {', '.join(names[k] for k in _REQUIRED)}; optional: "
            f"{', '.join(names[k] for k in _MAG)})")
    have_mag = [names[k] in index for k in _MAG]
    if any(have_mag) and not all(have_mag):
        absent = [names[k] for k, h in zip(_MAG, have_mag, strict=True) if not h]
        raise InputError(f"{path}: magnetometer columns incomplete, missing {', '.join(absent)}")
    keys = list(_REQUIRED) + (list(_MAG) if all(have_mag) else [])
    return {k: index[names[k]] for k in keys}


def _columns_slow(path: Path, names: dict[str, str]) -> dict[str, np.ndarray]:
    header, body = _read_table(path)
    cols = _pick(path, header, names)
    if not body:
        raise InputError(f"{path}: header only, no data rows")
    out: dict[str, np.ndarray] = {}
    for k, j in cols.items():
        col = np.empty(len(body))
        for i, row in enumerate(body):
            cell = row[j].strip() if j < len(row) else ""
            if cell == "" or cell.lower() == "nan":
                col[i] = math.nan
                continue
            try:
                col[i] = float(cell)
            except ValueError:
                raise InputError(f"{path}: row {i + 2}, column {names[k]}: {cell!r} is not a "
                                 "number") from None
        out[k] = col
    return out


def _columns(path: Path, header: list[str], skip: int,
             names: dict[str, str]) -> dict[str, np.ndarray]:
    """The numeric columns, parsed once by pyarrow (falls back to the exact reader)."""
    import pyarrow as pa
    from pyarrow import csv as pacsv

    cols = _pick(path, header, names)
    internal = [f"c{i}" for i in range(len(header))]  # header cells may repeat or be empty
    try:
        table = pacsv.read_csv(
            path,
            read_options=pacsv.ReadOptions(skip_rows=skip, column_names=internal,
                                           block_size=1 << 24),
            parse_options=pacsv.ParseOptions(newlines_in_values=False),
            convert_options=pacsv.ConvertOptions(
                include_columns=[internal[j] for j in cols.values()],
                column_types={internal[j]: pa.float64() for j in cols.values()},
                null_values=["", "nan", "NaN", "NAN"], strings_can_be_null=True))
    except (pa.ArrowInvalid, pa.ArrowTypeError, UnicodeDecodeError, OSError):
        return _columns_slow(path, names)
    if table.num_rows == 0:
        raise InputError(f"{path}: header only, no data rows")
    return {k: np.ascontiguousarray(
        table.column(internal[j]).to_numpy(zero_copy_only=False), dtype=np.float64)
        for k, j in cols.items()}


def _stack(cols: dict[str, np.ndarray], keys: tuple[str, ...]) -> np.ndarray:
    return np.ascontiguousarray(np.column_stack([cols[k] for k in keys]))


def _unit(name: str, value: str, table: dict[str, float | None]) -> float | None:
    if value not in table:
        raise InputError(f"{name} = {value!r}: allowed units are {', '.join(table)}")
    return table[value]


def _read_csv(path: Path, xio: bool, header: list[str], skip: int, time_unit: str,
              gyro_unit: str, accel_unit: str) -> ImuRecording:
    names = _XIO if xio else {k: k for k in _REQUIRED + _MAG}
    cols = _columns(path, header, skip, names)
    gyro = _stack(cols, ("gx", "gy", "gz"))
    accel = _stack(cols, ("ax", "ay", "az"))
    mag = _stack(cols, _MAG) if "mx" in cols else None
    t = cols["t"]
    notes: list[str] = []
    if xio:  # the layout names its units
        gyro = np.radians(gyro)
        accel = accel * G0
    else:
        ft = _unit("time unit", time_unit, TIME_UNITS)  # type: ignore[arg-type]
        fg = _unit("gyro unit", gyro_unit, GYRO_UNITS)  # type: ignore[arg-type]
        fa = _unit("accel unit", accel_unit, ACCEL_UNITS)
        if ft != 1.0:
            t = t * ft
        if fg != 1.0:
            gyro = gyro * fg
        if fa is not None and fa != 1.0:
            accel = accel * fa
    rec = ImuRecording(t=t, gyro=gyro, accel=accel, mag=mag,
                       source=f"{path} ({'xio' if xio else 'csv'})", notes=notes)
    check_units(rec, accel_auto=not xio and accel_unit == "auto",
                flags=not xio, given=(time_unit, gyro_unit, accel_unit))
    return rec


def _median_rest_norm(gyro: np.ndarray, accel: np.ndarray) -> float:
    """Median accelerometer norm over the samples where the gyro is nearly still."""
    an = np.linalg.norm(accel, axis=1)
    gn = np.linalg.norm(gyro, axis=1)
    ok = np.isfinite(an) & np.isfinite(gn)
    still = ok & (gn < 0.1)
    pick = still if still.sum() >= max(10, 0.05 * ok.sum()) else ok
    return float(np.median(an[pick])) if pick.any() else math.nan


def _gyro_tilt_ratio(t: np.ndarray, gyro: np.ndarray, accel: np.ndarray) -> tuple[float, int]:
    """Median of (gyro rotation about the horizontal axes) / (tilt change seen by the
    accelerometer) over 0.5 s windows with >= 3 deg of tilt change: ~1 for rad/s
    data, ~57 for deg/s data read as rad/s.  Returns (ratio, windows used)."""
    n = t.size
    dt = float(np.median(np.diff(t)))
    w = max(2, int(round(0.5 / dt)))
    m = n // w
    if m < 3:
        return math.nan, 0
    g = np.nan_to_num(gyro[: m * w]) * np.gradient(t)[: m * w, None]
    a = accel[: m * w].reshape(m, w, 3)
    u = np.nanmean(a, axis=1)
    norm = np.linalg.norm(u, axis=1)
    rest = np.nanmedian(norm)
    u = u / norm[:, None]
    rot = np.cumsum(g, axis=0)[w // 2::w]  # rotation at the window centres
    k = min(rot.shape[0], m) - 1
    drot = rot[1:k + 1] - rot[:k]
    uc = 0.5 * (u[:k] + u[1:k + 1])
    uc /= np.linalg.norm(uc, axis=1)[:, None]
    horiz = np.linalg.norm(drot - np.sum(drot * uc, axis=1)[:, None] * uc, axis=1)
    tilt = np.arccos(np.clip(np.sum(u[:k] * u[1:k + 1], axis=1), -1.0, 1.0))
    quiet = (np.abs(norm[:k] - rest) < 0.2 * rest) & (np.abs(norm[1:k + 1] - rest) < 0.2 * rest)
    use = quiet & (tilt > math.radians(3.0)) & np.isfinite(horiz) & np.isfinite(tilt)
    if use.sum() < 3:
        return math.nan, int(use.sum())
    return float(np.median(horiz[use] / tilt[use])), int(use.sum())


def check_units(rec: ImuRecording, *, accel_auto: bool = False, flags: bool = True,
                given: tuple[str, str, str] = ("s", "rad/s", "auto")) -> None:
    """Refuse a recording whose values only make sense in another unit (issue 16).

    Converts an accelerometer in g or mg when ``accel_auto`` (a note is added to
    ``rec.notes``).  ``flags``: the messages name the CLI flags (plain CSV).

    Raises
    ------
    InputError
        Naming the quantity, what was seen, the likely unit and the flag.
    """
    src = rec.source
    time_unit, gyro_unit, accel_unit = given
    t = rec.t
    ok_t = t.size >= 2 and bool(np.all(np.isfinite(t))) and bool(np.all(np.diff(t) > 0))
    if ok_t:
        dt = float(np.median(np.diff(t)))
        if dt > 0.5:
            likely = "ms" if dt < 500.0 else "us"
            fix = f"; give --time-unit {likely}" if flags else ""
            raise InputError(f"{src}: time steps of {dt:.6g} s (a {1 / dt:.3g} Hz IMU) only make "
                             f"sense if t is in {likely} (read as {time_unit}){fix}")
        if dt < 1e-5:
            fix = "; check --time-unit" if flags else ""
            raise InputError(f"{src}: time steps of {dt:.3g} s ({1 / dt:.3g} Hz) are too short "
                             f"for an IMU: t does not look like {time_unit}{fix}")
    gn = np.linalg.norm(rec.gyro, axis=1)
    gn = gn[np.isfinite(gn)]
    if gn.size:
        peak = float(np.percentile(gn, 99.9))
        if peak > GYRO_FULL_SCALE:
            fix = "; give --gyro-unit deg/s" if flags and gyro_unit == "rad/s" else ""
            raise InputError(f"{src}: the gyro reaches {peak:.4g} rad/s (99.9th percentile), "
                             f"beyond the {GYRO_FULL_SCALE:.1f} rad/s (2000 deg/s) of MEMS "
                             f"gyros: the data look like deg/s{fix}")
    if ok_t and gn.size:
        ratio, used = _gyro_tilt_ratio(t, rec.gyro, rec.accel)
        if used >= 3 and ratio > 8.0:
            fix = "; give --gyro-unit deg/s" if flags and gyro_unit == "rad/s" else ""
            raise InputError(f"{src}: integrating the gyro gives {ratio:.3g} times the tilt "
                             f"change the accelerometer sees ({used} windows of 0.5 s): the "
                             f"gyro looks like deg/s (read as {gyro_unit}){fix}")
        if used >= 3 and ratio < 1.0 / 8.0:
            fix = "; give --gyro-unit rad/s" if flags and gyro_unit != "rad/s" else ""
            raise InputError(f"{src}: integrating the gyro gives {ratio:.3g} times the tilt "
                             f"change the accelerometer sees ({used} windows of 0.5 s): the "
                             f"gyro looks like rad/s read as {gyro_unit}{fix}")
    m = _median_rest_norm(rec.gyro, rec.accel)
    if not math.isfinite(m):
        return
    if 7.0 <= m <= 12.5:
        return
    if accel_auto:
        for unit, lo, hi in (("g", 0.7, 1.3), ("mg", 700.0, 1300.0)):
            if lo <= m <= hi:
                f = ACCEL_UNITS[unit]
                assert f is not None
                rec.accel = rec.accel * f
                rec.notes.append(f"accelerometer norm at rest {m:.4g}: taken as {unit} and "
                                 f"converted to m/s^2 (--accel-unit {unit} says so; "
                                 "--accel-unit m/s^2 refuses the file instead)")
                return
    likely = "g" if 0.7 <= m <= 1.3 else ("mg" if 700 <= m <= 1300 else "an unknown unit")
    fix = " (--accel-unit m/s^2, g or mg)" if flags else ""
    raise InputError(f"{src}: accelerometer norm at rest {m:.4g} m/s^2 (read as {accel_unit}), "
                     f"far from 9.81: the data look like {likely}{fix}")


def _dataset(fh: object, path: Path, key: str, width: int | None,
             n: int | None = None) -> np.ndarray:
    import h5py

    obj = fh[key]  # type: ignore[index]
    if not isinstance(obj, h5py.Dataset):
        raise InputError(f"{path}: {key!r} is a {type(obj).__name__.lower()}, not a dataset")
    if obj.dtype.kind not in "fiub":
        raise InputError(f"{path}: {key!r} has type {obj.dtype}; expected numbers")
    shape = obj.shape
    want = (n if n is not None else "N",) + ((width,) if width else ())
    ok = len(shape) == (2 if width else 1) or (width is None and len(shape) == 2
                                                 and shape[1] == 1)
    if not ok or (width and shape[1] != width) or (n is not None and shape[0] != n):
        raise InputError(f"{path}: {key!r} has shape {shape}; expected {want}")
    return np.ascontiguousarray(obj[()], dtype=np.float64)


def _read_broad(path: Path) -> ImuRecording:
    import h5py

    try:
        fh = h5py.File(path, "r")
    except OSError as exc:
        raise InputError(f"{path}: not a readable HDF5 file ({exc})") from None
    with fh:
        missing = [k for k in ("imu_gyr", "imu_acc") if k not in fh]
        if missing:
            raise InputError(f"{path}: not a BROAD file, missing dataset(s) {', '.join(missing)}")
        if "sampling_rate" not in fh.attrs:
            raise InputError(f"{path}: not a BROAD file, no 'sampling_rate' attribute")
        raw = np.asarray(fh.attrs["sampling_rate"])
        if raw.size != 1 or raw.dtype.kind not in "fiu":
            raise InputError(f"{path}: sampling_rate = {raw!r}; expected one number [Hz]")
        fs = float(raw.reshape(()))
        if not (fs > 0 and math.isfinite(fs)):
            raise InputError(f"{path}: sampling_rate={fs}; expected a rate > 0 Hz")
        gyro = _dataset(fh, path, "imu_gyr", 3)
        n = gyro.shape[0]
        accel = _dataset(fh, path, "imu_acc", 3, n)
        mag = _dataset(fh, path, "imu_mag", 3, n) if "imu_mag" in fh else None
        ref = {}
        for k, width in (("opt_quat", 4), ("movement", None), ("opt_pos", 3)):
            if k in fh:
                ref[k] = _dataset(fh, path, k, width, n)
        if "movement" in ref:
            ref["movement"] = ref["movement"].astype(bool).reshape(-1)
    if n == 0:
        raise InputError(f"{path}: 'imu_gyr' holds no samples")
    t = np.arange(n) / fs
    rec = ImuRecording(t=t, gyro=gyro, accel=accel, mag=mag, source=f"{path} (broad)",
                       reference=ref)
    check_units(rec, flags=False, given=("s", "rad/s", "m/s^2"))
    return rec


def read_recording(path: str | Path, fmt: str = "auto", *, time_unit: str = "s",
                   gyro_unit: str = "rad/s", accel_unit: str = "auto") -> ImuRecording:
    """Read a recording; ``fmt`` in :data:`FORMATS` (``auto``: by suffix and header).

    Parameters
    ----------
    path : path
    fmt : str
    time_unit, gyro_unit, accel_unit : str
        Units of a plain CSV's columns (:data:`TIME_UNITS`, :data:`GYRO_UNITS`,
        :data:`ACCEL_UNITS`); the BROAD and x-io layouts name their own.

    Raises
    ------
    InputError
        A missing, binary or malformed file, or values that only make sense in
        another unit (:func:`check_units`).
    """
    p = Path(path)
    if fmt not in FORMATS:
        raise InputError(f"format={fmt!r}: expected one of {', '.join(FORMATS)}")
    for name, value, table in (("--time-unit", time_unit, TIME_UNITS),
                               ("--gyro-unit", gyro_unit, GYRO_UNITS),
                               ("--accel-unit", accel_unit, ACCEL_UNITS)):
        if value not in table:
            raise InputError(f"{name} {value!r}: allowed units are {', '.join(table)}")
    if not p.is_file():
        raise InputError(f"{p}: no such file")
    if fmt == "auto" and p.suffix.lower() in (".h5", ".hdf5", ".hdf"):
        fmt = "broad"
    if fmt == "broad":
        return _read_broad(p)
    header, skip = _header(p)
    if fmt == "auto":
        fmt = "xio" if _XIO["gx"] in {h.lower() for h in header} else "csv"
    return _read_csv(p, fmt == "xio", header, skip, time_unit, gyro_unit, accel_unit)


def write_attitude_csv(path: str | Path, t: np.ndarray, q: np.ndarray, euler: np.ndarray,
                       *, inputs: tuple[str | Path, ...] = ()) -> None:
    """Write ``t, qw, qx, qy, qz, phi, theta, psi`` (s, -, rad) with a header, atomically
    (:func:`quadmanip.atomic.atomic_file`; ``inputs`` are refused as the output).

    pyarrow's writer (shortest round-trip digits) takes 1.2 s for 1,000,000 rows where
    ``np.savetxt`` took 11 s.
    """
    import pyarrow as pa
    from pyarrow import csv as pacsv

    from ..atomic import atomic_file

    names = ("t", "qw", "qx", "qy", "qz", "phi", "theta", "psi")
    data = np.column_stack([t, q, euler])
    table = pa.table({n: np.ascontiguousarray(data[:, i]) for i, n in enumerate(names)})
    with atomic_file(path, "wb", inputs=inputs, what="-o") as fh:
        fh.write((",".join(names) + "\n").encode())
        pacsv.write_csv(table, fh, write_options=pacsv.WriteOptions(include_header=False))
