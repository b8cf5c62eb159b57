"""``quadmanip ground`` on a pty pair: the frames written at one end are shown and
recorded (CSV, Parquet) with the decoder's counts; bad input is one line, exit 2."""

from __future__ import annotations

import os
import sys
import threading
import time
import tty

import numpy as np
import pytest

from quadmanip.cli import main

pytest.importorskip("serial", reason="the ground station needs pyserial ([hw] extra)")
pytestmark = pytest.mark.skipif(not sys.platform.startswith(("linux", "darwin")),
                                reason="POSIX ptys")


@pytest.mark.parametrize("args, field", [
    ([], "--port"),
    (["--port", "/dev/null", "--out", "x.txt"], "--out"),
    (["--port", "/dev/null", "--duration", "0"], "--duration"),
    (["--port", "/nonexistent/tty", "--duration", "1"], "--port"),
])
def test_ground_bad_input(args, field, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["ground", *args]) == 2
    msg = capsys.readouterr().err.strip()
    assert field in msg and "\n" not in msg


def _samples(n: int):
    from quadmanip.links.telemetry import StateSample

    rng = np.random.default_rng(3)
    return [StateSample(0.018 * i, rng.normal(size=8).astype(np.float32).astype(float),
                        rng.normal(size=8).astype(np.float32).astype(float),
                        (1100 + i, 1200, 1300, 1400), (1500, 1600 + i), i // 3, i % 2)
            for i in range(n)]


@pytest.mark.parametrize("suffix", [".csv", ".parquet"])
def test_ground_records_what_the_pty_carried(suffix, tmp_path, capsys):
    from quadmanip.links.telemetry import T_IMU, ImuSample, encode_frame

    if suffix == ".parquet":
        pytest.importorskip("pyarrow")
    master, slave = os.openpty()
    tty.setraw(slave)
    path = os.ttyname(slave)
    sent = _samples(20)
    stream = bytearray(b"\x00garbage\xa5")
    for i, s in enumerate(sent):
        if i == 7:
            continue  # lost on the air: a sequence gap
        frame = bytearray(encode_frame(i, 1, s.to_payload()))
        if i == 11:
            frame[20] ^= 0x10  # corrupted: CRC error, dropped
        stream += frame
    imu = [ImuSample(0.5 + 0.01 * j, np.array([0.01, -0.02, 0.03 * j]),
                     np.array([0.1, 0.2, 9.8]), np.array([2e-5, 0.0, -4e-5])) for j in range(3)]
    for j, m in enumerate(imu):
        stream += encode_frame(20 + j, T_IMU, m.to_payload())
    kept = [i for i in range(20) if i not in (7, 11)]

    def feed():
        time.sleep(0.5)  # the command opens the port first
        os.write(master, bytes(stream))

    out = tmp_path / f"tm{suffix}"
    th = threading.Thread(target=feed)
    th.start()
    try:
        assert main(["ground", "--port", path, "--out", str(out), "--duration", "2.5"]) == 0
    finally:
        th.join()
        os.close(master)
        os.close(slave)
    cap = capsys.readouterr()
    assert "Traceback" not in cap.err
    assert f"{len(kept)} samples recorded" in cap.err and "3 IMU readings" in cap.err
    assert "CRC errors 1" in cap.err
    assert "lost 2" in cap.err  # 7 missing, 11 dropped: two gaps in the sequence
    if suffix == ".csv":
        import pandas as pd

        df = pd.read_csv(out)
    else:
        from quadmanip.logs.parquet import read_timeseries_parquet

        ts = read_timeseries_parquet(out)
        df = {k: np.asarray(v) for k, v in ts.columns.items()}
    np.testing.assert_array_equal(np.asarray(df["seq"]), kept)
    np.testing.assert_allclose(np.asarray(df["t"]), [sent[i].t for i in kept])
    np.testing.assert_allclose(np.asarray(df["phi"]), [sent[i].q[3] for i in kept], rtol=1e-6)
    np.testing.assert_array_equal(np.asarray(df["u1"]), [sent[i].pwm_us[0] for i in kept])
    np.testing.assert_array_equal(np.asarray(df["servo2_us"]),
                                  [sent[i].servo_us[1] for i in kept])
    # the IMU frame, in quadmanip estimate attitude's input format
    from quadmanip.estimation.io import read_recording

    rec = read_recording(tmp_path / "tm_imu.csv")
    np.testing.assert_allclose(rec.gyro, [m.gyro_b for m in imu], rtol=1e-6)
    np.testing.assert_allclose(rec.t, [m.t for m in imu])
