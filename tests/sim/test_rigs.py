"""The test rigs (issue 5, part 5; thesis Chapter 3, "Testing and Results")."""

from __future__ import annotations

import math

import numpy as np
import pytest

from quadmanip.cli import main
from quadmanip.control.attitude import (
    AT_NSTATE,
    THESIS_PIDPARQUAD,
    AttitudeGains,
    attitude_fbl_step,
)
from quadmanip.dynamics import forward_dynamics
from quadmanip.params import thesis, with_overrides
from quadmanip.params.layout import params_array
from quadmanip.signals import C_SIZE, M_SIZE, REF_ATT, REF_ATT_ACC, REF_ATT_VEL, REF_SIZE
from quadmanip.sim import ScenarioError, load_scenario, simulate
from quadmanip.sim.plants import rig_advance
from quadmanip.state import NX, Q_NAMES, V_NAMES, XV

RIGS = {"rig_roll": ("roll", "phi"), "rig_pitch": ("pitch", "theta"), "rig_yaw": ("yaw", "psi")}


@pytest.fixture(scope="module")
def rig_runs():
    return {name: simulate(load_scenario(name)) for name in RIGS}


@pytest.mark.parametrize("name", list(RIGS))
def test_rig_scenario_runs_and_reports_a_finite_band(rig_runs, name):
    r = rig_runs[name]
    rig, angle = RIGS[name]
    assert r.status == "completed", r.message
    s = r.summary()
    assert s["rig"] == rig and s["angle"] == angle and s["estimator"] == "dcm"
    for key in ("band_est_deg", "band_true_deg"):
        b = s[key]
        assert all(math.isfinite(b[k]) for k in ("min", "max", "peak_to_peak", "std"))
        assert b["min"] <= b["max"]
    # measured (seeds 1, 2, 3): estimated angle within -0.06 / +0.06 deg of the setpoint
    # in the steady window; the true angle carries the estimate's offset (accelerometer
    # bias: -0.67 deg roll, +0.18 deg pitch; yaw +0.95 deg)
    assert s["band_est_deg"]["peak_to_peak"] < 0.3
    assert abs(s["band_true_deg"]["mean"]) < 2.0
    assert s["thesis_band_deg"] == ({"min": -0.5, "max": 0.5} if rig == "roll" else
                                    {"min": -0.1, "max": 0.2} if rig == "pitch" else None)
    # the sensors ran (the GPS is disabled indoors)
    assert s["sensor_readings"]["gyro"] > 0 and s["sensor_readings"]["gps"] == 0


@pytest.mark.parametrize("name", list(RIGS))
def test_the_constrained_plant_moves_only_about_its_axis(rig_runs, name):
    r = rig_runs[name]
    _, angle = RIGS[name]
    rate = {"phi": "p", "theta": "q", "psi": "r"}[angle]
    free = {angle, rate}
    z0 = r.scenario.rig_setup.height
    for col in Q_NAMES[:6] + V_NAMES[:6]:
        if col in free:
            continue
        expected = z0 if col == "Z" else 0.0
        np.testing.assert_array_equal(r[col], expected, err_msg=col)
    assert np.ptp(np.degrees(r[angle])) > 10.0  # it did turn
    # the arm is absent: joints and end effector are not defined
    assert np.all(np.isnan(r["theta1"])) and np.all(np.isnan(r["x_ee"]))
    # the accelerometer at the pivot (the CoM) sees gravity only: |f| = g up to noise
    st = r.sensor_streams()
    assert np.allclose(np.linalg.norm(st.accel, axis=1), 9.80665, atol=0.5)


def test_robust_preset_holds_the_yaw_rig_band():
    """The flight default on the yaw rig: before rest needed the bias-corrected rate below
    rest_rate_limit, the rig's creep after a step was learned as bias and the controller
    followed it (band 0.63 deg peak to peak, true mean -2.5 deg; docs/estimation.md)."""
    sc = load_scenario("rig_yaw")
    r = simulate(sc.model_copy(update={"estimator_gains": {"attitude": {"preset": "robust"}}}))
    assert r.status == "completed", r.message
    s = r.summary()
    # measured (seed 3): 0.14 deg peak to peak, true mean +0.4 deg
    assert s["band_est_deg"]["peak_to_peak"] < 0.3
    assert abs(s["band_true_deg"]["mean"]) < 1.0


def test_roll_and_pitch_steps_follow_the_lightly_damped_design(rig_runs):
    """Table PIDparquad: s^3 + Kd s^2 + Kp s + Ki with Kd = 1, Kp = 100 -> zeta ~ 0.05:
    a large overshoot that rings out (measured 83-89 %, 5 % settling in 7-9 s)."""
    for name in ("rig_roll", "rig_pitch"):
        steps = [h for h in rig_runs[name].summary()["holds"] if "step_deg" in h]
        assert len(steps) == 3
        for h in steps:
            assert 60.0 < h["overshoot_pct"] < 100.0
        assert all(h["settling_time_s"] is not None and h["settling_time_s"] < 12.0
                   for h in steps[:2])


