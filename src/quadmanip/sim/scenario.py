"""Scenario files: the mission, the controller, the parameters and the simulation steps.

A scenario is TOML (see the README, "Scenario files")::

    name = "thesis pick and place"
    duration = 80.0                  # s
    controller = "fbl"               # "fbl", "dflc", "fmrlc"
    [[target]]                       # end-effector pose targets, reached in order
    t_start = 0.0                    # the move starts (default: when the previous ends)
    t_arrive = 10.0                  # the pose is reached (quintic, rest to rest)
    position = [5.0, 5.0, 5.0]       # m, inertial
    orientation = [0.5, 0.5, 0.5]    # rad, ZYX phi, theta, psi of the end effector
    [[payload]]
    mass = 0.150                     # kg
    pick = 15.0                      # s
    place = 65.0                     # s (optional)

with optional ``[initial]`` (``q``, ``v``: default hover at the origin, arm
hanging), ``[params]`` (``file`` = a TOML path or a named set; ``overrides`` =
dotted keys), ``[sim]`` (``step``, ``control_period``, ``rotor_model``) and
``[gains]`` (overrides of the chosen controller's gains record).

Flying on estimates (issue 5, part 4): ``estimator = "dcm"`` (default ``"none"``:
the true state) gives every controller the estimate from simulated sensors read
at their own rates; ``[sensors]`` sets ``seed``, ``noiseless`` and per-sensor spec
overrides (``[sensors.gyro]`` ... ``[sensors.gps]``, the fields of
:mod:`quadmanip.sensors.specs`); ``[estimator_gains]`` overrides
:class:`~quadmanip.estimation.NavGains`.

Test rigs (issue 5, part 5; ``docs/rigs.md``): ``rig = "roll" | "pitch" | "yaw"``
(default ``"none"``) constrains the quadrotor (arm absent) to that one rotation
about its centre of mass and flies the attitude FBL PID of Eqs. FBL_Ta1-FBL_uep
to the ``[[setpoint]]`` steps (``t`` [s], ``angle`` [rad]); ``[rig_setup]`` holds
the initial angle, the collective thrust, the bearing's damping, the pivot's
height and the settling time before the oscillation band is measured; ``[gains]``
overrides :class:`~quadmanip.control.attitude.AttitudeGains`.  A rig scenario has
no ``[[target]]``, ``[[payload]]`` or ``[initial]``.

A bad file is refused before the run, naming the key and the reason.
"""

from __future__ import annotations

import math
import warnings
from importlib import resources
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, create_model, model_validator

from .._fields import Count, Real
from .._validate import parse_toml, read_text, validation_message
from ..allocation import ROTOR_MODELS
from ..control.registry import MISSION_CONTROLLERS as _CONTROLLER_NAMES
from ..errors import InputError, QuadmanipWarning
from ..estimation.registry import ESTIMATOR_KINDS, ESTIMATORS
from ..params import NAMED_SETS, SystemParams, load_params, with_overrides
from ..sensors import SensorSuite
from ..sensors.table import OPTIONAL_SENSORS
from ..state import NQ, NV

__all__ = [
    "BUILTIN_SCENARIOS",
    "InitialSpec",
    "ParamsSpec",
    "PayloadSpec",
    "RigSpec",
    "Scenario",
    "ScenarioError",
    "SensorsSpec",
    "SetpointSpec",
    "SimSpec",
    "TargetSpec",
    "default_scenario",
    "load_scenario",
]

_CFG = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)

#: Scenarios shipped with the package (``quadmanip/data/scenarios/<name>.toml``).
BUILTIN_SCENARIOS: tuple[str, ...] = ("thesis", "thesis_dcm", "rig_roll", "rig_pitch",
                                      "rig_yaw")




class ScenarioError(InputError):
    """The scenario is invalid; the message names the key and the reason."""


