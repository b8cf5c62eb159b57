"""State estimation (thesis Chapter 3, "IMU Sensor Fusion").

* :func:`estimate_attitude` / :class:`AttitudeFilter` -- DCM complementary filter
  (Premerlani & Bizard, ArduPilot ``AP_AHRS_DCM``) with exact gyro integration,
  in :mod:`~quadmanip.estimation.dcm` (numba kernels, flat state/gain layouts);
  presets ``robust`` (default) and ``thesis`` (``preset=``);
* :mod:`~quadmanip.estimation.altitude` -- barometer above 3 m, sonar below,
  blended with hysteresis;
* :func:`run_estimator` / :func:`~quadmanip.estimation.navigation.nav_step` --
  the whole estimator (attitude, body rates, altitude, X/Y from GPS) on sensor
  streams at their own rates, the simulator's hook;
* :func:`to_euler` and quaternion helpers in :mod:`~quadmanip.estimation.rotations`;
* :func:`broad_rmse` -- the BROAD benchmark metric (Laidig et al., 2021).

Inertial frame: East-North-Up, y along magnetic north.  See ``docs/estimation.md``.
"""

from .altitude import AltitudeGains
from .attitude import MAX_NAN_RUN, AttitudeEstimator, AttitudeFilter, estimate_attitude
from .dcm import DcmGains
from .metrics import broad_errors, broad_rmse
from .navigation import EstimatorOutput, HorizontalGains, NavGains, run_estimator
from .rotations import euler_to_quat, quat_inverse, quat_multiply, to_euler

__all__ = [
    "MAX_NAN_RUN",
    "AltitudeGains",
    "AttitudeEstimator",
    "AttitudeFilter",
    "DcmGains",
    "EstimatorOutput",
    "HorizontalGains",
    "NavGains",
    "broad_errors",
    "broad_rmse",
    "estimate_attitude",
    "euler_to_quat",
    "quat_inverse",
    "quat_multiply",
    "run_estimator",
    "to_euler",
]
