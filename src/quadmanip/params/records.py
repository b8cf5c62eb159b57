"""Frozen, validated parameter records of the quadrotor manipulation system.

Every field carries its unit and its source in the thesis
(``shared/seed/quadrotor_manipulation_thesis.tex``) as ``json_schema_extra``
metadata; :func:`quadmanip.params.describe` prints them.  Values are SI inside:
the thesis's thrust fit (grams-force) is converted to newtons when loaded
(``c_gf``/``d_gf`` keys, see :class:`RotorParams`).

Fixed parameters live here; changing state (the simulation state, controller
memories) never does, following the split of Crazyflie's ``kalmanCoreParams_t``
and ``kalmanCoreData_t``.
"""

from __future__ import annotations

import math
from typing import Any

from pydantic import BaseModel, ConfigDict, Field, model_validator

from .._fields import Real
from .._fields import unit_field as _f

#: Standard gravity used to convert grams-force to newtons [m/s^2] (CGPM 1901).
GRAM_FORCE_N = 9.80665e-3

_CONFIG = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False, validate_default=True)


class BodyParams(BaseModel):
    """Quadrotor body (airframe, motors, electronics, battery).

    Sources: Table "Quadrotor Structure Parameters" (``quad_struct_par``) and the
    simulation Table "System Parameters" (``sys_par``).
    """

    model_config = _CONFIG

    m: Real = _f(unit="kg", source="Table sys_par (simulation mass)", gt=0, le=100,
                  description="quadrotor mass used by the model, without the arm")
    m_measured: Real | None = _f(None, unit="kg", source="Table quad_struct_par (scale)",
                                  gt=0, le=100,
                                  description="measured mass (kept for reference, not used)")
    Ix: Real = _f(unit="kg m^2", source="Table quad_struct_par", gt=0, le=10,
                   description="inertia about body x at the centre of mass")
    Iy: Real = _f(unit="kg m^2", source="Table quad_struct_par", gt=0, le=10,
                   description="inertia about body y at the centre of mass")
    Iz: Real = _f(unit="kg m^2", source="Table quad_struct_par", gt=0, le=10,
                   description="inertia about body z at the centre of mass")
    I_r: Real = _f(unit="kg m^2", source="Table quad_struct_par", ge=0, le=1,
                    description="rotor (propeller + motor bell) inertia about its spin axis")
    d: Real = _f(unit="m", source="Table quad_struct_par", gt=0, le=5,
                  description="distance from the centre of mass to each rotor axis")

    @model_validator(mode="after")
    def _triangle(self) -> BodyParams:
        # A rigid body's principal moments obey the triangle inequality.
        ix, iy, iz = self.Ix, self.Iy, self.Iz
        if ix + iy < iz * (1 - 1e-9) or iy + iz < ix * (1 - 1e-9) or ix + iz < iy * (1 - 1e-9):
            raise ValueError(
                f"Ix, Iy, Iz = {ix}, {iy}, {iz}: principal inertias must satisfy the "
                "triangle inequality (each <= sum of the other two)"
            )
        return self


