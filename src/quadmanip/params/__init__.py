"""System parameters: frozen, validated records loaded from TOML.

>>> from quadmanip.params import thesis, load_params
>>> p = thesis()                      # Table "System Parameters" + per-rotor fits
>>> p.body.m, p.arm.L1
(1.0, 0.07)
>>> q = load_params("thesis_identified")   # per-rotor K_F_j, K_M_j

A missing, unknown, non-finite, wrongly signed or out-of-range value raises
:class:`ParameterError` naming the key, the value and what is allowed, before any
computation starts.
"""

from __future__ import annotations

import json
import math
import tomllib
from collections.abc import Iterator, Mapping
from functools import cache
from importlib import resources
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ValidationError

from .._fields import field_unit
from .._validate import parse_toml, read_text, validation_message
from ..errors import InputError
from .layout import P_SIZE, rotor_index, to_array
from .records import (
    GRAM_FORCE_N,
    ArmParams,
    BodyParams,
    EnvironmentParams,
    RotorParams,
    SystemParams,
)

__all__ = [
    "GRAM_FORCE_N",
    "ArmParams",
    "BodyParams",
    "EnvironmentParams",
    "NAMED_SETS",
    "P_SIZE",
    "ParameterError",
    "RotorParams",
    "SystemParams",
    "describe",
    "dump_toml",
    "load_params",
    "params_from_dict",
    "rotor_index",
    "thesis",
    "thesis_identified",
    "to_array",
    "with_overrides",
]

#: Parameter sets shipped with the package (``quadmanip/data/<name>.toml``).
NAMED_SETS: tuple[str, ...] = ("thesis", "thesis_identified")


class ParameterError(InputError):
    """A parameter file or record is invalid; the message names key, value and rule."""


def _unit_of(loc: tuple[Any, ...]) -> str:
    """Unit and source of the field at ``loc``, for error messages."""
    model: Any = SystemParams
    for part in loc:
        if isinstance(part, int):
            continue
        if part == "rotors":
            model = RotorParams
            continue
        fields = getattr(model, "model_fields", None)
        if not fields or part not in fields:
            return ""
        info = fields[part]
        ann = info.annotation
        if isinstance(ann, type) and issubclass(ann, BaseModel):
            model = ann
            continue
        unit, source = field_unit(info)
        return f" [{unit}; {source}]" if unit else ""
    return ""


def _raise_from(err: ValidationError, origin: str) -> None:
    # one line (rotors numbered 1-4 as in the thesis): the CLI prints it as its reason
    msg = validation_message(err, one_based=True, unit_of=_unit_of)
    raise ParameterError(f"invalid parameters in {origin}: {msg}") from None


def params_from_dict(data: Mapping[str, Any], origin: str = "<dict>") -> SystemParams:
    """Validate a mapping (the TOML structure) into :class:`SystemParams`.

    Parameters
    ----------
    data : Mapping
        Keys ``name``, ``description``, ``body``, ``rotors`` (list of 4 tables),
        ``arm``, ``environment``.
    origin : str
        Where the data came from, used in error messages.

    Raises
    ------
    ParameterError
        Naming every offending key, its value and the rule.
    """
    try:
        return SystemParams.model_validate(dict(data))
    except ValidationError as err:
        _raise_from(err, origin)
        raise  # unreachable


def _named_path(name: str) -> Any:
    return resources.files("quadmanip").joinpath("data", f"{name}.toml")


@cache
def _load_named(name: str) -> SystemParams:
    text = _named_path(name).read_text(encoding="utf-8")
    return params_from_dict(tomllib.loads(text), origin=f"named set {name!r}")


def load_params(source: str | Path) -> SystemParams:
    """Load parameters from a named set (``"thesis"``, ``"thesis_identified"``) or a TOML file.

    Raises
    ------
    ParameterError
        On a missing file, a TOML syntax error or an invalid value.
    """
    if isinstance(source, str) and source in NAMED_SETS:
        return _load_named(source)
    path = Path(source)
    if not path.is_file():
        raise ParameterError(
            f"parameter source {str(source)!r}: no such file, and not a named set "
            f"(allowed: {', '.join(NAMED_SETS)})"
        )
    try:
        data = parse_toml(read_text(path, what="parameter file"), str(path))
    except InputError as err:
        raise ParameterError(str(err)) from None
    return params_from_dict(data, origin=str(path))


