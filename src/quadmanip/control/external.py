"""The external controller kind: the command comes from outside the loop.

:class:`quadmanip.sim.engine.Engine` steps the loop one control sample (or a chunk)
at a time; with this kind it writes the caller's command into ``cparams`` before
each sample and the kernel copies it out (``docs/engine.md``).  Gym environments
and hardware-in-the-loop drivers use it.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..params import SystemParams
from ..signals import C_SIZE
from .base import CompiledController

__all__ = ["ExternalController", "external_step"]


@njit(cache=True, error_model="numpy", _nrt=False)
def external_step(cp, cs, p, t, meas, ref, cmd):
    """Copy the held external command ``cp`` (C_SIZE,) into ``cmd``."""
    for i in range(C_SIZE):
        cmd[i] = cp[i]


class ExternalController(CompiledController):
    """A controller whose command is set from Python (:meth:`set_command`)."""

    name = "external"
    kernel = staticmethod(external_step)
    gains_type = None
    plant = "any"

    def __init__(self, params: SystemParams, dt: float = 1.8e-3) -> None:
        super().__init__(params, dt)
        self.cparams = np.zeros(C_SIZE)
        self.cstate = np.zeros(0)

    def set_command(self, cmd: np.ndarray) -> None:
        """Hold ``cmd`` (C_SIZE,: :data:`quadmanip.signals.COMMAND`) from the next sample."""
        self.cparams[:] = cmd

    def reset(self) -> None:
        """Zero the held command."""
        self.cparams[:] = 0.0