class RotorParams(BaseModel):
    """One rotor assembly (ESC + motor + propeller), identified in Chapter 3.

    Fits (u = PWM pulse width in microseconds):

    * ``Omega^2 = a u + b`` [rad^2/s^2], Eq. (pwm_wi), Table ``pwmvsangvel``;
    * ``F = c u + d`` [N], Eq. (F_j), Table ``pwmvsthrustmoment`` (given there in
      grams-force: TOML keys ``c_gf``/``d_gf`` are converted with 1 gf = 9.80665 mN);
    * ``M = e u + h`` [N m], Eq. (M_j), same table;
    * ``F = K_F Omega^2``, ``M = K_M Omega^2``, Eqs. (Fi)-(Mi), Table ``vales_KF_KM``
      (K_F is printed there in kg m rad^-2; it is N s^2 rad^-2).

    The two thrust models disagree by ~25 % at the same PWM (thesis-notes); a
    simulation says which it uses (``rotor_model`` of the scenario).
    """

    model_config = _CONFIG

    a: Real = _f(unit="rad^2 s^-2 us^-1", source="Table pwmvsangvel", gt=0,
                  description="slope of Omega^2 vs PWM")
    b: Real = _f(unit="rad^2 s^-2", source="Table pwmvsangvel",
                  description="offset of Omega^2 vs PWM")
    c: Real = _f(unit="N us^-1", source="Table pwmvsthrustmoment (gf, converted)", gt=0,
                  description="slope of thrust vs PWM")
    d: Real = _f(unit="N", source="Table pwmvsthrustmoment (gf, converted)",
                  description="offset of thrust vs PWM")
    e: Real = _f(unit="N m us^-1", source="Table pwmvsthrustmoment", gt=0,
                  description="slope of drag moment vs PWM")
    h: Real = _f(unit="N m", source="Table pwmvsthrustmoment",
                  description="offset of drag moment vs PWM")
    K_F: Real = _f(unit="N s^2 rad^-2", source="Table vales_KF_KM", gt=0, le=1,
                    description="thrust coefficient, F = K_F Omega^2")
    K_M: Real = _f(unit="N m s^2 rad^-2", source="Table vales_KF_KM", gt=0, le=1,
                    description="drag-moment coefficient, M = K_M Omega^2")
    pwm_min: Real = _f(1000.0, unit="us", source="Chapter 3, Angular Speed Identification",
                        ge=500, le=3000, description="lowest PWM: motors do not turn below it")
    pwm_max: Real = _f(2000.0, unit="us", source="Chapter 3, Angular Speed Identification",
                        ge=500, le=3000, description="highest PWM: saturation above it")

    @model_validator(mode="before")
    @classmethod
    def _grams_force(cls, data: Any) -> Any:
        # The thesis gives the thrust fit in grams-force: convert at this edge, once.
        if isinstance(data, dict):
            data = dict(data)
            for key in ("c", "d"):
                gf_key = f"{key}_gf"
                if gf_key in data:
                    if key in data:
                        raise ValueError(f"give either {key!r} (N) or {gf_key!r} (gf), not both")
                    val = data.pop(gf_key)
                    if (not isinstance(val, int | float) or isinstance(val, bool)
                            or not math.isfinite(val)):
                        raise ValueError(f"{gf_key} = {val!r}: must be a finite number (gf)")
                    data[key] = float(val) * GRAM_FORCE_N
        return data

    @model_validator(mode="after")
    def _ranges(self) -> RotorParams:
        if not self.pwm_min < self.pwm_max:
            raise ValueError(f"pwm_min = {self.pwm_min} must be < pwm_max = {self.pwm_max} (us)")
        if self.a * self.pwm_max + self.b <= 0:
            raise ValueError(
                f"a = {self.a}, b = {self.b}: Omega^2 = a u + b must be positive at "
                f"pwm_max = {self.pwm_max} us"
            )
        if self.c * self.pwm_max + self.d <= 0:
            raise ValueError(
                f"c = {self.c}, d = {self.d}: thrust c u + d must be positive at "
                f"pwm_max = {self.pwm_max} us"
            )
        if self.e * self.pwm_max + self.h <= 0:
            raise ValueError(
                f"e = {self.e}, h = {self.h}: drag moment e u + h must be positive at "
                f"pwm_max = {self.pwm_max} us"
            )
        return self

    # Derived quantities (no state): convenience for allocation and docs.
    @property
    def omega_sq_min(self) -> float:
        """Omega^2 at ``pwm_min``, floored at zero [rad^2/s^2]."""
        return max(0.0, self.a * self.pwm_min + self.b)

    @property
    def omega_sq_max(self) -> float:
        """Omega^2 at ``pwm_max`` [rad^2/s^2]."""
        return self.a * self.pwm_max + self.b

    @property
    def c_gf(self) -> float:
        """Thrust slope in the thesis's unit [gf/us]."""
        return self.c / GRAM_FORCE_N

    @property
    def d_gf(self) -> float:
        """Thrust offset in the thesis's unit [gf]."""
        return self.d / GRAM_FORCE_N


