"""Every controller conforms to the interface (discovered, not listed by hand)."""

from __future__ import annotations

import numpy as np
import pytest

import quadmanip.control as control
from quadmanip.control import (
    CONTROLLER_KINDS,
    CONTROLLERS,
    Command,
    CompiledController,
    Controller,
    Measurement,
    Reference,
    make_controller,
)
from quadmanip.errors import InputError
from quadmanip.params import thesis
from quadmanip.trajectory import REF_POS, REF_SIZE, RV_TH1

P = thesis()


def _subclasses(cls):
    for sub in cls.__subclasses__():
        yield sub
        yield from _subclasses(sub)


def discovered():
    # import every controller module so their classes exist
    import importlib
    import pkgutil

    for mod in pkgutil.walk_packages(control.__path__, control.__name__ + "."):
        importlib.import_module(mod.name)
    return sorted(set(_subclasses(CompiledController)), key=lambda c: c.__name__)


def hover():
    q = np.zeros(8)
    q[6] = np.pi / 2
    ref = np.zeros(REF_SIZE)
    ref[REF_POS + RV_TH1] = np.pi / 2
    return Measurement(q, np.zeros(8)), Reference.from_array(ref)


def test_all_implementations_registered():
    found = discovered()
    assert found, "no controller found"
    # every implementation is in the one registry, once; the mission controllers are
    # the registry's arm-plant kinds
    assert set(found) == set(CONTROLLER_KINDS)
    assert len(CONTROLLER_KINDS) == len(set(CONTROLLER_KINDS))
    assert {c.name for c in found if c.plant == "arm"} == set(CONTROLLERS)
    for c in found:
        assert c.kernel is not None and c.name != "base"


@pytest.mark.parametrize("name", sorted(CONTROLLERS))
def test_controller_conforms(name):
    ctrl = make_controller(name, P, 1.8e-3)
    assert isinstance(ctrl, Controller)
    meas, ref = hover()
    cmd = ctrl.step(0.0, meas, ref)
    assert isinstance(cmd, Command)
    arr = cmd.as_array()
    assert np.all(np.isfinite(arr))
    # a thrust is never negative (the FMRLC's first command is 0: it learns from zero)
    assert cmd.thrust >= 0.0
    # reset restores the initial memory: the same input gives the same first command
    for _ in range(50):
        ctrl.step(0.0, Measurement(meas.q + 0.01, meas.v), ref)
    ctrl.reset()
    np.testing.assert_allclose(ctrl.step(0.0, meas, ref).as_array(), arr)


def test_fbl_hover_is_exact_weight_compensation():
    ctrl = make_controller("fbl", P, 1.8e-3)
    cmd = ctrl.step(0.0, *hover())
    assert cmd.thrust == pytest.approx(P.total_mass * P.environment.g, rel=1e-12)
    np.testing.assert_allclose(cmd.body_torque, 0.0, atol=1e-12)
    np.testing.assert_allclose(cmd.joint_torque, 0.0, atol=1e-12)


def test_dflc_hover_gives_the_offset():
    cmd = make_controller("dflc", P, 1.8e-3).step(0.0, *hover())
    assert cmd.thrust == pytest.approx(P.total_mass * P.environment.g, rel=1e-12)
    np.testing.assert_allclose(cmd.body_torque, 0.0, atol=1e-12)


def test_fbl_pushes_towards_the_reference():
    ctrl = make_controller("fbl", P, 1.8e-3)
    meas, ref = hover()
    r = ref.as_array()
    r[0] = 1.0  # X_d ahead: pitch forward (positive theta accelerates +X)
    cmd = ctrl.step(0.0, meas, Reference.from_array(r))
    assert cmd.theta_d > 0 and cmd.body_torque[1] > 0
    r = ref.as_array()
    r[REF_POS + RV_TH1] = np.pi / 2 + 0.2
    ctrl.reset()
    assert ctrl.step(0.0, meas, Reference.from_array(r)).joint_torque[0] > 0


def test_bad_controller_name_and_gains():
    with pytest.raises(InputError, match="controller"):
        make_controller("pid", P, 1.8e-3)
    with pytest.raises(InputError, match="gains.kp_xy"):
        make_controller("fbl", P, 1.8e-3, {"kp_xy": -1.0})
    with pytest.raises(InputError, match="gains.phi.1"):
        make_controller("fbl", P, 1.8e-3, {"phi": (100.0, -8.0, 10.0)})
    with pytest.raises(InputError, match="gains.offset"):
        make_controller("dflc", P, 1.8e-3, {"offset": -50.0})
    with pytest.raises(InputError, match="gains.nope"):
        make_controller("fbl", P, 1.8e-3, {"nope": 1.0})
