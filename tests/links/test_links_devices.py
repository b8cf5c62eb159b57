"""Virtual devices on pseudo-terminals, read by INDEPENDENT clients.

The clients here are a few lines of raw pyserial: request bytes written out by
hand, replies unpacked with ``struct`` and checked with a hand-written XOR, NMEA
read with ``readline`` and parsed by pynmeagps -- none of quadmanip.links's
decoders or encoders.  Expected sensor values are computed here from the state
with scipy's rotations and the documented raw scales (ITG3205 14.375 LSB/(deg/s)
shifted right by 2; BMA180 ACC_1G = 255; HMC5883L 1090 LSB/Gauss), and compared
with what the board's sensor models produced.
"""

from __future__ import annotations

import math
import struct
import sys
import time

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

serial = pytest.importorskip("serial", reason="the device tests need pyserial ([hw] extra)")
pynmeagps = pytest.importorskip("pynmeagps", reason="the GPS device needs pynmeagps ([hw] extra)")
if not sys.platform.startswith(("linux", "darwin")):
    pytest.skip("pseudo-terminals are POSIX only", allow_module_level=True)

from quadmanip.links.devices import GpsDevice, MultiWiiBoard, Ssc32Device  # noqa: E402
from quadmanip.links.line import LineSpec  # noqa: E402
from quadmanip.links.msp import MspDecoder, RawImu  # noqa: E402
from quadmanip.links.plant import StaticPlant  # noqa: E402
from quadmanip.sensors import GpsSpec, SensorSuite  # noqa: E402
from quadmanip.state import IPHI, IPSI, ITHETA, IX, IY, IZ, NQ, NV  # noqa: E402

# generous: the first request compiles/loads the sensor kernels (numba cache)
TIMEOUT = 20.0
DEG = math.pi / 180


def xor(b: bytes) -> int:
    c = 0
    for x in b:
        c ^= x
    return c


def read_exact(port, n: int) -> bytes:
    out = b""
    deadline = time.monotonic() + TIMEOUT
    while len(out) < n and time.monotonic() < deadline:
        out += port.read(n - len(out))
    return out


@pytest.fixture
def tilted_plant():
    q = np.zeros(NQ)
    q[IX], q[IY], q[IZ] = 3.0, -2.0, 1.5
    q[IPHI], q[ITHETA], q[IPSI] = 0.2, -0.1, 0.7
    v = np.zeros(NV)
    v[IPHI:IPSI + 1] = (0.5, -0.3, 1.2)  # body rates [rad/s]
    v[IX], v[IY], v[IZ] = 1.0, 2.0, -0.4
    return StaticPlant(q, v)


def test_raw_imu_read_by_plain_pyserial(tilted_plant):
    suite = SensorSuite().noiseless()
    with MultiWiiBoard(tilted_plant, rng=np.random.default_rng(1), suite=suite) as board, \
            serial.Serial(board.path, 115200, timeout=1.0) as port:
        port.write(b"$M<\x00\x66\x66")  # MSP v1 request MSP_RAW_IMU (102 = 0x66)
        reply = read_exact(port, 24)
    assert reply[:5] == b"$M>\x12\x66" and len(reply) == 24
    assert xor(reply[3:23]) == reply[23]
    raw = np.array(struct.unpack("<9h", reply[5:23]), dtype=float)

    q, v = tilted_plant.truth().q, tilted_plant.truth().v
    R_ib = Rotation.from_euler("ZYX", [q[IPSI], q[ITHETA], q[IPHI]]).as_matrix()
    f_b = R_ib.T @ np.array([0.0, 0.0, 9.80665])  # hovering still: specific force = -g
    m_b = R_ib.T @ np.array(suite.mag.field_enu)
    expect = np.concatenate([np.round(f_b / 9.80665 * 255),
                             np.round(np.degrees(v[IPHI:IPSI + 1]) * 14.375 / 4),
                             np.round(m_b / 1e-4 * 1090)])
    np.testing.assert_array_equal(raw, expect)
    # ... and the board sent what its sensor models produced
    model = board.last_imu
    np.testing.assert_array_equal(raw[:3], np.round(model.accel_b / 9.80665 * 255))
    np.testing.assert_array_equal(raw[3:6], np.round(model.gyro_b / (4 / 14.375 * DEG)))