class TargetSpec(BaseModel):
    """One end-effector pose target (Chapter 5, Trajectory Generation)."""

    model_config = _CFG
    t_start: Real | None = Field(None, ge=0, description="s; default: previous t_arrive")
    t_arrive: Real = Field(gt=0, description="s")
    position: tuple[Real, Real, Real] = Field(description="m, inertial frame")
    orientation: tuple[Real, Real, Real] = Field(description="rad, ZYX phi, theta, psi")


class PayloadSpec(BaseModel):
    """A payload picked (and optionally placed) by the gripper at link 2's tip."""

    model_config = _CFG
    mass: Real = Field(gt=0, le=10, description="kg")
    pick: Real = Field(ge=0, description="s")
    place: Real | None = Field(None, description="s; None: kept to the end")

    @model_validator(mode="after")
    def _order(self) -> PayloadSpec:
        if self.place is not None and not self.place > self.pick:
            raise ValueError(f"place = {self.place} s must be after pick = {self.pick} s")
        return self


class InitialSpec(BaseModel):
    """Initial state (default: hover at the origin with the arm hanging)."""

    model_config = _CFG
    q: tuple[Real, ...] = Field((0.0, 0.0, 0.0, 0.0, 0.0, 0.0, math.pi / 2, 0.0),
                                 description="[X, Y, Z, phi, theta, psi, theta1, theta2]")
    v: tuple[Real, ...] = Field((0.0,) * NV, description="[Xd, Yd, Zd, p, q, r, th1d, th2d]")

    @model_validator(mode="after")
    def _sizes(self) -> InitialSpec:
        if len(self.q) != NQ:
            raise ValueError(f"q has {len(self.q)} entries: must have {NQ}")
        if len(self.v) != NV:
            raise ValueError(f"v has {len(self.v)} entries: must have {NV}")
        return self


class ParamsSpec(BaseModel):
    """Where the system parameters come from."""

    model_config = _CFG
    file: str = Field("thesis", description=f"TOML path or a named set ({', '.join(NAMED_SETS)})")
    overrides: dict[str, Real] = Field(default_factory=dict,
                                        description='dotted keys, e.g. "arm.b1" = 0.01')


class SimSpec(BaseModel):
    """Integration and sampling.

    The integration step must divide the control period (zero-order hold between
    control samples).  ``rotor_model``: ``"omega"`` (K_F Omega^2, the thesis's
    simulation) or ``"pwm"`` (c u + d fits).
    """

    model_config = _CFG
    # halving the default step moves the thesis mission's end-effector path by ~3e-10 m
    step: Real = Field(1.8e-3, gt=0, le=0.1, description="RK4 step, s")
    control_period: Real = Field(1.8e-3, gt=0, le=1.0,
                                  description="s (the thesis's on-board loop: 1.8 ms)")
    rotor_model: Literal[tuple(ROTOR_MODELS)] = "omega"  # type: ignore[valid-type]
    log_every: Count = Field(1, ge=1, description="store every n-th control sample in the "
                             "log and timeseries.csv (summary figures use every sample)")
    max_tilt: Real = Field(1.5, gt=0, le=1.57, description="guard on |phi|, |theta|, rad")
    max_position: Real = Field(1e4, gt=0, description="guard on |X|, |Y|, |Z|, m")
    max_speed: Real = Field(1e3, gt=0, description="guard on |velocity|, m/s")
    max_rate: Real = Field(200.0, gt=0, description="guard on body and joint rates, rad/s")
    lost_radius: Real | None = Field(None, gt=0, description="envelope, m: a run whose "
                                     "end-effector error stays above it for lost_time ends "
                                     "as lost; None: 1 m (5 m with estimator = \"dcm\")")
    lost_time: Real = Field(2.0, gt=0, description="s outside the envelope before lost")
    ground: Real | Literal["none"] | None = Field(
        None, description="height of the pad in {I}, m (the vehicle's legs reach as deep as "
        "the hanging arm's tip at the start); None: ground_clearance below that tip; "
        "\"none\": no ground (docs/hardware.md)")
    ground_clearance: Real = Field(
        0.5, ge=0, le=1e4, description="m, the default pad's depth below the hanging arm's "
        "tip at the start (0: the vehicle starts standing on the pad); 0.5 m is deeper than "
        "the deepest dip of the built-in missions (0.15 m, thesis_dcm with fmrlc)")

    @model_validator(mode="after")
    def _divides(self) -> SimSpec:
        n = self.control_period / self.step
        if abs(n - round(n)) > 1e-9 * max(1.0, n) or round(n) < 1:
            raise ValueError(
                f"step = {self.step} s must divide control_period = {self.control_period} s "
                "(an integer number of RK4 steps per control sample)"
            )
        return self

    @property
    def substeps(self) -> int:
        """RK4 steps per control sample."""
        return round(self.control_period / self.step)


