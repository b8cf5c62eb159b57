"""Checks of a scenario that can be made before its run (issue 16, "strict inputs").

:func:`scenario_problems` returns every problem of a scenario that would otherwise
surface only during (or after) the run: a duration shorter than one control
period, an initial state beyond the joint limits or the guard, a target outside
the guard's envelope or one that needs a speed the guard forbids, gains of any
controller named in ``[gains]`` (whichever flies), and a log that would not fit
in memory.  :meth:`quadmanip.sim.Scenario` joins them with ``"; "`` into one
line.  :func:`unused_tables` lists the tables that are given but not used (the
sensor tables of a true-state run): warnings, not errors.

Kept apart from :mod:`quadmanip.sim.scenario` (the schema) so that the schema and
the checks can change independently.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

from pydantic import BaseModel, ValidationError

from .._validate import shown, validation_message
from ..errors import InputError

if TYPE_CHECKING:
    from .scenario import Scenario

__all__ = ["MEMORY_LIMIT_ENV", "memory_limit_bytes", "planned_bytes", "scenario_problems",
           "unused_tables"]

#: Environment variable overriding the memory a run may plan for its logs [GiB].
MEMORY_LIMIT_ENV = "QUADMANIP_MEMORY_LIMIT_GIB"
_GIB = 1024.0 ** 3
#: Peak speed of a rest-to-rest quintic over distance d in time T is 1.875 d / T.
_QUINTIC_PEAK = 1.875


def memory_limit_bytes() -> float:
    """The memory a run may plan for its arrays: ``$QUADMANIP_MEMORY_LIMIT_GIB`` GiB, or
    half the machine's physical memory (at most 8 GiB)."""
    env = os.environ.get(MEMORY_LIMIT_ENV)
    if env:
        try:
            value = float(env)
        except ValueError:
            raise InputError(f"{MEMORY_LIMIT_ENV} = {env!r}: must be a number of GiB") from None
        if not (math.isfinite(value) and value > 0):
            raise InputError(f"{MEMORY_LIMIT_ENV} = {env!r}: must be > 0 GiB")
        return value * _GIB
    try:
        phys = float(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):
        phys = 16 * _GIB
    return min(8 * _GIB, 0.5 * phys)


def planned_bytes(sc: Scenario) -> tuple[float, str]:
    """Bytes the run will allocate up front (the log, and the sensor buffers of an
    ``estimator = "dcm"`` run), with a short breakdown for the message."""
    from .columns import N_LOG

    every = int(getattr(sc.sim, "log_every", 1) or 1)
    rows = math.floor(sc.duration / sc.sim.control_period + 1e-9) / every + 1
    log = rows * N_LOG * 8.0
    what = f"log {rows:.3g} rows x {N_LOG} columns x 8 B"
    if sc.estimator != "dcm":
        return log, what
    suite = sc.sensors
    rates = (suite.gyro.rate_hz, suite.accel.rate_hz, suite.mag.rate_hz, suite.baro.rate_hz,
             suite.sonar.rate_hz, suite.gps.rate_hz)
    # noise draws and records, at most ~20 float64 per reading together (sensing.py)
    readings = sum((sc.duration + sc.sensors.preflight) * r + 2 for r in rates)
    return log + readings * 20 * 8.0, what + f" + {readings:.3g} sensor readings x ~160 B"


def _gib(b: float) -> str:
    return f"{b / _GIB:.1f} GiB"


def _check_memory(sc: Scenario) -> list[str]:
    need, what = planned_bytes(sc)
    limit = memory_limit_bytes()
    if need <= limit:
        return []
    fix = ("set [sim] log_every" if "log_every" in type(sc.sim).model_fields
           else "shorten duration or lengthen sim.control_period")
    return [f"duration = {sc.duration} s at sim.control_period = {sc.sim.control_period} s "
            f"needs {_gib(need)} ({what}): above the {_gib(limit)} allowed ({fix}; or raise "
            f"{MEMORY_LIMIT_ENV})"]


def _check_duration(sc: Scenario) -> list[str]:
    if sc.duration < sc.sim.control_period:
        return [f"duration = {sc.duration} s: shorter than one control period "
                f"(sim.control_period = {sc.sim.control_period} s)"]
    return []


