"""Public attitude API: :func:`estimate_attitude` over a recording, :class:`AttitudeFilter`
step by step.  Both run the one DCM kernel of :mod:`quadmanip.estimation.dcm`, in
the preset chosen with ``preset=`` (``"robust"``, default, or ``"thesis"``).

Frames: body axes of the IMU; inertial frame East-North-Up with y along
*magnetic* north (so no declination enters).  Quaternions are (w, x, y, z),
body -> inertial, ``w >= 0``.  Without a magnetometer the heading is not
observable: it starts at psi = 0 and follows the gyro.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np

from ..errors import InputError
from .dcm import (
    NG,
    NS,
    NW,
    S_ACC_W,
    S_INIT,
    S_OMEGA_B,
    S_OMEGA_I,
    S_R,
    STEP_BAD_ACCEL,
    STEP_BAD_DT,
    STEP_BAD_GYRO,
    STEP_BAD_MAG,
    W_GAINS,
    W_Q,
    W_STATE,
    dcm_quaternion,
    dcm_run,
    filter_step_kernel,
    make_gains,
    new_state,
)
from .rotations import to_euler

__all__ = ["AttitudeEstimator", "AttitudeFilter", "MAX_NAN_RUN", "estimate_attitude"]

#: Longest run of consecutive NaN samples tolerated in one input column (see
#: :func:`estimate_attitude`); a slower sensor logged in a faster table leaves such gaps.
MAX_NAN_RUN = 50


@runtime_checkable
class AttitudeEstimator(Protocol):
    """The estimation stage's attitude interface: one step per IMU sample."""

    def update(self, gyro: np.ndarray, accel: np.ndarray, mag: np.ndarray | None,
               dt: float) -> np.ndarray:
        """Advance by ``dt`` [s] with one sample; return the quaternion (w, x, y, z)."""
        ...


def _longest_nan_run(bad: np.ndarray) -> tuple[int, int]:
    """Length and start index of the longest run of True in ``bad`` (1-D bool)."""
    if not bad.any():
        return 0, -1
    x = np.concatenate(([0], bad.view(np.int8), [0]))
    d = np.diff(x)
    starts = np.flatnonzero(d == 1)
    ends = np.flatnonzero(d == -1)
    lengths = ends - starts
    k = int(np.argmax(lengths))
    return int(lengths[k]), int(starts[k])


def _check_xyz(name: str, cols: str, a: Any, n: int, max_nan_run: int) -> np.ndarray:
    arr = np.ascontiguousarray(a, dtype=np.float64)
    if arr.shape != (n, 3):
        raise InputError(f"{name}: shape {np.shape(a)}; expected ({n}, 3) to match t")
    if np.any(np.isinf(arr)):
        row = int(np.flatnonzero(np.isinf(arr).any(axis=1))[0])
        raise InputError(f"{name}: infinite value at row {row}")
    for j, c in enumerate(cols):
        run, start = _longest_nan_run(np.isnan(arr[:, j]))
        if run > max_nan_run:
            raise InputError(
                f"{name} column {c}: {run} consecutive NaN values at rows "
                f"{start}-{start + run - 1} (at most {max_nan_run} allowed)")
    return arr


def _check_time(t: Any) -> np.ndarray:
    tt = np.ascontiguousarray(t, dtype=np.float64)
    if tt.ndim != 1 or tt.size < 1:
        raise InputError(f"t: shape {np.shape(t)}; expected a non-empty 1-D array of times [s]")
    if not np.all(np.isfinite(tt)):
        row = int(np.flatnonzero(~np.isfinite(tt))[0])
        raise InputError(f"t: non-finite time at row {row}")
    d = np.diff(tt)
    if np.any(d <= 0):
        row = int(np.flatnonzero(d <= 0)[0]) + 1
        raise InputError(f"t: not strictly increasing at row {row} "
                         f"(t[{row - 1}]={float(tt[row - 1])!r}, t[{row}]={float(tt[row])!r})")
    return tt


def estimate_attitude(
    t: np.ndarray,
    gyro: np.ndarray,
    accel: np.ndarray,
    mag: np.ndarray | None = None,
    *,
    max_nan_run: int = MAX_NAN_RUN,
    **gains: Any,
) -> np.ndarray:
    """Attitude of a recording with the DCM complementary filter.

    Parameters
    ----------
    t : (N,) strictly increasing sample times [s] (any origin).
    gyro : (N, 3) angular rate [rad/s], body axes.
    accel : (N, 3) specific force [m/s^2] (reads +g along body z when level at rest).
    mag : (N, 3) magnetic field, any unit, body axes; optional.
    max_nan_run : longest tolerated run of NaN in one column.  Within it a NaN gyro
        sample is replaced by the previous one, and a NaN accelerometer or
        magnetometer sample just skips that correction.
    **gains : fields of :class:`~quadmanip.estimation.dcm.DcmGains` (``kp_rp``,
        ``ki_rp``, ``kp_yaw``, ``ki_yaw``, ...), among them ``preset="robust"``
        (default) or ``"thesis"`` (the thesis's DCM), which sets the defaults of the
        others.

    Returns
    -------
    (N, 4) quaternions (w, x, y, z), body -> ENU (y magnetic north), ``w >= 0``.
    The first sample aligns the filter (roll/pitch from the accelerometer,
    heading from the magnetometer, psi = 0 without one).

    Raises
    ------
    InputError
        Bad shapes, non-monotonic or non-finite time, infinite values, NaN runs
        longer than ``max_nan_run``, unknown or out-of-range gains.
    """
    g = make_gains(**gains).to_array()
    if not isinstance(max_nan_run, int | np.integer) or max_nan_run < 0:
        raise InputError(f"max_nan_run={max_nan_run!r}: expected an integer >= 0")
    tt = _check_time(t)
    n = tt.size
    gy = _check_xyz("gyro", "xyz", gyro, n, max_nan_run)
    ac = _check_xyz("accel", "xyz", accel, n, max_nan_run)
    if np.isnan(gy[0]).any():
        raise InputError("gyro: the first sample must be finite")
    if mag is None:
        mg = np.zeros((n, 3))
        use = np.zeros(n, dtype=np.bool_)
    else:
        mg = _check_xyz("mag", "xyz", mag, n, max_nan_run)
        use = np.ones(n, dtype=np.bool_)
    dt = np.empty(n)
    dt[0] = 0.0
    dt[1:] = np.diff(tt)
    state = new_state()
    q = np.empty((n, 4))
    om = np.empty((n, 3))
    dcm_run(state, g, dt, gy, ac, mg, use, q, om)
    if state[S_INIT] == 0.0:
        raise InputError("accel: no finite, non-zero sample to align the filter with")
    return q


