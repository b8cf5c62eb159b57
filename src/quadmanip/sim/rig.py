"""Test-rig runs (thesis Chapter 3, "Testing and Results"; ``docs/rigs.md``).

:func:`simulate_rig` flies a scenario with ``rig = "roll" | "pitch" | "yaw"``: the
quadrotor alone (arm absent) on a pivot through its centre of mass that frees one
rotation (plant: :mod:`quadmanip.sim._rig`), the attitude FBL PID of Eqs.
FBL_Ta1-FBL_uep (:mod:`quadmanip.control.attitude`) at the scenario's control
period (the thesis's 1.8 ms), on the DCM estimate from the simulated sensors
(``estimator = "dcm"``, the built-in rigs) or on the true attitude
(``estimator = "none"``), to the ``[[setpoint]]`` steps.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np
from pydantic import ValidationError

from .._validate import validation_message
from ..allocation import ROTOR_MODELS, OmegaMixer
from ..control.attitude import AT_NSTATE, AttitudeGains
from ..errors import InputError
from ..params.layout import params_array
from ..signals import STATUS_OK
from ..state import IPHI, IZ, NX
from . import _rig
from .columns import N_LOG
from .scenario import Scenario
from .sensing import build_sensing
from .summary import THESIS_BANDS_DEG

__all__ = ["RIG_AXES", "THESIS_BANDS_DEG", "rig_gains", "simulate_rig"]

#: Free axis of each rig: 0 roll (body x), 1 pitch (body y), 2 yaw (z, bearing).
RIG_AXES: dict[str, int] = {"roll": 0, "pitch": 1, "yaw": 2}


def rig_gains(scenario: Scenario) -> AttitudeGains:
    """The scenario's attitude gains (defaults with its ``[gains]`` overrides)."""
    try:
        return AttitudeGains.model_validate(dict(scenario.gains))
    except ValidationError as err:
        raise InputError(validation_message(err, prefix="gains.")
                         + " (rig gains: phi, theta, psi = [Kp, Kd, Ki], integral_limit)"
                         ) from None


def simulate_rig(sc: Scenario, *, progress: Callable[[float], None] | None = None):
    """Run a rig scenario; returns a :class:`~quadmanip.sim.SimResult` (log columns as a
    mission's, with the joints and the end effector NaN: the arm is absent)."""
    from .result import SimResult, _diverged

    if not sc.is_rig:
        raise InputError(f"scenario {sc.name!r}: rig = 'none' (not a rig scenario)")
    params = sc.system_params()
    axis = RIG_AXES[sc.rig]
    body = params.body
    inertia = (body.Ix, body.Iy, body.Iz)[axis]
    setup = sc.rig_setup
    thrust = setup.thrust if setup.thrust is not None else body.m * params.environment.g
    gains = rig_gains(sc)
    sim = sc.sim
    Tc = sim.control_period
    cparams = gains.to_array(Tc, thrust)
    cstate = np.zeros(AT_NSTATE)
    n_samples = int(np.floor(sc.duration / Tc + 1e-9)) + 1
    log = np.full((n_samples, N_LOG), np.nan)
    x = np.zeros(NX)
    x[IZ] = setup.height
    x[IPHI + axis] = setup.initial_angle
    mem = np.zeros(_rig.R_SIZE)
    omega_r = np.zeros(4)
    est_on = sc.estimator == "dcm"
    sensing = build_sensing(sc.sensors.suite(), sc.sensors.seed, sc.duration, sim.step,
                            sc.nav_gains(), enabled=est_on, disabled=sc.sensors.disabled,
                            preflight=sc.sensors.preflight, x0=x)
    p = params_array(params)
    # a true-state run passes None: the loop's sensing branches are pruned at compile time
    sense_args = ((sensing.spec, sensing.state, sensing.noise, sensing.rec, sensing.nav_gains)
                  if est_on else (None,) * 5)
    mixer = OmegaMixer(params)
    # the yaw rig turns freely: no tilt guard applies to psi, only the rate guard
    guard = np.array([sim.max_tilt, sim.max_position, sim.max_speed, sim.max_rate])
    sp_t = np.array([s.t for s in sc.setpoint], dtype=float)
    sp_a = np.array([s.angle for s in sc.setpoint], dtype=float)
    chunk = max(1, int(round(1.0 / Tc)))
    status, k_end, var = STATUS_OK, n_samples - 1, -1
    wall = 0.0
    k = 0
    while k < n_samples:
        k1 = min(n_samples, k + chunk)
        t0 = time.perf_counter()
        status, k_end, var = _rig.run_rig_chunk(
            k, k1, axis, x, mem, cstate, omega_r, p, ROTOR_MODELS[sim.rotor_model],
            mixer._Einv, mixer._G_pwm_inv, mixer._A_pwm, cparams, sp_t, sp_a, inertia,
            setup.damping, Tc, sim.substeps, guard, *sense_args, log)
        wall += time.perf_counter() - t0
        if progress is not None:
            progress(min(1.0, k1 / n_samples))
        if status != STATUS_OK:
            break
        k = k1
    sens = sensing if est_on else None
    if status == STATUS_OK:
        return SimResult("completed", "", log, sc, params, None, wall, [], [], sens)
    return _diverged(status, k_end, var, x, Tc, log, sc, params, None, wall, [], [], sens)
