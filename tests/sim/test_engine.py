"""The engine (issue 9): one loop for every plant, chunking and stepping exact, the
external command kind, log decimation, the kind registries, and small stored numbers
of the base commit cb16bb9 the results must keep."""

from __future__ import annotations

import typing

import numpy as np
import pytest

from quadmanip.allocation import ROTOR_MODELS
from quadmanip.control.registry import CONTROLLER_KINDS, MISSION_CONTROLLERS
from quadmanip.signals import C_PHI_D, C_SIZE, C_THETA_D, STATUS_OK
from quadmanip.sim import Engine, load_scenario, simulate
from quadmanip.sim.columns import COL
from quadmanip.sim.plants import PLANT_KINDS
from quadmanip.sim.references import REFERENCE_KINDS
from quadmanip.sim.scenario import Scenario, SimSpec

TC = 0.0018


def short(name: str = "thesis", duration: float = 2.0, controller: str | None = None,
          **sim) -> Scenario:
    sc = load_scenario(name)
    if controller is not None:
        sc = sc.with_controller(controller)
    upd: dict[str, typing.Any] = {"duration": duration}
    if sim:
        upd["sim"] = sc.sim.model_copy(update=sim)
    return sc.model_copy(update=upd)


def test_chunks_and_single_steps_continue_exactly():
    sc = short()
    whole = simulate(sc)
    e = Engine(sc)
    e.advance(100, chunk=37)
    for _ in range(50):
        assert e.step() == STATUS_OK
    e.advance()
    assert e.done
    np.testing.assert_array_equal(e.result().log, whole.log)


def test_external_commands_reproduce_the_controller_bitwise():
    sc = short(duration=1.0)
    ref = simulate(sc)
    cmd_cols = [COL[n] for n in ("T_cmd", "tau1_cmd", "tau2_cmd", "tau3_cmd", "tau_j1_cmd",
                                 "tau_j2_cmd")]
    e = Engine(sc, external=True)
    assert e.controller.name == "external"
    k = 0
    while not e.done:
        c = np.zeros(C_SIZE)
        c[:6] = ref.log[k, cmd_cols]
        c[C_PHI_D] = ref.log[k, COL["phi_d"]]
        c[C_THETA_D] = ref.log[k, COL["theta_d"]]
        assert e.step(c) == STATUS_OK
        k += 1
    np.testing.assert_array_equal(e.result().log, ref.log)
    with pytest.raises(ValueError, match="external=True"):
        Engine(sc).step(np.zeros(C_SIZE))


def test_log_every_stores_less_and_keeps_every_summary_figure():
    full = simulate(short(duration=16.0))  # the pick at 15 s is in the summary
    dec = simulate(short(duration=16.0, log_every=7))
    np.testing.assert_array_equal(dec.log, full.log[::7])
    a, b = full.summary(), dec.summary()
    for key in ("wall_time_s", "realtime_factor"):
        a.pop(key), b.pop(key)
    assert a == b


def test_log_every_is_validated():
    with pytest.raises(ValueError, match="log_every"):
        SimSpec(log_every=0)


def test_one_registry_per_stage_is_what_validation_reads():
    assert typing.get_args(Scenario.model_fields["controller"].annotation) == MISSION_CONTROLLERS
    assert set(typing.get_args(SimSpec.model_fields["rotor_model"].annotation)) == set(
        ROTOR_MODELS)
    assert {c.name for c in CONTROLLER_KINDS} >= {"fbl", "dflc", "fmrlc", "attitude",
                                                   "external"}
    assert len({k.name for k in PLANT_KINDS}) == len(PLANT_KINDS) == 2
    assert len({k.name for k in REFERENCE_KINDS}) == len(REFERENCE_KINDS) == 2
    for k in PLANT_KINDS:
        assert k.accel is not None and k.advance is not None


def test_the_rig_is_the_mission_loop_with_other_kinds():
    e = Engine(short("rig_roll", duration=0.5))
    assert e.controller.name == "attitude" and not e._has_arm
    r = e.run()
    assert r.status == "completed" and np.isnan(r["x_ee"]).all()


