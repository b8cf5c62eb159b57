"""Columns of the simulation log: one row per control sample.

``CSV_COLUMNS`` is the contract of ``timeseries.csv`` (issue "The mission"): users'
scripts read these names, in this order.  The log keeps a few more columns
(``EXTRA_COLUMNS``: velocities, commanded values before saturation, saturation
flags, end-effector errors, rotor speeds, the state the controller was given and
the sensor reading counts) available on :class:`~quadmanip.sim.SimResult`.

``<name>_est`` (:data:`EST_NAMES`) is what the controller was given for the
vehicle's state at that sample: the estimator's output with ``estimator = "dcm"``,
the true state otherwise.  ``n_imu`` ... ``n_gps`` (:data:`SENSOR_COUNT_NAMES`)
count the readings taken up to and including the sample (0 without sensors).
"""

from __future__ import annotations

from ..sensors.table import SENSORS
from ..state import Q_NAMES, V_NAMES

EE_NAMES: tuple[str, ...] = ("x_ee", "y_ee", "z_ee", "phi_ee", "theta_ee", "psi_ee")

CSV_COLUMNS: tuple[str, ...] = (
    ("t",)
    + Q_NAMES
    + tuple(f"{n}_d" for n in Q_NAMES)
    + EE_NAMES
    + tuple(f"{n}_d" for n in EE_NAMES)
    + ("u1", "u2", "u3", "u4", "T", "tau1", "tau2", "tau3", "tau_j1", "tau_j2", "payload_mass")
)

#: The vehicle's state as the controller saw it (estimate or truth): q[:6], v[:6].
EST_NAMES: tuple[str, ...] = tuple(f"{n}_est" for n in Q_NAMES[:6] + V_NAMES[:6])
#: Cumulative sensor readings (IMU = gyro and accelerometer read together), one per row
#: of the sensor table but the accelerometer: n_imu, n_mag, n_baro, n_sonar, n_gps.
SENSOR_COUNT_NAMES: tuple[str, ...] = tuple(
    "n_imu" if k.name == "gyro" else f"n_{k.name}" for k in SENSORS if k.name != "accel")

EXTRA_COLUMNS: tuple[str, ...] = (
    V_NAMES
    + ("T_cmd", "tau1_cmd", "tau2_cmd", "tau3_cmd", "tau_j1_cmd", "tau_j2_cmd")
    + ("sat_rotor", "sat_servo", "ee_pos_err", "ee_rot_err")
    + ("omega1", "omega2", "omega3", "omega4")
    + EST_NAMES
    + SENSOR_COUNT_NAMES
)

LOG_COLUMNS: tuple[str, ...] = CSV_COLUMNS + EXTRA_COLUMNS
N_LOG = len(LOG_COLUMNS)

#: Column index by name.
COL: dict[str, int] = {name: i for i, name in enumerate(LOG_COLUMNS)}

# Offsets the compiled loop writes at (derived from the names above, never typed twice).
L_T = COL["t"]
L_Q = COL["X"]
L_QD = COL["X_d"]
L_EE = COL["x_ee"]
L_EED = COL["x_ee_d"]
L_PWM = COL["u1"]
L_WRENCH = COL["T"]
L_TJ = COL["tau_j1"]
L_PAYLOAD = COL["payload_mass"]
L_V = COL["Xd"]
L_CMD = COL["T_cmd"]
L_SAT_ROTOR = COL["sat_rotor"]
L_SAT_SERVO = COL["sat_servo"]
L_EE_POS_ERR = COL["ee_pos_err"]
L_EE_ROT_ERR = COL["ee_rot_err"]
L_OMEGA = COL["omega1"]
L_EST = COL["X_est"]
L_NSENS = COL["n_imu"]
