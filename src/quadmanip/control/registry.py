"""The controller registry: the one list of controller kinds.

Scenario validation (``controller = ...``), the CLI's choices, :func:`make_controller`
and the compiled dispatcher (:func:`quadmanip.control.dispatch.controller_step`) all
read :data:`CONTROLLER_KINDS`.  A kind's integer id is its position here.  Adding a
controller: one module with a :class:`~quadmanip.control.base.CompiledController`
subclass, and one entry below (``CONTRIBUTING.md``).
"""

from __future__ import annotations

from .attitude import AttitudeController
from .base import CompiledController
from .dflc import DFLCController
from .external import ExternalController
from .fbl import FBLController
from .fmrlc import FMRLCController
from .residual import ResidualDFLC, ResidualFBL, ResidualFMRLC
from .setpoint import SetpointController

__all__ = ["CONTROLLER_KINDS", "MISSION_CONTROLLERS", "kind_of", "by_name"]

#: Every controller kind, in id order (never reorder: append).
CONTROLLER_KINDS: tuple[type[CompiledController], ...] = (
    FBLController,
    DFLCController,
    FMRLCController,
    AttitudeController,
    ExternalController,
    ResidualFBL,
    ResidualDFLC,
    ResidualFMRLC,
    SetpointController,
)

#: The controllers a mission scenario may name (those flying the arm plant), in order.
MISSION_CONTROLLERS: tuple[str, ...] = tuple(
    c.name for c in CONTROLLER_KINDS if c.plant == "arm")


def kind_of(cls: type[CompiledController]) -> int:
    """The id of controller class ``cls``."""
    return CONTROLLER_KINDS.index(cls)


def by_name(name: str) -> type[CompiledController]:
    """The controller class called ``name`` (``KeyError`` otherwise)."""
    for c in CONTROLLER_KINDS:
        if c.name == name:
            return c
    raise KeyError(name)
