"""The run's envelope: a vehicle whose end effector stays far from its reference is *lost*.

A run ends as ``status = "lost"`` (exit code 3, like divergence) when the end-effector
position error (the logged ``ee_pos_err``, at every control sample) stays above
``sim.lost_radius`` (default 1 m on the true state, 5 m with ``estimator = "dcm"``:
the GPS-grade horizontal estimate alone is 0.7-1 m RMS) for ``sim.lost_time`` seconds
(default 2 s).  The verdict comes from one check after the loop (:meth:`Engine.result
<quadmanip.sim.engine.Engine.result>`) over the full-rate end-effector error, and the
result is cut at the verdict's sample.  A whole run (:meth:`Engine.run`, hence
``simulate``) also guards with it between chunks of the loop
(:meth:`Envelope.first_exit` on the chunk's EE error, ``_log.ee_position_error``,
computed as the log computes it): once lost, the loop stops at the chunk's end instead
of flying the rest of the mission, and the post-loop check then finds the same verdict
on the same samples, so the result is bit for bit the one the whole flight gave.
Stepping an engine by hand (``advance(n)``, ``step``: the gym environment, the plant
behind the virtual devices) is not stopped; their results still end ``lost``.

The cause names the loops whose command sat at its actuator's bound during the lost
window (:func:`quadmanip.control.authority.output_bound_times`) — the usual story of a
lost vehicle is a loop out of authority (a payload's moment beyond the roll universe,
the Z loop at its thrust ceiling).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from ..params import SystemParams
from .columns import COL, LOG_COLUMNS

__all__ = ["Envelope", "LostVerdict", "first_exit_scan", "lost_cause", "lost_radius"]


@njit(cache=True, error_model="numpy", nogil=True)
def first_exit_scan(err, k0, radius, n_hold, streak):
    """The envelope's rule over the errors ``err`` of samples ``k0 ..``: ``(since, k,
    streak)`` of the first stay outside ``radius`` (NaN counts as outside) lasting
    ``n_hold`` samples -- its first sample and the one that completes it, ``(-1, -1,
    .)`` if none -- and the first sample of the stay still open at the end (-1 if
    none).  ``streak`` carries that across calls: :meth:`Envelope.first_exit` chunk by
    chunk, and the summary's pass (``quadmanip.sim._post``) over a whole run."""
    s = streak
    for i in range(err.shape[0]):
        if err[i] <= radius:
            s = -1
        else:
            if s < 0:
                s = k0 + i
            if k0 + i - s + 1 >= n_hold:
                return s, s + n_hold - 1, s
    return -1, -1, s


def lost_radius(radius: float | None, estimator: str) -> float:
    """The envelope's radius [m]: ``radius`` if given, else 1 m (5 m on estimates)."""
    if radius is not None:
        return radius
    return 5.0 if estimator == "dcm" else 1.0


@dataclass(frozen=True)
class LostVerdict:
    """When and why a run was declared lost."""

    k: int
    t: float
    since: float
    error: float
    cause: str

    @property
    def message(self) -> str:
        """One line for :attr:`SimResult.message`."""
        return (f"lost at t = {self.t:.4f} s: end-effector error above the envelope since "
                f"t = {self.since:.4f} s ({self.error:.3g} m now); {self.cause}")


class Envelope:
    """Incremental check of the envelope over the log, chunk by chunk.

    Parameters
    ----------
    radius : float
        Envelope radius [m].
    hold_time : float
        How long the error must stay outside [s].
    control_period : float
        Log sample period [s].
    params : SystemParams
        For the output bounds named in the cause.
    """

    def __init__(self, radius: float, hold_time: float, control_period: float,
                 params: SystemParams) -> None:
        self.radius = radius
        self.n_hold = max(1, int(round(hold_time / control_period)))
        self.Tc = control_period
        self.params = params
        self._streak_start = -1  # first sample of the current run outside, -1 if none

    def update(self, log: np.ndarray, k0: int, k1: int) -> LostVerdict | None:
        """Check rows ``k0 .. k1 - 1``; the verdict at the first sample that completes a
        stay outside of ``hold_time``, else None."""
        hit = self.first_exit(log[k0:k1, COL["ee_pos_err"]], k0)
        return None if hit is None else self._verdict(log, *hit)

    def first_exit(self, err: np.ndarray, k0: int) -> tuple[int, int] | None:
        """Check the errors ``err`` of samples ``k0 ..``; ``(since, k)`` of the first stay
        outside of ``hold_time`` (its first sample and the one that completes it), else
        None.  Keeps the streak across calls."""
        since, k, self._streak_start = first_exit_scan(
            np.ascontiguousarray(err, dtype=float), k0, self.radius, self.n_hold,
            self._streak_start)
        return None if k < 0 else (since, k)

    def _verdict(self, log: np.ndarray, since: int, k: int) -> LostVerdict:
        w = log[since:k + 1]
        cause = lost_cause({n: w[:, i] for i, n in enumerate(LOG_COLUMNS)}, self.params,
                           self.Tc)
        return LostVerdict(k=k, t=float(log[k, COL["t"]]), since=float(log[since, COL["t"]]),
                           error=float(log[k, COL["ee_pos_err"]]), cause=cause)


def lost_cause(cols: dict[str, np.ndarray], params: SystemParams, control_period: float) -> str:
    """The cause of a lost verdict: the loops whose command (columns ``T_cmd`` ...
    ``tau_j2_cmd`` of the lost window, one row per control sample) sat at its bound."""
    from ..control.authority import output_bound_times

    bounds = output_bound_times(cols, params, control_period)
    hit = [f"{lp} {v['time_s']:.2f} s" for lp, v in bounds.items() if v["time_s"] > 0]
    return ("loops at their output bound meanwhile: " + ", ".join(hit)) if hit else (
        "no loop at its output bound (a loop too slow or a reference out of reach)")
