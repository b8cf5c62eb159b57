"""SensorGate on a stream of MSP_RAW_IMU replies through a line with 1 % byte errors:
what gets through the XOR checksum and the gate, integrated as the estimator would."""

from __future__ import annotations

import numpy as np

from quadmanip.flight import SensorGate
from quadmanip.links.line import Line, LineSpec
from quadmanip.links.msp import MSP_RAW_IMU, MspDecoder, RawImu
from quadmanip.sensors import SensorSuite


def test_the_gate_keeps_corrupted_gyro_readings_out_of_the_attitude():
    n, dt = 30_000, 1.8e-3
    t = np.arange(n) * dt
    gyro = np.stack([0.5 * np.sin(np.pi * t), 0.3 * np.cos(0.6 * np.pi * t),
                     0.2 * np.sin(0.2 * np.pi * t)], 1)  # a smooth rotation [rad/s]
    acc = np.stack([0.5 * np.sin(t), 0.3 * np.cos(t), np.full(n, 9.81)], 1)
    mag = np.array([2e-5, 0.0, -4e-5])
    line = Line(LineSpec(byte_error_rate=0.01), rng=np.random.default_rng(3))
    dec = MspDecoder(directions=">!", known_only=True)
    gates = {"now": SensorGate(SensorSuite()), "old": SensorGate(SensorSuite(), gyro_step=5.0)}
    held = dict.fromkeys(gates)
    err = dict.fromkeys(gates, 0.0)  # integrated |gyro error| of the held readings [rad]
    for k in range(n):
        for f in dec.feed(line.corrupt(RawImu(acc[k], gyro[k], mag).frame().encode())):
            if f.direction == ">" and f.cmd == MSP_RAW_IMU:
                r = RawImu.from_payload(f.payload)
                for name, gate in gates.items():
                    if gate.imu(r):
                        held[name] = r
        for name in gates:
            if held[name] is not None:
                e = float(np.abs(held[name].gyro_b - gyro[k]).max())
                err[name] += e * dt if e > 0.05 else 0.0
    assert err["now"] < 0.005, err  # ~0.001 rad over 54 s
    assert err["old"] > 3 * err["now"], err  # the old 5 rad/s step let bit-10 flips in
