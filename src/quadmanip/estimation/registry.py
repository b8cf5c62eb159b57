"""The estimator registry: the one list of what a scenario's ``estimator`` may name.

Scenario validation (``estimator = ...``), the CLI's ``--estimator`` choices
(``simulate``, ``sweep``, ``tune``) and the engine (whether the run builds the simulated
sensors and the estimator's sensing bundle) all read :data:`ESTIMATOR_KINDS`.  Adding
an estimator: its kernels behind the sensing stage (``quadmanip.sim._sensing``, the
measurement kinds of ``docs/estimation.md``) and one entry below.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..errors import InputError

__all__ = ["ESTIMATORS", "ESTIMATOR_KINDS", "EstimatorKind", "check_estimator", "estimator_kind"]


@dataclass(frozen=True)
class EstimatorKind:
    """One estimator a run may fly on.

    Attributes
    ----------
    name : str
        The scenario's ``estimator`` value.
    description : str
        One line for the CLI's help and the docs.
    uses_sensors : bool
        The run simulates the sensors and feeds the controllers this estimate (else the
        controllers get the true state and no sensing bundle is built).
    """

    name: str
    description: str
    uses_sensors: bool


#: Every estimator kind (never reorder: append).
ESTIMATOR_KINDS: tuple[EstimatorKind, ...] = (
    EstimatorKind("none", "controllers get the true state", False),
    EstimatorKind("dcm", "the estimate from the simulated MultiWii sensors: DCM attitude, "
                  "baro/sonar altitude, GPS Kalman X/Y (thesis Chapter 3)", True),
)

#: Their names, in order (the CLI's choices, the scenario's allowed values).
ESTIMATORS: tuple[str, ...] = tuple(k.name for k in ESTIMATOR_KINDS)


def estimator_kind(name: str) -> EstimatorKind:
    """The kind called ``name`` (``KeyError`` otherwise)."""
    for k in ESTIMATOR_KINDS:
        if k.name == name:
            return k
    raise KeyError(name)


def check_estimator(name: str, option: str = "--estimator") -> str:
    """``name`` if it is a registered estimator, else a one-line :class:`InputError`."""
    if name not in ESTIMATORS:
        raise InputError(f"{option} {name!r}: allowed values are {', '.join(ESTIMATORS)}")
    return name
