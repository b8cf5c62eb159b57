"""Validated sensor specifications (frozen records) and their flat float64 layouts.

Thesis Chapter 2, "Sensors": a MultiWii ZMR 10-DOF board (gyro ITG3205,
accelerometer BMA180, magnetometer HMC5883L, barometer BMP085), a Devantech
SRF04 sonar and a Skylab SKM53 GPS (NMEA-0183).  The thesis gives no noise
figures; the defaults below come from the parts' datasheets where one applies
(document number quoted in each field's ``source``) and are marked
``assumed`` otherwise.  The datasheet values were transcribed from the cited
documents, which were not available offline when this was written: check them
against the PDFs before relying on them for anything but simulation.

Units are SI: rad/s, m/s^2, tesla, metres, seconds.  A white-noise *density*
``N`` (one-sided, unit/sqrt(Hz)) becomes a per-sample standard deviation
``N sqrt(f_s / 2)`` at sample rate ``f_s`` (the Nyquist band of the samples).
Bias random walks ``K`` (unit/sqrt(s)) step by ``K sqrt(1/f_s)`` per sample.

Each record's :meth:`to_array` fills the layout named by its ``*_`` constants,
which the kernels of :mod:`quadmanip.sensors.models` read.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict

from .._fields import Real, field_unit
from .._fields import unit_field as _f

_CONFIG = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False, validate_default=True)

#: Standard gravity [m/s^2] (CGPM 1901).
G0 = 9.80665
#: Thesis attitude loop sample time [s] (Chapter 3, "Testing and Results": 1.8 ms).
THESIS_LOOP_DT = 1.8e-3
#: dh/dp of the standard atmosphere at sea level, 1/(rho0 g0) [m/Pa] (ISA rho0 = 1.225 kg/m^3).
M_PER_PA = 1.0 / (1.225 * G0)

DEG = math.pi / 180.0


class _Spec(BaseModel):
    model_config = _CONFIG

    def describe(self) -> list[tuple[str, Any, str, str]]:
        """``(field, value, unit, source)`` rows for documentation and the CLI."""
        rows = []
        for name, info in type(self).model_fields.items():
            unit, source = field_unit(info)
            rows.append((name, getattr(self, name), unit, source))
        return rows

    def sigma_white(self, density: float) -> float:
        """Per-sample standard deviation of a one-sided white density at this rate."""
        rate = float(self.rate_hz)  # type: ignore[attr-defined]
        return density * math.sqrt(rate / 2.0)


# --------------------------------------------------------------------------- gyro
GY_RATE = 0  #: sample rate [Hz]
GY_SIGMA = 1  #: per-sample white noise std [rad/s]
GY_RW_STEP = 2  #: bias random-walk std per sample [rad/s]
GY_RANGE = 3  #: full-scale range [rad/s] (saturation)
GY_LSB = 4  #: quantisation step [rad/s] (0: none)
NGY = 5
#: gyro sensor state: bias (3) [rad/s]
GYS_BIAS = 0
NGYS = 3
#: standard normals per gyro sample: white (3), bias walk (3)
GY_NOISE = 6


class GyroSpec(_Spec):
    """Three-axis rate gyro (InvenSense ITG-3205)."""

    rate_hz: Real = _f(1.0 / THESIS_LOOP_DT, unit="Hz", gt=0, le=10000,
                        source="thesis Ch. 3: 1.8 ms attitude loop (IMU read every loop)",
                        description="sample rate")
    noise_density: Real = _f(0.03 * DEG, unit="rad/s/sqrt(Hz)", ge=0, le=1,
                              source="ITG-3205 PS-ITG-3205A-00: rate noise density 0.03 deg/s/rtHz",
                              description="white rate noise density")
    bias_rw: Real = _f(0.002 * DEG, unit="rad/s/sqrt(s)", ge=0, le=1,
                        source="assumed (not in the datasheet)",
                        description="bias random walk")
    bias0_sigma: Real = _f(0.1 * DEG, unit="rad/s", ge=0, le=1,
                            source="assumed residual after start-up averaging at rest (MultiWii) "
                                   "and warm-up drift; the datasheet ZRO tolerance is "
                                   "+-40 deg/s uncalibrated",
                            description="std of the turn-on bias drawn per axis")
    full_scale: Real = _f(2000.0 * DEG, unit="rad/s", gt=0,
                       source="ITG-3205 PS-ITG-3205A-00: full scale +-2000 deg/s",
                       description="full-scale range")
    lsb: Real = _f(DEG / 14.375, unit="rad/s", ge=0,
                    source="ITG-3205 PS-ITG-3205A-00: 14.375 LSB/(deg/s)",
                    description="quantisation step")

    def to_array(self) -> np.ndarray:
        a = np.empty(NGY)
        a[GY_RATE] = self.rate_hz
        a[GY_SIGMA] = self.sigma_white(self.noise_density)
        a[GY_RW_STEP] = self.bias_rw * math.sqrt(1.0 / self.rate_hz)
        a[GY_RANGE] = self.full_scale
        a[GY_LSB] = self.lsb
        return a

    def initial_state(self, rng: np.random.Generator) -> np.ndarray:
        """Sensor state with a turn-on bias drawn from ``N(0, bias0_sigma^2)`` per axis."""
        s = np.zeros(NGYS)
        s[GYS_BIAS:GYS_BIAS + 3] = self.bias0_sigma * rng.standard_normal(3)
        return s


# --------------------------------------------------------------------------- accelerometer
AC_RATE = 0  #: sample rate [Hz]
AC_SIGMA = 1  #: per-sample white noise std [m/s^2]
AC_RW_STEP = 2  #: bias random-walk std per sample [m/s^2]
AC_RANGE = 3  #: full-scale range [m/s^2]
AC_LSB = 4  #: quantisation step [m/s^2]
AC_G = 5  #: gravity [m/s^2] (g_I = (0, 0, -g))
NAC = 6
ACS_BIAS = 0  #: accelerometer state: bias (3) [m/s^2]
NACS = 3
AC_NOISE = 6  #: standard normals per sample: white (3), bias walk (3)


class AccelSpec(_Spec):
    """Three-axis accelerometer (Bosch BMA180), measuring specific force."""

    rate_hz: Real = _f(1.0 / THESIS_LOOP_DT, unit="Hz", gt=0, le=10000,
                        source="thesis Ch. 3: 1.8 ms loop", description="sample rate")
    noise_density: Real = _f(150e-6 * G0, unit="m/s^2/sqrt(Hz)", ge=0, le=10,
                              source="BMA180 BST-BMA180-DS000-07: 150 ug/rtHz (low-noise mode)",
                              description="white noise density")
    bias_rw: Real = _f(0.0, unit="m/s^2/sqrt(s)", ge=0, le=10, source="assumed (none)",
                        description="bias random walk")
    bias0_sigma: Real = _f(0.01 * G0, unit="m/s^2", ge=0, le=10,
                            source="assumed residual after level calibration (10 mg)",
                            description="std of the turn-on bias per axis")
    full_scale: Real = _f(8.0 * G0, unit="m/s^2", gt=0,
                       source="assumed +-8 g range setting (BMA180 offers 1..16 g)",
                       description="full-scale range")
    lsb: Real = _f(0.99e-3 * G0, unit="m/s^2", ge=0,
                    source="BMA180 BST-BMA180-DS000-07: 0.99 mg/LSB at +-8 g (14 bit)",
                    description="quantisation step")
    gravity: Real = _f(G0, unit="m/s^2", gt=0, source="standard gravity",
                        description="gravity magnitude (g_I = (0, 0, -g))")

    def to_array(self) -> np.ndarray:
        a = np.empty(NAC)
        a[AC_RATE] = self.rate_hz
        a[AC_SIGMA] = self.sigma_white(self.noise_density)
        a[AC_RW_STEP] = self.bias_rw * math.sqrt(1.0 / self.rate_hz)
        a[AC_RANGE] = self.full_scale
        a[AC_LSB] = self.lsb
        a[AC_G] = self.gravity
        return a

    def initial_state(self, rng: np.random.Generator) -> np.ndarray:
        s = np.zeros(NACS)
        s[ACS_BIAS:ACS_BIAS + 3] = self.bias0_sigma * rng.standard_normal(3)
        return s


# --------------------------------------------------------------------------- magnetometer
MG_RATE = 0  #: sample rate [Hz]
MG_FIELD = 1  #: earth field in {I} (East, North, Up), 3 entries [T]
MG_HARD_IRON = 4  #: hard-iron offset in body axes, 3 entries [T]
MG_SIGMA = 7  #: per-sample white noise std [T]
MG_RANGE = 8  #: full-scale range [T]
MG_LSB = 9  #: quantisation step [T]
NMG = 10
MG_NOISE = 3  #: standard normals per sample

#: Assumed earth field at Alexandria, Egypt (thesis site, ~31.2 N 29.9 E), epoch ~2013:
#: total ~43 uT, inclination ~44 deg (approximate WMM values, not a model evaluation).
_B_TOTAL = 43e-6
_B_INCL = 44.0 * DEG


class MagSpec(_Spec):
    """Three-axis magnetometer (Honeywell HMC5883L)."""

    rate_hz: Real = _f(75.0, unit="Hz", gt=0, le=1000,
                        source="HMC5883L datasheet: 75 Hz highest continuous output rate",
                        description="sample rate")
    field_enu: tuple[Real, Real, Real] = _f(
        (0.0, _B_TOTAL * math.cos(_B_INCL), -_B_TOTAL * math.sin(_B_INCL)), unit="T",
        source="assumed: Alexandria ~43 uT, inclination ~44 deg; east = 0 because the "
               "inertial y axis is magnetic north by definition",
        description="earth field in the inertial ENU frame")
    hard_iron: tuple[Real, Real, Real] = _f(
        (0.0, 0.0, 0.0), unit="T", source="assumed calibrated (MultiWii mag calibration)",
        description="hard-iron offset added in body axes")
    noise_sigma: Real = _f(2e-3 * 1e-4, unit="T", ge=0, le=1e-3,
                            source="HMC5883L datasheet: noise floor 2 mGauss (std)",
                            description="per-sample white noise std")
    full_scale: Real = _f(1.3e-4, unit="T", gt=0,
                       source="HMC5883L datasheet: +-1.3 Gauss default gain",
                       description="full-scale range")
    lsb: Real = _f(1e-4 / 1090.0, unit="T", ge=0,
                    source="HMC5883L datasheet: 1090 LSB/Gauss at +-1.3 Ga",
                    description="quantisation step")

    def to_array(self) -> np.ndarray:
        a = np.empty(NMG)
        a[MG_RATE] = self.rate_hz
        a[MG_FIELD:MG_FIELD + 3] = self.field_enu
        a[MG_HARD_IRON:MG_HARD_IRON + 3] = self.hard_iron
        a[MG_SIGMA] = self.noise_sigma
        a[MG_RANGE] = self.full_scale
        a[MG_LSB] = self.lsb
        return a


# --------------------------------------------------------------------------- barometer
BA_RATE = 0  #: sample rate [Hz]
BA_SIGMA = 1  #: altitude noise std [m]
BA_LSB = 2  #: altitude quantisation step [m]
BA_OFFSET = 3  #: constant altitude offset [m]
BA_RW_STEP = 4  #: drift random-walk std per sample [m]
NBA = 5
BAS_DRIFT = 0  #: barometer state: drift [m]
NBAS = 1
BA_NOISE = 2  #: standard normals per sample: white, drift walk


class BaroSpec(_Spec):
    """Barometric altimeter (Bosch BMP085), output as altitude above the take-off point."""

    rate_hz: Real = _f(25.0, unit="Hz", gt=0, le=200,
                        source="assumed: BMP085 ultra-high-resolution conversion 25.5 ms + "
                               "temperature 4.5 ms -> ~30 Hz at most",
                        description="sample rate")
    noise_sigma: Real = _f(0.25, unit="m", ge=0, le=100,
                            source="BMP085 BST-BMP085-DS000: RMS noise 0.03 hPa = 0.25 m "
                                   "(ultra high resolution mode)",
                            description="altitude noise std")
    lsb: Real = _f(M_PER_PA, unit="m", ge=0,
                    source="BMP085: pressure resolution 1 Pa = 0.083 m at sea level (ISA)",
                    description="altitude quantisation step")
    offset: Real = _f(0.0, unit="m", source="assumed (zeroed at take-off)",
                       description="constant altitude offset")
    drift_rw: Real = _f(0.01, unit="m/sqrt(s)", ge=0, le=10,
                         source="assumed (weather/temperature drift)",
                         description="altitude drift random walk")
    offset0_sigma: Real = _f(0.0, unit="m", ge=0, le=1000, source="assumed",
                              description="std of a random initial drift")

    def to_array(self) -> np.ndarray:
        a = np.empty(NBA)
        a[BA_RATE] = self.rate_hz
        a[BA_SIGMA] = self.noise_sigma
        a[BA_LSB] = self.lsb
        a[BA_OFFSET] = self.offset
        a[BA_RW_STEP] = self.drift_rw * math.sqrt(1.0 / self.rate_hz)
        return a

    def initial_state(self, rng: np.random.Generator) -> np.ndarray:
        s = np.zeros(NBAS)
        s[BAS_DRIFT] = self.offset0_sigma * rng.standard_normal()
        return s


# --------------------------------------------------------------------------- sonar
SO_RATE = 0  #: sample rate [Hz]
SO_MIN = 1  #: minimum range [m]
SO_MAX = 2  #: maximum range [m]
SO_SIGMA = 3  #: range noise std [m]
SO_LSB = 4  #: range quantisation [m]
SO_COS_HALF = 5  #: cos of the beam half-angle (no echo from flatter tilt)
SO_GROUND = 6  #: ground height Z [m] (flat ground)
NSO = 7
SO_NOISE = 1  #: standard normals per sample


class SonarSpec(_Spec):
    """Ultrasonic range finder (Devantech SRF04) looking down along body -z."""

    rate_hz: Real = _f(20.0, unit="Hz", gt=0, le=100,
                        source="assumed: SRF04 needs >= 10 ms between pings; 50 ms cycle "
                               "(echo timeout) as Devantech recommends",
                        description="sample rate")
    min_range: Real = _f(0.03, unit="m", ge=0, source="SRF04 technical specification: 3 cm",
                          description="minimum range")
    max_range: Real = _f(3.0, unit="m", gt=0, source="SRF04 technical specification: 3 m",
                          description="maximum range")
    noise_sigma: Real = _f(0.01, unit="m", ge=0, le=1,
                            source="assumed (thesis: 'sensitive ... in range of 1 cm')",
                            description="range noise std")
    lsb: Real = _f(0.0, unit="m", ge=0, source="assumed (pulse timing, finer than the noise)",
                    description="range quantisation")
    beam_half_angle: Real = _f(15.0 * DEG, unit="rad", gt=0, lt=math.pi / 2,
                                source="assumed (SRF04 beam ~30 deg wide)",
                                description="tilt beyond which no echo returns")
    ground_z: Real = _f(0.0, unit="m", source="assumed flat ground at Z = 0",
                         description="ground height")

    def to_array(self) -> np.ndarray:
        a = np.empty(NSO)
        a[SO_RATE] = self.rate_hz
        a[SO_MIN] = self.min_range
        a[SO_MAX] = self.max_range
        a[SO_SIGMA] = self.noise_sigma
        a[SO_LSB] = self.lsb
        a[SO_COS_HALF] = math.cos(self.beam_half_angle)
        a[SO_GROUND] = self.ground_z
        return a


# --------------------------------------------------------------------------- GPS
GP_RATE = 0  #: fix rate [Hz]
GP_SIGMA_H = 1  #: horizontal std per axis [m]
GP_SIGMA_V = 2  #: vertical std [m]
GP_LATENCY = 3  #: latency [s]
GP_GM_A = 4  #: Gauss-Markov factor exp(-T/tau) per fix (0: white)
GP_GM_B = 5  #: sqrt(1 - a^2)
GP_VEL_SIGMA = 6  #: horizontal velocity noise std [m/s] (< 0: the receiver reports none)
NGP = 7
GP_NOISE = 3  #: standard normals per fix (position)
GP_VEL_NOISE = 2  #: standard normals per fix for the velocity (Xd, Yd), drawn after all
#: the position noise (a separate block, so the positions do not depend on it)
#: GPS state: Gauss-Markov error (3), then the delay ring buffer (see models.gps_state)
GPS_ERR = 0
GPS_HEAD = 3
GPS_COUNT = 4
GPS_CAP = 5
GPS_BUF = 6
GPS_REC = 4  #: ring-buffer record: t, X, Y, Z


class GpsSpec(_Spec):
    """GPS receiver (Skylab SKM53, NMEA-0183), output as local ENU position."""

    rate_hz: Real = _f(1.0, unit="Hz", gt=0, le=50,
                        source="SKM53 datasheet: 1 Hz update rate (default)",
                        description="fix rate")
    cep: Real = _f(3.0, unit="m", ge=0, le=1000, source="SKM53 datasheet: < 3 m CEP",
                    description="horizontal circular error probable (50 %)")
    sigma_v: Real = _f(5.0, unit="m", ge=0, le=1000,
                        source="assumed (vertical ~1.5-2x horizontal)",
                        description="vertical error std")
    latency: Real = _f(0.2, unit="s", ge=0, le=10,
                        source="assumed: NMEA sentences at 9600 baud (~0.15 s) + processing",
                        description="fix latency")
    correlation_time: Real = _f(0.0, unit="s", ge=0, le=1e5,
                                 source="assumed white (0); real GPS errors correlate over "
                                        "minutes",
                                 description="Gauss-Markov correlation time of the error")
    velocity: bool = _f(True, unit="-",
                        source="NMEA-0183 RMC speed and course over ground (SKM53 outputs RMC)",
                        description="the receiver reports the horizontal velocity (the "
                                    "simulator's GPS; SensorStreams carry positions only)")
    velocity_sigma: Real = _f(0.1, unit="m/s", ge=0, le=100,
                               source="assumed: 0.1 m/s, typical of MediaTek MT3329-class "
                                      "receivers such as the SKM53 (Doppler)",
                               description="horizontal velocity error std per axis (white)")

    @property
    def sigma_h(self) -> float:
        """Per-axis horizontal std from the CEP: CEP = 1.1774 sigma (Rayleigh median)."""
        return self.cep / math.sqrt(2.0 * math.log(2.0))

    def to_array(self) -> np.ndarray:
        a = np.empty(NGP)
        a[GP_RATE] = self.rate_hz
        a[GP_SIGMA_H] = self.sigma_h
        a[GP_SIGMA_V] = self.sigma_v
        a[GP_LATENCY] = self.latency
        if self.correlation_time > 0.0:
            gm = math.exp(-1.0 / (self.rate_hz * self.correlation_time))
        else:
            gm = 0.0
        a[GP_GM_A] = gm
        a[GP_GM_B] = math.sqrt(1.0 - gm * gm)
        a[GP_VEL_SIGMA] = self.velocity_sigma if self.velocity else -1.0
        return a


class SensorSuite(BaseModel):
    """The thesis's sensor set: 10-DOF MultiWii IMU, SRF04 sonar, SKM53 GPS."""

    model_config = _CONFIG

    gyro: GyroSpec = GyroSpec()
    accel: AccelSpec = AccelSpec()
    mag: MagSpec = MagSpec()
    baro: BaroSpec = BaroSpec()
    sonar: SonarSpec = SonarSpec()
    gps: GpsSpec = GpsSpec()

    def noiseless(self) -> SensorSuite:
        """The same suite with every noise, bias and quantisation switched off."""
        return SensorSuite(
            gyro=self.gyro.model_copy(update={"noise_density": 0.0, "bias_rw": 0.0,
                                              "bias0_sigma": 0.0, "lsb": 0.0}),
            accel=self.accel.model_copy(update={"noise_density": 0.0, "bias_rw": 0.0,
                                                "bias0_sigma": 0.0, "lsb": 0.0}),
            mag=self.mag.model_copy(update={"noise_sigma": 0.0, "lsb": 0.0,
                                            "hard_iron": (0.0, 0.0, 0.0)}),
            baro=self.baro.model_copy(update={"noise_sigma": 0.0, "lsb": 0.0, "drift_rw": 0.0,
                                              "offset0_sigma": 0.0, "offset": 0.0}),
            sonar=self.sonar.model_copy(update={"noise_sigma": 0.0, "lsb": 0.0}),
            gps=self.gps.model_copy(update={"cep": 0.0, "sigma_v": 0.0, "velocity_sigma": 0.0}),
        )