def test_noisy_imu_is_the_models_reading_and_attitude_v2(tilted_plant):
    with MultiWiiBoard(tilted_plant, rng=np.random.default_rng(2)) as board, \
            serial.Serial(board.path, 115200, timeout=1.0) as port:
        port.write(b"$M<\x00\x66\x66")
        reply = read_exact(port, 24)
        raw = struct.unpack("<9h", reply[5:23])
        model = RawImu.from_payload(board.last_imu.to_payload(board.units), board.units)
        assert raw[3:6] == tuple(round(x / board.units.gyro_lsb) for x in model.gyro_b)
        # MSP v2 MSP_ATTITUDE (108) request, CRC-8/DVB-S2 byte computed by hand
        body = bytes((0, 108, 0, 0, 0))
        crc = 0
        for a in body:
            crc ^= a
            for _ in range(8):
                crc = ((crc << 1) ^ 0xD5) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
        port.write(b"$X<" + body + bytes((crc,)))
        rep = read_exact(port, 9 + 6)
    assert rep[:3] == b"$X>" and struct.unpack("<BHH", rep[3:8]) == (0, 108, 6)
    roll, pitch, heading = struct.unpack("<3h", rep[8:14])
    assert (roll, pitch) == (round(0.2 / DEG * 10), round(-0.1 / DEG * 10))
    assert heading == round(90 - 0.7 / DEG)  # compass heading of body x, ENU yaw 0.7 rad


def test_set_motor_reaches_the_plant(tilted_plant):
    with MultiWiiBoard(tilted_plant, rng=np.random.default_rng(3)) as board, \
            serial.Serial(board.path, 115200, timeout=1.0) as port:
        payload = struct.pack("<8H", 1100, 1200, 1300, 1400, 0, 0, 0, 0)
        body = bytes((16, 214)) + payload
        port.write(b"$M<" + body + bytes((xor(body),)))
        assert read_exact(port, 6) == b"$M>\x00\xd6\xd6"  # empty acknowledgement
        port.write(b"$M<\x00\x68\x68")  # MSP_MOTOR (104)
        rep = read_exact(port, 22)
    assert struct.unpack("<8H", rep[5:21])[:4] == (1100, 1200, 1300, 1400)
    np.testing.assert_array_equal(tilted_plant.motors_us, [1100, 1200, 1300, 1400])


def test_faulty_line_never_yields_bad_frames(tilted_plant):
    spec = LineSpec(byte_error_rate=0.05, drop_rate=0.01)
    dec = MspDecoder(directions=">!")
    with MultiWiiBoard(tilted_plant, rng=np.random.default_rng(4), line=spec) as board, \
            serial.Serial(board.path, 115200, timeout=0.02) as port:
        got = []
        for _ in range(40):
            port.write(b"$M<\x00\x66\x66")
            got += dec.feed(port.read(64))
        time.sleep(0.2)
        got += dec.feed(port.read(4096))
        stats = board.link_stats()
    # 5 % byte errors both ways: P(30 bytes clean) ~ 0.2; every frame returned is valid
    assert all(f.cmd == 102 and len(f.payload) == 18 for f in got)
    assert 0 < len(got) < 40 and stats["rx"]["corrupted_bytes"] > 0
    assert dec.stats.checksum_errors + dec.stats.header_errors > 0


