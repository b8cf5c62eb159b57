"""Servo motion (SSC-32 speed/time rules), serial line model, NMEA generation and parsing."""

from __future__ import annotations

import datetime as dt
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from quadmanip.errors import InputError
from quadmanip.links import line, ssc32
from quadmanip.links.ssc32 import GroupMove, ServoBank, ServoTarget

pynmeagps = pytest.importorskip("pynmeagps", reason="NMEA needs the [hw] extra (pynmeagps)")
from quadmanip.links import nmea  # noqa: E402


# ---------------------------------------------------------------- servo model
def bank_at(pulses: dict[int, int], t: float = 0.0) -> ServoBank:
    b = ServoBank()
    b.command(t, GroupMove(tuple(ServoTarget(c, p) for c, p in pulses.items())))
    return b


def test_first_move_is_immediate_and_plain_move_jumps():
    b = ServoBank()
    assert np.isnan(b.pulse_us(0.0)[3])
    assert b.command(1.0, GroupMove((ServoTarget(3, 1200, 100),), 5000)) == 0.0  # unknown start
    assert b.pulse_us(1.0)[3] == 1200
    assert b.command(2.0, GroupMove((ServoTarget(3, 1800),))) == 0.0  # neither S nor T
    assert b.pulse_us(2.0)[3] == 1800 and not b.moving(2.0)


def test_speed_sets_duration():
    # manual: "#5 P1600 S750" moves at 750 us/s; from 1000: 600 us / 750 us/s = 0.8 s
    b = bank_at({5: 1000})
    assert b.command(10.0, GroupMove((ServoTarget(5, 1600, 750),))) == pytest.approx(0.8)
    assert b.pulse_us(10.4)[5] == pytest.approx(1300)
    assert b.pulse_us(10.8)[5] == pytest.approx(1600) and b.moving(10.79) and not b.moving(10.8)


def test_group_move_manual_example_2_finishes_together():
    # SSC-32U guide example 2: "#5 P1600 #17 P750 S500 #2 P2250 T2000": at least 2 s, ch17
    # no faster than 500 us/s.  From 1500 everywhere ch17 needs 1.5 s -> the move takes 2 s;
    # from 2500 ch17 needs 3.5 s -> all three channels take 3.5 s.
    for start17, dur in ((1500, 2.0), (2500, 3.5)):
        b = bank_at({5: 1500, 17: start17, 2: 1500})
        cmd = ssc32.parse_command(b"#5 P1600 #17 P750 S500 #2 P2250 T2000")
        assert b.command(0.0, cmd) == pytest.approx(dur)
        half = b.pulse_us(dur / 2)
        assert half[5] == pytest.approx(1550) and half[2] == pytest.approx(1875)
        assert half[17] == pytest.approx((start17 + 750) / 2)
        end = b.pulse_us(dur)
        assert (end[5], end[17], end[2]) == (1600, 750, 2250)


@settings(max_examples=60, deadline=None)
@given(st.integers(500, 2500), st.integers(500, 2500), st.integers(1, 65535),
       st.floats(0, 1))
def test_move_monotone_and_on_time(p0, p1, t_ms, frac):
    b = bank_at({0: p0})
    d = b.command(0.0, GroupMove((ServoTarget(0, p1),), t_ms))
    assert d == pytest.approx(t_ms / 1000)
    x = b.pulse_us(frac * d)[0]
    assert min(p0, p1) - 1e-9 <= x <= max(p0, p1) + 1e-9
    assert b.pulse_us(d)[0] == p1


def test_move_interrupted_starts_from_current_position():
    b = bank_at({1: 1000})
    b.command(0.0, GroupMove((ServoTarget(1, 2000),), 1000))
    b.command(0.5, GroupMove((ServoTarget(1, 1000),), 1000))  # reverse half-way (at 1500)
    assert b.pulse_us(1.0)[1] == pytest.approx(1250)


def test_query_pulse_bytes_and_angle_map():
    b = bank_at({0: 1500, 1: 2500, 2: 500})
    assert b.query_bytes(0.0, (0, 1, 2, 3)) == bytes((150, 250, 50, 0))
    assert ssc32.QueryPulse.decode_reply(bytes((150, 250))).tolist() == [1500, 2500]
    assert ssc32.pulse_to_angle(2500) == pytest.approx(math.pi / 2)
    assert ssc32.pulse_to_angle(500) == pytest.approx(-math.pi / 2)
    assert ssc32.angle_to_pulse(ssc32.pulse_to_angle(1234.0)) == pytest.approx(1234.0)


