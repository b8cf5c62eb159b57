"""Every inter-stage signal is declared once in quadmanip.signals: no two fields overlap,
the sizes chain, and the prefixes are unique across the package."""

from __future__ import annotations

import pytest

from quadmanip import signals
from quadmanip.signals import LAYOUTS, STATUS, STATUS_TEXT, chain


@pytest.mark.parametrize("layout", LAYOUTS, ids=[lay.name for lay in LAYOUTS])
def test_fields_do_not_overlap_and_fill_the_signal(layout):
    covered = [0] * layout.size
    for f in layout.fields:
        for i in range(layout.slice(f).start, layout.slice(f).stop):
            covered[i] += 1
    assert covered == [1] * layout.size, layout.name


def test_chain_rejects_a_field_declared_twice():
    with pytest.raises(ValueError, match="twice"):
        chain("bad", [("a", 1), ("a", 2)])


def test_every_status_has_a_text():
    assert sorted(STATUS_TEXT) == list(range(STATUS.size))


def test_module_constants_are_the_layouts_offsets():
    assert signals.M_OMEGA == signals.MEASUREMENT.offset("omega")
    assert signals.REF_ATT_ACC + signals.NRA == signals.REF_SIZE
    assert signals.C_THETA_D + 1 == signals.C_SIZE
    assert len(signals.C_NAMES) == signals.C_SIZE
