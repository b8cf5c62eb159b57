"""Rotor test-rig data: the project's CSV format and RCbenchmark (Tyto) step-test logs.

Chapter 3 measures, per PWM pulse width ``u``: the rotor speed (acoustic
tachometer), the thrust (a lever arm pressing on an electronic balance) and the
drawn voltage and current (drag moment from ``P = Omega M``, Eq. Pi).  Commercial
thrust stands (RCbenchmark Series 1580) log thrust, torque, voltage, current and
speed directly.  Both become a :class:`RigData` in SI units.

Project CSV format (``quadmanip`` rotor rig, see ``docs/identification.md``)
---------------------------------------------------------------------------
Lines starting with ``#`` are comments; ``# key = value`` lines set metadata
(``lever_ratio``, ``balance_zero_g``, ``blades``, ``motor_efficiency``; any other
key is rejected so a typo cannot pass silently).  The first other line is the
header; column names are case-insensitive, in any order:

==============  ==========================================================
``pwm_us``      PWM pulse width [us] (required); 0 = motor stopped
``omega_rad_s`` rotor speed [rad/s]   (or ``rpm`` [rev/min])
``wav``         recording of the rotor at that row (path relative to the
                CSV): speed from the acoustic tachometer (``blades``)
``thrust_N``    thrust [N]            (or ``thrust_gf`` [gram-force])
``balance_g``   lever-rig balance reading [g]: thrust = (reading - zero
                reading) x ``lever_ratio`` x g0, the zero reading from
                ``balance_zero_g`` or the mean of rows with ``pwm_us`` = 0
``torque_Nm``   reaction torque (drag moment) [N m]
``voltage_V``   supply voltage [V]
``current_A``   drawn current [A]
==============  ==========================================================

Empty cells are missing values.  Several rows may share a PWM (repetitions).
"""

from __future__ import annotations

import csv
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InputError
from ..params import GRAM_FORCE_N

__all__ = [
    "PROJECT_COLUMNS",
    "PROJECT_METADATA",
    "RigData",
    "lever_thrust",
    "read_project_csv",
    "read_rcbenchmark",
    "read_rig",
]

RPM_TO_RAD_S = 2.0 * math.pi / 60.0
#: Fastest rotor speed accepted [rad/s] (47,700 rpm: above the small-propeller range; a
#: speed column in rpm read as rad/s exceeds it for any rotor of a 1 kg vehicle).
OMEGA_MAX_RAD_S = 5000.0

#: Columns of the project's rig CSV and their meaning (name -> unit/meaning).
PROJECT_COLUMNS: Mapping[str, str] = {
    "pwm_us": "PWM pulse width [us] (required; 0 = motor stopped)",
    "omega_rad_s": "rotor speed [rad/s]",
    "rpm": "rotor speed [rev/min]",
    "wav": "WAV recording of the rotor (speed from the acoustic tachometer)",
    "thrust_n": "thrust [N]",
    "thrust_gf": "thrust [gram-force]",
    "balance_g": "lever-rig balance reading [g]",
    "torque_nm": "drag moment (reaction torque) [N m]",
    "voltage_v": "supply voltage [V]",
    "current_a": "drawn current [A]",
}

#: Metadata keys of the project's rig CSV (``# key = value``).
PROJECT_METADATA: Mapping[str, str] = {
    "lever_ratio": "balance-side / rotor-side lever arm (thesis: 1, pivot at the centre)",
    "balance_zero_g": "balance reading with the motor stopped [g]",
    "blades": "blades per propeller, for the wav column",
    "motor_efficiency": "mechanical / electrical power, for M = eta V I / Omega",
}


def _opt_array(v: ArrayLike | None, n: int, name: str) -> NDArray[np.float64] | None:
    if v is None:
        return None
    a = np.asarray(v, dtype=np.float64).ravel()
    if a.size != n:
        raise InputError(f"{name}: {a.size} values for {n} PWM values; lengths must match")
    if np.isinf(a).any():
        raise InputError(f"{name}: infinite values are not allowed (use NaN for missing)")
    if np.isnan(a).all():
        return None
    return a


