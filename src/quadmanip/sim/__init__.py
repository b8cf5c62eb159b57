"""The simulator: it wires trajectory, control, allocation and dynamics in one compiled loop.

>>> from quadmanip.sim import default_scenario, simulate
>>> result = simulate(default_scenario())            # doctest: +SKIP
>>> result.status, result.summary()["stable"]        # doctest: +SKIP
('completed', True)

The order of the stages within a sample is documented in
:mod:`quadmanip.sim._loop`; :class:`Engine` (:mod:`quadmanip.sim.engine`) is its one
Python driver, which also steps the loop one sample at a time with an external
command (``docs/engine.md``); :func:`simulate_batch` flies many missions in one
compiled call, vehicles across the cores (:mod:`quadmanip.sim.batch`).

A diverging run stops with the time and the variable named in
:attr:`SimResult.message` and keeps everything computed up to the last good sample.

``estimator = "dcm"`` flies every controller on the estimate from the simulated
sensors (:mod:`quadmanip.sim.sensing`); ``rig = "roll" | "pitch" | "yaw"`` runs a
test rig instead of a mission (:mod:`quadmanip.sim.rig`, ``docs/rigs.md``).
"""

from __future__ import annotations

from collections.abc import Callable

from ..control import CompiledController
from .batch import BatchRun, iter_batch, simulate_batch
from .columns import CSV_COLUMNS, LOG_COLUMNS
from .engine import Engine, prepare
from .result import SimResult
from .scenario import (
    BUILTIN_SCENARIOS,
    Scenario,
    ScenarioError,
    default_scenario,
    load_scenario,
)
from .sensing import Sensing

__all__ = [
    "BUILTIN_SCENARIOS",
    "BatchRun",
    "CSV_COLUMNS",
    "Engine",
    "LOG_COLUMNS",
    "Scenario",
    "ScenarioError",
    "Sensing",
    "SimResult",
    "default_scenario",
    "iter_batch",
    "load_scenario",
    "prepare",
    "simulate",
    "simulate_batch",
]


def simulate(scenario: Scenario | None = None, *, controller: CompiledController | None = None,
             progress: Callable[[float], None] | None = None) -> SimResult:
    """Fly ``scenario`` (default: the thesis mission, or a test rig) and return the
    :class:`SimResult` (``Engine(scenario, controller=controller).run(progress)``).

    Parameters
    ----------
    scenario : Scenario, optional
        Default :func:`default_scenario`.
    controller : CompiledController, optional
        A ready controller (its ``dt`` must equal the scenario's control period);
        default: the scenario's ``controller`` with its ``gains``.
    progress : callable, optional
        Called with the completed fraction after every chunk (~1 simulated second).
    """
    return Engine(scenario, controller=controller).run(progress)