def thesis() -> SystemParams:
    """The thesis's simulation parameters (Table ``sys_par``; rotor 1's K_F, K_M for all)."""
    return _load_named("thesis")


def thesis_identified() -> SystemParams:
    """Table ``sys_par`` with the per-rotor identified K_F_j, K_M_j (Table ``vales_KF_KM``)."""
    return _load_named("thesis_identified")


def _as_plain(params: SystemParams) -> dict[str, Any]:
    return params.model_dump(mode="python")


def with_overrides(params: SystemParams, overrides: Mapping[str, Any]) -> SystemParams:
    """A copy of ``params`` with dotted-key overrides, re-validated.

    >>> p = with_overrides(thesis(), {"arm.b1": 0.01, "rotors.1.K_F": 1.6e-5})

    Rotors are numbered 1-4 as in the thesis (``rotors.1`` is rotor 1).

    Raises
    ------
    ParameterError
        For an unknown key or an invalid value.
    """
    data = _as_plain(params)
    data["rotors"] = list(data["rotors"])
    for key, value in overrides.items():
        if not isinstance(key, str):
            raise ParameterError(f"override key {key!r}: must be a dotted string like 'arm.b1'")
        parts = key.split(".")
        node: Any = data
        for i, part in enumerate(parts):
            last = i == len(parts) - 1
            if isinstance(node, list):
                n_rot = len(node)
                if not (part.isdigit() and 1 <= int(part) <= n_rot):
                    raise ParameterError(
                        f"override {key!r}: {part!r} is not a rotor number (allowed: 1-{n_rot})"
                    )
                idx = int(part) - 1
                if last:
                    node[idx] = value
                else:
                    node = node[idx]
            elif isinstance(node, dict):
                if part not in node and not (last and part in ("c_gf", "d_gf")):
                    raise ParameterError(f"override {key!r}: unknown key {part!r}")
                if last:
                    if part in ("c_gf", "d_gf"):
                        node.pop(part[0], None)
                    node[part] = value
                else:
                    node = node[part]
            else:
                raise ParameterError(f"override {key!r}: {part!r} is not a table")
    return params_from_dict(data, origin="overrides")


def describe(params: SystemParams) -> Iterator[tuple[str, float | str, str, str]]:
    """Rows ``(key, value, unit, source)`` of every field, for display."""

    def walk(model: BaseModel, prefix: str) -> Iterator[tuple[str, float | str, str, str]]:
        for fname, info in type(model).model_fields.items():
            val = getattr(model, fname)
            key = f"{prefix}{fname}"
            if isinstance(val, BaseModel):
                yield from walk(val, key + ".")
            elif isinstance(val, tuple):
                for i, item in enumerate(val):
                    yield from walk(item, f"{key}[{i + 1}].")
            else:
                yield key, val, *field_unit(info)

    yield from walk(params, "")


def _toml_value(v: Any) -> str:
    if isinstance(v, str):
        # a JSON string is a valid TOML basic string (same escapes, incl. newlines)
        return json.dumps(v)
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float) and not math.isfinite(v):
        raise ParameterError(f"cannot write non-finite value {v!r}")
    return repr(float(v)) if isinstance(v, float) else str(v)


def dump_toml(params: SystemParams) -> str:
    """Serialise ``params`` to the TOML format :func:`load_params` reads (SI units)."""
    data = _as_plain(params)
    lines = [f"name = {_toml_value(data['name'])}",
             f"description = {_toml_value(data['description'])}", ""]
    for section in ("body", "arm", "environment"):
        lines.append(f"[{section}]")
        for k, v in data[section].items():
            if v is None:
                continue
            lines.append(f"{k} = {_toml_value(v)}")
        lines.append("")
    lines.append("# thrust fit c, d in N (the thesis gives gf: keys c_gf, d_gf also accepted)")
    for rotor in data["rotors"]:
        lines.append("[[rotors]]")
        for k, v in rotor.items():
            lines.append(f"{k} = {_toml_value(v)}")
        lines.append("")
    return "\n".join(lines)