@dataclass(frozen=True)
class RigData:
    """Rotor test-rig measurements in SI units, one entry per logged row.

    Missing quantities are None; missing values inside an array are NaN.

    Attributes
    ----------
    pwm_us : ndarray
        PWM pulse width [us].
    omega_rad_s, thrust_N, torque_Nm, voltage_V, current_A : ndarray or None
        Rotor speed [rad/s], thrust [N], drag moment [N m], voltage [V], current [A].
    source : str
        File name (for messages).
    fmt : str
        ``"project"``, ``"rcbenchmark"`` or ``"arrays"``.
    absent : mapping
        Why a quantity is missing, by name (``"omega_rad_s"``, ...), for messages.
    motor_efficiency : float or None
        Efficiency stated in the file (project format metadata).
    notes : tuple of str
        What the reader did (unit conversions, the speed source used).
    """

    pwm_us: NDArray[np.float64]
    omega_rad_s: NDArray[np.float64] | None = None
    thrust_N: NDArray[np.float64] | None = None
    torque_Nm: NDArray[np.float64] | None = None
    voltage_V: NDArray[np.float64] | None = None
    current_A: NDArray[np.float64] | None = None
    source: str = "<arrays>"
    fmt: str = "arrays"
    absent: Mapping[str, str] = field(default_factory=dict)
    motor_efficiency: float | None = None
    notes: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        u = np.asarray(self.pwm_us, dtype=np.float64).ravel()
        if u.size == 0:
            raise InputError(f"{self.source}: no data rows")
        if not np.isfinite(u).all():
            bad = int(np.argmax(~np.isfinite(u)))
            raise InputError(f"{self.source}: pwm_us row {bad + 1} = {u[bad]!r}; must be finite")
        if (u < 0).any() or (u > 5000).any():
            bad = int(np.argmax((u < 0) | (u > 5000)))
            hint = ""
            if (u >= 0).all() and 500 <= u.max() / 1000 <= 5000:
                hint = (": the values look like ns (servo pulses are 1000-2000 us = 1e6-2e6 "
                        "ns); divide pwm_us by 1000")
            raise InputError(
                f"{self.source}: pwm_us = {u[bad]!r} (row {bad + 1}); allowed 0-5000 us "
                f"(0 = motor stopped){hint}"
            )
        if u.max() > 0 and u.max() <= 5.0:
            raise InputError(f"{self.source}: pwm_us at most {u.max():g}: the values look like "
                             "ms (servo pulses are 1000-2000 us); multiply pwm_us by 1000")
        object.__setattr__(self, "pwm_us", u)
        for name in ("omega_rad_s", "thrust_N", "torque_Nm", "voltage_V", "current_A"):
            object.__setattr__(self, name, _opt_array(getattr(self, name), u.size, name))
        for name in ("omega_rad_s", "voltage_V", "current_A"):
            a = getattr(self, name)
            if a is not None and (a[np.isfinite(a)] < 0).any():
                raise InputError(f"{self.source}: {name} has negative values; must be >= 0")
        om = self.omega_rad_s
        if om is not None and np.isfinite(om).any() and np.nanmax(om) > OMEGA_MAX_RAD_S:
            raise InputError(
                f"{self.source}: omega_rad_s up to {np.nanmax(om):.6g} rad/s, beyond any "
                f"propeller's speed ({OMEGA_MAX_RAD_S:g} rad/s = "
                f"{OMEGA_MAX_RAD_S / RPM_TO_RAD_S:.0f} rpm): the values look like rpm; name "
                "the column rpm (converted to rad/s when read)")
        if self.motor_efficiency is not None and not 0 < self.motor_efficiency <= 1:
            raise InputError(f"motor_efficiency = {self.motor_efficiency!r}: allowed 0 < eta <= 1")
        object.__setattr__(self, "absent", dict(self.absent))

    def why_absent(self, name: str) -> str:
        """Reason a quantity is missing (for messages)."""
        return self.absent.get(name, f"no {name} data")