def test_ssc32_move_reaches_commanded_pulse_at_commanded_time(tilted_plant):
    with Ssc32Device(tilted_plant, rng=np.random.default_rng(5)) as dev, \
            serial.Serial(dev.path, 115200, timeout=1.0) as port:
        port.write(b"#0P1000\r")  # first move: no known position, goes at once
        port.write(b"QP0\r")
        assert read_exact(port, 1) == bytes((100,))
        port.write(b"#0 P2000 T300\r")
        port.write(b"Q\r")
        status = read_exact(port, 1)
        t_start, t_end = dev.servos.last_move
        time.sleep(0.45)
        port.write(b"Q\rQP0\r")
        done = read_exact(port, 2)
    assert t_end - t_start == pytest.approx(0.3)
    # the model's outputs: half-way at half time, the target at the commanded time
    assert dev.servos.pulse_us(t_start + 0.15)[0] == pytest.approx(1500)
    assert dev.servos.pulse_us(t_end)[0] == pytest.approx(2000)
    assert status in (b"+", b".")  # "+" unless the machine stalled 0.3 s in between
    assert done == b"." + bytes((200,))  # after the move: complete, 2000 us
    assert tilted_plant.servos is dev.servos


def test_gps_nmea_by_readline_and_pynmeagps(tilted_plant):
    spec = GpsSpec(cep=0.0, sigma_v=0.0, velocity_sigma=0.0, latency=0.0, rate_hz=10.0)
    with GpsDevice(tilted_plant, rng=np.random.default_rng(6), spec=spec) as dev, \
            serial.Serial(dev.path, 9600, timeout=TIMEOUT) as port:
        msgs = {}
        for _ in range(12):
            line = port.readline()
            try:
                m = pynmeagps.NMEAReader.parse(line, validate=pynmeagps.VALCKSUM)
            except pynmeagps.NMEAParseError:
                continue  # the first line may start mid-sentence
            if m is not None:
                msgs[m.msgID] = m
        origin = dev.origin
    assert {"GGA", "RMC", "VTG"} <= set(msgs)
    gga, rmc = msgs["GGA"], msgs["RMC"]
    # back to ENU with the documented tangent-plane radii (WGS-84), computed here
    a, e2 = 6378137.0, 6.69437999014e-3
    s2 = math.sin(math.radians(origin.lat_deg)) ** 2
    rm, rn = a * (1 - e2) / (1 - e2 * s2) ** 1.5, a / math.sqrt(1 - e2 * s2)
    north = math.radians(gga.lat - origin.lat_deg) * rm
    east = math.radians(gga.lon - origin.lon_deg) * rn * math.cos(math.radians(origin.lat_deg))
    assert (east, north, gga.alt) == pytest.approx((3.0, -2.0, 1.5), abs=0.02)
    speed = rmc.spd * 1852 / 3600
    assert speed == pytest.approx(math.hypot(1.0, 2.0), abs=1e-3)
    assert rmc.cog == pytest.approx(math.degrees(math.atan2(1.0, 2.0)), abs=0.01)


def test_close_pulls_the_port(tilted_plant):
    dev = Ssc32Device(tilted_plant, rng=np.random.default_rng(7)).start()
    path = dev.path
    port = serial.Serial(path, 115200, timeout=0.2)
    dev.close()
    with pytest.raises((serial.SerialException, OSError)):
        port.write(b"Q\r")
        for _ in range(5):
            port.read(1)
    port.close()


def test_gps_outage_reports_no_fix(tilted_plant):
    spec = GpsSpec(rate_hz=10.0)
    with GpsDevice(tilted_plant, rng=np.random.default_rng(8), spec=spec) as dev, \
            serial.Serial(dev.path, 9600, timeout=TIMEOUT) as port:
        dev.outage(tilted_plant.now() + 60.0)
        port.reset_input_buffer()
        qualities, status = [], []
        for _ in range(12):
            try:
                m = pynmeagps.NMEAReader.parse(port.readline(), validate=pynmeagps.VALCKSUM)
            except pynmeagps.NMEAParseError:
                continue
            if m is not None and m.msgID == "GGA":
                qualities.append(m.quality)
            if m is not None and m.msgID == "RMC":
                status.append(m.status)
    # (a fix queued before the outage may still arrive first)
    assert qualities and qualities[-1] == 0 and status and status[-1] == "V"