def _check_initial(sc: Scenario, params: Any) -> list[str]:
    if sc.is_rig:
        return []
    q, v, sim = sc.initial.q, sc.initial.v, sc.sim
    out = []
    if params is not None:
        arm = params.arm
        for i, name, lo, hi in ((6, "theta1", arm.theta1_min, arm.theta1_max),
                                (7, "theta2", arm.theta2_min, arm.theta2_max)):
            if not lo <= q[i] <= hi:
                out.append(f"initial.q[{i}] ({name}) = {q[i]} rad: beyond the joint limits "
                           f"[{lo:.6g}, {hi:.6g}] rad (arm.{name}_min/max)")
    for i, name in ((3, "phi"), (4, "theta")):
        if abs(q[i]) >= sim.max_tilt:
            out.append(f"initial.q[{i}] ({name}) = {q[i]} rad: beyond the guard "
                       f"sim.max_tilt = {sim.max_tilt} rad")
    for i, name in enumerate("XYZ"):
        if abs(q[i]) >= sim.max_position:
            out.append(f"initial.q[{i}] ({name}) = {q[i]} m: beyond the guard "
                       f"sim.max_position = {sim.max_position} m")
    for i in range(3):
        if abs(v[i]) >= sim.max_speed:
            out.append(f"initial.v[{i}] = {v[i]} m/s: beyond the guard sim.max_speed = "
                       f"{sim.max_speed} m/s")
    for i in range(3, 8):
        if abs(v[i]) >= sim.max_rate:
            out.append(f"initial.v[{i}] = {v[i]} rad/s: beyond the guard sim.max_rate = "
                       f"{sim.max_rate} rad/s")
    return out


def _check_targets(sc: Scenario) -> list[str]:
    out = []
    sim = sc.sim
    prev = tuple(sc.initial.q[:3])
    t_prev = 0.0
    for i, tg in enumerate(sc.target):
        for j, name in enumerate("XYZ"):
            if abs(tg.position[j]) >= sim.max_position:
                out.append(f"target[{i}].position[{j}] ({name}) = {tg.position[j]} m: outside "
                           f"the guard's envelope sim.max_position = {sim.max_position} m")
        start = t_prev if tg.t_start is None else tg.t_start
        span = tg.t_arrive - start
        if span > 0:
            dist = max(abs(a - b) for a, b in zip(tg.position, prev, strict=True))
            peak = _QUINTIC_PEAK * dist / span
            if peak > sim.max_speed:
                out.append(f"target[{i}]: {dist:.6g} m in {span:.6g} s needs a peak speed of "
                           f"{peak:.6g} m/s, above the guard sim.max_speed = {sim.max_speed} m/s"
                           " (later t_arrive, or a nearer target)")
        prev, t_prev = tuple(tg.position), tg.t_arrive
    return out


def _bools(record: type[BaseModel], table: Mapping[str, Any], prefix: str) -> list[str]:
    """Booleans given for number fields (the control gains records are lax pydantic)."""
    out = []
    for k, val in table.items():
        info = record.model_fields.get(k)
        if info is None or info.annotation is bool:
            continue
        items = val if isinstance(val, list | tuple) else [val]
        if any(isinstance(x, bool) for x in items):
            out.append(f"{prefix}{k} = {shown(val)}: must be a number (true/false is not a "
                       "number)")
    return out


def _check_gains(sc: Scenario) -> list[str]:
    from ..control import GAINS
    from .scenario import expand_gains_file

    if sc.is_rig:
        from .rig import rig_gains

        try:
            rig_gains(sc)
        except InputError as err:
            return [str(err)]
        return []
    # per-controller tables: every one is checked, whichever controller flies
    if any(k in GAINS for k in sc.gains):
        tables = [(k, v, f"gains.{k}.") for k, v in sc.gains.items()
                  if k in GAINS and isinstance(v, dict)]
    else:
        tables = [(sc.controller, dict(sc.gains), "gains.")]
    out = []
    for name, table, prefix in tables:
        record = GAINS.get(name)
        if record is None or not table:
            continue
        try:
            table = expand_gains_file(table)  # [gains] file = "..." (quadmanip tune)
        except InputError as err:
            out.append(str(err))
            continue
        bad = _bools(record, table, prefix)
        if bad:
            out += bad
            continue
        try:
            record.model_validate(table)
        except ValidationError as err:
            out.append(validation_message(err, prefix=prefix)
                       + f" (gains of controller {name!r})")
        except (TypeError, ValueError) as err:
            out.append(f"{prefix.rstrip('.')}: {err} (gains of controller {name!r})")
    return out


def scenario_problems(sc: Scenario) -> list[str]:
    """Every problem of ``sc`` that can be found before the run, one message each."""
    out = _check_duration(sc)
    params = None
    try:
        params = sc.system_params()
    except InputError as err:
        out.append(f"params: {err}")
    out += _check_initial(sc, params)
    if not sc.is_rig:
        out += _check_targets(sc)
    out += _check_gains(sc)
    out += _check_memory(sc)
    return out


def unused_tables(sc: Scenario) -> list[str]:
    """Tables given in the file that the run will not use (warnings)."""
    out = []
    if sc.estimator == "none":
        given = [k for k in ("sensors", "estimator_gains") if k in sc.model_fields_set]
        if given:
            out.append(f"[{'], ['.join(given)}] given but estimator = \"none\": the run flies "
                       "on the true state and ignores them (estimator = \"dcm\" uses them)")
    return out
