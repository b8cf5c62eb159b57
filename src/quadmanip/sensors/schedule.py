"""When a sensor reads and what it sees: the one scheduler both sampling front ends use
(issue 12, item 4).

Sensor ``s`` with rate ``r`` is due for its ``k``-th reading at the nominal instant
``t0 + k / r`` (:func:`nominal_time`).  :func:`quadmanip.sensors.simulate_sensors`
reads every sensor exactly at its nominal instants (:func:`sample_times`, the same
formula over ``k = 0, 1, ...``) from the interpolated trajectory; the simulator's
sensing stage (:mod:`quadmanip.sim._sensing`) knows the true state only at its step
instants and reads a sensor at the first step instant at or after its nominal instant
(:func:`is_due`), as a sensor polled in a fixed-rate loop is.

A reading reports the true state ``latency`` seconds old (the table's ``latency``
column; the GPS's fix latency): ``simulate_sensors`` interpolates the trajectory at
``t - latency`` (clamped to its start), the simulator reads its delay line of the true
state (:func:`delay_push` every step instant, :func:`delay_read`).

Every reading of every sensor, in both front ends, is taken by :func:`read_sensor`:
one compiled dispatcher to the table's ``kernel`` column, built from
:data:`quadmanip.sensors.table.SENSORS` at import (a chain of compiled closures, one
per row: numba cannot index a tuple of functions at run time, and first-class
function types are experimental and defeat inlining).  :func:`read_rows` is the
batch form ``simulate_sensors`` calls.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..errors import InputError
from ..state import NQ, NV
from .models import ring_interp
from .specs import SensorSuite
from .table import SENSORS, SensorKind

__all__ = ["DL_HEAD", "DL_REC", "delay_line", "delay_push", "delay_read", "draw_sensor",
           "is_due", "nominal_time", "read_rows", "read_sensor", "sample_times"]


@njit(cache=True, error_model="numpy", _nrt=False)
def nominal_time(t0: float, k: float, rate_hz: float) -> float:
    """The nominal instant of reading ``k`` of a sensor at ``rate_hz`` started at ``t0``."""
    return t0 + k / rate_hz


@njit(cache=True, error_model="numpy", _nrt=False)
def is_due(t: float, t_due: float) -> bool:
    """True when a step instant ``t`` is at or after ``t_due`` (1e-9 relative slack, so an
    instant that equals the nominal one up to rounding reads)."""
    return t >= t_due - 1e-9 * (1.0 + abs(t))


def sample_times(t0: float, t1: float, rate_hz: float) -> np.ndarray:
    """Nominal instants ``t0 + k / rate`` within ``[t0, t1]`` (:func:`nominal_time` for
    ``k = 0, 1, ...``)."""
    if not (rate_hz > 0 and math.isfinite(rate_hz)):
        raise InputError(f"rate_hz={rate_hz}: must be a finite rate > 0")
    n = int(math.floor((t1 - t0) * rate_hz + 1e-9)) + 1
    return t0 + np.arange(max(n, 0)) / rate_hz


def draw_sensor(kind: SensorKind, suite: SensorSuite, rng: np.random.Generator,
                n: int) -> tuple[np.ndarray, np.ndarray]:
    """A sensor's randomness for ``n`` readings, from its own child Generator ``rng``:
    its turn-on state first (``initial_state``, rows with ``has_state``; zeros
    otherwise), then its noise block by block (each block for all ``n`` readings), as
    both front ends draw it.  Returns ``(state (n_state,), noise (n, n_noise))``."""
    if kind.has_state:
        state = np.ascontiguousarray(getattr(suite, kind.name).initial_state(rng), dtype=float)
    else:
        state = np.zeros(kind.n_state)
    if state.shape != (kind.n_state,):
        raise InputError(f"sensor table: {kind.name}'s state has {state.size} entries; "
                         f"the table says {kind.n_state}")
    blocks = [rng.standard_normal((n, w)) for w in kind.noise] or [np.zeros((n, 0))]
    noise = np.ascontiguousarray(blocks[0] if len(blocks) == 1 else np.hstack(blocks))
    return state, noise


# --------------------------------------------------------------------------- sampling
def _chain(i: int):
    """``read(s, ...)``: the kernel of row ``s`` for rows ``i`` and later (False: none)."""
    if i == len(SENSORS):
        @njit(inline="always", error_model="numpy", _nrt=False)
        def none(s, q, v, v_dot, spec, state, noise, out):
            return False
        return none
    kernel = SENSORS[i].kernel
    rest = _chain(i + 1)

    @njit(inline="always", error_model="numpy", _nrt=False)
    def read(s, q, v, v_dot, spec, state, noise, out):
        if s == i:
            kernel(q, v, v_dot, spec, state, noise, out)
            return True
        return rest(s, q, v, v_dot, spec, state, noise, out)
    return read


_read = _chain(0)


@njit(cache=True, error_model="numpy", _nrt=False)
def read_sensor(s: int, q: np.ndarray, v: np.ndarray, v_dot: np.ndarray, spec: np.ndarray,
                state: np.ndarray, noise: np.ndarray, out: np.ndarray) -> bool:
    """One reading of sensor ``s`` (row of :data:`~quadmanip.sensors.table.SENSORS`) into
    ``out``: its ``kernel(q, v, v_dot, spec, state, noise, out)``.  False: no such row."""
    return _read(s, q, v, v_dot, spec, state, noise, out)


@njit(cache=True, error_model="numpy", _nrt=False)
def read_rows(s: int, q: np.ndarray, v: np.ndarray, v_dot: np.ndarray, spec: np.ndarray,
              state: np.ndarray, noise: np.ndarray, out: np.ndarray) -> None:
    """:func:`read_sensor` over rows: true states ``q``, ``v``, ``v_dot`` (n, 8) at the
    readings' instants (already delayed), ``noise`` (n, n_noise) -> ``out`` (n, width)."""
    for k in range(q.shape[0]):
        _read(s, q[k], v[k], v_dot[k], spec, state, noise[k], out[k])


