"""Codecs against the protocol documents: checksums, MSP v1/v2, telemetry, SSC-32 syntax.

Independent references: the checksums are recomputed here bit by bit from the
documents' own definitions (not with quadmanip.links.checksums), and frames are
compared with byte strings printed in the documents.
"""

from __future__ import annotations

import math
import struct

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from quadmanip.errors import InputError
from quadmanip.links import checksums as ck
from quadmanip.links import msp, ssc32, telemetry
from quadmanip.links.msp import MspDecoder, MspFrame, MultiWiiUnits

DEG = math.pi / 180


# ---------------------------------------------------------------- independent checksums
def xor_ref(data: bytes) -> int:
    c = 0
    for b in data:
        c ^= b
    return c


def crc8_dvb_s2_ref(data: bytes) -> int:
    """Bitwise, as the C snippet of the iNav wiki "MSP V2" page (poly 0xD5, init 0)."""
    crc = 0
    for a in data:
        crc ^= a
        for _ in range(8):
            crc = ((crc << 1) ^ 0xD5) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
    return crc


def frame_valid(raw: bytes) -> bool:
    """Checksum of an encoded MSP frame, recomputed independently."""
    if raw[1:2] == b"M":
        return xor_ref(raw[3:-1]) == raw[-1]
    return crc8_dvb_s2_ref(raw[3:-1]) == raw[-1]


def test_checksum_check_values():
    # CRC catalogue check values over b"123456789" (Greg Cook's catalogue of parametrised
    # CRC algorithms: CRC-8/DVB-S2 check = 0xBC, CRC-16/IBM-3740 a.k.a. CCITT-FALSE = 0x29B1)
    assert ck.crc8_dvb_s2(b"123456789") == 0xBC == crc8_dvb_s2_ref(b"123456789")
    assert ck.crc16_ccitt(b"123456789") == 0x29B1
    assert ck.xor8(b"\x12\x66" + bytes(range(18))) == xor_ref(b"\x12\x66" + bytes(range(18)))


@given(st.binary(max_size=300))
def test_crc8_table_matches_bitwise(data):
    assert ck.crc8_dvb_s2(data) == crc8_dvb_s2_ref(data)


# ---------------------------------------------------------------- MSP document examples
# iNav wiki "MSP V2" (github.com/iNavFlight/inav/wiki/MSP-V2), "Sample Message":
# MSP_IDENT as MSP V2 (function id: 100, payload size: 0) = 24 58 3c 00 64 00 00 00 8f
IDENT_V2 = bytes.fromhex("24583c00640000008f")
# ... "Embedded example": function 0x4242, flag 0xa5, 18-byte payload "Hello flying world"
HELLO_V2 = bytes.fromhex("24583ea542421200" "48656c6c6f20666c79696e6720776f726c64" "82")
# ... and the same embedded in a V1 frame (command 255), XOR checksum 0xe1
HELLO_V1 = bytes.fromhex("244d3e18ffa542421200" "48656c6c6f20666c79696e6720776f726c64" "82e1")


def test_msp_v2_document_examples():
    assert msp.encode_v2(msp.MSP_IDENT) == IDENT_V2
    assert msp.encode_v2(0x4242, b"Hello flying world", ">", flag=0xA5) == HELLO_V2
    (f,) = MspDecoder().feed(HELLO_V2)
    assert (f.cmd, f.flag, f.payload, f.direction, f.version) == (
        0x4242, 0xA5, b"Hello flying world", ">", 2)


def test_msp_v2_in_v1_document_example():
    (f,) = MspDecoder().feed(HELLO_V1)
    assert f.version == 1 and f.cmd == 255
    inner = msp.unwrap_v2_in_v1(f)
    assert inner is not None and inner.cmd == 0x4242 and inner.payload == b"Hello flying world"
    assert msp.encode_v1(255, HELLO_V2[3:], ">") == HELLO_V1


def test_msp_v1_request_bytes():
    # MultiWii Protocol.cpp: '$','M','<', size, cmd, payload, XOR(size, cmd, payload);
    # an empty MSP_RAW_IMU (102 = 0x66) request is therefore $M< 00 66 66
    assert msp.encode_v1(msp.MSP_RAW_IMU) == b"$M<\x00\x66\x66"
    assert msp.RawImu.request().encode() == b"$M<\x00\x66\x66"
    # an empty MSP_SET_MOTOR acknowledgement (headSerialReply(0)): $M> 00 d6 d6
    assert msp.encode_v1(msp.MSP_SET_MOTOR, b"", ">") == b"$M>\x00\xd6\xd6"