#: One spec table per sensor of the suite (``[sensors.gyro]`` ... ``[sensors.gps]``),
#: derived from :class:`~quadmanip.sensors.SensorSuite`'s fields, so a sensor added
#: there (and to the sensor table) is configurable here without an edit.
_SensorTables = create_model(
    "_SensorTables", __config__=_CFG,
    **{name: (info.annotation, Field(default_factory=info.annotation))
       for name, info in SensorSuite.model_fields.items()})


class SensorsSpec(_SensorTables):  # type: ignore[misc,valid-type]
    """The simulated sensors of ``estimator = "dcm"``: seed and spec overrides.

    Each sensor table takes the fields of its spec record
    (:mod:`quadmanip.sensors.specs`, SI units); ``noiseless = true`` switches
    every noise, bias and quantisation off (the estimator's own error remains);
    ``preflight`` [s] runs the sensors and the estimator with the vehicle at rest at
    its initial state before ``t = 0`` (the DCM aligns and learns the gyro bias, the
    GPS filter averages fixes), as a board does on the pad before take-off;
    ``disabled`` lists sensors that never read (the estimate of what they alone
    observe is then NaN -- X, Y without the GPS, Z without barometer and sonar --
    which stops a mission whose controller needs it).
    """

    model_config = _CFG
    seed: Count = Field(0, ge=0, description="seed of the numpy Generator of the sensor noise")
    noiseless: bool = False
    preflight: Real = Field(10.0, ge=0, le=600,
                             description="s the estimator runs before t = 0 with the vehicle "
                                         "at rest at its initial state (board on the pad); "
                                         "rounded to whole integration steps")
    disabled: tuple[Literal[OPTIONAL_SENSORS], ...] = Field(  # type: ignore[valid-type]
        (), description="sensors that give no reading (not fitted, or no signal: a GPS "
                        "indoors); the IMU cannot be disabled")

    def suite(self) -> SensorSuite:
        """The sensor suite (noiseless if asked)."""
        s = SensorSuite(**{name: getattr(self, name) for name in SensorSuite.model_fields})
        return s.noiseless() if self.noiseless else s


class SetpointSpec(BaseModel):
    """A step of a rig's reference angle: from ``t`` on, the angle is ``angle``."""

    model_config = _CFG
    t: Real = Field(ge=0, description="s")
    angle: Real = Field(ge=-math.pi, le=math.pi, description="rad")


class RigSpec(BaseModel):
    """A test rig's set-up (thesis Chapter 3, "Testing and Results")."""

    model_config = _CFG
    initial_angle: Real = Field(0.0, ge=-math.pi, le=math.pi,
                                 description="rad, the free angle at t = 0 (at rest)")
    thrust: Real | None = Field(None, ge=0, le=100,
                                 description="N, collective thrust held; default the "
                                             "quadrotor's weight m g (hover)")
    damping: Real = Field(0.0, ge=0, le=10, description="N m s/rad, viscous friction of the "
                                                          "pivot or bearing")
    height: Real = Field(0.5, gt=0, le=100, description="m, Z of the pivot (the sonar and "
                                                         "barometer see it)")
    band_settle: Real = Field(10.0, ge=0, description="s after the last setpoint change "
                                                       "before the oscillation band is taken")


