"""Flying on estimates (issue 5, part 4): sensors at their rates inside the compiled loop,
the estimator's output handed to the controller, estimation errors logged and reported."""

from __future__ import annotations

import math

import numpy as np
import pytest

from quadmanip.estimation import run_estimator
from quadmanip.sim import Scenario, ScenarioError, default_scenario, load_scenario, simulate
from quadmanip.sim.columns import EST_NAMES

RATES = {"n_imu": 1 / 1.8e-3, "n_mag": 75.0, "n_baro": 25.0, "n_sonar": 20.0, "n_gps": 1.0}


def _on_estimates(seed: int = 0, **update) -> Scenario:
    sc = default_scenario()
    sensors = sc.sensors.model_copy(update={"seed": seed})
    return sc.model_copy(update={"estimator": "dcm", "sensors": sensors, **update})


@pytest.fixture(scope="module")
def fbl_dcm():
    return simulate(_on_estimates(0))


def test_thesis_mission_with_fbl_on_estimates_completes(fbl_dcm):
    r = fbl_dcm
    assert r.status == "completed", r.message
    s = r.summary()
    assert s["estimator"] == "dcm" and s["joint_limits"]["within"]
    e = s["estimation"]
    # measured (seeds 0, 1, 2; 10 s preflight): attitude 1.2-2.0 deg rms, 2.0-2.8 deg max
    # (floor: the accelerometer's 10 mg residual bias, ~0.6 deg of unobservable tilt per
    # axis, and the gyro bias the DCM learns); altitude 0.07-0.11 / 0.23-0.36 m;
    # horizontal 0.67-0.79 / 1.2-1.6 m (GPS 3 m CEP at 1 Hz with Doppler velocity)
    assert math.degrees(e["attitude"]["rms"]) < 2.5
    assert math.degrees(e["attitude"]["max"]) < 3.5
    assert e["altitude"]["rms"] < 0.2 and e["altitude"]["max"] < 0.6
    assert e["horizontal"]["rms"] < 1.2 and e["horizontal"]["max"] < 2.5
    assert e["rates"]["rms"] < 0.02  # rad/s: gyro noise and the learned bias
    # end effector: measured 0.82 m rms, 1.38 m max (true state: 0.09 / 0.17 m)
    assert s["errors"]["ee_position"]["rms"] < 1.5
    assert s["errors"]["ee_position"]["max"] < 2.5
    # the estimate really is an estimate: it differs from the truth
    assert np.max(np.abs(r["X_est"] - r["X"])) > 0.05
    assert np.max(np.abs(r["phi_est"] - r["phi"])) > 1e-3


def test_true_state_run_hands_the_truth_and_reads_no_sensor():
    sc = default_scenario()
    sc = sc.model_copy(update={"duration": 3.0, "target": (sc.target[0].model_copy(
        update={"t_arrive": 2.0}),), "payload": ()})
    r = simulate(sc)
    assert r.sensing is None and r.summary()["estimator"] == "none"
    for n in EST_NAMES:
        np.testing.assert_array_equal(r[n], r[n.removesuffix("_est")])
    assert np.all(r["n_imu"] == 0) and np.all(r["n_gps"] == 0)
    assert r.summary()["estimation"]["attitude"]["max"] == 0.0
    with pytest.raises(ValueError, match="no sensors"):
        r.sensor_streams()


def test_sensor_rates_are_respected(fbl_dcm):
    r = fbl_dcm
    st = r.sensor_streams()
    # the preflight is a whole number of steps (10 s -> 5556 steps = 10.0008 s)
    pre = -st.t_imu[0]
    assert pre == pytest.approx(r.scenario.sensors.preflight, abs=1.8e-3)
    t = r.t
    for col, rate in RATES.items():
        n = r[col]
        # readings at the nominal instants -preflight + j / rate taken so far (at the first
        # step instant at or after each)
        expected = np.floor((t + pre) * rate + 1e-6) + 1
        np.testing.assert_array_equal(n, expected, err_msg=col)
    for times, rate in ((st.t_imu, RATES["n_imu"]), (st.t_mag, 75.0), (st.t_baro, 25.0),
                        (st.t_sonar, 20.0), (st.t_gps, 1.0)):
        d = np.diff(times)
        assert abs(np.mean(d) * rate - 1.0) < 2e-3
        # polled at the 1.8 ms step: each interval within one step of the period
        assert np.all(np.abs(d - 1.0 / rate) <= 1.8e-3 + 1e-9)
    assert st.t_imu[-1] <= 80.0


def test_replaying_the_recorded_streams_reproduces_the_loop_estimate(fbl_dcm):
    """The compiled loop and :func:`run_estimator` run the same ``nav_step`` on the same
    readings: the wiring (timing, new-reading flags, GPS velocity) is the offline hook's."""
    r = fbl_dcm
    out = run_estimator(r.sensor_streams(), t_ctrl=r.t, gains=r.scenario.nav_gains())
    for i, n in enumerate(("X", "Y", "Z", "phi", "theta", "psi")):
        np.testing.assert_allclose(out.x_hat[:, i], r[f"{n}_est"], atol=1e-9, err_msg=n)
    for i, n in enumerate(("Xd", "Yd", "Zd", "p", "q", "r")):
        np.testing.assert_allclose(out.x_hat[:, 8 + i], r[f"{n}_est"], atol=1e-9, err_msg=n)


