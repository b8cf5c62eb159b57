"""The gym environments: gymnasium's checker, seeding, residual = simulate(), errors,
domain randomisation."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from hypothesis import given, settings
from hypothesis import strategies as st

import quadmanip.gym  # noqa: F401  (registers the ids)
from quadmanip.errors import InputError
from quadmanip.gym import ENV_IDS
from quadmanip.sim import simulate

REACH = "quadmanip/EEReach-v0"
# short steps keep the rollouts cheap (the compiled loop is the same at any repeat)
FAST = {"action_repeat": 20}


@pytest.mark.filterwarnings("ignore:.*Box observation space (minimum|maximum) value")
@pytest.mark.parametrize("env_id", sorted(ENV_IDS))
@pytest.mark.parametrize("action", ["wrench", "attitude", "residual"])
def test_check_env(env_id, action):
    env = gym.make(env_id, action=action, **FAST)
    check_env(env.unwrapped, skip_render_check=True)


def _rollout(env, seed, actions):
    obs, _ = env.reset(seed=seed)
    out = [obs]
    for a in actions:
        obs, r, term, trunc, _ = env.step(a)
        out.append(np.append(obs, [r, term, trunc]))
        if term or trunc:
            break
    return out


def test_reset_seed_reproducible():
    env = gym.make(REACH, action="wrench", **FAST)
    rng = np.random.default_rng(0)
    acts = rng.uniform(-1, 1, (40, 6))
    a = _rollout(env, 5, acts)
    b = _rollout(env, 5, acts)
    assert len(a) == len(b)
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x, y)
    c = _rollout(env, 6, acts)
    assert not np.array_equal(a[0], c[0]) or not np.array_equal(a[-1], c[-1])


def test_observation_finite_after_termination():
    # full thrust and torque: the vehicle leaves the envelope within a few steps
    env = gym.make(REACH, action="wrench", lost_distance=0.5, **FAST)
    env.reset(seed=1)
    for _ in range(500):
        obs, r, term, trunc, info = env.step(np.ones(6))
        assert np.all(np.isfinite(obs)) and np.isfinite(r)
        if term or trunc:
            break
    assert term and info["status"] != "ok" and "summary" in info


def test_info_summary_off_same_episode():
    # info_summary=False leaves the summary out and nothing else changes
    acts = np.ones((500, 6))
    on = _rollout(gym.make(REACH, action="wrench", lost_distance=0.5, **FAST), 1, acts)
    env = gym.make(REACH, action="wrench", lost_distance=0.5, info_summary=False, **FAST)
    off = _rollout(env, 1, acts)
    assert len(on) == len(off) and on[-1][-2] == 1.0  # terminated
    for x, y in zip(on, off, strict=True):
        np.testing.assert_array_equal(x, y)
    env.reset(seed=1)
    info: dict = {}
    for a in acts:
        *_, term, trunc, info = env.step(a)
        if term or trunc:
            break
    assert info["status"] != "ok" and "summary" not in info


def test_residual_zero_equals_simulate():
    env = gym.make(REACH, action="residual", controller="fmrlc", action_repeat=50)
    # the second episode flies the controller the first one used (reused, reset):
    # nothing learned may carry over
    for seed in (4, 3):
        env.reset(seed=seed)
        while True:
            _, _, term, trunc, info = env.step(np.zeros(6))
            if term or trunc:
                break
        assert trunc and not term
    u = env.unwrapped
    assert u.scenario.controller == "fmrlc"
    got = u.engine.result()
    ref = simulate(u.scenario)
    assert got.status == ref.status == "completed"
    assert got.log.shape == ref.log.shape
    np.testing.assert_allclose(got.log, ref.log, rtol=0, atol=1e-12)


def test_invalid_actions_named():
    env = gym.make(REACH, action="wrench")
    env.reset(seed=0)
    with pytest.raises(InputError, match=r"action\[2\] = nan"):
        env.step(np.array([0, 0, np.nan, 0, 0, 0]))
    with pytest.raises(InputError, match=r"action: shape \(5,\), expected \(6,\)"):
        env.step(np.zeros(5))


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"actoin": "wrench"}, "unknown option 'actoin'"),
    ({"action": "thrust"}, "action = 'thrust'"),
    ({"controller": "pid"}, "controller = 'pid'"),
    ({"reward_weights": {"speed": 1.0}}, "unknown term 'speed'"),
    ({"action_repeat": 0}, "action_repeat = 0"),
    ({"info_summary": "no"}, "info_summary = 'no'"),
    ({"randomize": {"body.mass": {"uniform": [1, 2]}}}, "'mass'"),
    ({"randomize": {"body.m": {"beta": [1, 2]}}}, "unknown distribution 'beta'"),
    ({"knobs": {"targets": (1, 1), "bogus": 1}}, "bogus"),
])
def test_bad_options_named(kwargs, match):
    with pytest.raises(InputError, match=match):
        gym.make(REACH, **kwargs)


def test_domain_randomisation_seeded():
    rand = {"body.m": {"uniform": [1.0, 1.4]}, "estimator": {"choice": ["none", "dcm"]}}
    env = gym.make(REACH, action="residual", controller="fbl", randomize=rand, **FAST)
    seen = []
    for seed in (0, 0, 1, 2, 3):
        _, info = env.reset(seed=seed)
        d = info["randomized"]
        u = env.unwrapped
        # the draw is what flies
        assert u.scenario.system_params().body.m == d["body.m"]
        assert u.scenario.estimator == d["estimator"]
        assert 1.0 <= d["body.m"] <= 1.4
        seen.append(d["body.m"])
    assert seen[0] == seen[1] and len(set(seen)) == 4


_MAPPED: dict[str, object] = {}


def _mapped_env(action):
    if action not in _MAPPED:
        env = gym.make(REACH, action=action, disable_env_checker=True).unwrapped
        env.reset(seed=0)
        _MAPPED[action] = env
    return _MAPPED[action]


@settings(max_examples=40, deadline=None)
@given(action=st.sampled_from(["wrench", "attitude", "residual"]),
       a=st.lists(st.floats(-2.0, 2.0), min_size=6, max_size=6))
def test_action_map_is_the_documented_one(action, a):
    # the compiled step's affine map (offset + gain * clip(a)) against the formulas of
    # the class docstring written out here (ActionLimits.wrench for the wrench)
    env = _mapped_env(action)
    env.reset(seed=0)
    env.step(np.array(a))
    got = env.engine.controller.cparams[:6]
    c = np.clip(np.array(a), -1.0, 1.0)
    lim = env.limits
    t0, t1 = lim.thrust
    if action == "wrench":
        want = lim.wrench(c)
        assert np.all(env.engine.controller.cparams[6:] == 0.0)
    elif action == "residual":
        want = c * env.residual_scale * lim.scale()
    else:
        lo, hi = lim.joints[:, 0], lim.joints[:, 1]
        want = np.concatenate([[t0 + 0.5 * (c[0] + 1.0) * (t1 - t0)],
                               c[1:3] * env.max_tilt_d, [c[3] * np.pi],
                               lo + 0.5 * (c[4:6] + 1.0) * (hi - lo)])
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)