class Scenario(BaseModel):
    """A complete mission (targets, payloads, controller, parameters, steps) or a test rig."""

    model_config = _CFG
    name: str = Field(min_length=1)
    duration: Real = Field(gt=0, le=1e5, description="s")
    controller: Literal[_CONTROLLER_NAMES] = "fbl"  # type: ignore[valid-type]
    target: tuple[TargetSpec, ...] = ()
    payload: tuple[PayloadSpec, ...] = ()
    initial: InitialSpec = Field(default_factory=InitialSpec)
    params: ParamsSpec = Field(default_factory=ParamsSpec)
    sim: SimSpec = Field(default_factory=SimSpec)
    gains: dict[str, Any] = Field(default_factory=dict,
                                  description="overrides of the controller's gains record")
    estimator: Literal[ESTIMATORS] = Field(  # type: ignore[valid-type]
        "none", description="; ".join(f'"{k.name}": {k.description}' for k in ESTIMATOR_KINDS))
    sensors: SensorsSpec = Field(default_factory=SensorsSpec)
    estimator_gains: dict[str, Any] = Field(
        default_factory=dict, description="overrides of quadmanip.estimation.NavGains")
    rig: Literal["none", "roll", "pitch", "yaw"] = "none"
    setpoint: tuple[SetpointSpec, ...] = ()
    rig_setup: RigSpec = Field(default_factory=RigSpec)

    @property
    def is_rig(self) -> bool:
        """True for a test-rig scenario (``rig`` other than ``"none"``)."""
        return self.rig != "none"

    def nav_gains(self) -> Any:
        """The estimator gains (:class:`~quadmanip.estimation.NavGains`) with the overrides."""
        from ..estimation import NavGains

        return NavGains.model_validate(dict(self.estimator_gains))

    def _estimator(self) -> Scenario:
        try:
            self.nav_gains()
        except ValidationError as err:
            raise ValueError(validation_message(err, prefix="estimator_gains.")) from None
        return self

    def _rig(self) -> Scenario:
        if not self.is_rig:
            if not self.target:
                raise ValueError("target: missing (required: at least one [[target]])")
            # by value, so that a model_dump() round trip stays valid
            for key, unset in (("setpoint", self.setpoint == ()),
                               ("rig_setup", self.rig_setup == RigSpec())):
                if not unset:
                    raise ValueError(f"{key}: only for rig scenarios (rig = \"roll\", "
                                     "\"pitch\" or \"yaw\")")
            return self
        for key, unset in (("target", self.target == ()), ("payload", self.payload == ()),
                           ("initial", self.initial == InitialSpec())):
            if not unset:
                raise ValueError(f"{key}: not allowed in a rig scenario (rig = {self.rig!r}); "
                                 "the rig's start is rig_setup.initial_angle")
        if self.controller != "fbl":
            raise ValueError(f"controller = {self.controller!r}: the rigs fly the attitude "
                             "FBL PID of Eqs. FBL_Ta1-FBL_uep only (controller = \"fbl\")")
        if not self.setpoint:
            raise ValueError("setpoint: a rig scenario needs at least one [[setpoint]]")
        if self.setpoint[0].t != 0.0:
            raise ValueError(f"setpoint[0].t = {self.setpoint[0].t} s: the first setpoint "
                             "must start at t = 0")
        for i in range(1, len(self.setpoint)):
            if not self.setpoint[i].t > self.setpoint[i - 1].t:
                raise ValueError(f"setpoint[{i}].t = {self.setpoint[i].t} s must be after "
                                 f"setpoint[{i - 1}].t = {self.setpoint[i - 1].t} s")
        if self.setpoint[-1].t >= self.duration:
            raise ValueError(f"setpoint[{len(self.setpoint) - 1}].t = {self.setpoint[-1].t} s "
                             f"is not before the end (duration = {self.duration} s)")
        if self.rig != "yaw":
            for i, sp in enumerate(self.setpoint):
                if abs(sp.angle) > 1.2:
                    raise ValueError(f"setpoint[{i}].angle = {sp.angle} rad: the "
                                     f"{self.rig} rig's bracket allows |angle| <= 1.2 rad")
        return self

    def _times(self) -> Scenario:
        t_prev = 0.0
        for i, tg in enumerate(self.target):
            start = t_prev if tg.t_start is None else tg.t_start
            if start < t_prev - 1e-12:
                raise ValueError(f"target[{i}].t_start = {start} s is before the previous "
                                 f"target's t_arrive = {t_prev} s")
            if not tg.t_arrive > start:
                raise ValueError(f"target[{i}].t_arrive = {tg.t_arrive} s must be after "
                                 f"t_start = {start} s")
            if tg.t_arrive > self.duration:
                raise ValueError(f"target[{i}].t_arrive = {tg.t_arrive} s is after the end "
                                 f"(duration = {self.duration} s)")
            t_prev = tg.t_arrive
        t_free = 0.0
        for i, pl in enumerate(self.payload):
            if pl.pick < t_free:
                raise ValueError(f"payload[{i}].pick = {pl.pick} s: the gripper still holds "
                                 "the previous payload (payloads are carried one at a time)")
            if pl.pick > self.duration or (pl.place is not None and pl.place > self.duration):
                raise ValueError(f"payload[{i}]: pick/place after the end "
                                 f"(duration = {self.duration} s)")
            t_free = pl.place if pl.place is not None else math.inf
        return self

    @model_validator(mode="after")
    def _all_checks(self) -> Scenario:
        """Every cross-field rule and every pre-run check; all problems on one line."""
        from .checks import scenario_problems

        problems = []
        for check in (self._estimator, self._rig, self._times, self._gains_layout):
            try:
                check()
            except ValueError as err:
                problems.append(str(err))
        if not problems:  # the pre-run checks assume a coherent file
            problems = scenario_problems(self)
        if problems:
            raise ValueError("; ".join(problems))
        return self

    def unused_tables(self) -> list[str]:
        """Tables given but not used by this run (warned by :func:`load_scenario`)."""
        from .checks import unused_tables

        return unused_tables(self)

    def controller_gains(self) -> dict[str, Any]:
        """The gain overrides of the scenario's controller.

        ``[gains]`` is either flat (the keys of the controller's gains record) or made
        of per-controller sub-tables ``[gains.fbl]``, ``[gains.dflc]``,
        ``[gains.fmrlc]``, of which the flown controller's applies (none: its
        defaults), so that one scenario can be flown by every controller.
        ``file = "<path>"`` (relative to the working directory) loads a gains TOML such as
        ``quadmanip tune`` writes, the entries beside it overriding it; on estimates
        (``estimator = "dcm"``) the fuzzy controllers start from their ``"dcm"`` gain
        set unless a ``set`` is named.
        """
        per = [k for k in self.gains if k in _CONTROLLER_NAMES]
        g = dict(self.gains) if not per else dict(self.gains.get(self.controller, {}))
        g = expand_gains_file(g)
        if self.estimator == "dcm" and self.controller in ("dflc", "fmrlc") and "set" not in g:
            g = {"set": "dcm", **g}  # gains tuned on estimates (docs/results.md)
        return g

    def _gains_layout(self) -> Scenario:
        per = [k for k in self.gains if k in _CONTROLLER_NAMES]
        if per:
            flat = [k for k in self.gains if k not in _CONTROLLER_NAMES]
            if flat:
                raise ValueError(f"gains: per-controller sub-tables ({', '.join(per)}) mixed "
                                 f"with flat keys ({', '.join(flat)}): put every key in a "
                                 "[gains.<controller>] table")
            for k in per:
                if not isinstance(self.gains[k], dict):
                    raise ValueError(f"gains.{k} = {self.gains[k]!r}: must be a table of "
                                     f"{k}'s gains")
            if self.is_rig:
                raise ValueError("gains: a rig's gains are flat (phi, theta, psi, "
                                 "integral_limit), not per-controller")
        return self

    def system_params(self) -> SystemParams:
        """The parameters this scenario names, with its overrides applied."""
        src = self.params.file
        base = load_params(src if src in NAMED_SETS else Path(src))
        return with_overrides(base, self.params.overrides) if self.params.overrides else base

    def with_controller(self, controller: str) -> Scenario:
        """A copy flying ``controller`` instead (with per-controller ``[gains.<name>]``
        tables, that controller's applies; flat gains are kept as they are)."""
        return _validate({**self.model_dump(), "controller": controller}, "with_controller")