def lever_thrust(balance_g: ArrayLike, zero_g: float,
                 lever_ratio: float = 1.0) -> NDArray[np.float64]:
    """Thrust from the lever rig of Chapter 3 [N].

    The rotor on one end of a lever pivoted at its centre pushes the other end
    down on an electronic balance: thrust = (reading - reading at zero speed) x
    lever ratio, ``lever_ratio`` = balance-side arm / rotor-side arm (1 for the
    thesis's 50 cm arm pivoted at its centre), converted with 1 gf = 9.80665 mN.
    """
    if not (math.isfinite(zero_g)):
        raise InputError(f"balance_zero_g = {zero_g!r}: must be finite [g]")
    if not (math.isfinite(lever_ratio) and lever_ratio > 0):
        raise InputError(f"lever_ratio = {lever_ratio!r}: must be > 0 (balance arm / rotor arm)")
    return (np.asarray(balance_g, dtype=np.float64) - zero_g) * lever_ratio * GRAM_FORCE_N


# --------------------------------------------------------------------------- CSV helpers


def _read_text(path: Path) -> str:
    if not path.is_file():
        raise InputError(f"rig file {str(path)!r}: no such file")
    try:
        return path.read_text(encoding="utf-8-sig")
    except UnicodeDecodeError:
        return path.read_text(encoding="latin-1")


def _float_cell(text: str, line: int, column: str, source: str) -> float:
    t = text.strip()
    if t == "":
        return math.nan
    try:
        v = float(t)
    except ValueError:
        raise InputError(
            f"{source}: line {line}, column {column!r}: {t!r} is not a number"
        ) from None
    if math.isinf(v):
        raise InputError(f"{source}: line {line}, column {column!r}: {t!r} is not finite")
    return v


_META_RE = re.compile(r"^#\s*([A-Za-z_][A-Za-z0-9_]*)\s*=\s*(.*?)\s*$")


