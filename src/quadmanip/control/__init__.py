"""Controllers of the quadrotor manipulation system (thesis Chapter 5).

* ``"fbl"``: :class:`~quadmanip.control.fbl.FBLController`, feedback-linearization PID;
* ``"dflc"``: :class:`~quadmanip.control.dflc.DFLCController`, direct fuzzy logic control;
* ``"fmrlc"``: :class:`~quadmanip.control.fmrlc.FMRLCController`, fuzzy model reference
  learning control.

All implement :class:`~quadmanip.control.base.Controller` (``reset()``,
``step(t, measurement, reference) -> Command``) over one compiled kernel each,
which the simulator's compiled loop calls through
:func:`~quadmanip.control.dispatch.controller_step`.  The one list of kinds is
:data:`~quadmanip.control.registry.CONTROLLER_KINDS` (also the rigs' ``"attitude"``
PID and the ``"external"`` command of :class:`quadmanip.sim.engine.Engine`).
The fuzzy inference core is :mod:`quadmanip.control.fuzzy`.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from pydantic import ValidationError

from ..errors import InputError
from ..params import SystemParams
from .base import (
    C_PHI_D,
    C_SIZE,
    C_THETA_D,
    M_SIZE,
    Command,
    CompiledController,
    Controller,
    Measurement,
    Reference,
)
from .dflc import DFLCController, DFLCGains
from .fbl import FBLController, FBLGains
from .fmrlc import FMRLCController, FMRLCGains
from .registry import CONTROLLER_KINDS, MISSION_CONTROLLERS, by_name

__all__ = [
    "C_PHI_D",
    "C_SIZE",
    "C_THETA_D",
    "CONTROLLERS",
    "CONTROLLER_KINDS",
    "M_SIZE",
    "Command",
    "CompiledController",
    "Controller",
    "DFLCController",
    "DFLCGains",
    "FMRLCController",
    "FMRLCGains",
    "FBLController",
    "FBLGains",
    "Measurement",
    "Reference",
    "make_controller",
]

#: Mission controller names (scenario ``controller = ...``) and their classes, read
#: from :data:`~quadmanip.control.registry.CONTROLLER_KINDS` (the one list).
CONTROLLERS: dict[str, type[CompiledController]] = {
    n: by_name(n) for n in MISSION_CONTROLLERS}
#: Each mission controller's gains record.
GAINS: dict[str, type[Any]] = {n: c.gains_type for n, c in CONTROLLERS.items()}


def make_controller(name: str, params: SystemParams, dt: float,
                    gains: Mapping[str, Any] | None = None) -> CompiledController:
    """Build controller ``name`` with optional gain overrides (validated).

    Raises
    ------
    InputError
        Unknown controller name or invalid gains (naming the key).
    """
    if name not in CONTROLLERS:
        raise InputError(
            f"controller = {name!r}: allowed values are {', '.join(CONTROLLERS)}"
        )
    record = None
    if gains:
        if not all(isinstance(k, str) for k in gains):
            raise InputError(f"gains: keys must be names, got {list(gains)!r}")
        try:
            record = GAINS[name](**dict(gains))
        except ValidationError as err:
            parts = []
            for e in err.errors():
                key = ".".join(str(x) for x in e["loc"])
                if e["type"] == "extra_forbidden":
                    parts.append(f"gains.{key}: unknown key for controller {name!r}")
                else:
                    parts.append(f"gains.{key} = {e.get('input')!r}: {e['msg']}")
            raise InputError("; ".join(parts)) from None
    cls = CONTROLLERS[name]
    return cls(params, dt, record) if record is not None else cls(params, dt)
