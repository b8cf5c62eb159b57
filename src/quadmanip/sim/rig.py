"""Test-rig runs (thesis Chapter 3, "Testing and Results"; ``docs/rigs.md``).

:func:`simulate_rig` flies a scenario with ``rig = "roll" | "pitch" | "yaw"``: the
quadrotor alone (arm absent) on a pivot through its centre of mass that frees one
rotation (plant ``"pivot"``: :mod:`quadmanip.sim.plants`), the attitude FBL PID of Eqs.
FBL_Ta1-FBL_uep (:mod:`quadmanip.control.attitude`) at the scenario's control
period (the thesis's 1.8 ms), on the DCM estimate from the simulated sensors
(``estimator = "dcm"``, the built-in rigs) or on the true attitude
(``estimator = "none"``), to the ``[[setpoint]]`` steps.
"""

from __future__ import annotations

from collections.abc import Callable

from pydantic import ValidationError

from .._validate import validation_message
from ..control.attitude import AttitudeGains
from ..errors import InputError
from .scenario import Scenario
from .summary import THESIS_BANDS_DEG

__all__ = ["RIG_AXES", "THESIS_BANDS_DEG", "rig_gains", "simulate_rig"]

#: Free axis of each rig: 0 roll (body x), 1 pitch (body y), 2 yaw (z, bearing).
RIG_AXES: dict[str, int] = {"roll": 0, "pitch": 1, "yaw": 2}


def rig_gains(scenario: Scenario) -> AttitudeGains:
    """The scenario's attitude gains (defaults with its ``[gains]`` overrides)."""
    try:
        return AttitudeGains.model_validate(dict(scenario.gains))
    except ValidationError as err:
        raise InputError(validation_message(err, prefix="gains.")
                         + " (rig gains: phi, theta, psi = [Kp, Kd, Ki], integral_limit)"
                         ) from None


def simulate_rig(sc: Scenario, *, progress: Callable[[float], None] | None = None):
    """Run a rig scenario; returns a :class:`~quadmanip.sim.SimResult` (log columns as a
    mission's, with the joints and the end effector NaN: the arm is absent).  The same
    loop as a mission's (:mod:`quadmanip.sim._loop`) with the ``"pivot"`` plant, the
    ``"steps"`` reference and the ``"attitude"`` controller."""
    from .engine import Engine

    if not sc.is_rig:
        raise InputError(f"scenario {sc.name!r}: rig = 'none' (not a rig scenario)")
    return Engine(sc).run(progress)
