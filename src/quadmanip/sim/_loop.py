"""The compiled simulation loop: the stage list, one sample after the other.

At each control sample ``k`` (time ``t = k Tc``):

1. **events** -- payload picks/places scheduled at or before ``t`` take effect
   (link 2's mass, CoM and inertia change; velocities are continuous: thesis-notes);
2. **measurement** -- the controller's view (:func:`~quadmanip.sim._stages.measure`):
   with sensors the estimate (:mod:`quadmanip.sim._sensing`), else the true state;
   the rotor speeds at the last command;
3. **reference** -- of the run's reference kind at ``t``
   (:mod:`quadmanip.sim.references`);
4. **controller** -- of the run's controller kind
   (:func:`quadmanip.control.dispatch.controller_step`); a non-finite command
   stops the run;
5. **allocation** -- wrench to saturated PWM per rotor, servo limits
   (:func:`~quadmanip.sim._stages.actuate`);
6. **log** -- raw signals only (:func:`quadmanip.sim._log.log_sample`; the
   end-effector columns are made after the run);
7. **dynamics** -- ``n_sub`` steps of the run's plant kind with the actuation held
   (:mod:`quadmanip.sim.plants`), sensors read at the intermediate step instants;
8. **guard** -- a non-finite or runaway state stops the run, naming the variable.

Bundles (tuples of arrays, one per stage; numba passes them as structs -- the
bundled loop costs the same per sample as the 27-argument one it replaced,
``benchmarks/bench_mission.py``): ``clock = (Tc, n_sub)``, ``plant = (p, pc, x)``,
``events = (ev_t, ev_m)``, ``sensing = (spec, st, noise, rec, nav_gains)`` or None
(numba then prunes the sensing branches at compile time), ``reference`` (per
kind), ``controller = (cparams, cstate, p_nom)``, ``alloc = (rotor_model, Einv,
G_pwm_inv, A_pwm)``, ``guard`` (G_SIZE,), ``mem`` (LM_SIZE,: loop memory) and
``log = (full, stored, every)``.  The three kinds are compile-time literals
(``numba.literally``): a run compiles only its own plant, reference and controller.

Everything a vehicle owns is in its bundles and nothing here reads a global
array, so a batch of vehicles is ``for v in prange(n): run_chunk(..bundles of v..)``
over the same function (``docs/engine.md``).
"""

from __future__ import annotations

from numba import literally, njit

from ..control.dispatch import controller_step
from ..signals import (
    C_SIZE,
    LM_CMD,
    LM_MEAS,
    LM_REF,
    LM_XDOT,
    LM_XN,
    M_SIZE,
    REF_SIZE,
    STATUS_COMMAND,
    STATUS_OK,
)
from ..state import NX
from ._log import log_sample
from ._stages import actuate, apply_events, first_nonfinite, guard_check, integrate, measure
from .references import reference_at


# Why ``_nrt=False``: with numba's runtime on, every array an njit function receives or
# slices is reference-counted with an atomic increment and decrement, and numba's
# pruning pass removes few of them in functions this size: 122 per sample with fbl
# (counted with gdb breakpoints on NRT_incref/NRT_decref), ~22 % of the loop's time
# in perf.  The loop allocates nothing (its scratch is in ``mem``: LOOP_MEMORY), so it
# needs no runtime, and the kernels it calls do not either (each says ``_nrt=False``
# itself: numba's cache keeps one build of a kernel whichever caller compiled it).
# ``_nrt`` is a numba target option (``numba.core.options``) the house already uses
# (``control/fuzzy/_jit.py``); without it the results are the same, only slower.
@njit(cache=True, error_model="numpy", _nrt=False)
def run_chunk(plant_kind, reference_kind, controller_kind, k0, k1, clock, plant, events,
              sensing, reference, controller, alloc, guard, mem, log):
    """Simulate control samples ``k0 .. k1 - 1``; returns ``(status, k, variable)``.

    Mutates the plant state ``x`` of ``plant = (p, pc, x)``, ``mem``, the controller
    memory, the sensing state and rows ``k0 .. k`` of the log.  On a guard failure at
    sample ``k`` row ``k`` holds the last good sample and the state the offending one; on a
    non-finite command at ``k`` row ``k`` is not written and ``variable`` is the
    command entry.
    """
    literally(plant_kind)
    literally(reference_kind)
    literally(controller_kind)
    Tc, n_sub = clock
    dt = Tc / n_sub
    p_true, _pc, x = plant
    meas = mem[LM_MEAS:LM_MEAS + M_SIZE]
    ref = mem[LM_REF:LM_REF + REF_SIZE]
    cmd = mem[LM_CMD:LM_CMD + C_SIZE]
    xdot = mem[LM_XDOT:LM_XDOT + NX]
    xn = mem[LM_XN:LM_XN + NX]
    # as fresh scratch: the reference and the derivative start at zero in every chunk
    ref[:] = 0.0
    xdot[:] = 0.0
    for k in range(k0, k1):
        t = k * Tc
        mp = apply_events(events, mem, t, Tc)
        measure(plant_kind, plant, sensing, mem, mp, t, xdot, meas)
        reference_at(reference_kind, reference, t, Tc, ref)
        controller_step(controller_kind, controller, t, meas, ref, cmd)
        bad = first_nonfinite(cmd)
        if bad >= 0:
            return STATUS_COMMAND, k, bad
        actuate(alloc, p_true, cmd, mem)
        log_sample(log, k, x, ref, cmd, meas, mem, sensing)
        integrate(plant_kind, plant, sensing, mem, mp, t, dt, n_sub, xdot, xn)
        status, var = guard_check(x, guard)
        if status != STATUS_OK:
            return status, k, var
    return STATUS_OK, k1 - 1, -1
