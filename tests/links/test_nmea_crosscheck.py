"""GPS fixes through a noisy line: NMEA's XOR checksum lets a sentence with two bit
errors in the same bit position pass, and :class:`FixAssembler`'s cross-checks (the
RMC's position against the GGA's, the VTG's velocity against the RMC's) keep such
sentences out of the estimator (measured with 20,000 bursts in the class docstring)."""

from __future__ import annotations

import datetime as dt
import functools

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


@functools.cache  # the three tests below share two runs (~2 s each)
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
            # a fix from an RMC has no altitude, a VTG alone no position
            e_pos = float(np.nanmax(np.abs(fx[:3] - pos), initial=0.0))
            e_vel = float(np.abs(fx[3:] - vel).max()) if np.isfinite(fx[3:]).all() else 0.0
            if e_pos > 0.05 or e_vel > 0.05:  # the encoding's own rounding is < 0.02
                wrong.append((e_pos, e_vel))
    return got, wrong


def test_cross_checked_fixes_keep_corrupted_sentences_out():
    got, wrong = _fly(True, 3000)
    assert got > 500  # about a quarter of the epochs survive 1 % byte errors whole
    assert all(p <= 0.2 and v <= 0.2 for p, v in wrong), wrong


def test_without_the_rmc_check_wrong_fixes_get_through():
    """What the check is for: unconfirmed GGAs (RMC lost) carry wrong digits."""
    got, wrong = _fly(False, 3000)
    assert got > 1000
    assert any(p > 0.5 for p, _ in wrong), wrong


def _sentences(k: int, pos, vel):
    origin = GeoOrigin()
    burst = encode_fix(GpsFix(dt.datetime(2026, 1, 1, 12, 0, k), np.asarray(pos, float),
                              np.asarray(vel, float)), origin)
    return list(NmeaDecoder().feed(burst))


def test_an_epoch_that_lost_its_gga_or_its_gga_and_rmc_still_gives_a_fix():
    """GGA lost: the RMC opens the epoch (position without altitude, Z NaN), the VTG
    closes it; GGA and RMC lost: the VTG alone is a velocity-only fix (X, Y, Z NaN).
    With ``require_rmc`` neither is handed out."""
    gga, rmc, vtg = _sentences(0, [3.0, -4.0, 7.0], [1.0, -0.5])
    for strict in (False, True):
        asm = FixAssembler(GeoOrigin(), require_rmc=strict)
        assert asm.feed(rmc, 0.0) is None
        fx = asm.feed(vtg, 0.05)
        if strict:
            assert fx is None and asm.rejected == 1
        else:
            np.testing.assert_allclose(fx[:2], [3.0, -4.0], atol=0.02)
            assert np.isnan(fx[2])
            np.testing.assert_allclose(fx[3:], [1.0, -0.5], atol=0.01)
            assert asm.from_rmc == 1
        v_only = asm.feed(vtg, 1.05)
        if strict:
            assert v_only is None
        else:
            assert np.all(np.isnan(v_only[:3]))
            np.testing.assert_allclose(v_only[3:], [1.0, -0.5], atol=0.01)
            assert (asm.fixes, asm.without_position) == (2, 1)
    # the next epoch's RMC closes an epoch whose VTG was lost, then opens its own
    gga2, rmc2, vtg2 = _sentences(1, [5.0, 0.0, 7.0], [0.0, 0.0])
    asm = FixAssembler(GeoOrigin())
    assert asm.feed(gga, 0.0) is None and asm.feed(rmc, 0.02) is None
    first = asm.feed(rmc2, 1.0)
    np.testing.assert_allclose(first, [3.0, -4.0, 7.0, 1.0, -0.5], atol=0.02)
    second = asm.feed(vtg2, 1.05)
    np.testing.assert_allclose(second[:2], [5.0, 0.0], atol=0.02)


def test_fixes_per_epoch_at_one_percent_byte_errors():
    """Every sentence counts: GGA or RMC gives a position in ~3 epochs of 4 (GGA alone:
    ~1 in 2), RMC or VTG a velocity in ~6 of 7; require_rmc keeps ~1 in 4."""
    n = 3000
    got, _ = _fly(False, n)
    strict, _ = _fly(True, n)
    assert 0.80 * n < got  # positions (~0.73 n) + velocity-only fixes (~0.11 n)
    assert 0.18 * n < strict < 0.32 * n
