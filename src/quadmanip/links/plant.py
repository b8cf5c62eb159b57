"""The plant behind the virtual devices: a Protocol the simulator's stepping loop implements.

The devices (:mod:`quadmanip.links.devices`) never integrate dynamics: they ask a
:class:`PlantSource` for the true state when a reading is due and hand it the
commands that arrive (motor pulses from MSP_SET_MOTOR, the SSC-32's servo
outputs after every move).  A real-time simulator implements the Protocol; until
then :class:`StaticPlant` holds a given state (hover, or any state a test sets)
and records the commands, so the links can be tested without dynamics, and
:class:`ReplayPlant` replays a recorded run (a :class:`quadmanip.sim.SimResult`) in
real time, recording the commands without applying them.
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

__all__ = ["PlantSource", "PlantTruth", "ReplayPlant", "StaticPlant"]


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


class _ClockedPlant:
    """Plant time from a clock, and the commands recorded (shared by the plants below)."""

    def __init__(self, time_scale: float, clock: Callable[[], float], t_start: float) -> None:
        if not (time_scale > 0 and np.isfinite(time_scale)):
            raise InputError(f"time_scale={time_scale}: must be a finite number > 0")
        self._clock = clock
        self._t0 = clock()
        self._scale = float(time_scale)
        self._t_start = float(t_start)
        self._lock = threading.Lock()
        self.motors_us = np.zeros(4)  #: last MSP_SET_MOTOR pulses [us]
        self.motor_log: list[tuple[float, np.ndarray]] = []  #: (t, pulses) per command
        self.servo_moves = 0  #: SSC-32 moves received
        self.servos: ServoBank | None = None

    def now(self) -> float:
        return self._t_start + (self._clock() - self._t0) * self._scale

    @property
    def wall_start(self) -> float:
        """The clock's reading at which plant time was ``t_start`` (with the default
        :func:`time.monotonic`, an instant another process can share)."""
        return self._t0

    def command_motors(self, t: float, pwm_us: np.ndarray) -> None:
        p = np.array(pwm_us, dtype=np.float64)
        with self._lock:
            self.motors_us = p
            self.motor_log.append((t, p))

    def command_servos(self, t: float, servos: ServoBank) -> None:
        with self._lock:
            self.servos = servos
            self.servo_moves += 1


class StaticPlant(_ClockedPlant):
    """A plant that holds one state (default: hovering 1 m up) and records commands.

    Time runs with ``clock`` (default :func:`time.monotonic`) times ``time_scale``
    from construction.  :meth:`set_state` changes the held state (tests use it to
    present known angles and rates to the sensor models).
    """

    def __init__(self, q: np.ndarray | None = None, v: np.ndarray | None = None,
                 v_dot: np.ndarray | None = None, *, time_scale: float = 1.0,
                 clock: Callable[[], float] = time.monotonic) -> None:
        super().__init__(time_scale, clock, 0.0)
        q0 = np.zeros(NQ)
        q0[IZ] = 1.0
        self.set_state(q0 if q is None else q, v, v_dot)

    def set_state(self, q, v=None, v_dot=None) -> None:
        with self._lock:
            self._q = _vec(q, NQ, "q")
            self._v = np.zeros(NV) if v is None else _vec(v, NV, "v")
            self._vd = np.zeros(NV) if v_dot is None else _vec(v_dot, NV, "v_dot")

    def truth(self) -> PlantTruth:
        t = self.now()
        with self._lock:
            return PlantTruth(t, self._q.copy(), self._v.copy(), self._vd.copy())


class ReplayPlant(_ClockedPlant):
    """Replays a recorded true trajectory in (scaled) real time; commands are recorded only.

    ``t`` (n,) strictly increasing [s], ``q`` and ``v`` (n, 8); ``v_dot`` defaults to
    the time derivative of ``v`` (``numpy.gradient``: the accelerometer sees the
    recorded motion).  Angles are unwrapped before interpolation; after the end the
    last state is held.  Plant time starts at ``t[0]``.
    """

    def __init__(self, t, q, v, v_dot=None, *, time_scale: float = 1.0,
                 clock: Callable[[], float] = time.monotonic) -> None:
        t = np.ascontiguousarray(t, dtype=np.float64)
        if t.ndim != 1 or t.size < 2 or not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
            raise InputError("t: expected >= 2 finite, strictly increasing times")
        cols = []
        for name, x in (("q", q), ("v", v)):
            a = np.asarray(x, dtype=np.float64)
            if a.shape != (t.size, 8):
                raise InputError(f"{name}: shape {a.shape}; expected ({t.size}, 8)")
            if not np.all(np.isfinite(a)):
                raise InputError(f"{name}: contains NaN or inf")
            cols.append(a)
        qa = cols[0].copy()
        qa[:, 3:6] = np.unwrap(qa[:, 3:6], axis=0)
        vd = np.gradient(cols[1], t, axis=0) if v_dot is None else np.asarray(v_dot, float)
        if vd.shape != (t.size, NV):
            raise InputError(f"v_dot: shape {vd.shape}; expected ({t.size}, {NV})")
        super().__init__(time_scale, clock, float(t[0]))
        self._t = t
        self._x = np.ascontiguousarray(np.hstack([qa, cols[1], vd]))

    @property
    def t_end(self) -> float:
        """Last recorded time [s]."""
        return float(self._t[-1])

    @classmethod
    def from_result(cls, result, **kw) -> ReplayPlant:
        """Replay a :class:`quadmanip.sim.SimResult` (its true ``q`` and ``v`` columns).

        A rig has no arm: its joint columns are NaN throughout and replay as 0 (no
        sensor sees the joints).
        """
        from ..sim.columns import COL

        log = result.log
        i_q, i_v = COL["X"], COL["Xd"]
        q, v = log[:, i_q:i_q + NQ].copy(), log[:, i_v:i_v + NV].copy()
        for a in (q, v):
            a[:, np.all(np.isnan(a), axis=0)] = 0.0
        return cls(log[:, COL["t"]], q, v, **kw)

    def truth(self) -> PlantTruth:
        t = self.now()
        ts = self._t
        i = int(np.searchsorted(ts, t))
        if i <= 0:
            row = self._x[0]
        elif i >= ts.size:
            row = self._x[-1]
        else:
            a = (t - ts[i - 1]) / (ts[i] - ts[i - 1])
            row = self._x[i - 1] + a * (self._x[i] - self._x[i - 1])
        return PlantTruth(t, row[:NQ].copy(), row[NQ:NQ + NV].copy(), row[NQ + NV:].copy())