# Small numbers of the base commit cb16bb9 (before issue 9), computed with
# PYTHONPATH=<cb16bb9>/src: the thesis mission's first 18 s (the 150 g pick at 15 s) per
# controller, true state; the pitch rig's first 12 s.  EE positions at t = 5, 10, 15, 18 s.
BASE = {
    "fbl": {
        "ee_xyz": [[2.5035038287488636, 2.4568107057719835, 2.392667448644662],
                   [4.999418307024257, 4.999646507825155, 5.000040318674222],
                   [5.000005369059293, 5.000010308518759, 5.0000005052338565],
                   [4.950796988735901, 4.966763057237911, 4.8550773487510845]],
        "ee_position_rms": 0.06179097745137467,
        "ee_orientation_max": 1.4712838605627852,
        "pick_peak": 0.17348465497331755,
        "sat_rotors_s": 0.0,
    },
    "dflc": {
        "ee_xyz": [[2.5013481143327048, 2.44782693638326, 2.3831126257549515],
                   [5.018076277236533, 5.008697869151397, 5.002429985349864],
                   [5.012509161198807, 5.00254329358458, 4.988812582412655],
                   [5.015150500604807, 5.009134858301312, 4.979284238256669]],
        "ee_position_rms": 0.03179294245591879,
        "ee_orientation_max": 0.08132657280143252,
        "pick_peak": 0.05456720915359086,
        "sat_rotors_s": 0.0,
    },
    "fmrlc": {
        "ee_xyz": [[2.497965753521412, 2.452644535014634, 2.338380482243125],
                   [5.006963812532114, 5.010028148270351, 4.9959344986404295],
                   [4.9931244785428985, 4.997109418704204, 4.9997769764244975],
                   [5.000001433515175, 5.002730517940221, 4.999964457456348]],
        "ee_position_rms": 0.03609863887105167,
        "ee_orientation_max": 0.06944082554984672,
        "pick_peak": 0.008830995484187497,
        "sat_rotors_s": 0.019799999999999998,
    },
}
# the pitch rig on the true state (the estimation work changes runs on estimates on
# purpose): the steady band is round-off, the step's overshoot the figure to keep
BASE_RIG_PITCH = {"band_true_deg": [-6.275679085069493e-15, 1.1422030222238218e-14],
                  "overshoot_pct": 87.36922357384796}


# dflc and fmrlc were retuned on purpose by the controllers issue after issue 9 (their
# numbers above are kept as the base commit's record); fbl's law and gains are unchanged
@pytest.mark.parametrize("controller", ["fbl"])
def test_results_unchanged_against_the_base_commit(controller):
    want = BASE[controller]
    r = simulate(short(duration=18.0, controller=controller))
    rows = [int(round(t / TC)) for t in (5.0, 10.0, 15.0, 18.0)]
    ee = r.log[rows][:, [COL["x_ee"], COL["y_ee"], COL["z_ee"]]]
    np.testing.assert_allclose(ee, want["ee_xyz"], rtol=0, atol=1e-6)
    s = r.summary()
    for got, key in ((s["errors"]["ee_position"]["rms"], "ee_position_rms"),
                     (s["errors"]["ee_orientation"]["max"], "ee_orientation_max"),
                     (s["events"][0]["peak_ee_position_deviation"], "pick_peak"),
                     (s["saturation_time_s"]["rotors"], "sat_rotors_s")):
        assert got == pytest.approx(want[key], rel=5e-5, abs=1e-12), key


def test_rig_band_unchanged_against_the_base_commit():
    sc = short("rig_pitch", duration=12.0).model_copy(update={"estimator": "none"})
    h = simulate(sc).summary()["holds"]
    band = [h[0]["band_true_deg"]["min"], h[0]["band_true_deg"]["max"]]
    assert band == pytest.approx(BASE_RIG_PITCH["band_true_deg"], abs=1e-9)
    assert h[1]["overshoot_pct"] == pytest.approx(BASE_RIG_PITCH["overshoot_pct"], rel=5e-5)
