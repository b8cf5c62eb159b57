"""Output universes from the actuator authority (issue 11, item 1; docs/fuzzy.md)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from quadmanip.allocation import OmegaMixer
from quadmanip.control import DFLCGains, FMRLCGains
from quadmanip.control.authority import (
    LOOPS,
    actuator_authority,
    auto_tune_ceilings,
    output_bound_times,
    rated_disturbance,
)
from quadmanip.control.dflc import THESIS_DFLC_GAINS, dflc_output_universe
from quadmanip.control.fmrlc import (
    FG_LOOPS,
    FP_BOUND,
    FP_GC_MAX,
    FP_GE_MAX,
    FP_GU,
    FP_STRIDE,
    THESIS_FMRLC_LOOPS,
)
from quadmanip.control.fuzzy import COG, MAX_ACTIVE, WORK_SIZE, dflc_kernel
from quadmanip.params import thesis


@pytest.fixture(scope="module")
def params():
    return thesis()


def _saturated(params, wrench):
    return bool(OmegaMixer(params).allocate(wrench).saturated)


def test_torque_authority_is_where_the_mixer_saturates(params):
    """Independent check with the Omega^2 mixer of Eq. control_matrix: each derived bound
    (conservative over the rotors) is realised at the mid thrust; a pair's own exact
    range (tau_1 = d (F4 - F2), tau_2 = d (F3 - F1)) saturates 1 % beyond it."""
    au = actuator_authority(params)
    t_mid = 2.0 * (au.rotor_thrust_max + au.rotor_thrust_min)
    for axis, bound in ((1, au.roll_torque), (2, au.pitch_torque), (3, au.yaw_torque)):
        w = np.array([t_mid, 0.0, 0.0, 0.0])
        w[axis] = 0.99 * bound
        assert not _saturated(params, w), axis
    f_hi = [r.K_F * r.omega_sq_max for r in params.rotors]
    f_lo = [r.K_F * r.omega_sq_min for r in params.rotors]
    for axis, (i, j) in ((1, (1, 3)), (2, (0, 2))):
        hi, lo = min(f_hi[i], f_hi[j]), max(f_lo[i], f_lo[j])
        exact = params.body.d * (hi - lo)
        assert exact >= au.roll_torque - 1e-12
        w = np.array([2.0 * (hi + lo), 0.0, 0.0, 0.0])
        w[axis] = 1.01 * exact
        assert _saturated(params, w), axis
    assert not _saturated(params, [0.99 * au.thrust_max, 0, 0, 0])
    assert _saturated(params, [1.01 * 4 * max(f_hi), 0, 0, 0])


def test_rated_payload_is_the_servo_limit_for_the_thesis_vehicle(params):
    au = actuator_authority(params)
    a, g = params.arm, params.environment.g
    # servo 1 at its limit holding the stretched arm and the rated payload at the tip
    torque = g * (a.m1 * a.L1 / 2 + a.m2 * (a.L1 + a.L2 / 2) + au.rated_payload * (a.L1 + a.L2))
    assert torque == pytest.approx(a.tau1_max)
    assert 0.3 < au.rated_payload < 0.33
    assert au.payload_lift > au.rated_payload  # lift is not what binds here


@settings(max_examples=25, deadline=None)
@given(T_a=st.floats(0.01, 1.0), k=st.floats(1.1, 4.0))
def test_ceilings_fall_with_the_tuning_window(params, T_a, k):
    """A longer auto-tuning window lets the rated disturbance move the output further,
    so the ceilings fall (as 1/T_a^2 and 1/T_a)."""
    for lp in ("z", "phi", "theta", "theta1", "theta2"):
        e1, c1 = auto_tune_ceilings(params, lp, T_a)
        e2, c2 = auto_tune_ceilings(params, lp, k * T_a)
        assert e2 == pytest.approx(e1 / k**2)
        assert c2 == pytest.approx(c1 / k)
    assert auto_tune_ceilings(params, "psi", T_a) == (math.inf, math.inf)
    with pytest.raises(ValueError, match="loop"):
        rated_disturbance(params, "x")


def test_fmrlc_defaults_read_the_authority(params):
    au = actuator_authority(params)
    c = FMRLCGains().to_array(1.8e-3, params, OmegaMixer(params).G)
    for i, lp in enumerate(LOOPS):
        b = FG_LOOPS + i * FP_STRIDE
        assert c[b + FP_GU] == pytest.approx(au.output_universe(lp))
        assert c[b + FP_BOUND] == pytest.approx(1.0)
        ge, gc = auto_tune_ceilings(params, lp, getattr(FMRLCGains(), lp).T_a)
        assert c[b + FP_GE_MAX] <= ge and c[b + FP_GC_MAX] <= gc
    # a g_u above the authority keeps the centres within the authority
    big = FMRLCGains(phi={**FMRLCGains().phi.model_dump(), "g_u": 3 * au.roll_torque})
    c = big.to_array(1.8e-3, params, OmegaMixer(params).G)
    b = FG_LOOPS + 1 * FP_STRIDE
    assert c[b + FP_GU] * c[b + FP_BOUND] == pytest.approx(au.roll_torque)


def test_named_gain_sets():
    th = FMRLCGains(set="thesis")
    assert th.phi == THESIS_FMRLC_LOOPS["phi"] and th.bounded is False
    assert FMRLCGains(set="thesis", bounded=True).bounded is True  # beside it: overrides
    assert DFLCGains(set="thesis").z == THESIS_DFLC_GAINS["z"]
    assert FMRLCGains(set="dcm").xy.x != FMRLCGains().xy.x
    with pytest.raises(ValueError, match="set = 'nope': allowed values are"):
        FMRLCGains(set="nope")


def test_dflc_pairs_take_the_universe_triples_keep_theirs(params):
    off = params.total_mass * params.environment.g
    c = DFLCGains().to_array(1.8e-3, params)
    c3 = DFLCGains(phi=(1.0, 1.0, 9.0)).to_array(1.8e-3, params)
    au = actuator_authority(params)
    act = (np.empty(MAX_ACTIVE, dtype=np.int64), np.empty(MAX_ACTIVE, dtype=np.int64),
           np.empty(MAX_ACTIVE), np.empty(WORK_SIZE))
    # a saturated loop asks for exactly its actuator's bound (the surface peaks at 2/3)
    peak = dflc_kernel(1.0, 3.0, COG, *act)
    assert c[16 + 3] * peak == pytest.approx(au.roll_torque)  # DF_KU + L_PHI
    assert c[16 + 6] * peak == pytest.approx(au.joint1_torque)  # L_TH1
    assert c3[16 + 3] == 9.0
    assert dflc_output_universe(params, "z", off) * peak == pytest.approx(au.thrust_max - off)
    w = (params.total_mass + au.rated_payload) * params.environment.g
    assert math.cos(dflc_output_universe(params, "x", off)) * au.thrust_max == pytest.approx(w)


def test_output_bound_times_counts_runs(params):
    au = actuator_authority(params)
    n = 100
    cols = {k: np.zeros(n) for k in ("tau1_cmd", "tau2_cmd", "tau3_cmd", "tau_j1_cmd",
                                      "tau_j2_cmd")}
    cols["T_cmd"] = np.full(n, 10.0)
    cols["tau1_cmd"][10:20] = au.roll_torque * 2
    cols["tau1_cmd"][50:53] = -au.roll_torque
    cols["T_cmd"][0:5] = au.thrust_max
    out = output_bound_times(cols, params, 0.01)
    assert out["phi"] == {"time_s": pytest.approx(0.13), "longest_s": pytest.approx(0.10)}
    assert out["z"]["time_s"] == pytest.approx(0.05)
    assert out["psi"]["time_s"] == 0.0
