"""Altitude estimation: barometer above 3 m, sonar below, blended with hysteresis.

Thesis Chapter 2, "Sensors": "the pressure sensor will be used at distance
larger than 3 m, while if the distance is lower than 3 m the sonar sensor
(SRF04) will be used".  The thesis gives no switching rule; decisions
(``docs/estimation.md``):

* **Hysteresis.**  Sonar mode hands over to the barometer when the estimate
  rises above ``to_baro`` (3.0 m, the SRF04's maximum range) or the sonar has
  given no echo for ``sonar_timeout``; barometer mode hands back below
  ``to_sonar`` (2.6 m) while the sonar reads.  The 0.4 m band stops chattering
  when hovering near 3 m.
* **Blend, not switch.**  The measurement is ``w z_sonar + (1 - w) (z_baro - b)``;
  the weight ``w`` ramps between 0 and 1 over ``blend_time`` (0.5 s), and the
  barometer offset ``b`` is tracked (first-order, ``offset_tau``) whenever both
  sensors read, so at the hand-over both terms agree and the measurement
  does not step.
* **Complementary filter.**  The estimate follows the measurement through a
  third-order complementary filter driven by the vertical acceleration from
  the IMU, ``a_z = (R_ib f_b)_z - g``:
  ``z' = v_z + k1 e``, ``v_z' = a_z - b + k2 e``, ``b' = -k3 e``, ``e = z_m - z``,
  with the triple pole ``k1 = 3 omega``, ``k2 = 3 omega^2``, ``k3 = omega^3``; the
  bias state ``b`` absorbs the accelerometer's bias (and tilt error), which would
  otherwise bias ``v_z`` by ``~2 b / omega``.  ``omega`` moves with the blend weight
  from 3 rad/s on the sonar (1 cm noise) to 0.8 rad/s on the barometer (0.25 m).
  The state moves only by integration, so the estimate is continuous whatever the
  measurement does; the blend keeps it from having to catch up with a step.

The sonar's slant range is turned into height with the estimated tilt,
``z_sonar = r cos(phi) cos(theta) = r R_ib[2, 2]`` (flat ground at Z = 0).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from pydantic import BaseModel, ConfigDict, model_validator

from .._fields import Real
from .._fields import unit_field as _g

# --------------------------------------------------------------------------- state layout
A_Z = 0  #: altitude estimate [m] (inertial Z, up, ground at 0)
A_VZ = 1  #: vertical velocity estimate [m/s]
A_OFFSET = 2  #: tracked barometer offset b = z_baro - z_sonar [m]
A_W = 3  #: sonar weight of the blended measurement, in [0, 1]
A_MODE = 4  #: 1.0 sonar mode, 0.0 barometer mode
A_BARO = 5  #: last barometer altitude [m]
A_BARO_AGE = 6  #: time since it [s]
A_SONAR = 7  #: last sonar height r cos(tilt) [m]
A_SONAR_AGE = 8  #: time since it [s]
A_INIT = 9  #: 1.0 once initialised
A_MEAS = 10  #: last blended measurement [m] (NaN if none)
A_SWITCHES = 11  #: number of mode changes (diagnostic)
A_OFFSET_OK = 12  #: 1.0 once the offset has been measured
A_ABIAS = 13  #: estimated bias of the vertical acceleration [m/s^2]
NA = 14  #: length of the altitude state

MODE_BARO = 0.0
MODE_SONAR = 1.0

# --------------------------------------------------------------------------- gains layout
AG_OMEGA_SONAR = 0  #: filter bandwidth on the sonar [rad/s]
AG_OMEGA_BARO = 1  #: filter bandwidth on the barometer [rad/s]
AG_TO_BARO = 2  #: hand over to the barometer above this [m]
AG_TO_SONAR = 3  #: hand back to the sonar below this [m]
AG_BLEND = 4  #: blend ramp duration [s] (0: hard switch)
AG_OFFSET_TAU = 5  #: barometer offset tracking time constant [s] (0: not tracked)
AG_SONAR_TIMEOUT = 6  #: sonar reading considered stale after this [s]
AG_BARO_TIMEOUT = 7  #: barometer reading considered stale after this [s]
NAG = 8  #: length of the altitude gains

_NEVER = 1e30




class AltitudeGains(BaseModel):
    """Gains and thresholds of the altitude estimator (frozen, validated)."""

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)

    omega_sonar: Real = _g(3.0, unit="rad/s", gt=0, le=100,
                            source="assumed (1 cm sonar noise: follow it closely)",
                            description="complementary filter bandwidth on the sonar")
    omega_baro: Real = _g(0.8, unit="rad/s", gt=0, le=100,
                           source="assumed (0.25 m barometer noise: lean on the IMU)",
                           description="complementary filter bandwidth on the barometer")
    to_baro: Real = _g(3.0, unit="m", gt=0, le=100,
                        source="thesis Ch. 2: barometer above 3 m (= SRF04 max range)",
                        description="hand over to the barometer above this altitude")
    to_sonar: Real = _g(2.6, unit="m", gt=0, le=100, source="assumed (0.4 m hysteresis band)",
                         description="hand back to the sonar below this altitude")
    blend_time: Real = _g(0.5, unit="s", ge=0, le=100, source="assumed",
                           description="duration of the weight ramp between the two sensors")
    offset_tau: Real = _g(2.0, unit="s", ge=0, le=1e4, source="assumed",
                           description="time constant of the barometer offset tracking")
    sonar_timeout: Real = _g(0.15, unit="s", gt=0, le=10, source="assumed (3 sonar periods)",
                              description="sonar reading stale after this")
    baro_timeout: Real = _g(0.5, unit="s", gt=0, le=10, source="assumed",
                             description="barometer reading stale after this")

    @model_validator(mode="after")
    def _band(self) -> AltitudeGains:
        if not self.to_sonar < self.to_baro:
            raise ValueError(f"to_sonar={self.to_sonar} must be below to_baro={self.to_baro} "
                             "(hysteresis band)")
        return self

    def to_array(self) -> np.ndarray:
        """The flat gains vector (layout ``AG_*``)."""
        g = np.empty(NAG)
        g[AG_OMEGA_SONAR] = self.omega_sonar
        g[AG_OMEGA_BARO] = self.omega_baro
        g[AG_TO_BARO] = self.to_baro
        g[AG_TO_SONAR] = self.to_sonar
        g[AG_BLEND] = self.blend_time
        g[AG_OFFSET_TAU] = self.offset_tau
        g[AG_SONAR_TIMEOUT] = self.sonar_timeout
        g[AG_BARO_TIMEOUT] = self.baro_timeout
        return g


def new_altitude_state() -> np.ndarray:
    """An uninitialised altitude state (``NA`` float64)."""
    s = np.zeros(NA)
    s[A_BARO_AGE] = _NEVER
    s[A_SONAR_AGE] = _NEVER
    s[A_MEAS] = np.nan
    return s


@njit(cache=True, error_model="numpy", _nrt=False)
def alt_baro(state: np.ndarray, z_baro: float) -> None:
    """Record a barometer altitude [m] (ignored if not finite)."""
    if math.isfinite(z_baro):
        state[A_BARO] = z_baro
        state[A_BARO_AGE] = 0.0


@njit(cache=True, error_model="numpy", _nrt=False)
def alt_sonar(state: np.ndarray, range_m: float, cos_tilt: float) -> None:
    """Record a sonar slant range [m]; NaN (no echo) or a tilt past 90 deg is ignored."""
    if math.isfinite(range_m) and cos_tilt > 0.0:
        state[A_SONAR] = range_m * cos_tilt
        state[A_SONAR_AGE] = 0.0


@njit(cache=True, error_model="numpy", _nrt=False)
def alt_step(state: np.ndarray, gains: np.ndarray, a_z: float, dt: float) -> None:
    """Advance the altitude estimate by ``dt`` with vertical acceleration ``a_z`` [m/s^2].

    Call at the IMU rate after :func:`alt_baro` / :func:`alt_sonar` for new readings.
    """
    state[A_BARO_AGE] += dt
    state[A_SONAR_AGE] += dt
    s_ok = state[A_SONAR_AGE] <= gains[AG_SONAR_TIMEOUT]
    b_ok = state[A_BARO_AGE] <= gains[AG_BARO_TIMEOUT]
    if not math.isfinite(a_z):
        a_z = 0.0
    if state[A_INIT] == 0.0:
        if not (s_ok or b_ok):
            return
        if s_ok and b_ok and gains[AG_OFFSET_TAU] > 0.0:
            state[A_OFFSET] = state[A_BARO] - state[A_SONAR]
            state[A_OFFSET_OK] = 1.0
        z0 = state[A_SONAR] if s_ok else state[A_BARO] - state[A_OFFSET]
        state[A_Z] = z0
        state[A_VZ] = 0.0
        mode = MODE_SONAR if (s_ok and z0 < gains[AG_TO_BARO]) else MODE_BARO
        state[A_MODE] = mode
        state[A_W] = mode
        state[A_INIT] = 1.0

    # barometer offset, measured against the sonar whenever both read
    if s_ok and b_ok and gains[AG_OFFSET_TAU] > 0.0:
        d = state[A_BARO] - state[A_SONAR]
        if state[A_OFFSET_OK] == 0.0:
            state[A_OFFSET] = d
            state[A_OFFSET_OK] = 1.0
        else:
            k = dt / gains[AG_OFFSET_TAU]
            if k > 1.0:
                k = 1.0
            state[A_OFFSET] += k * (d - state[A_OFFSET])

    # hysteresis on the estimate (not on a noisy reading)
    z = state[A_Z]
    if state[A_MODE] == MODE_SONAR:
        if z > gains[AG_TO_BARO] or not s_ok:
            state[A_MODE] = MODE_BARO
            state[A_SWITCHES] += 1.0
    elif s_ok and z < gains[AG_TO_SONAR]:
        state[A_MODE] = MODE_SONAR
        state[A_SWITCHES] += 1.0

    # weight ramp towards the mode
    w = state[A_W]
    step = dt / gains[AG_BLEND] if gains[AG_BLEND] > 0.0 else 1.0
    dw = state[A_MODE] - w
    if dw > step:
        dw = step
    elif dw < -step:
        dw = -step
    w += dw
    state[A_W] = w

    if s_ok and b_ok:
        zm = w * state[A_SONAR] + (1.0 - w) * (state[A_BARO] - state[A_OFFSET])
    elif s_ok:
        zm = state[A_SONAR]
    elif b_ok:
        zm = state[A_BARO] - state[A_OFFSET]
    else:
        zm = math.nan
    state[A_MEAS] = zm
    e = zm - z if math.isfinite(zm) else 0.0
    # bandwidth follows the blend weight: tight on the sonar, loose on the barometer
    if s_ok and b_ok:
        om = w * gains[AG_OMEGA_SONAR] + (1.0 - w) * gains[AG_OMEGA_BARO]
    elif s_ok:
        om = gains[AG_OMEGA_SONAR]
    else:
        om = gains[AG_OMEGA_BARO]
    # third order, triple pole at -omega: the accelerometer's bias is estimated too, so
    # neither z nor v_z keeps a steady error from it
    k1 = 3.0 * om
    k2 = 3.0 * om * om
    k3 = om * om * om
    a = a_z - state[A_ABIAS]
    vz = state[A_VZ]
    state[A_Z] = z + (vz + k1 * e) * dt + 0.5 * a * dt * dt
    state[A_VZ] = vz + (a + k2 * e) * dt
    state[A_ABIAS] -= k3 * e * dt


@njit(cache=True, error_model="numpy", _nrt=False)
def alt_run(state: np.ndarray, gains: np.ndarray, dt: np.ndarray, a_z: np.ndarray,
            baro: np.ndarray, sonar: np.ndarray, cos_tilt: np.ndarray, out: np.ndarray) -> None:
    """Run the altitude estimator on per-step arrays (NaN = no new reading this step).

    ``out`` (N, 4): altitude, vertical velocity, sonar weight, blended measurement.
    """
    for k in range(dt.shape[0]):
        if math.isfinite(baro[k]):
            alt_baro(state, baro[k])
        if math.isfinite(sonar[k]):
            alt_sonar(state, sonar[k], cos_tilt[k])
        alt_step(state, gains, a_z[k], dt[k])
        out[k, 0] = state[A_Z] if state[A_INIT] != 0.0 else math.nan
        out[k, 1] = state[A_VZ]
        out[k, 2] = state[A_W]
        out[k, 3] = state[A_MEAS]
