"""GPS fixes through a noisy line: NMEA's XOR checksum lets a sentence with two bit
errors in the same bit position pass, and :class:`FixAssembler`'s cross-checks (the
RMC's position against the GGA's, the VTG's velocity against the RMC's) keep such
sentences out of the estimator (measured with 20,000 bursts in the class docstring)."""

from __future__ import annotations

import datetime as dt

import numpy as np
import pytest

pytest.importorskip("pynmeagps")

from quadmanip.links.line import Line, LineSpec  # noqa: E402
from quadmanip.links.nmea import (  # noqa: E402
    FixAssembler,
    GeoOrigin,
    GpsFix,
    NmeaDecoder,
    encode_fix,
)


def _fly(require_rmc: bool, n: int = 3000) -> tuple[int, list[tuple[float, float]]]:
    """Fixes handed out and (position, velocity) errors of the wrong ones, for ``n``
    bursts of random fixes through a 9600-baud line with 1 % byte errors."""
    rng = np.random.default_rng(0)
    line = Line(LineSpec(baud=9600, byte_error_rate=0.01), rng=np.random.default_rng(1))
    origin = GeoOrigin()
    dec, asm = NmeaDecoder(), FixAssembler(origin, require_rmc=require_rmc)
    t0 = dt.datetime(2026, 1, 1, 12, 0, 0)
    got, wrong = 0, []
    for k in range(n):
        pos, vel = rng.uniform(-30, 30, 3), rng.uniform(-3, 3, 2)
        burst = line.corrupt(encode_fix(GpsFix(t0 + dt.timedelta(seconds=k), pos, vel),
                                        origin))
        for fx in [asm.feed(m, float(k)) for m in dec.feed(burst)] + [asm.poll(k + 0.5)]:
            if fx is None:
                continue
            got += 1
            e_pos = float(np.abs(fx[:3] - pos).max())
            e_vel = float(np.abs(fx[3:] - vel).max()) if np.isfinite(fx[3:]).all() else 0.0
            if e_pos > 0.05 or e_vel > 0.05:  # the encoding's own rounding is < 0.02
                wrong.append((e_pos, e_vel))
    return got, wrong


def test_cross_checked_fixes_keep_corrupted_sentences_out():
    got, wrong = _fly(require_rmc=True)
    assert got > 500  # about a quarter of the epochs survive 1 % byte errors whole
    assert all(p <= 0.2 and v <= 0.2 for p, v in wrong), wrong


def test_without_the_rmc_check_wrong_fixes_get_through():
    """What the check is for: unconfirmed GGAs (RMC lost) carry wrong digits."""
    got, wrong = _fly(require_rmc=False)
    assert got > 1000
    assert any(p > 0.5 for p, _ in wrong), wrong