def test_reproducible_by_seed():
    sc = _on_estimates(5, duration=12.0, target=(default_scenario().target[0],), payload=())
    a, b = simulate(sc), simulate(sc)
    np.testing.assert_array_equal(a.log, b.log)
    c = simulate(sc.model_copy(update={"sensors": sc.sensors.model_copy(update={"seed": 6})}))
    assert np.max(np.abs(c["phi_est"] - a["phi_est"])) > 1e-4
    # changing one sensor's rate leaves the others' noise alone (one Generator each).
    # The loop is closed, so the true altitude the barometer reads moves by round-off-
    # sized amounts with the estimate; with quantisation off, those stay far below the
    # barometer's 0.25 m noise, which a re-drawn noise sequence would not.
    fine = sc.sensors.model_copy(update={"baro": sc.sensors.baro.model_copy(
        update={"lsb": 0.0})})
    e = simulate(sc.model_copy(update={"sensors": fine}))
    slow_mag = fine.model_copy(update={"mag": fine.mag.model_copy(update={"rate_hz": 50.0})})
    d = simulate(sc.model_copy(update={"sensors": slow_mag}))
    n = d.sensor_streams().baro.size
    np.testing.assert_allclose(d.sensor_streams().baro, e.sensor_streams().baro[:n],
                               rtol=0, atol=5e-3)


def test_noiseless_sensors_give_a_close_estimate():
    sc = _on_estimates(0, duration=12.0, target=(default_scenario().target[0],), payload=())
    sc = sc.model_copy(update={"sensors": sc.sensors.model_copy(update={"noiseless": True})})
    r = simulate(sc)
    e = r.summary()["estimation"]
    # measured: 0.02 deg rms, 7 mm horizontal, 3.7 cm altitude (the altitude filter's lag
    # on the climb); with the datasheet noise and biases: 1.9 deg, 0.66 m, 5.6 cm
    assert math.degrees(e["attitude"]["rms"]) < 0.2
    assert e["horizontal"]["rms"] < 0.05 and e["altitude"]["rms"] < 0.06


def test_dflc_completes_the_mission_on_estimates():
    """``thesis_dcm``: the thesis mission on estimates, with the fuzzy X/Y loops softened
    for GPS-grade estimates (scenario ``[gains.dflc]`` table)."""
    r = simulate(load_scenario("thesis_dcm").with_controller("dflc"))
    assert r.status == "completed", r.message
    s = r.summary()
    # measured seeds 0-9: all complete, 0.73-1.30 m rms
    assert s["errors"]["ee_position"]["rms"] < 2.0
    assert math.degrees(s["estimation"]["attitude"]["rms"]) < 3.0


def test_fmrlc_completes_the_mission_on_estimates():
    """FMRLC on estimates, seeds 0-4 (measured on seeds 0-5: all complete, EE error
    0.67-1.08 m rms, like FBL's 0.82 m: the GPS-grade X/Y estimate dominates).  Its
    inverse model takes the rate of y_e from the reference model's derivative and the
    measured rate: a difference quotient of noisy estimates made learning a random
    walk and seed 0 diverged at 57 s."""
    sc = load_scenario("thesis_dcm").with_controller("fmrlc")
    for seed in range(5):
        r = simulate(sc.model_copy(update={"sensors": sc.sensors.model_copy(
            update={"seed": seed})}))
        assert r.status == "completed", (seed, r.message)
        assert r.summary()["errors"]["ee_position"]["rms"] < 1.5, seed


def test_scenario_keys_are_validated(tmp_path):
    f = tmp_path / "s.toml"
    head = ('name = "x"\nduration = 5.0\n[[target]]\nt_arrive = 4.0\n'
            'position = [1.0, 1.0, 1.0]\norientation = [0.2, 0.2, 0.2]\n')
    f.write_text('estimator = "ekf"\n' + head)
    with pytest.raises(ScenarioError, match="estimator"):
        load_scenario(f)
    f.write_text(head + "[sensors.gyro]\nnoise_density = -1.0\n")
    with pytest.raises(ScenarioError, match=r"sensors.gyro.noise_density"):
        load_scenario(f)
    f.write_text(head + "[sensors]\ndisabled = [\"gyro\"]\n")
    with pytest.raises(ScenarioError, match="sensors.disabled"):
        load_scenario(f)
    f.write_text(head + "[estimator_gains.horizontal]\nposition_sigma = 0.0\n")
    with pytest.raises(ScenarioError, match="estimator_gains"):
        load_scenario(f)
    f.write_text(head + "[gains]\nkp_xy = 1.0\n[gains.dflc]\nx = [1.0, 2.0, 1.6]\n")
    with pytest.raises(ScenarioError, match="per-controller"):
        load_scenario(f)
    f.write_text('estimator = "dcm"\n' + head + "[sensors.gyro]\nrate_hz = 1000.0\n"
                 "[sensors.accel]\nrate_hz = 1000.0\n")
    with pytest.raises(ValueError, match="faster than the integration step"):
        simulate(load_scenario(f))


def test_cli_flies_on_estimates(tmp_path, capsys):
    from quadmanip.cli import main

    sc = tmp_path / "s.toml"
    sc.write_text('name = "hop"\nduration = 4.0\n[[target]]\nt_arrive = 3.0\n'
                  'position = [0.5, 0.2, 0.3]\norientation = [0.3, 0.3, 0.3]\n')
    out = tmp_path / "out"
    assert main(["simulate", str(sc), "--estimator", "dcm", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "estimator dcm" in text and "estimation error horizontal" in text
    assert (out / "estimation.png").is_file()
    assert main(["simulate", str(sc), "--estimator", "ekf", "--no-plots"]) == 2
