"""Random missions the FMRLC once lost, flown again (issue 11)."""

from __future__ import annotations

import pytest

from quadmanip.control.tuning import judge
from quadmanip.sim import Scenario, simulate
from quadmanip.sim.missions import random_missions


def _attitude_prior(prior: float) -> dict:
    from quadmanip.control.fmrlc import PROJECT_FMRLC_LOOPS as loops

    return {n: loops[n].model_dump() | {"prior": prior} for n in ("phi", "theta")}


def _fly(seed: int, index: int, gains: dict) -> object:
    m = random_missions(1, seed, start=index)[0]
    data = m.model_dump() | {"controller": "fmrlc", "gains": gains}
    return judge(simulate(Scenario.model_validate(data)))


@pytest.mark.parametrize("hover_prior", [True, False])
def test_mission_1000_10_descent_with_payload(hover_prior):
    """Mission 1000/10: a 12 m descent carrying 234 g.  With the Z rules starting at zero
    thrust the descent lag (10 cm) moves the Z error onto never-learned rules: the thrust
    falls 14 -> 6 N in 80 ms, then rebounds to 24 N, the jolt throws joint 1 off by 0.8 rad
    and the vehicle is lost (the attitude rules empty too, as before the PD prior, which
    alone also rides it through).  With the hover prior (the default) it holds within
    2 cm."""
    gains = {"hover_prior": hover_prior} | ({} if hover_prior else _attitude_prior(0.0))
    s = _fly(1000, 10, gains)
    if hover_prior:
        assert s.status == "completed" and not s.lost, s.message
        assert s.worst_pos < 0.02 and s.worst_rot < 0.02, s
    else:  # the mechanism is still what the test says (a test that can fail)
        assert s.lost


@pytest.mark.parametrize("prior", [1.0, 0.0])
def test_mission_2000_127_fast_move_braking(prior):
    """Mission 2000/127: a 7.3 m first move in 4.7 s.  At arrival the X/Y loop asks for
    the tilt limit to brake; with an empty attitude rule base the saturated corner's rules
    were never learned and give no torque (the vehicle rolls at 0.2 rad/s and overshoots
    1.2 m).  With the PD prior of the phi/theta rule bases (default) it holds within 2 cm."""
    s = _fly(2000, 127, _attitude_prior(prior))
    if prior:
        assert s.status == "completed" and not s.lost, s.message
        assert s.worst_pos < 0.02 and s.worst_rot < 0.02, s
    else:
        assert s.lost
