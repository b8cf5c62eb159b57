"""``quadmanip devices``: bad input is one line and exit 2; a run serves a raw client."""

from __future__ import annotations

import os
import signal
import struct
import subprocess
import sys

import pytest

from quadmanip.cli import main

serial = pytest.importorskip("serial", reason="needs pyserial ([hw] extra)")
pytest.importorskip("pynmeagps", reason="needs pynmeagps ([hw] extra)")


@pytest.mark.parametrize("args, field", [
    (["--plant", "kalman"], "--plant"),
    (["rig_roll", "--plant", "step"], "--plant"),
    (["--baud", "10"], "--baud"),
    (["--byte-error-rate", "1.5"], "--byte-error-rate"),
    (["--duration", "-1"], "--duration"),
    (["--time-scale", "0"], "--time-scale"),
    (["--controller", "pid"], "--controller"),
])
def test_devices_bad_input(args, field, capsys):
    assert main(["devices", *args]) == 2
    msg = capsys.readouterr().err.strip()
    assert field in msg and "\n" not in msg


@pytest.mark.skipif(not sys.platform.startswith(("linux", "darwin")), reason="POSIX ptys")
def test_devices_serves_replay_until_sigterm():
    env = dict(os.environ)
    proc = subprocess.Popen([sys.executable, "-c", "from quadmanip.cli import _script; _script()",
                             "devices", "rig_roll", "--duration", "120", "--baud", "115200"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    try:
        lines = [proc.stdout.readline() for _ in range(3)]  # blocks until the devices are up
        paths = dict(line.split() for line in lines)
        assert set(paths) == {"fc", "servo", "gps"}
        with serial.Serial(paths["fc"], 115200, timeout=10) as port:
            port.write(b"$M<\x00\x65\x65")  # MSP_STATUS (101)
            rep = port.read(17)
        assert rep[:5] == b"$M>\x0b\x65"
        assert struct.unpack("<H", rep[5:7])[0] == 1800  # cycle time [us]: 1.8 ms
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 143
    assert "fc: rx 6 B" in err and "Traceback" not in err
