"""The closed-loop plant (``links.step.StepPlant``) driven by an INDEPENDENT client.

The client is raw pyserial: MSP v1 frames built by hand with a hand-written XOR,
replies unpacked with ``struct``; SSC-32 commands typed as ASCII.  The plant must
respond: full throttle makes the barometer's altitude climb, idle makes it fall,
and a servo pulse moves the joint towards the pulse's angle.
"""

from __future__ import annotations

import math
import struct
import sys
import time

import numpy as np
import pytest

serial = pytest.importorskip("serial", reason="the device tests need pyserial ([hw] extra)")
pytest.importorskip("pynmeagps", reason="the GPS device needs pynmeagps ([hw] extra)")
if not sys.platform.startswith(("linux", "darwin")):
    pytest.skip("pseudo-terminals are POSIX only", allow_module_level=True)

from quadmanip.errors import InputError  # noqa: E402
from quadmanip.links.rig import VirtualRig  # noqa: E402
from quadmanip.links.step import ServoModel, StepPlant  # noqa: E402
from quadmanip.sim import load_scenario  # noqa: E402
from quadmanip.state import ITH1, IZ  # noqa: E402

TIMEOUT = 20.0


def xor(b: bytes) -> int:
    c = 0
    for x in b:
        c ^= x
    return c


def msp(cmd: int, payload: bytes = b"") -> bytes:
    body = bytes((len(payload), cmd)) + payload
    return b"$M<" + body + bytes((xor(body),))


def altitude(port) -> float:
    """MSP_ALTITUDE (109) by hand: EstAlt int32 [cm]."""
    port.reset_input_buffer()
    port.write(msp(109))
    out = b""
    deadline = time.monotonic() + TIMEOUT
    while len(out) < 12 and time.monotonic() < deadline:
        out += port.read(12 - len(out))
    assert out[:3] == b"$M>" and out[3] == 6 and out[4] == 109
    assert xor(out[3:11]) == out[11]
    return struct.unpack("<i", out[5:9])[0] / 100.0


def set_motor(port, pwm: int) -> None:
    port.write(msp(214, struct.pack("<8H", *([pwm] * 4 + [1000] * 4))))
    ack = port.read(6)
    assert ack[:5] == b"$M>\x00\xd6"


@pytest.fixture(scope="module")
def scenario():
    return load_scenario("thesis").model_copy(update={"duration": 30.0})


def test_motors_and_servos_move_the_plant(scenario):
    plant = StepPlant(scenario, time_scale=1.0)
    with VirtualRig(plant, rng=np.random.default_rng(3), suite=scenario.sensors.suite()) as rig:
        plant.start()
        try:
            fc = serial.Serial(rig.paths["fc"], timeout=0.5)
            servo = serial.Serial(rig.paths["servo"], timeout=0.5)
            z0 = plant.truth().q[IZ]
            a0 = altitude(fc)
            set_motor(fc, 1500)  # 16 N against 11.7 N of weight
            time.sleep(0.4)
            z_up = plant.truth().q[IZ]
            assert z_up > z0 + 0.05, (z0, z_up, plant.status)
            set_motor(fc, 1000)
            time.sleep(0.4)
            z_down = plant.truth().q[IZ]
            assert z_down < z_up, (z_up, z_down, plant.status)
            # the raw client sees the climb in the barometer's altitude (the model lags)
            assert z_down - z0 > 0.2
            assert altitude(fc) - a0 > 0.1, (a0, z_down - z0)
            # joint 1: 1500 us is the middle of [0, pi]; 2000 us is +45 deg from it
            th0 = plant.truth().q[ITH1]
            servo.write(b"#0P2000\r")
            time.sleep(0.5)
            th1 = plant.truth().q[ITH1]
            target = math.pi / 2 + math.radians(45)
            assert abs(th1 - target) < abs(th0 - target) / 2, (th0, th1, target)
            assert plant.servo_moves == 1 and len(plant.motor_log) == 2
            assert plant.error is None and plant.steps > 100
            fc.close()
            servo.close()
        finally:
            plant.close()
    res = plant.result()
    assert res.log.shape[0] == plant.steps


def test_servo_model_saturates_at_the_record_limit(scenario):
    plant = StepPlant(scenario)
    tau = plant.servo_torque(np.array([3.0, -3.0]), np.zeros(2), np.zeros(2))
    a = plant.params.arm
    np.testing.assert_allclose(tau, [a.tau1_max, -a.tau2_max])
    small = plant.servo_torque(np.array([1e-3, 0.0]), np.zeros(2), np.zeros(2))
    assert 0 < small[0] < a.tau1_max and small[1] == 0.0
    with pytest.raises(InputError, match="saturation_error"):
        ServoModel(saturation_error=0.0)
    with pytest.raises(InputError, match="rig"):
        StepPlant(load_scenario("rig_roll"))
