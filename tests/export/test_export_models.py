"""Exported URDF and MJCF against forward_dynamics, with Pinocchio and MuJoCo loading them.

The reference simulators only read the files: a wrong mass, frame, joint ref, damping,
actuator gear or velocity convention in the export shows up as an acceleration error.
"""

from __future__ import annotations

import shutil
import subprocess

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from quadmanip.dynamics import forward_dynamics
from quadmanip.errors import InputError
from quadmanip.export import (
    ACTUATOR_NAMES,
    PAYLOAD_BODY,
    export_mjcf,
    export_model,
    export_urdf,
    validate_urdf,
)
from quadmanip.kinematics import forward_kinematics
from quadmanip.params import thesis, with_overrides

mujoco = pytest.importorskip("mujoco")
pin = pytest.importorskip("pinocchio")

N_STATES = 100
PAYLOADS = (0.0, 0.15)
# thesis (b1 = b2 = 0) and a friction override, so the damping export is exercised
FRICTION = ({}, {"arm.b1": 0.013, "arm.b2": 0.007})


def random_state(rng: np.random.Generator):
    q = np.concatenate([rng.uniform(-5, 5, 3), rng.uniform(-1.2, 1.2, 2), rng.uniform(-3, 3, 1),
                        rng.uniform(0, np.pi, 1), rng.uniform(-np.pi / 2, np.pi / 2, 1)])
    v = rng.uniform(-2, 2, 8)
    # inside the MJCF's ctrlrange (thrust 0-22 N, |tau_j1| <= 0.63, |tau_j2| <= 0.32 N m)
    u = np.concatenate([rng.uniform(0, 20, 1), rng.uniform(-0.3, 0.3, 3),
                        rng.uniform(-0.3, 0.3, 2)])
    return q, v, u


def mj_qacc(model, data, q, v, u):
    quat = Rotation.from_euler("ZYX", [q[5], q[4], q[3]]).as_quat(scalar_first=True)
    data.qpos[:] = np.concatenate([q[:3], quat, q[6:]])
    data.qvel[:] = v
    data.ctrl[:] = u
    mujoco.mj_forward(model, data)
    return data.qacc.copy()


def pin_accel(model, data, q, v, u):
    """Documented mapping (quadmanip.export.urdf): free-flyer q, v, tau and back."""
    R = Rotation.from_euler("ZYX", [q[5], q[4], q[3]])
    Rm = R.as_matrix()
    q_pin = np.concatenate([q[:3], R.as_quat(), q[6:]])
    v_b = Rm.T @ v[:3]
    v_pin = np.concatenate([v_b, v[3:]])
    tau = np.concatenate([[0.0, 0.0, u[0]], u[1:4], u[4:6] - model.damping[6:] * v[6:]])
    a = pin.aba(model, data, q_pin, v_pin, tau)
    return np.concatenate([Rm @ (a[:3] + np.cross(v[3:6], v_b)), a[3:]])


def rel_err(a, ref):
    return float(np.max(np.abs(a - ref) / np.maximum(1.0, np.abs(ref))))


@pytest.mark.parametrize("payload", PAYLOADS)
@pytest.mark.parametrize("friction", FRICTION, ids=("b0", "b_override"))
def test_mujoco_qacc_is_forward_dynamics(payload, friction):
    params = with_overrides(thesis(), friction) if friction else thesis()
    model = mujoco.MjModel.from_xml_string(export_mjcf(params, payload))
    data = mujoco.MjData(model)
    assert (model.nq, model.nv, model.nu) == (9, 8, 6)
    assert [model.actuator(i).name for i in range(model.nu)] == list(ACTUATOR_NAMES)
    assert model.body(PAYLOAD_BODY).mass[0] == pytest.approx(payload, abs=0)
    rng = np.random.default_rng(20261216 + int(100 * payload) + len(friction))
    worst = 0.0
    for _ in range(N_STATES):
        q, v, u = random_state(rng)
        ref = forward_dynamics(params, q, v, u[0], u[1:4], u[4:6], payload_mass=payload)
        acc = mj_qacc(model, data, q, v, u)
        assert data.nefc == 0  # no limit or contact constraint acted
        worst = max(worst, rel_err(acc, ref))
    # MuJoCo's inertia floor about each rod's axis (ROD_AXIAL_INERTIA) moves qacc ~5e-11
    assert worst < 1e-8, worst


def test_mujoco_payload_mass_set_after_loading():
    """The documented name: model.body("payload").mass = m equals exporting with m."""
    params = thesis()
    model = mujoco.MjModel.from_xml_string(export_mjcf(params))
    model.body(PAYLOAD_BODY).mass[0] = 0.15
    data = mujoco.MjData(model)
    rng = np.random.default_rng(3)
    for _ in range(10):
        q, v, u = random_state(rng)
        ref = forward_dynamics(params, q, v, u[0], u[1:4], u[4:6], payload_mass=0.15)
        assert rel_err(mj_qacc(model, data, q, v, u), ref) < 1e-8