class AttitudeFilter:
    """Step-by-step DCM filter (same kernel as :func:`estimate_attitude`).

    ``**gains`` are fields of :class:`~quadmanip.estimation.dcm.DcmGains`, among them
    ``preset="robust"`` (default) or ``"thesis"``.

    Example
    -------
    >>> f = AttitudeFilter(kp_rp=0.1)
    >>> q = f.update(gyro, accel, mag, dt)        # doctest: +SKIP
    """

    def __init__(self, **gains: Any) -> None:
        self.gains = make_gains(**gains)
        self._step = filter_step_kernel()
        self._work = np.zeros(NW)
        self._work[W_STATE:W_STATE + NS] = new_state()
        self._work[W_GAINS:W_GAINS + NG] = self.gains.to_array()
        #: the filter state (a view into the work vector; layout ``dcm.S_*``)
        self.state = self._work[W_STATE:W_STATE + NS]
        self._g = self._work[W_GAINS:W_GAINS + NG]
        self._q = self._work[W_Q:W_Q + 4]
        #: "no magnetometer" for the step kernel: an all-NaN sample (a dropout)
        self._no_mag = np.full(3, np.nan)

    def update(self, gyro: np.ndarray, accel: np.ndarray, mag: np.ndarray | None = None,
               dt: float = 0.0) -> np.ndarray:
        """Advance by ``dt`` [s] with one sample; returns the quaternion (copy).

        One compiled call (:func:`~quadmanip.estimation.dcm.dcm_filter_step`) checks
        and runs the sample when the inputs are contiguous float64 vectors (a row of
        an (N, 3) array is); anything else is converted first.
        """
        # the per-sample cost from Python is the call itself (docs/estimation.md, "Cost
        # from Python"): one compiled call, no numpy before it, ``if code`` on the int
        try:
            code = self._step(self._work, gyro, accel, self._no_mag if mag is None else mag,
                              dt)
        except TypeError:  # not float64 C vectors (lists, float32, 2-D, ...): convert
            code = self._update_converted(gyro, accel, mag, dt)
        if code:
            raise InputError(self._message(code, gyro, accel, mag, dt))
        return self._q.copy()

    def _update_converted(self, gyro: Any, accel: Any, mag: Any, dt: Any) -> int:
        gy = np.ascontiguousarray(gyro, dtype=np.float64)
        ac = np.ascontiguousarray(accel, dtype=np.float64)
        mg = self._no_mag if mag is None else np.ascontiguousarray(mag, dtype=np.float64)
        for name, v in (("gyro", gy), ("accel", ac), ("mag", mg)):
            if v.shape != (3,):
                raise InputError(f"{name}: shape {v.shape}; expected (3,)")
        try:
            step = float(dt)
        except (TypeError, ValueError):
            raise InputError(f"dt={dt!r}: expected a finite step >= 0 s") from None
        return int(self._step(self._work, gy, ac, mg, step))

    @staticmethod
    def _message(code: int, gyro: Any, accel: Any, mag: Any, dt: Any) -> str:
        if code == STEP_BAD_DT:
            return f"dt={dt!r}: expected a finite step >= 0 s"
        name, v = {STEP_BAD_GYRO: ("gyro", gyro), STEP_BAD_ACCEL: ("accel", accel),
                   STEP_BAD_MAG: ("mag", mag)}[code]
        arr = np.asarray(v)
        if arr.shape != (3,):
            return f"{name}: shape {arr.shape}; expected (3,)"
        return f"{name}={arr.tolist()!r}: infinite value (NaN marks a dropout; inf is refused)"

    @property
    def aligned(self) -> bool:
        return bool(self.state[S_INIT] != 0.0)

    @property
    def quaternion(self) -> np.ndarray:
        out = np.empty(4)
        dcm_quaternion(self.state, out)
        return out

    @property
    def R_ib(self) -> np.ndarray:
        return self.state[S_R:S_R + 9].reshape(3, 3).copy()

    @property
    def euler(self) -> np.ndarray:
        """ZYX (phi, theta, psi) [rad]."""
        return to_euler(self.quaternion)

    @property
    def omega_b(self) -> np.ndarray:
        """Bias-corrected body rate gyro + omega_I [rad/s]."""
        return self.state[S_OMEGA_B:S_OMEGA_B + 3].copy()

    @property
    def gyro_bias(self) -> np.ndarray:
        """Estimated gyro bias [rad/s] (= -omega_I)."""
        return -self.state[S_OMEGA_I:S_OMEGA_I + 3]

    @property
    def accel_weight(self) -> float:
        return float(self.state[S_ACC_W])