# --------------------------------------------------------------------------- latency
DL_CAP = 0  #: delay line: capacity (records)
DL_HEAD = 1  #: next record to write
DL_COUNT = 2  #: records written (up to the capacity)
DL_BUF = 3  #: first record
DL_REC = 1 + NQ + NV  #: record: t, q (8), v (8)


def delay_line(latency: float, step: float, margin: int = 4) -> np.ndarray:
    """An empty delay line of the true state long enough for ``latency`` [s] at one push
    per ``step`` [s] (``margin`` records more, as :func:`quadmanip.sensors.models.gps_state`)."""
    cap = int(math.ceil(max(latency, 0.0) / step)) + margin
    line = np.zeros(DL_BUF + DL_REC * cap)
    line[DL_CAP] = cap
    return line


@njit(cache=True, error_model="numpy", _nrt=False)
def delay_push(line: np.ndarray, t: float, q: np.ndarray, v: np.ndarray) -> None:
    """Record the true state ``q``, ``v`` at step instant ``t`` (call every step)."""
    cap = int(line[DL_CAP])
    head = int(line[DL_HEAD])
    base = DL_BUF + DL_REC * head
    line[base] = t
    for i in range(NQ):
        line[base + 1 + i] = q[i]
    for i in range(NV):
        line[base + 1 + NQ + i] = v[i]
    line[DL_HEAD] = (head + 1) % cap
    if line[DL_COUNT] < cap:
        line[DL_COUNT] += 1.0


@njit(cache=True, error_model="numpy", _nrt=False)
def delay_read(line: np.ndarray, t: float, qv: np.ndarray) -> bool:
    """The true state at time ``t`` from the line into ``qv`` (q then v, NQ + NV):
    linear interpolation between the records around ``t``, clamped at the line's ends
    (:func:`quadmanip.sensors.models.ring_interp`, the GPS delay line's reader too).
    False when the line is empty."""
    return ring_interp(line, DL_HEAD, DL_COUNT, DL_CAP, DL_BUF, DL_REC, t, qv)