def test_msp_encode_rejects():
    with pytest.raises(InputError, match="cmd=300"):
        msp.encode_v1(300)
    with pytest.raises(InputError, match="direction"):
        msp.encode_v1(100, b"", "?")
    with pytest.raises(InputError, match="254"):
        msp.encode_v1(100, bytes(255))


# ---------------------------------------------------------------- MSP round trips
frames = st.builds(
    MspFrame,
    cmd=st.integers(0, 255),
    payload=st.binary(max_size=60),
    direction=st.sampled_from("<>!"),
    version=st.sampled_from([1, 2]),
).filter(lambda f: msp._size_ok(f.cmd, f.direction, len(f.payload)))


@settings(max_examples=150, deadline=None)
@given(st.lists(frames, max_size=8), st.integers(1, 40))
def test_msp_stream_round_trip(fs, chunk):
    raw = b"".join(f.encode() for f in fs)
    dec = MspDecoder()
    got = []
    for i in range(0, len(raw), chunk):
        got += dec.feed(raw[i:i + chunk])
    assert got == fs
    assert dec.stats.dropped_bytes == 0 and dec.pending == 0


@settings(max_examples=150, deadline=None)
@given(st.binary(max_size=400))
def test_msp_garbage_never_raises_and_frames_are_valid(data):
    dec = MspDecoder()
    got = dec.feed(data)
    for f in got:
        assert frame_valid(f.encode())
    # every byte is accounted for: in a frame, dropped, or still waiting
    assert dec.stats.dropped_bytes + dec.pending + sum(len(f.encode()) for f in got) == len(data)


@settings(max_examples=100, deadline=None)
@given(st.lists(frames, min_size=1, max_size=6),
       st.lists(st.binary(max_size=30).map(lambda b: b.replace(b"$", b"")),
                min_size=7, max_size=7))
def test_msp_garbage_between_frames_recovered(fs, junk):
    raw = junk[0] + b"".join(f.encode() + j for f, j in zip(fs, junk[1:], strict=False))
    dec = MspDecoder()
    assert dec.feed(raw) == fs
    assert dec.stats.dropped_bytes == sum(len(j) for j in junk[:len(fs) + 1])


# ---------------------------------------------------------------- payload codecs (SI edge)
U = MultiWiiUnits()
finite = st.floats(-1e3, 1e3, allow_nan=False)


@given(st.lists(st.floats(-70, 70), min_size=3, max_size=3),
       st.lists(st.floats(-30, 30), min_size=3, max_size=3),
       st.lists(st.floats(-1e-4, 1e-4), min_size=3, max_size=3))
def test_raw_imu_round_trip_within_half_count(acc, gyro, mag):
    m = msp.RawImu(np.array(acc), np.array(gyro), np.array(mag))
    back = msp.RawImu.from_payload(m.to_payload(U), U)
    assert np.all(np.abs(back.accel_b - acc) <= 0.5 * U.gravity / U.acc_1g + 1e-12)
    assert np.all(np.abs(back.gyro_b - gyro) <= 0.5 * U.gyro_lsb + 1e-12)
    assert np.all(np.abs(back.mag_b - mag) <= 0.5 * U.mag_lsb + 1e-15)


def test_raw_imu_units_documented():
    # 1 g on z -> ACC_1G = 255 counts; 14.375/4 counts per deg/s; 1090 counts per gauss
    m = msp.RawImu(np.array([0, 0, 9.80665]), np.array([DEG * 100, 0, 0]),
                   np.array([0, 1e-4, 0]))
    raw = struct.unpack("<9h", m.to_payload(U))
    assert raw == (0, 0, 255, round(100 * 14.375 / 4), 0, 0, 0, 1090, 0)
    sat = struct.unpack("<9h", msp.RawImu(np.full(3, 1e9), np.full(3, -1e9),
                                          np.zeros(3)).to_payload(U))
    assert sat[:6] == (32767,) * 3 + (-32768,) * 3


@given(st.floats(-math.pi, math.pi), st.floats(-1.5, 1.5), st.floats(-math.pi, math.pi))
def test_attitude_round_trip(roll, pitch, heading):
    a = msp.Attitude.from_payload(msp.Attitude(roll, pitch, heading).to_payload())
    d = lambda x, y: abs((x - y + math.pi) % (2 * math.pi) - math.pi)  # noqa: E731
    assert d(a.roll, roll) <= 0.05 * DEG + 1e-9 and d(a.pitch, pitch) <= 0.05 * DEG + 1e-9
    assert d(a.heading, heading) <= 0.5 * DEG + 1e-9


