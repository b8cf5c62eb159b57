"""When a sensor reads: the one schedule both sampling front ends use (issue 12, item 4).

Sensor ``s`` with rate ``r`` is due for its ``k``-th reading at the nominal instant
``t0 + k / r`` (:func:`nominal_time`).  :func:`quadmanip.sensors.simulate_sensors`
reads every sensor exactly at its nominal instants (:func:`sample_times`, the same
formula over ``k = 0, 1, ...``) from the interpolated trajectory; the simulator's
sensing stage (:mod:`quadmanip.sim._sensing`) knows the true state only at its step
instants and reads a sensor at the first step instant at or after its nominal instant
(:func:`is_due`), as a sensor polled in a fixed-rate loop is.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..errors import InputError

__all__ = ["is_due", "nominal_time", "sample_times"]


@njit(cache=True)
def nominal_time(t0: float, k: float, rate_hz: float) -> float:
    """The nominal instant of reading ``k`` of a sensor at ``rate_hz`` started at ``t0``."""
    return t0 + k / rate_hz


@njit(cache=True)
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
