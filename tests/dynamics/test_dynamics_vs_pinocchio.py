"""Forward dynamics, mass matrix and interaction wrench against Pinocchio.

The Pinocchio model is built here independently of quadmanip's kernels: a
free-flyer root carrying the quadrotor and the welded link 0, two revolute-Z
joints placed by the thesis's DH rows (Table D_H) composed generically, slender-rod
inertias (Eq. Iii) and the payload as a separate point mass at link 2's tip.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from quadmanip.dynamics import (
    arm_joint_terms,
    bias_forces,
    energy,
    forward_dynamics,
    interaction_wrench,
    mass_matrix,
)
from quadmanip.params import thesis, with_overrides

pin = pytest.importorskip("pinocchio")


def dh(d: float, a: float, alpha: float, theta: float) -> np.ndarray:
    """Standard DH: Rz(theta) Tz(d) Tx(a) Rx(alpha)."""
    ct, st, ca, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
    return np.array([[ct, -st * ca, st * sa, a * ct],
                     [st, ct * ca, -ct * sa, a * st],
                     [0.0, sa, ca, d],
                     [0.0, 0.0, 0.0, 1.0]])


def se3(T: np.ndarray):
    return pin.SE3(T[:3, :3].copy(), T[:3, 3].copy())


def build_model(params, payload_mass: float):
    b, a, g = params.body, params.arm, params.environment.g
    model = pin.Model()
    root = model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "root")
    model.appendBodyToJoint(root, pin.Inertia(b.m, np.zeros(3), np.diag([b.Ix, b.Iy, b.Iz])),
                            pin.SE3.Identity())
    j0 = a.m0 * a.L0**2 / 12
    model.appendBodyToJoint(root, pin.Inertia(a.m0, np.array([0, 0, -a.L0 / 2]),
                                              np.diag([j0, j0, 0.0])), pin.SE3.Identity())
    # joint 1 sits at frame {0} = DH row 0 (d=-L0, a=0, alpha=-pi/2, theta=-pi/2)
    j1 = model.addJoint(root, pin.JointModelRZ(), se3(dh(-a.L0, 0.0, -np.pi / 2, -np.pi / 2)), "j1")
    # the link-1 body frame is {0} rotated by theta1; frame {1} = that * Tx(L1) Rx(pi/2)
    J1 = a.m1 * a.L1**2 / 12
    model.appendBodyToJoint(j1, pin.Inertia(a.m1, np.array([a.L1 / 2, 0, 0]),
                                            np.diag([0.0, J1, J1])), pin.SE3.Identity())
    j2 = model.addJoint(j1, pin.JointModelRZ(), se3(dh(0.0, a.L1, np.pi / 2, 0.0)), "j2")
    J2 = a.m2 * a.L2**2 / 12
    model.appendBodyToJoint(j2, pin.Inertia(a.m2, np.array([a.L2 / 2, 0, 0]),
                                            np.diag([0.0, J2, J2])), pin.SE3.Identity())
    if payload_mass > 0:
        model.appendBodyToJoint(j2, pin.Inertia(payload_mass, np.array([a.L2, 0, 0]),
                                                np.zeros((3, 3))), pin.SE3.Identity())
    model.gravity = pin.Motion(np.array([0, 0, -g, 0, 0, 0]))
    return model, model.createData()


def to_pin(q: np.ndarray, v: np.ndarray):
    R = Rotation.from_euler("ZYX", [q[5], q[4], q[3]])
    Rm = R.as_matrix()
    q_pin = np.concatenate([q[:3], R.as_quat(), q[6:8]])  # quat x, y, z, w
    v_b = Rm.T @ v[:3]
    v_pin = np.concatenate([v_b, v[3:6], v[6:8]])
    return q_pin, v_pin, Rm, v_b


def pin_accel(model, data, params, q, v, u):
    q_pin, v_pin, Rm, v_b = to_pin(q, v)
    a = params.arm
    tau = np.concatenate([[0, 0, u[0]], u[1:4],
                          [u[4] - a.b1 * v[6], u[5] - a.b2 * v[7]]])
    acc = pin.aba(model, data, q_pin, v_pin, tau)
    a_I = Rm @ (acc[:3] + np.cross(v[3:6], v_b))
    return np.concatenate([a_I, acc[3:]])


def random_case(rng: np.random.Generator):
    q = np.concatenate([rng.uniform(-5, 5, 3), rng.uniform(-1.2, 1.2, 2), rng.uniform(-3, 3, 1),
                        rng.uniform(0, np.pi, 1), rng.uniform(-np.pi / 2, np.pi / 2, 1)])
    v = rng.uniform(-2, 2, 8)
    u = np.concatenate([rng.uniform(0, 30, 1), rng.uniform(-1, 1, 3), rng.uniform(-0.6, 0.6, 2)])
    return q, v, u


@pytest.mark.parametrize("payload", [0.0, 0.15])
@pytest.mark.parametrize("friction", [False, True])
def test_forward_dynamics_matches_pinocchio(payload, friction):
    params = thesis()
    if friction:
        params = with_overrides(params, {"arm.b1": 0.013, "arm.b2": 0.007})
    model, data = build_model(params, payload)
    rng = np.random.default_rng(20261214 + int(payload * 100) + friction)
    worst = 0.0
    for _ in range(200):
        q, v, u = random_case(rng)
        ours = forward_dynamics(params, q, v, u[0], u[1:4], u[4:6], payload_mass=payload)
        ref = pin_accel(model, data, params, q, v, u)
        err = np.max(np.abs(ours - ref) / np.maximum(1.0, np.abs(ref)))
        worst = max(worst, err)
    assert worst < 1e-9, worst


@pytest.mark.parametrize("payload", [0.0, 0.15])
def test_mass_matrix_matches_crba(payload):
    params = thesis()
    model, data = build_model(params, payload)
    rng = np.random.default_rng(7)
    for _ in range(50):
        q, v, _ = random_case(rng)
        q_pin, _, Rm, _ = to_pin(q, v)
        M_pin = pin.crba(model, data, q_pin)
        M_pin = np.triu(M_pin) + np.triu(M_pin, 1).T
        S = np.eye(8)
        S[:3, :3] = Rm.T
        np.testing.assert_allclose(mass_matrix(params, q, payload), S.T @ M_pin @ S,
                                   rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("payload", [0.0, 0.15])
def test_interaction_wrench_closes_quadrotor_equations(payload):
    """The quadrotor alone, with the arm's wrench, reproduces Pinocchio's accelerations
    (Eqs. Xdd-epdd written exactly: m a = R T e3 + m g + R F_mq, I w' + w x I w = tau + M_mq)."""
    params = thesis()
    model, data = build_model(params, payload)
    b, g = params.body, params.environment.g
    I_q = np.diag([b.Ix, b.Iy, b.Iz])
    rng = np.random.default_rng(11)
    for _ in range(50):
        q, v, u = random_case(rng)
        acc = pin_accel(model, data, params, q, v, u)
        F_b, M_b = interaction_wrench(params, q, v, acc, payload_mass=payload)
        Rm = Rotation.from_euler("ZYX", [q[5], q[4], q[3]]).as_matrix()
        lin = (Rm @ np.array([0, 0, u[0]]) + b.m * np.array([0, 0, -g]) + Rm @ F_b) / b.m
        w = v[3:6]
        ang = np.linalg.solve(I_q, u[1:4] + M_b - np.cross(w, I_q @ w))
        np.testing.assert_allclose(lin, acc[:3], rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(ang, acc[3:6], rtol=1e-9, atol=1e-9)


def test_arm_joint_terms_close_joint_equations():
    params = with_overrides(thesis(), {"arm.b1": 0.01, "arm.b2": 0.02})
    model, data = build_model(params, 0.15)
    rng = np.random.default_rng(5)
    for _ in range(50):
        q, v, u = random_case(rng)
        acc = pin_accel(model, data, params, q, v, u)
        M_arm, N_arm = arm_joint_terms(params, q, v, acc[:6], payload_mass=0.15)
        np.testing.assert_allclose(M_arm @ acc[6:], u[4:6] + N_arm, rtol=1e-9, atol=1e-10)


@pytest.mark.parametrize("payload", [0.0, 0.15])
def test_bias_forces_and_energy_match_pinocchio(payload):
    params = thesis()
    model, data = build_model(params, payload)
    rng = np.random.default_rng(13)
    for _ in range(50):
        q, v, _ = random_case(rng)
        q_pin, v_pin, Rm, v_b = to_pin(q, v)
        h_pin = pin.rnea(model, data, q_pin, v_pin, np.zeros(8))  # C v + g in nu
        M_pin = pin.crba(model, data, q_pin)
        M_pin = np.triu(M_pin) + np.triu(M_pin, 1).T
        # public coordinates: h = S^T (h_nu - M_nu[:, :3] (omega x v_b)), S = diag(R^T, 1, 1)
        h_nu = h_pin - M_pin[:, :3] @ np.cross(v[3:6], v_b)
        S = np.eye(8)
        S[:3, :3] = Rm.T
        np.testing.assert_allclose(bias_forces(params, q, v, payload), S.T @ h_nu,
                                   rtol=1e-10, atol=1e-10)
        kin, pot = energy(params, q, v, payload)
        pin.computeAllTerms(model, data, q_pin, v_pin)
        assert kin == pytest.approx(pin.computeKineticEnergy(model, data, q_pin, v_pin),
                                    rel=1e-12)
        assert pot == pytest.approx(pin.computePotentialEnergy(model, data, q_pin), rel=1e-10,
                                    abs=1e-10)


@pytest.mark.parametrize("payload", [0.0, 0.2])
def test_kane_reference_matches_pinocchio(payload):
    """The reference the generated kernels are checked against is itself checked here
    (the public functions above run the generated path)."""
    from quadmanip.dynamics._kernels import forward_dynamics_kane
    from quadmanip.params.layout import params_array

    params = with_overrides(thesis(), {"arm.b1": 0.013, "arm.b2": 0.007})
    model, data = build_model(params, payload)
    p = params_array(params)
    rng = np.random.default_rng(31 + int(payload * 10))
    out = np.empty(8)
    for _ in range(100):
        q, v, u = random_case(rng)
        forward_dynamics_kane(p, q, v, u, payload, out)
        ref = pin_accel(model, data, params, q, v, u)
        np.testing.assert_allclose(out, ref, rtol=1e-9, atol=1e-9)