class ArmParams(BaseModel):
    """Two-link arm (Chapter 2 design, Chapter 4 model, Table sys_par).

    Links are slender rods (Eq. Iii): ``I = m L^2 / 12 diag(0, 1, 1)`` in the link
    frame.  Link 0 is welded under the body, from the centre of mass down -z body
    to joint 1.  Joint limits are the project's decision (thesis-notes, Kinematics).
    """

    model_config = _CONFIG

    L0: Real = _f(unit="m", source="Table sys_par", gt=0, le=5,
                   description="length of link 0 (body CoM to joint 1, along -z body)")
    L1: Real = _f(unit="m", source="Table sys_par", gt=0, le=5, description="length of link 1")
    L2: Real = _f(unit="m", source="Table sys_par", gt=0, le=5, description="length of link 2")
    m0: Real = _f(unit="kg", source="Table sys_par", ge=0, le=50, description="mass of link 0")
    m1: Real = _f(unit="kg", source="Table sys_par", gt=0, le=50, description="mass of link 1")
    m2: Real = _f(unit="kg", source="Table sys_par", gt=0, le=50,
                   description="mass of link 2 with gripper (no payload)")
    b1: Real = _f(0.0, unit="N m s rad^-1", source="Eq. Tm1details (value not given: 0)", ge=0,
                   le=100, description="viscous friction of joint 1")
    b2: Real = _f(0.0, unit="N m s rad^-1", source="Eq. Tm2details (value not given: 0)", ge=0,
                   le=100, description="viscous friction of joint 2")
    theta1_min: Real = _f(0.0, unit="rad", source="thesis-notes (servo 180 deg)", ge=-2 * math.pi,
                           le=2 * math.pi, description="lower limit of joint 1")
    theta1_max: Real = _f(math.pi, unit="rad", source="thesis-notes (servo 180 deg)",
                           ge=-2 * math.pi, le=2 * math.pi, description="upper limit of joint 1")
    theta2_min: Real = _f(-math.pi / 2, unit="rad", source="thesis-notes (servo 180 deg)",
                           ge=-2 * math.pi, le=2 * math.pi, description="lower limit of joint 2")
    theta2_max: Real = _f(math.pi / 2, unit="rad", source="thesis-notes (servo 180 deg)",
                           ge=-2 * math.pi, le=2 * math.pi, description="upper limit of joint 2")
    tau1_max: Real = _f(0.63, unit="N m", source="Chapter 2 (HS-5485HB servo)", gt=0, le=100,
                         description="torque limit of the joint-1 servo")
    tau2_max: Real = _f(0.32, unit="N m", source="Chapter 2 (HS-422 servo)", gt=0, le=100,
                         description="torque limit of the joint-2 servo")
    servo_rate_max: Real = _f(math.radians(350.0), unit="rad/s", source="Chapter 2 (350 deg/s)",
                               gt=0, le=100, description="no-load servo speed (informative)")

    @model_validator(mode="after")
    def _limits(self) -> ArmParams:
        for j in (1, 2):
            lo, hi = getattr(self, f"theta{j}_min"), getattr(self, f"theta{j}_max")
            if not lo < hi:
                raise ValueError(f"theta{j}_min = {lo} must be < theta{j}_max = {hi} (rad)")
        return self


class EnvironmentParams(BaseModel):
    """Environment: gravity and air."""

    model_config = _CONFIG

    g: Real = _f(9.81, unit="m/s^2", source="standard value (thesis: g)", gt=0, le=30,
                  description="gravitational acceleration, along -Z inertial")
    rho: Real = _f(1.225, unit="kg/m^3", source="ISA sea level (Eqs. F_thrust, P_power)", gt=0,
                    le=10, description="air density")


class SystemParams(BaseModel):
    """The whole system: body, four rotors, arm, environment.

    Rotor numbering and signs follow Eqs. (Ta1)-(Ta3) and (omega_bar): rotor 1 on
    +x body, rotor 2 on -y, rotor 3 on -x, rotor 4 on +y; rotors 1 and 3 react
    with -z moments (tau_3 = -M1 + M2 - M3 + M4).
    """

    model_config = _CONFIG

    name: str = Field("custom", description="name of this parameter set")
    description: str = Field("", description="free text: where the values come from")
    body: BodyParams
    rotors: tuple[RotorParams, RotorParams, RotorParams, RotorParams] = Field(
        description="the four rotor assemblies, in the thesis's numbering"
    )
    arm: ArmParams
    environment: EnvironmentParams = Field(default_factory=EnvironmentParams)

    @property
    def total_mass(self) -> float:
        """Body + arm mass without payload [kg]."""
        a = self.arm
        return self.body.m + a.m0 + a.m1 + a.m2