# ---------------------------------------------------------------- line model
def test_wire_time_arithmetic():
    # 8N1: 10 bits a byte; the 24-byte MSP_RAW_IMU reply at 115200 baud > 1.8 ms period
    assert line.wire_time(24, 115200) == pytest.approx(2.0833e-3, rel=1e-4)
    assert line.wire_time(24, 115200) > 1.8e-3
    assert line.wire_time(30, line.DEFAULT_BAUD) == pytest.approx(0.3e-3)


def test_line_schedule_serialises_messages():
    ln = line.Line(line.LineSpec(baud=100_000, latency=0.001), rng=np.random.default_rng(0))
    assert ln.schedule(10, 0.0) == pytest.approx(0.002)  # 1 ms latency + 10 x 100 us
    assert ln.schedule(10, 0.0) == pytest.approx(0.003)  # waits for the line
    assert ln.schedule(10, 1.0) == pytest.approx(1.002)


def test_line_fault_rates_and_seeding():
    spec = line.LineSpec(byte_error_rate=0.01, drop_rate=0.02)
    data = bytes(200_000)
    a = line.Line(spec, rng=np.random.default_rng(5))
    out = a.corrupt(data)
    n = len(data)
    # binomial bounds (5 sigma)
    assert abs(a.stats.dropped_bytes - 0.02 * n) < 5 * math.sqrt(0.02 * n)
    assert len(out) == n - a.stats.dropped_bytes
    flipped = sum(1 for b in out if b)
    assert flipped == a.stats.corrupted_bytes
    assert abs(flipped - 0.01 * 0.98 * n) < 5 * math.sqrt(0.01 * n)
    assert all(bin(b).count("1") == 1 for b in out if b)  # one bit per bad byte
    b = line.Line(spec, rng=np.random.default_rng(5))
    assert b.corrupt(data) == out
    clean = line.Line(line.LineSpec(), rng=np.random.default_rng(5))
    assert clean.corrupt(data) == data


def test_line_spec_rejects():
    with pytest.raises(ValueError, match="baud"):
        line.LineSpec(baud=10)
    with pytest.raises(InputError, match="rng"):
        line.Line(rng=1)


# ---------------------------------------------------------------- NMEA
T0 = dt.datetime(2013, 6, 1, 12, 0, 0, tzinfo=dt.UTC)


@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(-500, 500), min_size=3, max_size=3),
       st.lists(st.floats(-20, 20), min_size=2, max_size=2))
def test_nmea_fix_round_trip_through_pynmeagps(pos, vel):
    raw = nmea.encode_fix(nmea.GpsFix(T0, np.array(pos), np.array(vel)))
    lines = raw.split(b"\r\n")[:-1]
    msgs = [pynmeagps.NMEAReader.parse(s + b"\r\n", validate=pynmeagps.VALCKSUM) for s in lines]
    assert [m.msgID for m in msgs] == ["GGA", "RMC", "VTG"]
    # pynmeagps writes 5 decimals of arc-minutes: 1.85 cm north, 1.6 cm east at 31 deg
    np.testing.assert_allclose(nmea.fix_from_gga(msgs[0]), pos, atol=0.02)
    # speed with 3 decimals of a knot (0.26 mm/s), course to 0.01 deg
    tol = 1e-3 + 2e-4 * math.hypot(*vel)
    np.testing.assert_allclose(nmea.velocity_from_rmc(msgs[1]), vel, atol=tol)
    np.testing.assert_allclose(nmea.velocity_from_vtg(msgs[2]), vel, atol=tol)
    assert msgs[1].date == T0.date() and msgs[0].time == T0.time().replace(tzinfo=None)


def test_geo_origin_scale():
    o = nmea.GeoOrigin(lat_deg=0.0, lon_deg=0.0)
    lat, lon, _ = o.to_geodetic(np.array([0.0, 1852.0 * 60, 0.0]))  # 60 NM north
    assert lat == pytest.approx(1.0, rel=0.01)  # one nautical mile ~ one arc-minute
    o = nmea.GeoOrigin()
    p = np.array([123.0, -45.0, 6.0])
    np.testing.assert_allclose(o.to_enu(*o.to_geodetic(p)), p, atol=1e-9)
    with pytest.raises(InputError, match="latitude"):
        nmea.GeoOrigin(lat_deg=95.0)


def test_nmea_decoder_rejects_bad_checksum_and_no_checksum():
    good = nmea.encode_fix(nmea.GpsFix(T0, np.zeros(3), np.zeros(2))).split(b"\r\n")[0] + b"\r\n"
    bad = good.replace(b"*", b"*0")[:-5] + b"00\r\n"
    dec = nmea.NmeaDecoder()
    got = dec.feed(b"noise$GPGGA,1,2\r\n" + bad + good + b"$GPGG")
    assert len(got) == 1 and got[0].msgID == "GGA"
    assert dec.stats.checksum_errors == 1 and dec.pending == 5
