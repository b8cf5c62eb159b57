"""Field helpers shared by every validated record (parameters, sensor specs, gains).

One place for two things that were written three times before:

* :data:`Real` and :data:`Count`: numbers in pydantic *strict* mode, so that a
  TOML ``true`` is never taken as ``1.0`` (``duration = true``, ``body.m = true``
  were accepted by pydantic's lax mode), nor a string ``"1.0"`` as a number.
  Integers are still accepted where a float is asked for (``m = 1``).
* :func:`unit_field`: a pydantic ``Field`` carrying the physical ``unit`` and the
  thesis ``source`` as ``json_schema_extra`` metadata; :func:`field_unit` reads it
  back (error messages, ``params describe``, the docs tables).
"""

from __future__ import annotations

from typing import Annotated, Any

from pydantic import Field, Strict
from pydantic.fields import FieldInfo

__all__ = ["Count", "Real", "field_unit", "unit_field"]

#: A float field that refuses booleans and strings (ints are widened to float).
Real = Annotated[float, Strict()]
#: An int field that refuses booleans, floats and strings.
Count = Annotated[int, Strict()]


def unit_field(default: Any = ..., *, unit: str, source: str, description: str,
               **constraints: Any) -> Any:
    """A pydantic field with ``unit`` and ``source`` attached as metadata.

    Parameters
    ----------
    default
        The default value (``...``: required).
    unit : str
        SI unit (``"kg m^2"``, ``"rad/s"``, ``"-"``).
    source : str
        Where the value comes from (thesis table or equation, datasheet).
    description : str
        One line for the docs and ``params describe``.
    **constraints
        Passed to :func:`pydantic.Field` (``gt``, ``le``, ...).
    """
    return Field(default, description=description,
                 json_schema_extra={"unit": unit, "source": source}, **constraints)


def field_unit(info: FieldInfo) -> tuple[str, str]:
    """``(unit, source)`` of a field made by :func:`unit_field` (empty strings otherwise)."""
    extra = info.json_schema_extra
    if isinstance(extra, dict):
        return str(extra.get("unit", "")), str(extra.get("source", ""))
    return "", ""
