"""Random missions the FMRLC once lost, flown again (issue 11)."""

from __future__ import annotations

import pytest

from quadmanip.control.tuning import judge
from quadmanip.sim import Scenario, simulate
from quadmanip.sim.missions import random_missions


def _fly(seed: int, index: int, gains: dict) -> object:
    m = random_missions(1, seed, start=index)[0]
    data = m.model_dump() | {"controller": "fmrlc", "gains": gains}
    return judge(simulate(Scenario.model_validate(data)))


@pytest.mark.parametrize("hover_prior", [True, False])
def test_mission_1000_10_descent_with_payload(hover_prior):
    """Mission 1000/10: a 12 m descent carrying 234 g.  With the Z rules starting at zero
    thrust the descent lag (10 cm) moves the Z error onto never-learned rules: the thrust
    falls 14 -> 6 N in 80 ms, then rebounds to 24 N, the jolt throws joint 1 off by 0.8 rad
    and the vehicle is lost.  With the hover prior (the default) it holds within 2 cm."""
    s = _fly(1000, 10, {"hover_prior": hover_prior})
    if hover_prior:
        assert s.status == "completed" and not s.lost, s.message
        assert s.worst_pos < 0.02 and s.worst_rot < 0.02, s
    else:  # the mechanism is still what the test says (a test that can fail)
        assert s.lost
