"""``quadmanip estimate attitude``: files in, CSV out, one-line errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from quadmanip.cli import main
from quadmanip.estimation import estimate_attitude, to_euler

SHARED = Path(__file__).resolve().parents[2] / ".." / "shared" / "data" / "imu"
G = 9.80665


def write_csv(path: Path, header: str, rows: np.ndarray) -> Path:
    np.savetxt(path, rows, delimiter=",", header=header, comments="", fmt="%.10g")
    return path


def synthetic(n=500):
    t = np.arange(n) * 0.01
    gyro = np.column_stack([0.1 * np.sin(t), 0.2 * np.cos(t), np.full(n, 0.3)])
    acc = np.tile([0.0, 0.0, G], (n, 1))
    mag = np.tile([0.0, 25.0, -40.0], (n, 1))
    return t, gyro, acc, mag


def read_out(path: Path):
    header = path.read_text().splitlines()[0]
    assert header == "t,qw,qx,qy,qz,phi,theta,psi"
    return np.loadtxt(path, delimiter=",", skiprows=1)


def test_csv_roundtrip_matches_the_library(tmp_path):
    t, g, a, m = synthetic()
    src = write_csv(tmp_path / "in.csv", "t,gx,gy,gz,ax,ay,az,mx,my,mz",
                    np.column_stack([t, g, a, m]))
    out = tmp_path / "out.csv"
    assert main(["estimate", "attitude", str(src), "-o", str(out)]) == 0
    data = read_out(out)
    q = estimate_attitude(t, g, a, m)
    np.testing.assert_allclose(data[:, 1:5], q, atol=1e-9)
    np.testing.assert_allclose(data[:, 5:], to_euler(q), atol=1e-9)
    # without magnetometer columns, and with a gain option
    src2 = write_csv(tmp_path / "in2.csv", "t,gx,gy,gz,ax,ay,az", np.column_stack([t, g, a]))
    assert main(["estimate", "attitude", str(src2), "-o", str(out), "--kp-rp", "0.5"]) == 0
    np.testing.assert_allclose(read_out(out)[:, 1:5], estimate_attitude(t, g, a, kp_rp=0.5),
                               atol=1e-9)


@pytest.mark.parametrize("case,header,expect", [
    ("missing", "t,gx,gy,gz,ax,ay", "missing column(s) az"),
    ("nonmono", "t,gx,gy,gz,ax,ay,az", "not strictly increasing at row 3"),
    ("nanrun", "t,gx,gy,gz,ax,ay,az", "gyro column x: 80 consecutive NaN values"),
    ("text", "t,gx,gy,gz,ax,ay,az", "is not a number"),
    ("partial_mag", "t,gx,gy,gz,ax,ay,az,mx,my", "magnetometer columns incomplete"),
])
def test_bad_files_give_one_line_errors(tmp_path, capsys, case, header, expect):
    t, g, a, _ = synthetic(200)
    cols = header.split(",")
    rows = np.column_stack([t, g, a, np.zeros((200, 2))])[:, :len(cols)]
    if case == "nonmono":
        rows[3, 0] = rows[2, 0]
    if case == "nanrun":
        rows[50:130, 1] = np.nan
    src = write_csv(tmp_path / "bad.csv", header, rows)
    if case == "text":
        lines = src.read_text().splitlines()
        lines[5] = lines[5].replace(lines[5].split(",")[2], "abc", 1)
        src.write_text("\n".join(lines) + "\n")
    code = main(["estimate", "attitude", str(src), "-o", str(tmp_path / "o.csv")])
    err = capsys.readouterr().err
    assert code == 2
    assert expect in " ".join(err.split())
    assert "Traceback" not in err


def test_missing_file_and_bad_format(tmp_path, capsys):
    assert main(["estimate", "attitude", str(tmp_path / "none.csv"), "-o", "x.csv"]) == 2
    assert "no such file" in capsys.readouterr().err
    src = write_csv(tmp_path / "in.csv", "t,gx,gy,gz,ax,ay,az",
                    np.column_stack(synthetic(10)[:3]))
    assert main(["estimate", "attitude", str(src), "-o", "x.csv", "--format", "xls"]) == 2
    assert "--format" in capsys.readouterr().err
    assert main(["estimate", "attitude", str(src), "-o", str(tmp_path / "o.csv"),
                 "--format", "broad"]) == 2
    assert "HDF5" in capsys.readouterr().err


@pytest.mark.skipif(not (SHARED / "fusion_example").is_dir(), reason="shared/ data absent")
def test_cli_on_the_xio_recording(tmp_path):
    src = SHARED / "fusion_example" / "sensor_data.csv"
    out = tmp_path / "xio.csv"
    assert main(["estimate", "attitude", str(src), "-o", str(out)]) == 0
    data = read_out(out)
    assert data.shape == (13514, 8)
    assert np.all(np.isfinite(data))
    np.testing.assert_allclose(np.linalg.norm(data[:, 1:5], axis=1), 1.0, atol=1e-8)
    # the recording starts level and still (x-io example): roll, pitch ~ 0
    assert np.all(np.abs(np.degrees(data[:100, 5:7])) < 3.0)


@pytest.mark.skipif(not (SHARED / "broad").is_dir(), reason="shared/ data absent")
def test_cli_on_a_broad_file(tmp_path):
    src = SHARED / "broad" / "02_undisturbed_slow_rotation_B.hdf5"
    out = tmp_path / "b.csv"
    assert main(["estimate", "attitude", str(src), "-o", str(out), "--format", "broad"]) == 0
    data = read_out(out)
    assert data.shape[0] == 53240
    np.testing.assert_allclose(np.diff(data[:, 0]), 1 / 285.7142857142857, rtol=1e-6)


FIXTURE = Path(__file__).resolve().parents[1] / "data" / "broad_15_fast_translation_excerpt.hdf5"


def test_cli_filter_presets_on_the_fixture(tmp_path, capsys):
    from quadmanip.estimation import broad_rmse
    from quadmanip.estimation.io import read_recording

    rec = read_recording(FIXTURE, "broad")
    ref, mv = rec.reference["opt_quat"], rec.reference["movement"]
    err = {}
    for preset in ("robust", "thesis"):
        out = tmp_path / f"{preset}.csv"
        assert main(["estimate", "attitude", str(FIXTURE), "--format", "broad", "-o", str(out),
                     "--filter", preset]) == 0
        q = read_out(out)[:, 1:5]
        np.testing.assert_allclose(q, estimate_attitude(rec.t, rec.gyro, rec.accel, rec.mag,
                                                        preset=preset), atol=1e-9)
        err[preset] = broad_rmse(q, ref, mv)["total"]
    assert err["robust"] < err["thesis"]
    # the default is the robust preset; gains still apply on top of a preset
    out = tmp_path / "d.csv"
    assert main(["estimate", "attitude", str(FIXTURE), "-o", str(out), "--kp-rp", "0.2"]) == 0
    np.testing.assert_allclose(read_out(out)[:, 1:5], estimate_attitude(
        rec.t, rec.gyro, rec.accel, rec.mag, kp_rp=0.2), atol=1e-9)
    capsys.readouterr()
    assert main(["estimate", "attitude", str(FIXTURE), "-o", str(out), "--filter", "fast"]) == 2
    assert "--filter='fast'" in capsys.readouterr().err
