"""Flight software over the virtual devices: bad input, and a pulled port -> failsafe."""

from __future__ import annotations

import sys
import threading
import time

import numpy as np
import pytest

from quadmanip.cli import main

serial = pytest.importorskip("serial", reason="the flight software needs pyserial ([hw] extra)")
pytest.importorskip("pynmeagps", reason="the GPS port needs pynmeagps ([hw] extra)")


@pytest.mark.parametrize("args, field", [
    (["fly", "--port-servo", "x", "--port-gps", "y"], "--port-fc"),
    (["fly", "--port-fc", "a", "--port-servo", "x", "--port-gps", "y", "--controller", "pid"],
     "--controller"),
    (["hil", "--time-scale", "0"], "--time-scale"),
    (["hil", "--pull-port", "xbee", "1"], "--pull-port"),
    (["hil", "--telemetry", "/nonexistent/ttyXBEE"], "--telemetry"),
    (["hil", "rig_roll"], "rig"),
])
def test_flight_bad_input(args, field, capsys):
    assert main(args) == 2
    msg = capsys.readouterr().err.strip()
    assert field in msg and "\n" not in msg


@pytest.mark.skipif(not sys.platform.startswith(("linux", "darwin")), reason="POSIX ptys")
def test_pulled_port_is_a_failsafe_with_its_cause():
    from quadmanip.flight import FlightFailsafe, FlightPorts, FlightSoftware
    from quadmanip.links.plant import StaticPlant
    from quadmanip.links.rig import VirtualRig
    from quadmanip.sim import load_scenario

    sc = load_scenario("thesis_dcm")
    plant = StaticPlant()
    with VirtualRig(plant, rng=np.random.default_rng(1)) as rig:
        p = rig.paths
        fs = FlightSoftware(sc, FlightPorts(p["fc"], p["servo"], p["gps"]), time_scale=1.0)
        def pull_when_flying():  # once the ESCs were commanded (after the first GPS fix)
            deadline = time.monotonic() + 30.0
            while not plant.motor_log and time.monotonic() < deadline:
                time.sleep(0.01)
            rig.devices["fc"].close()

        threading.Thread(target=pull_when_flying, daemon=True).start()
        with pytest.raises(FlightFailsafe) as info:
            fs.run(40.0, preflight=0.5)
    cause = info.value.cause
    assert "port lost" in cause or "sensor timeout" in cause
    rep = info.value.report
    assert 0 < rep.cycles < 40.0 / sc.sim.control_period
    assert len(plant.motor_log) > 0  # it flew (commanded the ESCs) before the port went


@pytest.mark.skipif(not sys.platform.startswith(("linux", "darwin")), reason="POSIX ptys")
def test_hil_pulled_servo_port_lands_on_the_pad_and_exits_4(tmp_path, capsys):
    """``hil --pull-port servo T``: the SSC-32's pty closes mid-flight; the land failsafe
    flies the vehicle down onto the plant's pad (IMU and board still there), logs the
    cause on one line and exits 4, no traceback; the run folder is written."""
    import json
    import os
    import tty

    from quadmanip.links.telemetry import T_STATE, StateSample, TelemetryDecoder

    out = tmp_path / "run"
    # the telemetry port (--telemetry): a pty drained meanwhile, as `ground` would
    master, slave = os.openpty()
    tty.setraw(slave)
    got = bytearray()
    done = threading.Event()

    def drain():
        import select
        while not done.is_set():
            if select.select([master], [], [], 0.05)[0]:
                got.extend(os.read(master, 65536))

    th = threading.Thread(target=drain, daemon=True)
    th.start()
    try:
        rc = main(["hil", "thesis_dcm", "--duration", "5", "--preflight", "1", "--time-scale",
                   "0.5", "--pull-port", "servo", "1.0", "--telemetry", os.ttyname(slave),
                   "--out", str(out)])
    finally:
        done.set()
        th.join()
        os.close(master)
        os.close(slave)
    err = capsys.readouterr().err
    states = [StateSample.from_payload(f.payload)
              for f in TelemetryDecoder().feed(bytes(got)) if f.type == T_STATE]
    assert len(states) > 20  # a state frame every 10 cycles of the flight
    assert all(np.isfinite(s.q).all() for s in states)
    assert rc == 4, err
    assert "Traceback" not in err
    line = [x for x in err.splitlines() if x.startswith("FAILSAFE")]
    assert len(line) == 1 and "servo (SSC-32)" in line[0]
    s = json.loads((out / "summary.json").read_text())
    assert "servo" in s["failsafe"] and s["links"]["fc"]["frames"] > 0
    # landed: the pad stopped the descent (or the flight ended while still landing)
    assert "landed" in s["failsafe"] or "still landing" in s["failsafe"]
    # the estimation block is the flight software's estimate against the plant's truth
    # (the plant runs no estimator): its attitude error is that of a DCM, not zero
    assert s["estimator"] == "dcm"
    assert 0.0 < s["estimation"]["attitude"]["rms"] < 0.2
    gps = np.genfromtxt(out / "flight_gps.csv", delimiter=",", names=True)
    assert gps.dtype.names == ("t", "X", "Y", "Xd", "Yd", "applied")
    assert gps.size >= 2 and np.all((gps["applied"] >= 0) & (gps["applied"] <= 15))
    est = np.genfromtxt(out / "flight_estimates.csv", delimiter=",", names=True)
    assert est.dtype.names[:3] == ("t", "X_est", "Y_est") and est.size > 100


