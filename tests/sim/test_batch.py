"""simulate_batch: every run equals simulate() of its scenario, bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

from quadmanip.control import make_controller
from quadmanip.errors import InputError
from quadmanip.sim import simulate, simulate_batch
from quadmanip.sim.missions import MissionKnobs, random_missions
from quadmanip.sweep.spec import apply_values

# short missions (about 10-20 s flown) with picks and places: the batch's plumbing
KN = MissionKnobs.make(targets=(1, 3), distance=(0.0, 4.0), altitude=(1.0, 3.0),
                       hold=(2.0, 3.0), event_hold=(6.5, 7.0), event_delay=0.5,
                       payloads=(0, 1))
MACHINE = ("wall_time_s", "realtime_factor")


def _same(a, b) -> bool:
    """Equal as summary.json would write them (NaN equal to NaN)."""
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a if k not in MACHINE)
    if isinstance(a, list | tuple):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, float) and isinstance(b, float) and np.isnan(a) and np.isnan(b):
        return True
    return type(a) is type(b) and a == b


def _missions():
    """50 random missions: every 5th on the DCM estimate (another bundle type: its own
    group), every 7th storing every 4th sample, one with a guard that trips."""
    out = []
    for i, sc in enumerate(random_missions(50, seed=11, knobs=KN)):
        vals = {}
        if i % 5 == 1:
            vals["estimator"] = "dcm"
        if i % 7 == 3:
            vals["sim.log_every"] = 4
        if i == 8:
            vals["sim.max_tilt"] = 1e-4  # the guard trips on the first move
        out.append(apply_values(sc, vals, f"mission {i}") if vals else sc)
    return out


def test_fifty_missions_equal_simulate():
    scs = _missions()
    # small waves: several per group, so the pipeline (build / fly / assemble) turns over
    batch = simulate_batch(scs, threads=2, keep_log=True, wave_bytes=4 * 2**20)
    assert [b.index for b in batch] == list(range(50))
    statuses = set()
    for sc, b in zip(scs, batch, strict=True):
        ref = simulate(sc)
        s = ref.summary()
        assert b.status == ref.status and b.message == ref.message
        assert _same(s, b.summary), b.index
        assert b.log is not None and b.log.shape == ref.log.shape
        assert np.array_equal(b.log, ref.log, equal_nan=True), b.index
        assert b.vehicle_steps == round(s["sim_time_s"] / sc.sim.step)
        statuses.add(b.status)
    assert "diverged" in statuses and "completed" in statuses


def test_serial_path_errors_and_no_log():
    scs = random_missions(3, seed=4, knobs=KN)
    # a controller for another control period: refused by prepare
    ctrls = [None, make_controller("fbl", scs[1].system_params(), 3.6e-3, {}), None]
    with pytest.raises(InputError, match=r"scenarios\[1\]: controller dt"):
        simulate_batch(scs, threads=1, controllers=ctrls)
    got = simulate_batch(scs, threads=1, errors="record", controllers=ctrls)
    assert got[1].status == "error" and "controller dt" in got[1].message
    for b, sc in ((got[0], scs[0]), (got[2], scs[2])):
        assert b.log is None
        assert _same(simulate(sc).summary(), b.summary)
    with pytest.raises(InputError, match="threads"):
        simulate_batch(scs, threads=0)
    with pytest.raises(InputError, match="no scenarios"):
        simulate_batch([])