def expand_gains_file(table: dict[str, Any]) -> dict[str, Any]:
    """A gains table with ``file = "<path>"`` replaced by the file's entries, the entries
    given beside it overriding them (unchanged without ``file``)."""
    if "file" not in table:
        return table
    return {**_gains_file(table["file"]), **{k: v for k, v in table.items() if k != "file"}}


def _gains_file(path: Any) -> dict[str, Any]:
    if not isinstance(path, str) or not Path(path).is_file():
        raise ScenarioError(f"gains.file = {path!r}: no such file (a gains TOML, e.g. written "
                            "by quadmanip tune)")
    return parse_toml(read_text(path, what="gains file"), f"gains.file = {path!r}")


def _validate(data: dict[str, Any], origin: str) -> Scenario:
    try:
        return Scenario.model_validate(data)
    except ValidationError as err:
        raise ScenarioError(f"invalid scenario {origin}: {validation_message(err)}") from None


def scenario_data(source: str | Path) -> tuple[dict[str, Any], str]:
    """The TOML tables of a scenario file or built-in name, and its origin for messages.

    A UTF-8 BOM is dropped, a binary file is named as such, and a relative ``[params]
    file`` is resolved against the scenario's folder.  Shared by :func:`load_scenario`
    and the sweep reader (which strips its ``[sweep]`` table first).

    Raises
    ------
    ScenarioError
    """
    if isinstance(source, str) and source in BUILTIN_SCENARIOS:
        text = resources.files("quadmanip").joinpath("data", "scenarios",
                                                    f"{source}.toml").read_text("utf-8")
        origin = f"built-in {source!r}"
    else:
        path = Path(source)
        if not path.is_file():
            raise ScenarioError(f"scenario {str(source)!r}: no such file, and not a built-in "
                                f"scenario (allowed: {', '.join(BUILTIN_SCENARIOS)})")
        try:
            text = read_text(path, what="scenario")
        except InputError as err:
            raise ScenarioError(str(err)) from None
        origin = str(path)
    try:
        data = parse_toml(text, origin)
    except InputError as err:
        raise ScenarioError(str(err)) from None
    if not isinstance(source, str) or source not in BUILTIN_SCENARIOS:
        _resolve_params_file(data, Path(source).parent)
    return data, origin


