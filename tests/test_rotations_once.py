"""The rotations are written once (quadmanip.rotations) and every stage uses them."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from quadmanip import rotations
from quadmanip.estimation import rotations as est_rotations
from quadmanip.kinematics import _kernels as kin
from quadmanip.sim import _post

angle = st.floats(-3.0, 3.0)


def test_every_stage_imports_the_one_zyx_rotation():
    assert kin.rot_zyx is rotations.rot_zyx
    assert est_rotations.so3_exp is rotations.so3_exp
    assert _post.rot_zyx is rotations.rot_zyx  # the summary's EE rotation error


@settings(max_examples=30, deadline=None)
@given(angle, st.floats(-1.5, 1.5), angle, st.floats(-2, 2), st.floats(-2, 2), st.floats(-2, 2))
def test_zyx_matches_scipy_and_the_body_transform(phi, theta, psi, x, y, z):
    R = np.empty((3, 3))
    rotations.rot_zyx(phi, theta, psi, R)
    want = Rotation.from_euler("ZYX", [psi, theta, phi]).as_matrix()
    np.testing.assert_allclose(R, want, atol=1e-12)
    np.testing.assert_allclose(rotations.to_body(phi, theta, psi, x, y, z), R.T @ [x, y, z],
                               atol=1e-12)


@settings(max_examples=30, deadline=None)
@given(st.lists(st.floats(-2.0, 2.0), min_size=3, max_size=3))
def test_so3_exp_matches_scipy(w):
    out = np.empty((3, 3))
    rotations.so3_exp(np.array(w), out)
    np.testing.assert_allclose(out, Rotation.from_rotvec(w).as_matrix(), atol=1e-12)
