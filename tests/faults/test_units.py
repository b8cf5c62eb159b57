"""Unit sanity checks on real-data inputs (issue 16, part 3), and -o never destroys an input."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.io import wavfile

from quadmanip.cli import main
from quadmanip.errors import InputError
from quadmanip.estimation.io import read_recording
from quadmanip.identification import read_rig, read_wav

G = 9.80665


def _imu(tmp_path, *, gyro_scale=1.0, t_scale=1.0, acc_scale=1.0, n=3000, name="imu.csv"):
    """A roll oscillation phi = 0.5 sin(t) seen by gyro and accelerometer (rad/s, m/s^2)."""
    t = np.arange(n) * 0.01
    phi = 0.5 * np.sin(t)
    gyro = np.column_stack([0.5 * np.cos(t), np.zeros(n), np.zeros(n)])
    acc = G * np.column_stack([np.zeros(n), np.sin(phi), np.cos(phi)])
    f = tmp_path / name
    np.savetxt(f, np.column_stack([t * t_scale, gyro * gyro_scale, acc * acc_scale]),
               delimiter=",", header="t,gx,gy,gz,ax,ay,az", comments="", fmt="%.10g")
    return f


def test_plain_si_recording_passes(tmp_path):
    rec = read_recording(_imu(tmp_path))
    assert rec.notes == [] and rec.t.size == 3000


def test_gyro_in_deg_s_is_refused_with_the_flag(tmp_path):
    f = _imu(tmp_path, gyro_scale=180 / math.pi)
    with pytest.raises(InputError, match=r"looks like deg/s.*--gyro-unit deg/s"):
        read_recording(f)
    rec = read_recording(f, gyro_unit="deg/s")
    np.testing.assert_allclose(rec.gyro[:, 0], 0.5 * np.cos(rec.t), atol=1e-8)


def test_gyro_beyond_any_mems_range(tmp_path):
    f = _imu(tmp_path, gyro_scale=100.0)
    with pytest.raises(InputError, match="beyond the 34.9 rad/s"):
        read_recording(f)


def test_time_in_ms_is_refused_with_the_flag(tmp_path):
    f = _imu(tmp_path, t_scale=1000.0)
    with pytest.raises(InputError, match=r"only make sense if t is in ms.*--time-unit ms"):
        read_recording(f)
    assert read_recording(f, time_unit="ms").t[1] == pytest.approx(0.01)


def test_accelerometer_in_g_is_converted_with_a_note(tmp_path, capsys):
    f = _imu(tmp_path, acc_scale=1 / G)
    rec = read_recording(f)
    assert rec.notes and "taken as g" in rec.notes[0]
    assert np.median(np.linalg.norm(rec.accel, axis=1)) == pytest.approx(G, rel=1e-6)
    with pytest.raises(InputError, match="look like g"):
        read_recording(f, accel_unit="m/s^2")
    assert main(["estimate", "attitude", str(f), "-o", str(tmp_path / "q.csv")]) == 0
    assert "warning: accelerometer norm at rest" in capsys.readouterr().err


def test_accelerometer_of_unknown_scale_is_refused(tmp_path):
    with pytest.raises(InputError, match="far from 9.81"):
        read_recording(_imu(tmp_path, acc_scale=10.0))


def test_estimate_output_equal_to_input_is_refused(tmp_path, capsys):
    f = _imu(tmp_path)
    before = f.read_bytes()
    assert main(["estimate", "attitude", str(f), "-o", str(f)]) == 2
    err = capsys.readouterr().err
    assert "also an input" in err and err.count("\n") == 1
    assert f.read_bytes() == before


def _rig_csv(tmp_path, pwm, omega, col="omega_rad_s"):
    rows = [f"pwm_us,{col},thrust_gf"] + [f"{u},{w},{0.01 * w}" for u, w in
                                           zip(pwm, omega, strict=True)]
    f = tmp_path / "rig.csv"
    f.write_text("\n".join(rows) + "\n")
    return f


def test_rpm_in_the_rad_s_column_is_refused(tmp_path):
    pwm = np.linspace(1100, 1900, 9)
    rpm = np.linspace(3000, 9000, 9)
    with pytest.raises(InputError, match="look like rpm; name the column rpm"):
        read_rig(_rig_csv(tmp_path, pwm, rpm))
    ok = read_rig(_rig_csv(tmp_path, pwm, rpm, col="rpm"))
    assert ok.omega_rad_s is not None and ok.omega_rad_s.max() == pytest.approx(
        9000 * 2 * math.pi / 60)


@pytest.mark.parametrize("scale,unit", [(1000.0, "ns"), (1e-3, "ms")])
def test_pwm_in_ns_or_ms_is_refused(tmp_path, scale, unit):
    pwm = np.linspace(1100, 1900, 9) * scale
    with pytest.raises(InputError, match=f"look like {unit}"):
        read_rig(_rig_csv(tmp_path, pwm, np.linspace(300, 900, 9)))


def test_identify_output_equal_to_input_is_refused(tmp_path):
    f = _rig_csv(tmp_path, np.linspace(1100, 1900, 9), np.linspace(300, 900, 9))
    before = f.read_bytes()
    assert main(["identify", "rotor", str(f), "-o", str(f), "--no-plot"]) == 2
    assert f.read_bytes() == before


def test_stereo_wav_with_opposite_polarity_is_not_silent(tmp_path):
    fs = 8000
    t = np.arange(fs) / fs
    x = 0.5 * np.sign(np.sin(2 * np.pi * 150 * t))
    f = tmp_path / "st.wav"
    wavfile.write(f, fs, (np.column_stack([x, -x]) * 32000).astype(np.int16))
    rec = read_wav(f)
    assert np.sqrt(np.mean(rec.samples ** 2)) == pytest.approx(0.5 * 32000 / 32768, rel=1e-3)
    assert rec.notes and "opposite polarity" in rec.notes[0]
    wavfile.write(f, fs, (np.column_stack([x, x]) * 32000).astype(np.int16))
    assert read_wav(f).notes == ()
