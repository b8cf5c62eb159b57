"""The ground (issue 15, part 2): a pad under the vehicle in the arm plant.  The
default pad leaves the built-in missions bit for bit as they were; on a pad the
vehicle rests, lifts off under thrust, and a fall stops on it."""

from __future__ import annotations

import numpy as np

from quadmanip.signals import C_SIZE, STATUS_OK
from quadmanip.sim import Engine, load_scenario, simulate
from quadmanip.sim.plants import PC_Z_FLOOR
from quadmanip.state import IPSI, IZ, XV


def _with(sc, **sim):
    return sc.model_copy(update={"sim": sc.sim.model_copy(update=sim)})


def test_default_pad_leaves_the_deepest_dipping_mission_unchanged():
    # thesis_dcm with fmrlc dips deepest of the built-in missions (0.15 m at 0.34 s)
    sc = load_scenario("thesis_dcm").with_controller("fmrlc").model_copy(
        update={"duration": 20.0})
    with_pad, without = simulate(sc), simulate(_with(sc, ground="none"))
    assert with_pad.status == "completed"
    np.testing.assert_array_equal(with_pad.log, without.log)
    assert with_pad.summary()["errors"] == without.summary()["errors"]
    assert np.isfinite(Engine(sc)._plant[1][PC_Z_FLOOR])
    assert Engine(_with(sc, ground="none"))._plant[1][PC_Z_FLOOR] == -np.inf


def _hold(e, thrust, seconds):
    c = np.zeros(C_SIZE)
    c[0] = thrust
    for _ in range(round(seconds / e.Tc)):
        assert e.step(c) == STATUS_OK


def test_on_the_pad_it_rests_then_lifts_off():
    sc = _with(load_scenario("thesis").model_copy(update={"duration": 3.0}),
               ground_clearance=0.0)
    e = Engine(sc, external=True)
    z0 = float(e.x[IZ])
    weight = e.params.total_mass * e.params.environment.g
    _hold(e, 0.0, 0.5)  # motors off: it stands on the pad
    assert e.x[IZ] == z0 and np.all(e.x[XV:XV + IPSI + 1] == 0.0)
    _hold(e, 1.5 * weight, 0.5)  # half the weight again as thrust: up it goes
    assert e.x[IZ] > z0 + 0.1


def test_a_fall_stops_on_the_pad():
    sc = _with(load_scenario("thesis").model_copy(update={"duration": 3.0}),
               ground_clearance=0.3)
    e = Engine(sc, external=True)
    z0 = float(e.x[IZ])
    _hold(e, 0.0, 1.0)  # free fall of 0.3 m takes 0.25 s
    assert abs(e.x[IZ] - (z0 - 0.3)) < 1e-12
    assert np.all(e.x[XV:XV + IPSI + 1] == 0.0)
