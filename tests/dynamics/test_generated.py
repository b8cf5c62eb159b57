"""The generated dynamics (``_generated.py``) against the Kane reference, and its drift check.

Every routed entry point of :mod:`quadmanip.dynamics._kernels` (forward dynamics,
state derivative, RK4 step, interaction wrench, joint terms, mass matrix and bias,
energy) equals its ``*_kane`` reference to 1e-12 relative, on random states, with
payload 0 / 0.15 / 0.2 kg and friction off and on.  Pinocchio checks the routed
path in ``test_dynamics_vs_pinocchio.py``.
"""

from __future__ import annotations

import importlib.util
import re
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from quadmanip.dynamics import _generated as gen
from quadmanip.dynamics import _kernels as K
from quadmanip.params import thesis, with_overrides
from quadmanip.params.layout import P_IX, params_array

ROOT = Path(__file__).resolve().parents[2]
GENERATOR = ROOT / "tools" / "gen_dynamics.py"
TARGET = ROOT / "src" / "quadmanip" / "dynamics" / "_generated.py"
TOL = 1e-12


def _generator():
    if not GENERATOR.exists():
        pytest.skip("tools/gen_dynamics.py is not part of this install")
    spec = importlib.util.spec_from_file_location("gen_dynamics", GENERATOR)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _header(text: str, key: str) -> str:
    m = re.search(rf"^# {key}: ([0-9a-f]{{64}})$", text, re.M)
    assert m, f"no {key} line in the header of {TARGET.name}"
    return m.group(1)


def test_generated_file_matches_its_generator():
    """Fails when the generator (or the parameter layout) changed without regenerating,
    or when the generated file was edited by hand."""
    g = _generator()
    text = TARGET.read_text()
    assert text.startswith(g.HEADER), "header line missing"
    assert _header(text, "inputs-sha256") == g.inputs_hash(), (
        "tools/gen_dynamics.py or params/layout.py changed: run python tools/gen_dynamics.py")
    body = text.split("\n", 3)[3]
    assert _header(text, "body-sha256") == g.body_hash(body), (
        "_generated.py was edited by hand: run python tools/gen_dynamics.py")


def test_regeneration_is_identical():
    """The strongest drift check: regenerate (about 2 s) and compare the text."""
    sympy = pytest.importorskip("sympy", reason="regeneration needs sympy (extra [gen])")
    text = TARGET.read_text()
    m = re.search(r"SymPy (\S+):", text)
    if m is None or m.group(1) != sympy.__version__:
        pytest.skip(f"generated with SymPy {m.group(1) if m else '?'}, "
                    f"installed {sympy.__version__}: text may differ")
    assert _generator().generate() == text


def _params(friction: bool):
    p = thesis()
    if friction:
        p = with_overrides(p, {"arm.b1": 0.013, "arm.b2": 0.007})
    return params_array(p)


def _case(rng: np.random.Generator):
    q = np.concatenate([rng.uniform(-5, 5, 3), rng.uniform(-1.2, 1.2, 2),
                        rng.uniform(-3, 3, 1), rng.uniform(-0.5, np.pi + 0.5, 1),
                        rng.uniform(-2.0, 2.0, 1)])
    v = rng.uniform(-3, 3, 8)
    u = np.concatenate([rng.uniform(0, 30, 1), rng.uniform(-1, 1, 3), rng.uniform(-0.6, 0.6, 2)])
    return q, v, u


def _rel(a, b) -> float:
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300))


CASES = [(mp, fr) for mp in (0.0, 0.15, 0.2) for fr in (False, True)]


@pytest.mark.parametrize(("mp", "friction"), CASES)
def test_forward_dynamics_state_derivative_rk4_equal_kane(mp, friction):
    p = _params(friction)
    rng = np.random.default_rng(90 + int(mp * 100) + 7 * friction)
    a, b = np.empty(8), np.empty(8)
    xa, xb = np.empty(16), np.empty(16)
    worst = {"fd": 0.0, "xdot": 0.0, "rk4": 0.0}
    for i in range(150):
        q, v, u = _case(rng)
        K.forward_dynamics_kernel(p, q, v, u, mp, a)
        K.forward_dynamics_kane(p, q, v, u, mp, b)
        worst["fd"] = max(worst["fd"], _rel(a, b))
        x = np.concatenate([q, v])
        obar = 0.0 if i % 3 == 0 else rng.uniform(-400, 400)
        K.state_derivative(p, x, u, mp, obar, xa)
        K.state_derivative_kane(p, x, u, mp, obar, xb)
        worst["xdot"] = max(worst["xdot"], _rel(xa, xb))
        K.rk4_step(p, x, u, mp, obar, 0.0018, xa)
        K.rk4_step_kane(p, x, u, mp, obar, 0.0018, xb)
        worst["rk4"] = max(worst["rk4"], _rel(xa - x, xb - x))  # relative to the increment
    assert max(worst.values()) < TOL, worst


