"""The plant behind the virtual devices: a Protocol the simulator's stepping loop implements.

The devices (:mod:`quadmanip.links.devices`) never integrate dynamics: they ask a
:class:`PlantSource` for the true state when a reading is due and hand it the
commands that arrive (motor pulses from MSP_SET_MOTOR, the SSC-32's servo
outputs after every move).  A real-time simulator implements the Protocol; until
then :class:`StaticPlant` holds a given state (hover, or any state a test sets)
and records the commands, so the links can be tested without dynamics.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

from ..errors import InputError
from ..state import IZ, NQ, NV
from .ssc32 import ServoBank

__all__ = ["PlantSource", "PlantTruth", "StaticPlant"]


@dataclass(frozen=True, eq=False)
class PlantTruth:
    """True state at time ``t`` [s]: ``q``, ``v``, ``v_dot`` (8,) in :mod:`quadmanip.state`."""

    t: float
    q: np.ndarray
    v: np.ndarray
    v_dot: np.ndarray = field(default_factory=lambda: np.zeros(NV))


@runtime_checkable
class PlantSource(Protocol):
    """What the virtual devices need from the simulated vehicle."""

    def now(self) -> float:
        """Plant time [s] (simulation time; real time scaled for a real-time run)."""
        ...

    def truth(self) -> PlantTruth:
        """The true state now (a snapshot the caller may keep)."""
        ...

    def command_motors(self, t: float, pwm_us: np.ndarray) -> None:
        """Motor pulses (4,) [us] from MSP_SET_MOTOR, received at plant time ``t``."""
        ...

    def command_servos(self, t: float, servos: ServoBank) -> None:
        """A servo move started at ``t``; ``servos.pulse_us(t')`` gives the outputs later."""
        ...


def _vec(x, n: int, name: str) -> np.ndarray:
    a = np.array(x, dtype=np.float64).ravel()
    if a.shape != (n,) or not np.all(np.isfinite(a)):
        raise InputError(f"{name}: expected {n} finite values, got {np.shape(x)}")
    return a


class StaticPlant:
    """A plant that holds one state (default: hovering 1 m up) and records commands.

    Time runs with ``clock`` (default :func:`time.monotonic`) times ``time_scale``
    from construction.  :meth:`set_state` changes the held state (tests use it to
    present known angles and rates to the sensor models).
    """

    def __init__(self, q: np.ndarray | None = None, v: np.ndarray | None = None,
                 v_dot: np.ndarray | None = None, *, time_scale: float = 1.0,
                 clock: Callable[[], float] = time.monotonic) -> None:
        if not time_scale > 0:
            raise InputError(f"time_scale={time_scale}: must be > 0")
        self._clock = clock
        self._t0 = clock()
        self._scale = float(time_scale)
        self._lock = threading.Lock()
        q0 = np.zeros(NQ)
        q0[IZ] = 1.0
        self.set_state(q0 if q is None else q, v, v_dot)
        self.motors_us = np.zeros(4)  #: last MSP_SET_MOTOR pulses [us]
        self.motor_log: list[tuple[float, np.ndarray]] = []  #: (t, pulses) per command
        self.servos: ServoBank | None = None

    def set_state(self, q, v=None, v_dot=None) -> None:
        with self._lock:
            self._q = _vec(q, NQ, "q")
            self._v = np.zeros(NV) if v is None else _vec(v, NV, "v")
            self._vd = np.zeros(NV) if v_dot is None else _vec(v_dot, NV, "v_dot")

    def now(self) -> float:
        return (self._clock() - self._t0) * self._scale

    def truth(self) -> PlantTruth:
        t = self.now()
        with self._lock:
            return PlantTruth(t, self._q.copy(), self._v.copy(), self._vd.copy())

    def command_motors(self, t: float, pwm_us: np.ndarray) -> None:
        p = np.array(pwm_us, dtype=np.float64)
        with self._lock:
            self.motors_us = p
            self.motor_log.append((t, p))

    def command_servos(self, t: float, servos: ServoBank) -> None:
        self.servos = servos