def test_sensor_gate_rejects_what_the_xor_checksum_lets_through():
    """Two flipped bits in one column of an MSP v1 reply keep its XOR checksum: the gate
    rejects a reading beyond the sensor's range or jumping beyond what a body can
    between readings, takes a jump that the next reading confirms, and re-anchors
    after ``relock`` rejections in a row."""
    from quadmanip.flight import SensorGate
    from quadmanip.links.msp import MspDecoder, MultiWiiUnits, RawImu
    from quadmanip.sensors import SensorSuite

    units = MultiWiiUnits()
    level = RawImu(np.array([0.0, 0.0, 9.81]), np.array([0.01, 0.0, 0.0]),
                   np.array([2e-5, 0.0, -4e-5]))
    frame = bytearray(level.frame(units).encode())
    frame[6] ^= 0x40  # accel x high byte, bit 6: +16384 counts (64 g) ...
    frame[8] ^= 0x40  # ... and the same bit of accel y's high byte: XOR unchanged
    (got,) = MspDecoder(directions=">!", known_only=True).feed(bytes(frame))
    bad = RawImu.from_payload(got.payload, units)
    assert abs(bad.accel_b[0]) > 60 * 9.8  # through the checksum
    gate = SensorGate(SensorSuite())
    assert gate.imu(level) and not gate.imu(bad)
    def imu(dz: float, p: float = 0.01) -> RawImu:
        return RawImu(np.array([0.0, 0.0, 9.81 + dz]), np.array([p, 0.0, 0.0]), level.mag_b)

    # +2 g, -2 g, +2 g: no two in a row agree; the fourth is taken (relock)
    assert [gate.imu(imu(d)) for d in (20.0, -20.0, 20.0, -20.0)] == [False, False,
                                                                      False, True]
    assert gate.rejected == 1 + 3
    # a rate step of 1.5 rad/s (readings lost meanwhile) confirmed by the next reading
    gate = SensorGate(SensorSuite())
    assert gate.imu(imu(0.0))
    assert [gate.imu(imu(0.0, 1.5)) for _ in range(2)] == [False, True]
    # a corrupted gyro reading (bit 10: +4.97 rad/s, the old gate's 5 rad/s let it in)
    assert not gate.imu(imu(0.0, 1.5 + 1024 * units.gyro_lsb))
    assert gate.imu(imu(0.0, 1.5))  # the true readings go on
    assert gate.altitude(1.0) and not gate.altitude(40.0) and gate.altitude(1.2)
    assert not gate.altitude(20.0) and gate.altitude(20.1)  # confirmed: a real climb
    assert gate.rejected == 1 + 1 + 1 + 1
