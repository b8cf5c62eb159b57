"""Input checks shared by the typed Python APIs (before any compiled work starts).

Also the one formatter of pydantic validation errors (:func:`validation_message`):
every record (parameters, scenario, gains, sensor specs, rotor fits) reports *all*
its errors on one line, joined with ``"; "``, each naming the key, the value and
the rule, so the CLI's one-line reason lists everything wrong with a file at once.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from pydantic import ValidationError

from .errors import InputError

#: Longest value shown in a message (a 5000-deep nested array stays one short line).
_MAX_SHOWN = 60


def shown(value: Any) -> str:
    """``repr(value)`` cut to a readable length for one-line messages."""
    try:
        text = repr(value)
    except RecursionError:  # a pathologically nested input
        text = f"<deeply nested {type(value).__name__}>"
    return text if len(text) <= _MAX_SHOWN else text[:_MAX_SHOWN - 5] + " ...>"


def format_loc(loc: tuple[Any, ...], *, one_based: bool = False) -> str:
    """``rotors[1].K_F`` style key of a pydantic error location."""
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part + 1 if one_based else part}]"
        else:
            out += ("." if out else "") + str(part)
    return out


def _rule(e: Any) -> str:
    msg = str(e["msg"]).removeprefix("Value error, ")
    if isinstance(e.get("input"), bool) and e["type"] in ("float_type", "int_type",
                                                          "float_parsing", "int_parsing"):
        return "must be a number (true/false is not a number)"
    return msg


def validation_message(err: ValidationError, *, prefix: str = "", one_based: bool = False,
                       unit_of: Callable[[tuple[Any, ...]], str] | None = None) -> str:
    """Every error of ``err`` on one line, joined with ``"; "``.

    Parameters
    ----------
    err : pydantic.ValidationError
    prefix : str
        Put before each key (``"gains."``, ``"estimator_gains."``).
    one_based : bool
        Number list entries from 1 (the thesis numbers rotors 1-4).
    unit_of : callable, optional
        ``loc -> " [unit; source]"`` appended to value errors.

    Returns
    -------
    str
        ``"key = value: rule; other: missing (required); ..."``.
    """
    parts = []
    for e in err.errors():
        loc = tuple(e["loc"])
        key = prefix + format_loc(loc, one_based=one_based) if loc else prefix.rstrip(".")
        unit = unit_of(loc) if unit_of is not None and loc else ""
        if e["type"] == "missing":
            parts.append(f"{key}: missing (required){unit}")
        elif e["type"] == "extra_forbidden":
            parts.append(f"{key}: unknown key")
        elif isinstance(e.get("input"), dict) or not key:  # a rule across fields of a table
            parts.append(f"{key}: {_rule(e)}" if key else _rule(e))
        else:
            parts.append(f"{key} = {shown(e.get('input'))}: {_rule(e)}{unit}")
    return "; ".join(parts)


def vector(name: str, value: Any, size: int) -> np.ndarray:
    """``value`` as a contiguous float64 vector of ``size`` finite entries.

    Raises
    ------
    InputError
        Naming ``name``, the shape or the offending entries.
    """
    try:
        arr = np.ascontiguousarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError(f"{name} = {value!r}: must be an array of {size} numbers") from None
    if arr.ndim == 0 and size == 1:
        arr = arr.reshape(1)
    if arr.shape != (size,):
        raise InputError(f"{name} has shape {arr.shape}: must have shape ({size},)")
    if not np.all(np.isfinite(arr)):
        bad = np.flatnonzero(~np.isfinite(arr)).tolist()
        raise InputError(f"{name} = {arr.tolist()}: entries {bad} are not finite")
    return arr


def scalar(name: str, value: Any, *, lo: float | None = None, hi: float | None = None,
           lo_open: bool = False) -> float:
    """``value`` as a finite float within ``[lo, hi]`` (``(lo, hi]`` if ``lo_open``)."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{name} = {value!r}: must be a number") from None
    if not np.isfinite(x):
        raise InputError(f"{name} = {x}: must be finite")
    if lo is not None and (x < lo or (lo_open and x == lo)):
        rule = f"> {lo}" if lo_open else f">= {lo}"
        raise InputError(f"{name} = {x}: must be {rule}")
    if hi is not None and x > hi:
        raise InputError(f"{name} = {x}: must be <= {hi}")
    return x


def array(name: str, value: Any, *, ndim: int | None = None, shape_tail: tuple[int, ...] = ()
          ) -> np.ndarray:
    """``value`` as a float64 array with all entries finite, checked for shape."""
    try:
        arr = np.ascontiguousarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError(f"{name}: must be a numeric array") from None
    if ndim is not None and arr.ndim != ndim:
        raise InputError(f"{name} has {arr.ndim} dimensions (shape {arr.shape}): must have {ndim}")
    if shape_tail and arr.shape[arr.ndim - len(shape_tail):] != shape_tail:
        raise InputError(f"{name} has shape {arr.shape}: trailing shape must be {shape_tail}")
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{name}: contains {int(np.sum(~np.isfinite(arr)))} non-finite entries")
    return arr


def read_text(path: Any, *, what: str = "file", limit: int = 64 * 1024 * 1024) -> str:
    """The UTF-8 text of a small input file (scenario, parameter set), checked first.

    A UTF-8 byte-order mark is dropped (editors on Windows write one; TOML parsers
    then report a syntax error at line 1); a binary file (NUL bytes, or not UTF-8)
    is named as such instead of being parsed; a file above ``limit`` bytes, a
    folder or an unreadable file is refused.

    Raises
    ------
    InputError
        Naming the file and what it is.
    """
    from pathlib import Path

    p = Path(path)
    try:
        if p.is_dir():
            raise InputError(f"{what} {str(p)!r}: is a folder, not a file")
        size = p.stat().st_size
        if size > limit:
            raise InputError(f"{what} {str(p)!r}: {size} bytes, larger than the {limit} "
                             "allowed for a text file of this kind")
        raw = p.read_bytes()
    except OSError as exc:
        raise InputError(f"{what} {str(p)!r}: cannot read ({exc.strerror or exc})") from None
    if b"\x00" in raw[:65536]:
        raise InputError(f"{what} {str(p)!r}: a binary file (NUL bytes), not a TOML text file")
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError as err:
        raise InputError(f"{what} {str(p)!r}: not UTF-8 text (byte {err.start}: "
                         f"{raw[err.start:err.start + 1]!r}); a binary file?") from None


def parse_toml(text: str, origin: str) -> dict[str, Any]:
    """``tomllib.loads`` with a one-line :class:`InputError` naming ``origin``."""
    import tomllib

    try:
        return tomllib.loads(text.removeprefix("\ufeff"))
    except tomllib.TOMLDecodeError as err:
        raise InputError(f"{origin}: TOML syntax error: {err}") from None
    except RecursionError:
        raise InputError(f"{origin}: nested too deeply to be a scenario or parameter file"
                         ) from None
