"""Tuning over missions (issue 11, item 2): objective, gains TOML, CLI refusals."""

from __future__ import annotations

import math
import tomllib

import pytest

from quadmanip.cli import main
from quadmanip.control import FMRLCGains, make_controller
from quadmanip.control.tuning import (
    FAIL_PENALTY,
    FAIL_SCORE,
    MissionScore,
    apply_factors,
    objective,
    start_gains,
    tune,
    write_gains_toml,
)
from quadmanip.params import thesis
from quadmanip.sim import Scenario, default_scenario
from quadmanip.sim.payload_map import map_scenario


def test_objective_penalises_failures():
    good = [MissionScore("completed", False, 0.01, 0.004)] * 19
    assert objective(good + [MissionScore("completed", False, 0.01, 0.004)]) == pytest.approx(0.5)
    lost = good + [MissionScore("completed", True, 3.0, 0.2)]
    div = good + [MissionScore("diverged", False, math.inf, math.inf)]
    for s in (lost, div):
        assert objective(s) >= FAIL_PENALTY
        assert s[-1].score == FAIL_SCORE


def test_factors_scale_groups():
    base = start_gains("fmrlc")
    g = apply_factors("fmrlc", base, {"att.g_p": 2.0, "xy.K_e": 0.5})
    assert g["phi"]["g_p"] == pytest.approx(2 * base["phi"]["g_p"])
    assert g["theta"]["g_p"] == pytest.approx(2 * base["theta"]["g_p"])
    assert g["xy"]["x"][0] == pytest.approx(0.5 * base["xy"]["x"][0])
    assert base["phi"]["g_p"] == FMRLCGains().phi.g_p  # the base is not modified
    FMRLCGains(**g)  # still a valid record


def test_gains_file_loads_with_overrides_beside(tmp_path):
    g = apply_factors("fmrlc", start_gains("fmrlc"), {"att.g_p": 3.0})
    path = write_gains_toml(tmp_path / "gains.toml", g, ["a header"])
    assert tomllib.loads(path.read_text())["phi"]["g_p"] == pytest.approx(g["phi"]["g_p"])
    assert not list(tmp_path.glob(".*tmp"))  # atomic write leaves no temp file
    sc = default_scenario().with_controller("fmrlc")
    d = sc.model_dump()
    d["gains"] = {"file": str(path), "learn": False}
    sc2 = Scenario.model_validate(d)
    cg = sc2.controller_gains()
    ctrl = make_controller("fmrlc", thesis(), 1.8e-3, cg)
    assert ctrl.gains.phi.g_p == pytest.approx(g["phi"]["g_p"])
    assert ctrl.gains.learn is False
    d["gains"] = {"file": str(tmp_path / "missing.toml")}
    with pytest.raises(Exception, match="gains.file"):
        Scenario.model_validate(d).controller_gains()


def test_estimates_select_the_dcm_set():
    sc = default_scenario().with_controller("fmrlc").model_copy(update={"estimator": "dcm"})
    assert sc.controller_gains() == {"set": "dcm"}
    sc = sc.model_copy(update={"gains": {"set": "project"}})
    assert sc.controller_gains() == {"set": "project"}
    fbl = default_scenario().model_copy(update={"estimator": "dcm"})
    assert fbl.controller_gains() == {}


def test_tune_small_budget_finishes_and_reports_held_out():
    train = [map_scenario(0.1, 0.9, "fmrlc")]
    held = [map_scenario(0.15, 0.7, "fmrlc")]
    res = tune("fmrlc", train, held, trials=2, seed=0, workers=1)
    assert res.train_best <= res.train_start
    assert len(res.held_best_scores) == 1 and math.isfinite(res.held_start)
    FMRLCGains(**res.gains)


@pytest.mark.parametrize("args, text", [
    (["--controller", "fbl"], "--controller 'fbl'"),
    (["--controller", "fmrlc", "--trials", "0"], "--trials 0"),
    (["--controller", "fmrlc", "--missions", "0"], "--missions 0"),
    (["--controller", "fmrlc", "--estimator", "ekf"], "--estimator 'ekf'"),
])
def test_tune_refuses_bad_options(args, text, capsys):
    assert main(["tune", *args]) == 2
    assert text in capsys.readouterr().err


def test_envelope_refuses_bad_options(capsys):
    assert main(["envelope", "--controller", "pid"]) == 2
    assert "--controller 'pid'" in capsys.readouterr().err
    assert main(["envelope", "--controller", "fmrlc", "--masses", "a,b"]) == 2
    assert "--masses" in capsys.readouterr().err


def test_evaluate_in_one_batch_equals_simulate_one_by_one():
    """tune / envelope fly each set as one compiled batch: every score equals judge() of
    simulate() (the missions of a set, a diverging one among them)."""
    from quadmanip.control.tuning import _fly_one, evaluate
    from quadmanip.sim.missions import MissionKnobs, random_missions
    from quadmanip.sweep.spec import apply_values

    kn = MissionKnobs.make(targets=(1, 2), distance=(0.0, 3.0), altitude=(1.0, 3.0),
                           hold=(3.5, 4.0), event_hold=(6.5, 7.0), event_delay=0.5,
                           payloads=(0, 1))
    scs = random_missions(4, seed=8, knobs=kn)
    scs[2] = apply_values(scs[2], {"sim.max_tilt": 1e-4}, "mission 2")  # diverges
    gains = start_gains("dflc")
    seen = []
    got = evaluate(scs, "dflc", gains, workers=2, progress=lambda d, n: seen.append((d, n)))
    ref = [_fly_one((s, "dflc", gains)) for s in scs]
    assert got == ref
    assert got[2].status == "diverged" and got[0].status == "completed"
    assert seen[-1] == (4, 4)