def test_attitude_altitude_raw_units():
    # MultiWii: angle[] in 0.1 deg, heading in deg; EstAlt in cm (int32), vario cm/s
    assert struct.unpack("<3h", msp.Attitude(10 * DEG, -5.5 * DEG, 90 * DEG).to_payload()) == (
        100, -55, 90)
    assert struct.unpack("<ih", msp.Altitude(12.345, -0.5).to_payload()) == (1234, -50)
    assert msp.Altitude.from_payload(struct.pack("<i", 250)).altitude == 2.5  # pre-r1172


@given(st.floats(0, 0.065), st.integers(0, 65535), st.integers(0, 31))
def test_status_round_trip(cycle, errs, sensors):
    s = msp.Status.from_payload(msp.Status(cycle, errs, sensors, 1, 2).to_payload())
    assert abs(s.cycle_time - cycle) <= 0.5e-6 and (s.i2c_errors, s.sensors) == (errs, sensors)


@given(st.lists(st.integers(0, 65535), min_size=8, max_size=8))
def test_pulse_messages_round_trip(p):
    for cls in (msp.Motors, msp.SetMotor, msp.Rc, msp.SetRawRc):
        m = cls(tuple(p))
        f = m.frame()
        (g,) = MspDecoder().feed(f.encode())
        assert msp.decode_message(g) == m


def test_pulse_message_rejects():
    with pytest.raises(InputError, match="SetMotor: 3 values"):
        msp.SetMotor((1000, 1000, 1000)).to_payload()
    with pytest.raises(InputError, match="70000"):
        msp.Rc((70000, 1, 1, 1)).to_payload()


# ---------------------------------------------------------------- telemetry
samples = st.builds(
    telemetry.StateSample,
    t=st.floats(0, 1e6),
    q=st.lists(st.floats(-100, 100), min_size=8, max_size=8).map(np.array),
    v=st.lists(st.floats(-100, 100), min_size=8, max_size=8).map(np.array),
    pwm_us=st.lists(st.integers(0, 65535), min_size=4, max_size=4).map(tuple),
    servo_us=st.lists(st.integers(0, 65535), min_size=2, max_size=2).map(tuple),
)


@settings(max_examples=60, deadline=None)
@given(st.lists(samples, max_size=5), st.integers(0, 65535))
def test_telemetry_round_trip(ss, seq0):
    raw = b"".join(telemetry.encode_frame(seq0 + i, telemetry.T_STATE, s.to_payload())
                   for i, s in enumerate(ss))
    dec = telemetry.TelemetryDecoder()
    got = dec.feed(raw)
    assert [f.seq for f in got] == [(seq0 + i) & 0xFFFF for i in range(len(ss))]
    for f, s in zip(got, ss, strict=True):
        b = telemetry.StateSample.from_payload(f.payload)
        assert b.t == s.t and b.pwm_us == s.pwm_us
        np.testing.assert_allclose(b.q, s.q, rtol=1e-6, atol=1e-5)  # float32 on the wire
    assert dec.stats.lost_frames == 0


def test_telemetry_layout_and_lost_frames():
    raw = telemetry.encode_frame(7, 1, b"abc")
    # sync a5 5a, version 1, seq 7 (u16 LE), type 1, length 3, payload, CRC-16 LE
    assert raw[:8] == bytes.fromhex("a55a010700010300") and raw[8:11] == b"abc"
    assert struct.unpack("<H", raw[11:])[0] == ck.crc16_ccitt(raw[2:11])
    dec = telemetry.TelemetryDecoder()
    dec.feed(raw + telemetry.encode_frame(10, 1, b"") + telemetry.encode_frame(11, 1, b""))
    assert dec.stats.lost_frames == 2 and dec.stats.frames == 3


# ---------------------------------------------------------------- SSC-32 syntax
def test_ssc32_manual_examples_parse():
    # SSC-32U user guide, "Multiple servo command", examples 1 and 2
    m1 = ssc32.parse_command(b"#5 P1600 #10 P750 T2500")
    assert m1 == ssc32.GroupMove((ssc32.ServoTarget(5, 1600), ssc32.ServoTarget(10, 750)), 2500)
    m2 = ssc32.parse_command(b"#5 P1600 #17 P750 S500 #2 P2250 T2000")
    assert [t.speed_us_s for t in m2.targets] == [None, 500, None] and m2.time_ms == 2000
    assert ssc32.parse_command(b"#5P1600S750") == ssc32.GroupMove(
        (ssc32.ServoTarget(5, 1600, 750),))
    assert ssc32.parse_command(b"q") == ssc32.QueryMovement()
    assert ssc32.parse_command(b"QP 0 QP 5") == ssc32.QueryPulse((0, 5))