def test_yaw_rig_settles_from_a_large_initial_angle_with_the_default_gains(rig_runs):
    r = rig_runs["rig_yaw"]
    assert math.degrees(r["psi"][0]) == pytest.approx(90.0)
    h0 = r.summary()["holds"][0]
    assert h0["settling_time_s"] is not None and h0["settling_time_s"] < 6.0  # measured 3.1 s


def test_printed_yaw_gains_do_not_stabilise():
    """Table PIDparquad's yaw row as printed (Kp 0.01, Ki 250, Kd 260) violates Routh's
    condition Kd Kp > Ki: the rig keeps swinging (the integral clamp bounds it)."""
    kp, kd, ki = THESIS_PIDPARQUAD["psi"]
    assert kd * kp < ki
    sc = load_scenario("rig_yaw")
    sc = sc.model_copy(update={"estimator": "none", "duration": 30.0,
                               "setpoint": sc.setpoint[:1], "gains": {"psi": (kp, kd, ki)}})
    r = simulate(sc)
    late = r.t > 15.0
    assert np.ptp(np.degrees(r["psi"][late])) > 20.0  # measured ~110 deg peak to peak
    default = simulate(sc.model_copy(update={"gains": {}}))
    assert np.ptp(np.degrees(default["psi"][late])) < 0.1


def test_rig_step_is_the_exact_solution():
    """I w' = tau - c w under a constant torque, against the closed form."""
    inertia, tau, h = 0.013215, 0.02, 0.0018
    for c in (0.0, 0.004):
        x = np.zeros(NX)
        x[3], x[XV + 3] = 0.1, -0.5
        for _ in range(1000):
            rig_advance(x, 0, inertia, c, tau, h)
        t = 1000 * h
        if c == 0.0:
            w = -0.5 + tau / inertia * t
            a = 0.1 - 0.5 * t + 0.5 * tau / inertia * t * t
        else:
            k = c / inertia
            w_inf = tau / c
            w = w_inf + (-0.5 - w_inf) * math.exp(-k * t)
            a = 0.1 + w_inf * t + (-0.5 - w_inf) * (1.0 - math.exp(-k * t)) / k
        assert x[XV + 3] == pytest.approx(w, rel=1e-10)
        assert x[3] == pytest.approx(a, rel=1e-10)


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_rig_equation_is_the_full_models_about_a_principal_axis(axis):
    """Rotating about one body axis through the CoM, the project's coupled model (arm
    made negligible) gives exactly the rig's I_axis omega_dot = tau and no other
    angular acceleration: the rig's equation is the model's, constrained."""
    p = with_overrides(thesis(), {"arm.m0": 1e-12, "arm.m1": 1e-12, "arm.m2": 1e-12})
    q = np.zeros(8)
    q[6] = math.pi / 2
    v = np.zeros(8)
    q[3 + axis] = 0.3
    v[3 + axis] = 1.5  # rad/s about the free axis
    u = np.zeros(6)
    u[0] = p.total_mass * p.environment.g
    u[1 + axis] = 0.05
    vd = forward_dynamics(p, q, v, u[0], u[1:4], u[4:6], payload_mass=0.0)
    inertia = (p.body.Ix, p.body.Iy, p.body.Iz)[axis]
    assert vd[3 + axis] == pytest.approx(0.05 / inertia, rel=1e-6)
    others = [vd[3 + i] for i in range(3) if i != axis]
    assert np.allclose(others, 0.0, atol=1e-6 * 0.05 / inertia)