def read_project_csv(path: str | Path, *, blades: int | None = None,
                     tachometer_options: Mapping[str, Any] | None = None) -> RigData:
    """Read a rig file in the project's CSV format (module docstring).

    Parameters
    ----------
    path : str or Path
        The CSV file.
    blades : int, optional
        Blades per propeller for the ``wav`` column (overrides ``# blades``).
    tachometer_options : mapping, optional
        Extra options for :func:`~quadmanip.identification.estimate_rotor_speed`.

    Raises
    ------
    InputError
        Unknown or duplicate columns, conflicting columns (two speed or thrust
        columns), unknown metadata, non-numeric cells, a lever rig without a
        zero reading.
    """
    p = Path(path)
    src = str(p)
    meta: dict[str, float] = {}
    rows: list[tuple[int, list[str]]] = []
    header: list[str] | None = None
    lines = _read_text(p).splitlines()
    body: list[tuple[int, str]] = []
    for i, line in enumerate(lines, start=1):
        s = line.strip()
        if not s:
            continue
        if s.startswith("#"):
            m = _META_RE.match(s)
            if m:
                key, val = m.group(1).lower(), m.group(2)
                if key not in PROJECT_METADATA:
                    raise InputError(
                        f"{src}: line {i}: unknown metadata key {key!r} (allowed: "
                        f"{', '.join(PROJECT_METADATA)}; free comments must not contain '=')"
                    )
                meta[key] = _float_cell(val, i, key, src)
            continue
        body.append((i, line))
    if not body:
        raise InputError(f"{src}: no header line (expected columns such as pwm_us,thrust_gf,...)")
    parsed = list(csv.reader([b for _, b in body]))
    header = [h.strip().lower() for h in parsed[0]]
    while header and header[-1] == "":
        header.pop()
    unknown = [h for h in header if h not in PROJECT_COLUMNS]
    if unknown:
        raise InputError(
            f"{src}: unknown column(s) {', '.join(repr(h) for h in unknown)}; allowed: "
            f"{', '.join(PROJECT_COLUMNS)} (an RCbenchmark log? use --format rcbenchmark)"
        )
    dup = sorted({h for h in header if header.count(h) > 1})
    if dup:
        raise InputError(f"{src}: duplicate column(s) {', '.join(dup)}")
    if "pwm_us" not in header:
        raise InputError(f"{src}: the required column 'pwm_us' is missing (columns: "
                         f"{', '.join(header)})")
    for group in (("omega_rad_s", "rpm"), ("thrust_n", "thrust_gf", "balance_g")):
        present = [g for g in group if g in header]
        if len(present) > 1:
            raise InputError(f"{src}: columns {' and '.join(present)} both given; use one")
    measured = [h for h in header if h not in ("pwm_us",)]
    if not measured:
        raise InputError(
            f"{src}: only 'pwm_us' given; add measurements ({', '.join(PROJECT_COLUMNS)})")
    for (lineno, _), cells in zip(body[1:], parsed[1:], strict=True):
        if len(cells) > len(header) and any(c.strip() for c in cells[len(header):]):
            raise InputError(f"{src}: line {lineno}: {len(cells)} cells for {len(header)} columns")
        rows.append((lineno, (cells + [""] * len(header))[: len(header)]))
    if not rows:
        raise InputError(f"{src}: header but no data rows")
    col = {h: i for i, h in enumerate(header)}

    def numeric(name: str) -> NDArray[np.float64] | None:
        if name not in col:
            return None
        return np.array([_float_cell(cells[col[name]], ln, name, src) for ln, cells in rows])

    pwm = numeric("pwm_us")
    assert pwm is not None
    if np.isnan(pwm).any():
        bad = rows[int(np.argmax(np.isnan(pwm)))][0]
        raise InputError(f"{src}: line {bad}: pwm_us is empty; every row needs a PWM value")
    notes: list[str] = []
    absent: dict[str, str] = {}
    omega = numeric("omega_rad_s")
    if omega is None and "rpm" in col:
        rpm = numeric("rpm")
        omega = None if rpm is None else rpm * RPM_TO_RAD_S
        notes.append("speed converted from rpm")
    if "wav" in col:
        from .tachometer import rotor_speed_from_wav  # local: avoid an import cycle

        n_blades = blades if blades is not None else meta.get("blades")
        if n_blades is None or n_blades != int(n_blades) or n_blades < 1:
            raise InputError(
                f"{src}: a wav column needs the blade count ('# blades = 2' or --blades), "
                f"got {n_blades!r}"
            )
        if omega is None:
            omega = np.full(pwm.size, np.nan)
        opts = dict(tachometer_options or {})
        n_wav = 0
        for k, (ln, cells) in enumerate(rows):
            name = cells[col["wav"]].strip()
            if not name or np.isfinite(omega[k]) or pwm[k] == 0:
                continue
            wav_path = (p.parent / name) if not Path(name).is_absolute() else Path(name)
            try:
                res = rotor_speed_from_wav(wav_path, blades=int(n_blades), **opts)
            except InputError as err:
                raise InputError(f"{src}: line {ln}: {err}") from None
            omega[k] = res.omega_rad_s
            n_wav += 1
            notes.extend(f"line {ln} ({name}): {w}" for w in res.warnings)
        notes.append(f"speed of {n_wav} row(s) from the acoustic tachometer "
                     f"({int(n_blades)} blades)")
    if omega is None:
        absent["omega_rad_s"] = "no speed data (no omega_rad_s, rpm or wav column)"
    thrust = numeric("thrust_n")
    if thrust is None and "thrust_gf" in col:
        gf = numeric("thrust_gf")
        thrust = None if gf is None else gf * GRAM_FORCE_N
        notes.append("thrust converted from gram-force (1 gf = 9.80665 mN)")
    if "balance_g" in col:
        bal = numeric("balance_g")
        assert bal is not None
        ratio = meta.get("lever_ratio", 1.0)
        if "balance_zero_g" in meta:
            zero = meta["balance_zero_g"]
            how = "'# balance_zero_g'"
        else:
            stopped = (pwm == 0) & np.isfinite(bal)
            if not stopped.any():
                raise InputError(
                    f"{src}: lever rig (balance_g) without a zero-speed reading: add a row with "
                    "pwm_us = 0 (motor stopped) or a line '# balance_zero_g = <reading>'"
                )
            zero = float(np.mean(bal[stopped]))
            how = f"mean of {int(stopped.sum())} row(s) with pwm_us = 0"
        thrust = lever_thrust(bal, zero, ratio)
        notes.append(f"lever rig: thrust = (balance - {zero:g} g [{how}]) x {ratio:g} x g0")
    if thrust is None:
        absent["thrust_N"] = "no thrust column (thrust_N, thrust_gf or balance_g)"
    torque = numeric("torque_nm")
    if torque is None:
        absent["torque_Nm"] = "no torque_Nm column"
    volt, amp = numeric("voltage_v"), numeric("current_a")
    if volt is None or amp is None:
        absent["power"] = "no voltage_V and current_A columns"
    eta = meta.get("motor_efficiency")
    return RigData(pwm_us=pwm, omega_rad_s=omega, thrust_N=thrust, torque_Nm=torque,
                   voltage_V=volt, current_A=amp, source=src, fmt="project", absent=absent,
                   motor_efficiency=eta, notes=tuple(notes))