@pytest.mark.parametrize("bad", [b"#5", b"#40P1500", b"#1P3000", b"P1500", b"#1P1500T9#2P900",
                                 b"#1P1500 QP1", b"#1P1500X", b"QP", b"#1P1500T70000"])
def test_ssc32_parse_rejects(bad):
    with pytest.raises(InputError):
        ssc32.parse_command(bad)


moves = st.builds(
    ssc32.GroupMove,
    targets=st.lists(st.builds(ssc32.ServoTarget, st.integers(0, 31), st.integers(500, 2500),
                               st.none() | st.integers(1, 65535)),
                     min_size=1, max_size=5, unique_by=lambda t: t.channel).map(tuple),
    time_ms=st.none() | st.integers(0, 65535),
)


@given(st.lists(moves | st.just(ssc32.QueryMovement())
                | st.builds(ssc32.QueryPulse, st.lists(st.integers(0, 31), min_size=1,
                                                       max_size=4).map(tuple)), max_size=6),
       st.binary(max_size=20))
def test_ssc32_stream_round_trip_after_garbage(cmds, junk):
    dec = ssc32.Ssc32Decoder()
    # garbage ends at the first CR: the decoder drops that line (or it is empty)
    got = dec.feed(junk + b"\r" + b"".join(c.encode() for c in cmds))
    assert got[-len(cmds):] == cmds if cmds else True
    assert len(got) - len(cmds) <= junk.count(b"\r") + 1


def test_ssc32_escape_cancels_and_overlong_line_dropped():
    dec = ssc32.Ssc32Decoder()
    assert dec.feed(b"#1P900\x1b#2P1200\r") == [ssc32.GroupMove((ssc32.ServoTarget(2, 1200),))]
    assert dec.feed(b"#" * 2000 + b"\rQ\r") == [ssc32.QueryMovement()]
    assert dec.stats.header_errors == 1


# ---------------------------------------------------------------- every decoder on garbage
@settings(max_examples=120, deadline=None)
@given(st.binary(max_size=600), st.sampled_from(["ssc32", "nmea", "telemetry", "msp"]))
def test_every_decoder_survives_garbage(data, name):
    pytest.importorskip("pynmeagps")
    from quadmanip.links import DECODERS

    dec = DECODERS[name]()
    got = dec.feed(data) + dec.feed(data[::-1])
    assert dec.stats.bytes_in == 2 * len(data)
    if name == "telemetry":
        for f in got:  # re-encoding a returned frame reproduces a CRC-valid frame
            raw = telemetry.encode_frame(f.seq, f.type, f.payload)
            assert ck.crc16_ccitt(raw[2:-2]) == struct.unpack("<H", raw[-2:])[0]


def test_registered_decoders_implement_the_protocol():
    pytest.importorskip("pynmeagps")
    from quadmanip.links import DECODERS, StreamDecoder

    for name, cls in DECODERS.items():
        dec = cls()
        assert isinstance(dec, StreamDecoder), name
        assert dec.feed(b"") == [] and dec.stats.bytes_in == 0


def test_msp_known_only_does_not_wait_on_a_corrupted_command():
    """A reply whose command byte was hit by a line error claims a long unknown payload:
    the general decoder waits for it (and the replies behind it); a master's decoder
    with ``known_only`` drops the header at once and returns the next reply."""
    from quadmanip.links.msp import MSP_RAW_IMU, MspDecoder, MspFrame

    good = MspFrame(MSP_RAW_IMU, bytes(range(18)), ">", 1).encode()
    bad = bytearray(good)
    bad[3], bad[4] = 200, 0x7B  # size 200 for an unknown command 123
    stream = bytes(bad[:5]) + good
    assert MspDecoder(directions=">!").feed(stream) == []  # waits for 200 bytes
    out = MspDecoder(directions=">!", known_only=True).feed(stream)
    assert [f.cmd for f in out] == [MSP_RAW_IMU] and out[0].payload == bytes(range(18))
    err = MspFrame(MSP_RAW_IMU, b"\x01", "!", 1).encode()  # an error with a payload
    assert MspDecoder(directions=">!", known_only=True).feed(err + good)[0].direction == ">"