def test_gps_reports_from_negative_plant_time_and_pairs_position_with_velocity():
    """The receiver reports during a preflight (plant time < 0), one burst per period
    (the first at once, not twice), and FixAssembler pairs each GGA with its own
    RMC and VTG (the RMC confirming the position), else drops it or, without
    ``require_rmc``, hands it out with the VTG's velocity or alone."""
    from quadmanip.links.nmea import FixAssembler, NmeaDecoder

    clock = [100.0]
    plant = StaticPlant(time_scale=1.0, clock=lambda: clock[0])
    spec = GpsSpec(cep=0.0, sigma_v=0.0, velocity_sigma=0.0)
    dev = GpsDevice(plant, rng=np.random.default_rng(8), spec=spec)
    try:
        # the model samples latency minus the burst's wire time before the burst starts
        assert dev.model_latency == pytest.approx(spec.latency - 185 * 10 / 9600)
        bursts = []
        for t in (-5.0, -4.99, -4.5, -4.0):
            clock[0] = 100.0 + t
            bursts.append(dev._tick(plant.now()))
    finally:
        dev.close()
    assert [bool(b) for b in bursts] == [True, False, False, True]
    msgs = list(NmeaDecoder().feed(bursts[0]))
    assert [m.msgID for m in msgs] == ["GGA", "RMC", "VTG"]
    asm = FixAssembler(dev.origin, require_rmc=True)
    out = [asm.feed(m, 0.0) for m in msgs]
    assert out[0] is None and out[1] is None  # the epoch goes with its VTG
    np.testing.assert_allclose(out[2], [0.0, 0.0, 1.0, 0.0, 0.0], atol=0.02)  # hovering 1 m up
    # the RMC confirms the GGA's position; lost, the epoch is dropped (require_rmc)
    assert asm.feed(msgs[0], 1.0) is None
    assert asm.feed(msgs[2], 1.05) is None and asm.rejected == 1
    # the VTG lost: the epoch goes at ``hold`` with the RMC's velocity
    assert asm.feed(msgs[0], 2.0) is None and asm.feed(msgs[1], 2.01) is None
    assert asm.poll(2.1) is None
    late = asm.poll(2.0 + asm.hold + 0.01)
    assert late is not None and np.all(np.isfinite(late))
    # without require_rmc (the default): the VTG's velocity, or the GGA alone after ``hold``
    loose = FixAssembler(dev.origin)
    assert loose.feed(msgs[0], 1.0) is None and loose.feed(msgs[2], 1.05) is not None
    assert loose.feed(msgs[0], 2.0) is None and loose.poll(2.1) is None
    alone = loose.poll(2.0 + loose.hold + 0.01)
    assert alone is not None and np.all(np.isnan(alone[3:])) and np.all(np.isfinite(alone[:3]))
    assert (asm.fixes, asm.without_velocity) == (2, 0)
    assert (loose.fixes, loose.without_velocity) == (2, 1)


def test_warm_up_leaves_the_devices_readings_unchanged(tilted_plant):
    """``start`` warms the kernels the serving thread calls (a cold numba cache made
    the first ``hil`` time out) on scratch copies: the readings and the noise streams
    are those of a device that was not warmed up."""
    def readings(warm: bool):
        board = MultiWiiBoard(tilted_plant, rng=np.random.default_rng(5))
        gps = GpsDevice(tilted_plant, rng=np.random.default_rng(6))
        try:
            if warm:
                board.warm_up()
                gps.warm_up()
            tr = tilted_plant.truth()
            imu = [s.sample(tr.t, tr.q, tr.v, tr.v_dot)
                   for s in (board.gyro, board.accel, board.mag, board.baro)]
            return imu, gps._tick(0.0), gps._tick(1.0)
        finally:
            board.close()
            gps.close()

    cold, warm = readings(False), readings(True)
    for a, b in zip(cold[0], warm[0], strict=True):
        np.testing.assert_array_equal(a, b)
    assert cold[1:] == warm[1:]
