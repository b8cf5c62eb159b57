"""Random-mission generator: reachable, speed-bounded, events placed by the rules."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from quadmanip.errors import InputError
from quadmanip.kinematics import solve_ik
from quadmanip.kinematics._kernels import ee_pose_kernel
from quadmanip.params import thesis
from quadmanip.params.layout import params_array
from quadmanip.sim import prepare, simulate
from quadmanip.sim.missions import MissionKnobs, peak_speeds, random_missions
from quadmanip.sim.summary import EVENT_WINDOW_S
from quadmanip.trajectory import REF_POS, REF_VEL

KN = MissionKnobs()
P = thesis()
P_ARR = params_array(P)


def _planned_speeds(sc, dt=0.01):
    """Peak speeds of the vehicle reference and of the planned (level) end effector,
    from the plan the simulator flies (finite differences of FK on a fine grid)."""
    plan = prepare(sc).plan
    t = np.arange(0.0, sc.duration + dt, dt)
    ref = plan.sample(t)
    v_veh = np.linalg.norm(ref[:, REF_VEL:REF_VEL + 3], axis=1).max()
    q = np.zeros(8)
    pts = np.empty((t.size, 3))
    pose = np.empty(6)
    for k in range(t.size):
        r = ref[k, REF_POS:REF_POS + 6]
        q[[0, 1, 2, 5, 6, 7]] = r
        ee_pose_kernel(P_ARR, q, pose)
        pts[k] = pose[:3]
    v_ee = (np.linalg.norm(np.diff(pts, axis=0), axis=1) / dt).max()
    return v_veh, v_ee


def _check_mission(sc, kn: MissionKnobs) -> None:
    assert kn.targets[0] <= len(sc.target) <= kn.targets[1]
    assert kn.payloads[0] <= len(sc.payload) <= kn.payloads[1]
    holds = []
    for i, tg in enumerate(sc.target):
        r = math.hypot(tg.position[0], tg.position[1])
        assert kn.distance[0] - 1e-9 <= r <= kn.distance[1] + 1e-9
        assert kn.altitude[0] <= tg.position[2] <= kn.altitude[1]
        for ang, rng in zip(tg.orientation, (kn.phi, kn.theta, kn.psi), strict=True):
            assert rng[0] <= ang <= rng[1]
        sol = solve_ik(P, tg.position, tg.orientation)  # raises if unreachable
        assert not sol.singular and math.sin(sol.q[6]) >= kn.min_sin_theta1
        assert tg.t_arrive - tg.t_start >= kn.min_move_time - 1e-9
        t1 = sc.target[i + 1].t_start if i + 1 < len(sc.target) else sc.duration
        holds.append((tg.t_arrive, t1))
    # every pick and place in its own hold, >= 1 s measurable after the 5 s window
    used = []
    for pl in sc.payload:
        assert kn.payload_mass[0] <= pl.mass <= kn.payload_mass[1]
        idx = []
        for t_ev in (pl.pick, pl.place):
            (h,) = [j for j, (a, b) in enumerate(holds) if a <= t_ev <= b]
            a, b = holds[h]
            assert kn.event_hold[0] - 1e-9 <= b - a <= kn.event_hold[1] + 1e-9
            assert t_ev - a >= kn.event_delay - 1e-9
            assert b - (t_ev + EVENT_WINDOW_S) >= kn.event_margin - 1e-9
            idx.append(h)
        assert idx[0] < idx[1]  # picked in one hold, placed in a later one
        used += idx
    assert len(set(used)) == len(used)
    for j, (a, b) in enumerate(holds):
        if j not in used:
            assert kn.hold[0] - 1e-9 <= b - a <= kn.hold[1] + 1e-9


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2**32 - 1), index=st.integers(0, 10_000))
def test_default_missions_follow_the_rules(seed, index):
    (sc,) = random_missions(1, seed=seed, start=index)
    _check_mission(sc, KN)
    v_veh, v_ee = _planned_speeds(sc)
    assert v_veh <= KN.peak_speed[1] * (1 + 1e-9)
    assert v_ee <= KN.peak_speed[1] * (1 + 1e-3)


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2**16), v=st.floats(0.3, 5.0), tmin=st.floats(1.0, 6.0),
       n_pl=st.integers(0, 2), theta=st.tuples(st.floats(0.05, 0.7), st.floats(0.7, 1.45)))
def test_knobs_are_honoured(seed, v, tmin, n_pl, theta):
    kn = MissionKnobs.make(targets=(2 * n_pl, 4) if n_pl else (1, 3), payloads=(n_pl, n_pl),
                           peak_speed=(0.5 * v, v), min_move_time=tmin, theta=theta,
                           distance=(5.0, 10.0), altitude=(1.0, 3.0), hold=(2.0, 4.0))
    (sc,) = random_missions(1, seed=seed, knobs=kn)
    assert len(sc.payload) == n_pl
    _check_mission(sc, kn)
    v_veh, v_ee = _planned_speeds(sc)
    assert max(v_veh, v_ee) <= v * (1 + 1e-3)


def test_move_time_is_tight():
    """At the speed bound (not the 4 s floor) the peak hits the bound within the margin."""
    (sc,) = random_missions(1, seed=3)
    kn = KN
    q = [np.asarray(s.q) for s in [sc.initial]]
    ik = [solve_ik(P, tg.position, tg.orientation).q for tg in sc.target]
    tg = sc.target[0]
    T = tg.t_arrive - tg.t_start
    if T > kn.min_move_time + 1e-9:
        v_veh, v_ee = peak_speeds(P, q[0], ik[0], T)
        assert max(v_veh, v_ee) == pytest.approx(kn.peak_speed[1], rel=6e-3)


def test_mission_does_not_depend_on_n_and_seeds_differ():
    a = random_missions(3, seed=5)
    b = random_missions(1, seed=5, start=2)
    assert a[2].model_dump() | {"name": ""} == b[0].model_dump() | {"name": ""}
    c = random_missions(3, seed=6)
    assert [m.model_dump()["target"] for m in a] != [m.model_dump()["target"] for m in c]


@pytest.mark.parametrize("bad, word", [
    ({"targets": (3, 1)}, "targets"), ({"payloads": (3, 3)}, "payloads"),
    ({"theta": (-0.2, 1.0)}, "theta"), ({"payload_mass": (-0.1, 0.2)}, "payload_mass"),
    ({"event_hold": (5.0, 15.0)}, "event_hold"), ({"controller": "pid"}, "controller"),
    ({"peak_speed": (0.0, 3.0)}, "peak_speed"), ({"bogus": 1}, "bogus"),
])
def test_bad_knobs_are_named(bad, word):
    with pytest.raises(InputError, match=word) as exc:
        MissionKnobs.make(**bad)
    assert "\n" not in str(exc.value)


def test_bad_counts():
    with pytest.raises(InputError, match="n = 0"):
        random_missions(0)
    with pytest.raises(InputError, match="seed"):
        random_missions(1, seed=-1)


def test_a_few_missions_fly_with_fbl():
    """Three default missions fly to the end with fbl (reachable, nothing diverges)."""
    for sc in random_missions(3, seed=11):
        res = simulate(sc)
        assert res.status == "completed", res.message
        assert res.summary()["joint_limits"]["within"]