# --------------------------------------------------------------------------- RCbenchmark


def _norm(name: str) -> str:
    """Header name normalised for matching: lower case, micro/mu -> u, no dots or spaces."""
    s = name.strip().lower().replace("\u00b5", "u").replace("\u03bc", "u")
    s = s.replace("\u00b7", "").replace("\u22c5", "").replace(".", "")
    return re.sub(r"\s+", " ", s)


_RCB_PWM = "esc signal (us)"
_RCB_THRUST = {"thrust (gf)": GRAM_FORCE_N, "thrust (kgf)": 1000 * GRAM_FORCE_N, "thrust (n)": 1.0,
               "thrust (lbf)": 4.4482216152605, "thrust (ozf)": 0.27801385095378}
_RCB_TORQUE = {"torque (nm)": 1.0, "torque (lbfft)": 1.3558179483314,
               "torque (ozfin)": 0.0070615518}
_RCB_OPTICAL = "motor optical speed (rpm)"
_RCB_ELECTRICAL = "motor electrical speed (rpm)"
_RCB_VOLT = "voltage (v)"
_RCB_AMP = "current (a)"


def read_rcbenchmark(path: str | Path) -> RigData:
    """Read an RCbenchmark (Tyto Robotics) thrust-stand log (steps test CSV).

    Uses ``ESC signal (µs)`` (required), ``Thrust`` (gf, kgf, N, lbf or ozf),
    ``Torque`` (N·m, lbf·ft or ozf·in), ``Voltage (V)``, ``Current (A)`` and the
    speed: ``Motor Optical Speed (RPM)`` when it holds readings, else ``Motor
    Electrical Speed (RPM)`` (which RCbenchmark converts with the motor pole count
    configured in the app; the log does not record it).  A UTF-8 BOM is accepted.

    Raises
    ------
    InputError
        Without the ESC signal column, or for non-numeric cells.
    """
    p = Path(path)
    src = str(p)
    reader = csv.reader(_read_text(p).splitlines())
    try:
        header = next(reader)
    except StopIteration:
        raise InputError(f"{src}: empty file") from None
    names = [_norm(h) for h in header]
    if _RCB_PWM not in names:
        shown = ", ".join(repr(h.strip()) for h in header[:6] if h.strip())
        raise InputError(
            f"{src}: not an RCbenchmark log: no 'ESC signal (µs)' column (found {shown}, ...); "
            "for the project's format use --format project"
        )
    col = {n: i for i, n in enumerate(names)}
    data_rows = [(i, r) for i, r in enumerate(reader, start=2) if any(c.strip() for c in r)]

    def column(name: str, scale: float = 1.0) -> NDArray[np.float64] | None:
        if name not in col:
            return None
        j = col[name]
        vals = [_float_cell(r[j] if j < len(r) else "", ln, header[j].strip(), src)
                for ln, r in data_rows]
        return np.array(vals) * scale

    pwm_all = column(_RCB_PWM)
    assert pwm_all is not None
    keep = np.isfinite(pwm_all)
    if not keep.any():
        raise InputError(f"{src}: no row has an ESC signal value")
    notes: list[str] = []
    if (~keep).any():
        notes.append(f"{int((~keep).sum())} row(s) without an ESC signal skipped")
    absent: dict[str, str] = {}

    def pick(name: str, scale: float = 1.0) -> NDArray[np.float64] | None:
        a = column(name, scale)
        return None if a is None else a[keep]

    thrust = None
    for name, scale in _RCB_THRUST.items():
        if name in col:
            thrust = pick(name, scale)
            break
    if thrust is None:
        absent["thrust_N"] = "no Thrust column"
    torque = None
    for name, scale in _RCB_TORQUE.items():
        if name in col:
            torque = pick(name, scale)
            break
    if torque is None:
        absent["torque_Nm"] = "no Torque column"
    omega = None
    opt, ele = pick(_RCB_OPTICAL), pick(_RCB_ELECTRICAL)

    def has_readings(a: NDArray[np.float64] | None) -> bool:
        return a is not None and bool(np.any(np.nan_to_num(a) > 0))

    if has_readings(opt):
        assert opt is not None
        omega = opt * RPM_TO_RAD_S
        notes.append("speed from 'Motor Optical Speed (RPM)'")
    elif has_readings(ele):
        assert ele is not None
        omega = ele * RPM_TO_RAD_S
        notes.append("speed from 'Motor Electrical Speed (RPM)' (converted by RCbenchmark with "
                     "the configured motor pole count, not recorded in the log)")
    else:
        found = [n for n, a in (("'Motor Optical Speed (RPM)'", opt),
                                ("'Motor Electrical Speed (RPM)'", ele)) if a is not None]
        absent["omega_rad_s"] = "no speed data (" + (
            " and ".join(found) + " are 0 in every row" if found else "no speed column") + ")"
    volt, amp = pick(_RCB_VOLT), pick(_RCB_AMP)
    if volt is None or amp is None:
        absent["power"] = "no 'Voltage (V)' and 'Current (A)' columns"
    return RigData(pwm_us=pwm_all[keep], omega_rad_s=omega, thrust_N=thrust, torque_Nm=torque,
                   voltage_V=volt, current_A=amp, source=src, fmt="rcbenchmark",
                   absent=absent, notes=tuple(notes))


def read_rig(path: str | Path, fmt: str = "auto", **options: Any) -> RigData:
    """Read a rig file: ``fmt`` = ``"project"``, ``"rcbenchmark"`` or ``"auto"`` (by header).

    ``options`` go to :func:`read_project_csv` (``blades``, ``tachometer_options``).
    """
    fmt = fmt.lower()
    options = {k: v for k, v in options.items() if v is not None}
    if fmt not in ("auto", "project", "rcbenchmark"):
        raise InputError(f"format = {fmt!r}: allowed auto, project, rcbenchmark")
    p = Path(path)
    if fmt == "auto":
        first = next((ln for ln in _read_text(p).splitlines()
                      if ln.strip() and not ln.lstrip().startswith("#")), "")
        fmt = "rcbenchmark" if "esc signal" in _norm(first) else "project"
    if fmt == "rcbenchmark":
        if options:
            raise InputError(f"options {sorted(options)} apply to the project format only")
        return read_rcbenchmark(p)
    return read_project_csv(p, **options)