def test_attitude_fbl_law_matches_the_thesis_equations():
    """Eqs. FBL_Ta1-FBL_uep evaluated by hand at a non-trivial state."""
    p = thesis()
    pa = params_array(p)
    dt = 1.8e-3
    g = AttitudeGains()
    cp = g.to_array(dt, 9.81)
    cs = np.zeros(AT_NSTATE)
    cs[:] = (0.01, -0.02, 0.03)  # integrals
    meas = np.zeros(M_SIZE)
    meas[3:6] = (0.1, -0.05, 0.2)  # phi, theta, psi
    meas[8 + 3:8 + 6] = (0.3, -0.2, 0.1)  # p, q, r
    meas[16:20] = (400.0, 390.0, 410.0, 380.0)
    ref = np.zeros(REF_SIZE)
    ref[REF_ATT:REF_ATT + 3] = (0.2, 0.0, 0.1)
    ref[REF_ATT_VEL:REF_ATT_VEL + 3] = (0.01, 0.02, 0.03)
    ref[REF_ATT_ACC:REF_ATT_ACC + 3] = (0.5, -0.5, 0.1)
    cmd = np.empty(C_SIZE)
    attitude_fbl_step(cp, cs, pa, 0.0, meas, ref, cmd)
    ref = np.concatenate([ref[REF_ATT:REF_ATT + 3], ref[REF_ATT_VEL:REF_ATT_VEL + 3],
                          ref[REF_ATT_ACC:REF_ATT_ACC + 3]])
    phi, th = 0.1, -0.05
    P, Q, R = 0.3, -0.2, 0.1
    # Euler rates from body rates (ZYX)
    phid = P + (math.sin(phi) * Q + math.cos(phi) * R) * math.tan(th)
    thd = math.cos(phi) * Q - math.sin(phi) * R
    psid = (math.sin(phi) * Q + math.cos(phi) * R) / math.cos(th)
    obar = 400.0 - 390.0 + 410.0 - 380.0
    ix, iy, iz, ir = p.body.Ix, p.body.Iy, p.body.Iz, p.body.I_r
    ints = (0.01, -0.02, 0.03)
    gains = (g.phi, g.theta, g.psi)
    eta = (phi, th, 0.2)
    etad = (phid, thd, psid)
    u = [ref[6 + i] + gains[i][0] * (ref[i] - eta[i]) + gains[i][1] * (ref[3 + i] - etad[i])
         + gains[i][2] * ints[i] for i in range(3)]
    assert cmd[0] == 9.81
    assert cmd[1] == pytest.approx(ix * u[0] - thd * psid * (iy - iz) + ir * thd * obar)
    assert cmd[2] == pytest.approx(iy * u[1] - phid * psid * (iz - ix) - ir * phid * obar)
    assert cmd[3] == pytest.approx(iz * u[2] - phid * thd * (ix - iy))
    # integrals advanced by e dt
    np.testing.assert_allclose(cs, np.array(ints) + (np.array(ref[:3]) - np.array(eta)) * dt)


def test_rig_reproducible_by_seed_and_true_state_rig_is_noise_free():
    sc = load_scenario("rig_pitch").model_copy(update={"duration": 12.0})
    a, b = simulate(sc), simulate(sc)
    np.testing.assert_array_equal(a.log, b.log)
    t = sc.model_copy(update={"estimator": "none"})
    r = simulate(t)
    assert r.sensing is None
    np.testing.assert_array_equal(r["theta_est"], r["theta"])


def test_rig_scenario_validation(tmp_path):
    f = tmp_path / "r.toml"
    f.write_text('name = "r"\nrig = "roll"\nduration = 5.0\n[[setpoint]]\nt = 0.0\n'
                 'angle = 0.1\n[[target]]\nt_arrive = 2.0\nposition = [1.0, 1.0, 1.0]\n'
                 'orientation = [0.2, 0.2, 0.2]\n')
    with pytest.raises(ScenarioError, match="target: not allowed in a rig scenario"):
        load_scenario(f)
    f.write_text('name = "r"\nrig = "roll"\nduration = 5.0\n[[setpoint]]\nt = 1.0\n'
                 'angle = 0.1\n')
    with pytest.raises(ScenarioError, match="first setpoint must start at t = 0"):
        load_scenario(f)
    f.write_text('name = "r"\nrig = "pitch"\ncontroller = "dflc"\nduration = 5.0\n'
                 '[[setpoint]]\nt = 0.0\nangle = 0.1\n')
    with pytest.raises(ScenarioError, match="attitude FBL PID"):
        load_scenario(f)
    f.write_text('name = "r"\nrig = "pitch"\nduration = 5.0\n[[setpoint]]\nt = 0.0\n'
                 'angle = 0.1\n[gains]\nphi = [1.0, 2.0]\n')
    with pytest.raises(ValueError, match="gains.phi"):
        simulate(load_scenario(f))
    f.write_text('name = "m"\nduration = 5.0\n[[setpoint]]\nt = 0.0\nangle = 0.1\n'
                 '[[target]]\nt_arrive = 2.0\nposition = [1.0, 1.0, 1.0]\n'
                 'orientation = [0.2, 0.2, 0.2]\n')
    with pytest.raises(ScenarioError, match="setpoint: only for rig scenarios"):
        load_scenario(f)


def test_cli_simulates_a_rig(tmp_path, capsys):
    out = tmp_path / "rig"
    assert main(["simulate", "rig_roll", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "steady band" in text and "thesis measured band" in text
    assert (out / "rig_roll.png").stat().st_size > 10_000
    assert (out / "estimation.png").is_file() and (out / "summary.json").is_file()
    assert main(["compare", "rig_roll"]) == 2