def test_mujoco_ctrl_zero_is_free_fall_and_ref_gives_dh_angles():
    params = thesis()
    model = mujoco.MjModel.from_xml_string(export_mjcf(params))
    data = mujoco.MjData(model)
    # qpos0 = the joints' ref: the arm hangs (theta1 = pi/2, theta2 = 0)
    np.testing.assert_allclose(model.qpos0[7:], [np.pi / 2, 0.0])
    rng = np.random.default_rng(4)
    ee = model.site("end_effector").id
    for _ in range(20):
        q, v, _ = random_state(rng)
        acc = mj_qacc(model, data, q, v, np.zeros(6))
        ref = forward_dynamics(params, q, v, 0.0, np.zeros(3), np.zeros(2))
        assert rel_err(acc, ref) < 1e-8
        T = forward_kinematics(params, q)
        np.testing.assert_allclose(data.site_xpos[ee], T[:3, 3], atol=1e-12)
        np.testing.assert_allclose(data.xmat[model.body(PAYLOAD_BODY).id].reshape(3, 3),
                                   T[:3, :3], atol=1e-12)


@pytest.mark.parametrize("payload", PAYLOADS)
@pytest.mark.parametrize("friction", FRICTION, ids=("b0", "b_override"))
def test_pinocchio_urdf_matches_forward_dynamics(payload, friction):
    params = with_overrides(thesis(), friction) if friction else thesis()
    model = pin.buildModelFromXML(export_urdf(params, payload), pin.JointModelFreeFlyer())
    data = model.createData()
    assert (model.nq, model.nv) == (9, 8)
    np.testing.assert_array_equal(model.damping[6:], [params.arm.b1, params.arm.b2])
    rng = np.random.default_rng(20261217 + int(100 * payload) + len(friction))
    worst = 0.0
    for _ in range(N_STATES):
        q, v, u = random_state(rng)
        ref = forward_dynamics(params, q, v, u[0], u[1:4], u[4:6], payload_mass=payload)
        worst = max(worst, rel_err(pin_accel(model, data, q, v, u), ref))
    assert worst < 1e-12, worst


def test_pinocchio_frames_are_forward_kinematics():
    params = thesis()
    model = pin.buildModelFromXML(export_urdf(params), pin.JointModelFreeFlyer())
    data = model.createData()
    fid = model.getFrameId("end_effector")
    rng = np.random.default_rng(6)
    for _ in range(20):
        q, _, _ = random_state(rng)
        R = Rotation.from_euler("ZYX", [q[5], q[4], q[3]])
        pin.framesForwardKinematics(model, data, np.concatenate([q[:3], R.as_quat(), q[6:]]))
        T = forward_kinematics(params, q)
        np.testing.assert_allclose(data.oMf[fid].homogeneous, T, atol=1e-12)


@pytest.mark.parametrize("payload", PAYLOADS)
def test_urdf_passes_validation(payload, tmp_path):
    text = export_urdf(thesis(), payload)
    assert validate_urdf(text) == []
    exe = shutil.which("check_urdf")
    if exe is None:
        pytest.skip("check_urdf (urdfdom) not installed: own validator only")
    f = tmp_path / "q.urdf"
    f.write_text(text)
    out = subprocess.run([exe, str(f)], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "Successfully Parsed" in out.stdout


@pytest.mark.parametrize(("old", "new", "expect"), [
    ('iyy="0.012522"', 'iyy="0.5"', "triangle inequality"),
    ('ixx="0.013215"', 'ixx="-0.013215"', ">= 0"),
    ('<mass value="0.055" />', '<mass value="-0.055" />', "mass"),
    ('<axis xyz="0 0 1" />', '<axis xyz="0 0 2" />', "unit length"),
    ('<link name="rotor4" />', '<link name="rotor3" />', "not unique"),
    ('<child link="link2" />', '<child link="nolink" />', "does not exist"),
])
def test_validator_catches_broken_urdf(old, new, expect):
    text = export_urdf(thesis())
    assert old in text
    problems = validate_urdf(text.replace(old, new, 1))
    assert any(expect in str(p) for p in problems), problems


@settings(max_examples=15, deadline=None)
@given(L1=st.floats(0.03, 0.5), L2=st.floats(0.03, 0.5), m1=st.floats(0.01, 1.0),
       m2=st.floats(0.01, 1.0), mp=st.floats(0.0, 1.0), seed=st.integers(0, 2**31))
def test_export_holds_for_other_parameters(L1, L2, m1, m2, mp, seed):
    params = with_overrides(thesis(), {"arm.L1": L1, "arm.L2": L2, "arm.m1": m1, "arm.m2": m2})
    assert validate_urdf(export_urdf(params, mp)) == []
    model = mujoco.MjModel.from_xml_string(export_mjcf(params, mp))
    q, v, u = random_state(np.random.default_rng(seed))
    ref = forward_dynamics(params, q, v, u[0], u[1:4], u[4:6], payload_mass=mp)
    assert rel_err(mj_qacc(model, mujoco.MjData(model), q, v, u), ref) < 1e-8
    pm = pin.buildModelFromXML(export_urdf(params, mp), pin.JointModelFreeFlyer())
    assert rel_err(pin_accel(pm, pm.createData(), q, v, u), ref) < 1e-12


def test_bad_format_and_payload():
    with pytest.raises(InputError, match="allowed values are urdf, mjcf"):
        export_model(thesis(), "sdf")
    with pytest.raises(InputError, match="payload_mass"):
        export_mjcf(thesis(), -0.1)
