"""Residual controller kinds: a mission controller's command plus a residual set from
outside (the gym environments' ``action="residual"``, :mod:`quadmanip.gym`).

Each kind wraps one mission controller's kernel: ``cparams = [residual (NU), the
inner controller's cparams]`` and the inner controller's ``cstate``; a sample runs
the inner kernel unchanged and adds the residual to the input ``u`` (thrust, body
torques, joint torques).  With a zero residual the command is the inner
controller's to the bit (``x + 0.0 == x``), so an episode equals ``simulate()`` of
the same scenario (``tests/gym/test_residual.py``).  Not mission controllers by
name (``plant = "any"``): the environments build them around the scenario's.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np
from numba import njit

from ..state import NU
from .base import CompiledController
from .dflc import dflc_step
from .fbl import fbl_step
from .fmrlc import fmrlc_step

__all__ = ["RESIDUAL_OF", "ResidualController", "residual_for"]


@njit(cache=True, error_model="numpy", _nrt=False, inline="always")
def _add_residual(cp, cmd):
    for i in range(NU):
        cmd[i] += cp[i]


@njit(cache=True, error_model="numpy", _nrt=False)
def residual_fbl_step(cp, cs, p, t, meas, ref, cmd):
    """FBL's command plus the residual ``cp[:NU]``."""
    fbl_step(cp[NU:], cs, p, t, meas, ref, cmd)
    _add_residual(cp, cmd)


@njit(cache=True, error_model="numpy", _nrt=False)
def residual_dflc_step(cp, cs, p, t, meas, ref, cmd):
    """DFLC's command plus the residual ``cp[:NU]``."""
    dflc_step(cp[NU:], cs, p, t, meas, ref, cmd)
    _add_residual(cp, cmd)


@njit(cache=True, error_model="numpy", _nrt=False)
def residual_fmrlc_step(cp, cs, p, t, meas, ref, cmd):
    """FMRLC's command plus the residual ``cp[:NU]``."""
    fmrlc_step(cp[NU:], cs, p, t, meas, ref, cmd)
    _add_residual(cp, cmd)


class ResidualController:
    """Mixin of the residual kinds (each concrete kind is also a
    :class:`CompiledController`): built around a ready inner controller.

    Parameters
    ----------
    inner : CompiledController
        The mission controller whose command the residual is added to (its memory is
        shared: the residual kind's ``cstate`` is the inner one's).
    """

    name: ClassVar[str] = "residual"
    plant: ClassVar[str] = "any"
    gains_type: ClassVar[object] = None
    #: The inner controller's name.
    inner_name: ClassVar[str] = ""
    cparams: np.ndarray
    cstate: np.ndarray

    def __init__(self, inner: CompiledController) -> None:
        if inner.name != self.inner_name:
            raise ValueError(f"{type(self).__name__} wraps {self.inner_name!r}, got "
                             f"{inner.name!r}")
        super().__init__(inner.params, inner.dt)  # type: ignore[call-arg]
        self.inner = inner
        self.p_nom = inner.p_nom
        self.cparams = np.concatenate([np.zeros(NU), inner.cparams])
        self.cstate = inner.cstate

    def set_residual(self, residual: np.ndarray) -> None:
        """Hold ``residual`` (NU,: layout ``quadmanip.state.U*``) from the next sample."""
        self.cparams[:NU] = residual

    def reset(self) -> None:
        """Reset the inner controller's memory and zero the residual."""
        self.inner.reset()
        self.cstate = self.inner.cstate
        self.cparams[:NU] = 0.0


class ResidualFBL(ResidualController, CompiledController):
    """FBL plus a residual."""

    name = "residual_fbl"
    inner_name = "fbl"
    kernel = staticmethod(residual_fbl_step)


class ResidualDFLC(ResidualController, CompiledController):
    """DFLC plus a residual."""

    name = "residual_dflc"
    inner_name = "dflc"
    kernel = staticmethod(residual_dflc_step)


class ResidualFMRLC(ResidualController, CompiledController):
    """FMRLC plus a residual."""

    name = "residual_fmrlc"
    inner_name = "fmrlc"
    kernel = staticmethod(residual_fmrlc_step)


#: The residual kind of each mission controller.
RESIDUAL_OF: dict[str, type[ResidualController]] = {
    c.inner_name: c for c in (ResidualFBL, ResidualDFLC, ResidualFMRLC)}


def residual_for(inner: CompiledController) -> CompiledController:
    """The residual kind around ``inner``."""
    ctrl = RESIDUAL_OF[inner.name](inner)
    assert isinstance(ctrl, CompiledController)
    return ctrl
