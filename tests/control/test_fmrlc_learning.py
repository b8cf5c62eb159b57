"""FMRLC learning on a first-order plant (the mechanism alone, off the quadrotor)."""

from __future__ import annotations

import numpy as np
import pytest

from quadmanip.control import FMRLCController
from quadmanip.control.fmrlc import A_Z, FS_STARTED, FMRLCGains, FMRLCLoop, _adaptive_loop
from quadmanip.control.fuzzy import COG, MAX_ACTIVE, WORK_SIZE
from quadmanip.params import thesis

DT = 0.01


def run_square_wave(learn: bool, periods: int = 12):
    """Plant y' = -y + 2 u, reference a +-1 square wave of period 4 s."""
    loop = FMRLCLoop(g_e=1.0, g_c=0.5, g_u=2.0, g_ye=2.0, g_yc=0.5, g_p=0.05, tau=0.3,
                     T_a=0.0, g_e_max=1.0, g_c_max=0.5)
    # hover_prior off: the Z loop here is a generic first-order plant, its rules start at 0
    ctrl = FMRLCController(thesis(), DT, FMRLCGains(z=loop, learn=learn, hover_prior=False))
    cp, cs = ctrl.cparams, ctrl.cstate
    act_i = np.empty(MAX_ACTIVE, dtype=np.int64)
    act_j = np.empty(MAX_ACTIVE, dtype=np.int64)
    act_mu = np.empty(MAX_ACTIVE)
    work = np.empty(WORK_SIZE)
    n_per = int(round(4.0 / DT))
    y = 0.0
    ym = 0.0
    a = 1.0 - np.exp(-DT / 0.3)
    errs = []
    u = 0.0
    for k in range(periods * n_per):
        r = 1.0 if (k % n_per) < n_per // 2 else -1.0
        ydot = -y + 2.0 * u  # the plant's rate under the input held since the last sample
        u = _adaptive_loop(cp, cs, A_Z, r, 0.0, y, ydot, learn, COG, act_i, act_j, act_mu, work)
        cs[FS_STARTED] = 1.0  # set by fmrlc_step after its first sample in the full loop
        ym += a * (r - ym)
        y += DT * (-y + 2.0 * u)
        errs.append(abs(ym - y))
    errs = np.array(errs).reshape(periods, n_per)
    return errs.mean(axis=1), ctrl.centres("z")


def test_model_following_error_falls_period_after_period():
    per_period, centres = run_square_wave(learn=True)
    # learning: the error of the last periods is a fraction of the first period's
    assert per_period[-1] < 0.25 * per_period[0], per_period
    assert per_period[-3:].mean() < per_period[1:4].mean()
    # the centres stay bounded by the output universe
    assert np.all(np.abs(centres) <= 1.0 + 1e-12)
    assert np.any(centres != 0.0)
    # without learning the fixed (zero) rule base does nothing
    fixed, c0 = run_square_wave(learn=False, periods=3)
    assert np.all(c0 == 0.0)
    assert fixed.mean() > 2 * per_period[-1]


def test_centres_bounded_when_the_plant_does_not_respond():
    loop = FMRLCLoop(g_e=1.0, g_c=0.5, g_u=2.0, g_ye=2.0, g_yc=0.5, g_p=0.2, tau=0.3,
                     T_a=0.0, g_e_max=1.0, g_c_max=0.5)
    ctrl = FMRLCController(thesis(), DT, FMRLCGains(z=loop, centre_bound=0.8,
                                                    hover_prior=False))
    act_i = np.empty(MAX_ACTIVE, dtype=np.int64)
    act_j = np.empty(MAX_ACTIVE, dtype=np.int64)
    act_mu = np.empty(MAX_ACTIVE)
    work = np.empty(WORK_SIZE)
    for _ in range(3000):  # the output never moves: learning pushes without end
        _adaptive_loop(ctrl.cparams, ctrl.cstate, A_Z, 1.0, 0.0, 0.0, 0.0, True, COG,
                       act_i, act_j, act_mu, work)
        ctrl.cstate[FS_STARTED] = 1.0
    c = ctrl.centres("z")
    assert np.max(np.abs(c)) == 0.8


def test_unlearned_thrust_rules_give_the_nominal_hover_thrust():
    """Before any learning every Z rule gives the nominal model's hover thrust (the prior
    of the rule base), whatever the error: an excursion onto never-learned rules cannot
    cut the thrust to zero (the loss of random mission 1000/10, docs/fuzzy.md)."""
    p = thesis()
    ctrl = FMRLCController(p, DT)
    act_i = np.empty(MAX_ACTIVE, dtype=np.int64)
    act_j = np.empty(MAX_ACTIVE, dtype=np.int64)
    act_mu = np.empty(MAX_ACTIVE)
    work = np.empty(WORK_SIZE)
    hover = p.total_mass * p.environment.g
    for e, c in ((0.0, 0.0), (-0.3, 0.1), (0.7, -2.0), (-5.0, 5.0)):
        ctrl.reset()
        u = _adaptive_loop(ctrl.cparams, ctrl.cstate, A_Z, e, c, 0.0, 0.0, False, COG,
                           act_i, act_j, act_mu, work)
        assert u == pytest.approx(hover, rel=1e-12), (e, c)
    thesis_set = FMRLCController(p, DT, FMRLCGains(set="thesis"))
    u0 = _adaptive_loop(thesis_set.cparams, thesis_set.cstate, A_Z, 0.3, 0.0, 0.0, 0.0, False,
                        COG, act_i, act_j, act_mu, work)
    assert u0 == 0.0  # the thesis's empty rule base, kept as the named set


def test_attitude_rules_start_as_the_inverse_models_table():
    """Before learning, the phi/theta rule bases are the fuzzy inverse model's own table
    (``clip(E_i + C_j, -1, 1)``, prior 1): a saturated attitude error commands the whole
    authority instead of nothing; the other loops start empty (Z at hover)."""
    from quadmanip.control.fuzzy import FIM_CENTRES

    ctrl = FMRLCController(thesis(), DT)
    act_i = np.empty(MAX_ACTIVE, dtype=np.int64)
    act_j = np.empty(MAX_ACTIVE, dtype=np.int64)
    act_mu = np.empty(MAX_ACTIVE)
    work = np.empty(WORK_SIZE)
    for loop in range(6):  # initialise every loop's rule base (first sample)
        _adaptive_loop(ctrl.cparams, ctrl.cstate, loop, 0.0, 0.0, 0.0, 0.0, False, COG,
                       act_i, act_j, act_mu, work)
    np.testing.assert_allclose(ctrl.centres("phi"), FIM_CENTRES)
    np.testing.assert_allclose(ctrl.centres("theta"), FIM_CENTRES)
    assert np.all(ctrl.centres("psi") == 0.0) and np.all(ctrl.centres("theta1") == 0.0)
