"""make_vec equals gymnasium's SyncVectorEnv (next-step autoreset)."""

from __future__ import annotations

import os

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode, SyncVectorEnv

import quadmanip.gym  # noqa: F401
from quadmanip.errors import InputError
from quadmanip.gym import make_vec

# episodes of 0.5 s and a tight envelope: every env resets several times (both
# truncations and terminations) in the steps below.  The 64 x 2000 check is run
# by hand: QUADMANIP_GYM_VEC=64x2000 python -m pytest tests/gym/test_vector.py
# (docs/gym.md).
OPTS = {"action": "wrench", "action_repeat": 10, "time_limit": 0.5, "lost_distance": 0.3}
N_ENVS, N_STEPS = (int(v) for v in os.environ.get("QUADMANIP_GYM_VEC", "3x120").split("x"))


@pytest.mark.parametrize(("batched", "parallel", "mode", "summary"), [
    (True, False, "next_step", True), (True, True, "next_step", True),
    (False, None, "next_step", True), (True, False, "same_step", True),
    (False, None, "same_step", True), (True, False, "next_step", False),
    (True, False, "same_step", False)])
def test_vector_equals_sync(batched, parallel, mode, summary):
    opts = OPTS | {"info_summary": summary}
    ours = make_vec("quadmanip/EEReach-v0", N_ENVS, batched=batched, parallel=parallel,
                    autoreset_mode=mode, **opts)
    ref = SyncVectorEnv([lambda: gym.make("quadmanip/EEReach-v0", **opts)
                         for _ in range(N_ENVS)],
                        autoreset_mode=AutoresetMode[mode.upper()])
    o1, _ = ours.reset(seed=11)
    o2, _ = ref.reset(seed=11)
    np.testing.assert_array_equal(o1, o2)
    rng = np.random.default_rng(4)
    e0 = ours.envs[0]
    t0, t1 = e0.limits.thrust
    hover = 2 * (e0.params.total_mass * e0.params.environment.g - t0) / (t1 - t0) - 1
    n_term = n_trunc = n_summ = 0
    for _ in range(N_STEPS):
        a = rng.uniform(-1, 1, (N_ENVS, 6)).astype(np.float32)
        a[0] = 0.0  # env 0 hovers (its episodes are truncated), the others crash
        a[0, 0] = hover
        r1 = ours.step(a)
        r2 = ref.step(a)
        for x, y in zip(r1[:4], r2[:4], strict=True):
            np.testing.assert_array_equal(x, y)
        assert r1[4].keys() == r2[4].keys()
        for k in ("t", "ee_pos_err", "ee_rot_err", "status", "_t", "_status"):
            np.testing.assert_array_equal(r1[4][k], r2[4][k])
        assert summary or ("summary" not in r1[4]
                           and "summary" not in r1[4].get("final_info", {}))
        if "summary" in r2[4]:
            np.testing.assert_array_equal(r1[4]["_summary"], r2[4]["_summary"])
            np.testing.assert_array_equal(r1[4]["summary"]["status"],
                                          r2[4]["summary"]["status"])
        if "final_obs" in r2[4]:  # same-step autoreset
            np.testing.assert_array_equal(r1[4]["_final_obs"], r2[4]["_final_obs"])
            for i in np.flatnonzero(r2[4]["_final_obs"]):
                np.testing.assert_array_equal(r1[4]["final_obs"][i], r2[4]["final_obs"][i])
            f1, f2 = r1[4]["final_info"], r2[4]["final_info"]
            assert f1.keys() == f2.keys()
            for k in ("t", "ee_pos_err", "ee_rot_err", "status", "_status"):
                np.testing.assert_array_equal(f1[k], f2[k])
            if summary:
                np.testing.assert_array_equal(f1["summary"]["status"],
                                              f2["summary"]["status"])
        n_summ += int("summary" in r1[4] or "summary" in r1[4].get("final_info", {}))
        n_term += int(r1[2].sum())
        n_trunc += int(r1[3].sum())
    assert n_term > 0 and n_trunc > 0
    assert n_summ > 0 if summary else n_summ == 0
    ours.close()
    ref.close()


def test_make_vec_errors():
    with pytest.raises(InputError, match="unknown id 'quadmanip/Nope-v0'"):
        make_vec("quadmanip/Nope-v0", 2)
    with pytest.raises(InputError, match="num_envs = 0"):
        make_vec("quadmanip/EEReach-v0", 0)
    with pytest.raises(InputError, match="autoreset_mode = 'disabled'"):
        make_vec("quadmanip/EEReach-v0", 1, autoreset_mode="disabled")
    v = make_vec("quadmanip/EEReach-v0", 2, **OPTS)
    v.reset(seed=0)
    with pytest.raises(InputError, match=r"actions: shape \(6,\)"):
        v.step(np.zeros(6))