def scenario_from_data(data: dict[str, Any], origin: str) -> Scenario:
    """Validate a scenario's tables; warn (:class:`~quadmanip.errors.QuadmanipWarning`)
    about tables the run will not use."""
    sc = _validate(data, origin)
    for note in sc.unused_tables():
        warnings.warn(f"{origin}: {note}", QuadmanipWarning, stacklevel=3)
    return sc


def load_scenario(source: str | Path) -> Scenario:
    """Load a scenario from a TOML file or a built-in name (``"thesis"``).

    Raises
    ------
    ScenarioError
        Missing, binary or non-UTF-8 file, TOML syntax error, or invalid keys and
        values (all of them, on one line).
    """
    return scenario_from_data(*scenario_data(source))


def _resolve_params_file(data: dict[str, Any], folder: Path) -> None:
    """A relative ``[params] file`` is relative to the scenario's folder (not the current
    one), so a scenario and its parameter set can be moved, and run from anywhere."""
    table = data.get("params")
    if not isinstance(table, dict):
        return
    f = table.get("file")
    if isinstance(f, str) and f not in NAMED_SETS and not Path(f).is_absolute():
        table["file"] = str(folder / f)


def default_scenario() -> Scenario:
    """The thesis mission exactly as the notes fix it (Chapter 5)."""
    return load_scenario("thesis")