@pytest.mark.parametrize(("mp", "friction"), CASES)
def test_model_terms_equal_kane(mp, friction):
    """Interaction wrench, joint terms, mass matrix, bias and energy (the FBL's nominal
    model and the public API)."""
    p = _params(friction)
    rng = np.random.default_rng(190 + int(mp * 100) + 7 * friction)
    worst = 0.0
    for _ in range(60):
        q, v, _ = _case(rng)
        vd = rng.uniform(-20, 20, 8)
        wa, wb = np.empty(6), np.empty(6)
        K.interaction_wrench_kernel(p, q, v, vd, mp, wa)
        K.interaction_wrench_kane(p, q, v, vd, mp, wb)
        worst = max(worst, _rel(wa, wb))
        Ma, Na, Mb, Nb = np.empty((2, 2)), np.empty(2), np.empty((2, 2)), np.empty(2)
        K.arm_joint_terms_kernel(p, q, v, vd[:6], mp, Ma, Na)
        K.arm_joint_terms_kane(p, q, v, vd[:6], mp, Mb, Nb)
        worst = max(worst, _rel(Ma, Mb), _rel(Na, Nb))
        Ma8, ha, Mb8, hb = np.empty((8, 8)), np.empty(8), np.empty((8, 8)), np.empty(8)
        K.mass_bias_kernel(p, q, v, mp, Ma8, ha)
        K.mass_bias_kane(p, q, v, mp, Mb8, hb)
        worst = max(worst, _rel(Ma8, Mb8), _rel(ha, hb))
        ea = K.energy_kernel(p, q, v, mp)
        eb = K.energy_kane(p, q, v, mp)
        worst = max(worst, _rel(ea[0], eb[0]), abs(ea[1] - eb[1]) / max(1.0, abs(eb[1])))
    assert worst < TOL, worst


@given(st.lists(st.floats(-4.0, 4.0), min_size=16, max_size=16),
       st.lists(st.floats(-2.0, 2.0), min_size=6, max_size=6),
       st.sampled_from([0.0, 0.15, 0.2]))
@settings(max_examples=60, deadline=None)
def test_forward_dynamics_equal_kane_any_state(xs, us, mp):
    p = _params(True)
    x = np.array(xs)
    x[4] = np.clip(x[4], -1.4, 1.4)  # away from the Euler singularity of the rates
    u = np.array(us) + np.array([15.0, 0, 0, 0, 0, 0])
    a, b = np.empty(8), np.empty(8)
    K.forward_dynamics_kernel(p, x[:8], x[8:], u, mp, a)
    K.forward_dynamics_kane(p, x[:8], x[8:], u, mp, b)
    assert _rel(a, b) < TOL


def test_not_positive_definite_gives_nan_like_the_reference():
    p = _params(False).copy()
    p[P_IX] = -1.0  # an impossible inertia: M is not positive definite
    q, v, u = _case(np.random.default_rng(0))
    a, b = np.empty(8), np.empty(8)
    K.forward_dynamics_kernel(p, q, v, u, 0.0, a)
    K.forward_dynamics_kane(p, q, v, u, 0.0, b)
    assert np.isnan(a).all() and np.isnan(b).all()


def test_body_constants_follow_the_payload_equations():
    p = _params(False)
    k = gen.body_constants(p, 0.15)
    mt, d, inertia = K.link2_with_payload(p[K.P_M2], p[K.P_L2], 0.15)
    assert k[gen.K_MT] == pytest.approx(mt, rel=1e-15)
    assert k[gen.K_D2] == pytest.approx(d, rel=1e-15)
    assert k[gen.K_J2] == pytest.approx(inertia, rel=1e-14)
