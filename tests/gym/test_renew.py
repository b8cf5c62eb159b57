"""Engine.renew and Engine(log=False), what the gym's resets use: a renewed engine flies
exactly as a new one, and an engine without a log flies exactly as one with it."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import quadmanip.gym  # noqa: F401  (registers the ids)
from quadmanip.sim.engine import Engine
from quadmanip.sim.missions import MissionKnobs, random_mission

KNOBS = MissionKnobs.make(controller="fbl", targets=(1, 1), payloads=(0, 0),
                          distance=(0.0, 1.0), hold=(0.5, 1.0))
PICK = MissionKnobs.make(controller="fbl", targets=(2, 2), payloads=(1, 1),
                         distance=(0.0, 1.0))


def _same(a, b):
    np.testing.assert_array_equal(a.log, b.log)
    assert (a.status, a.message) == (b.status, b.message)
    sa, sb = a.summary(), b.summary()
    for k in ("wall_time_s", "realtime_factor"):
        sa.pop(k, None)
        sb.pop(k, None)
    assert sa == sb


def test_renew_equals_new_engine():
    long_ = random_mission(np.random.default_rng(3), PICK)
    short = random_mission(np.random.default_rng(4), KNOBS)
    assert long_.duration > short.duration
    eng = Engine(short)
    eng.run()
    buf = eng._full_buf
    # longer than the buffers: new ones
    eng.renew(long_)
    assert eng._full_buf is not buf and eng.k == 0
    held = eng.run()
    _same(held, Engine(long_).run())
    plan = held.plan.coeffs.copy()
    # shorter: the longer run's buffers are reused, its rows past the end not cleared
    buf = eng._full_buf
    eng.renew(short)
    assert eng._full_buf is buf and eng.k == 0
    _same(eng.run(), Engine(short).run())
    eng.renew(short)  # its plan arrays now the engine's private ones
    eng.renew(long_)
    np.testing.assert_array_equal(held.plan.coeffs, plan)  # a held result is untouched


def test_log_off_flies_the_same():
    sc = random_mission(np.random.default_rng(5), PICK)
    on, off = Engine(sc), Engine(sc, log=False)
    on.advance()
    off.advance()
    np.testing.assert_array_equal(on.x, off.x)
    assert (on.k, on.status) == (off.k, off.status)
    for call in (off.result, off.log_columns, lambda: off.advance(stop_when_lost=True)):
        with pytest.raises(ValueError, match="log=False"):
            call()
    off.renew(random_mission(np.random.default_rng(6), KNOBS))
    assert off._full.strides[0] == 0  # still without a log


def test_env_without_summary_same_episodes():
    # info_summary=False flies without a log and renews its engine: the same
    # observations and rewards over several episodes as with the summary (and its log)
    opts = {"action": "wrench", "action_repeat": 10, "time_limit": 0.3}
    envs = [gym.make("quadmanip/EEPickPlace-v0", info_summary=s, **opts) for s in (True, False)]
    rng = np.random.default_rng(2)
    acts = rng.uniform(-1, 1, (120, 6))
    obs = [e.reset(seed=9)[0] for e in envs]
    np.testing.assert_array_equal(*obs)
    ends = 0
    for a in acts:
        out = [e.step(a) for e in envs]
        for x, y in zip(out[0][:4], out[1][:4], strict=True):
            np.testing.assert_array_equal(x, y)
        assert ("summary" in out[0][4]) == (out[0][2] or out[0][3])
        assert "summary" not in out[1][4]
        if out[0][2] or out[0][3]:
            ends += 1
            np.testing.assert_array_equal(*(e.reset()[0] for e in envs))
    assert ends >= 3


def test_renew_keeps_the_bundles_arrays():
    # same task, no randomisation: from the second renew on every array of the
    # bundles is the previous one's (what spares the vector env's typed-list
    # update), refilled with the new mission
    env = gym.make("quadmanip/EEReach-v0", action="wrench", info_summary=False).unwrapped
    env.reset(seed=0)
    env.reset(seed=1)  # the first renew: private copies of the (frozen) plan arrays
    eng = env.engine
    before = eng.bundles()
    env.step(np.zeros(6))
    env.reset(seed=2)
    assert env.engine is eng
    after = eng.bundles()
    for b0, b1 in zip(before, after, strict=True):
        for a0, a1 in zip(b0 if isinstance(b0, tuple) else (b0,),
                          b1 if isinstance(b1, tuple) else (b1,), strict=True):
            assert a0 is a1 or not isinstance(a0, np.ndarray)
    fresh = Engine(env.scenario, external=True, log=False).bundles()
    np.testing.assert_array_equal(after[1][2], fresh[1][2])  # the new mission's start
    np.testing.assert_array_equal(after[4][1], fresh[4][1])  # and its plan
