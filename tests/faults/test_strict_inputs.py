"""Strict inputs (issue 16, part 2): refused before the run, all at once, on one line."""

from __future__ import annotations

import os
import warnings

import h5py
import numpy as np
import pytest

from quadmanip.errors import InputError, QuadmanipWarning
from quadmanip.params import ParameterError, thesis, with_overrides
from quadmanip.sim import ScenarioError, load_scenario
from quadmanip.sim.checks import MEMORY_LIMIT_ENV

HEAD = 'name = "t"\nduration = 20.0\n'
TARGET = ('[[target]]\nt_arrive = 5.0\nposition = [1.0, 1.0, 1.0]\n'
          'orientation = [0.2, 0.2, 0.2]\n')


def _load(tmp_path, text, name="s.toml"):
    f = tmp_path / name
    f.write_text(text)
    return load_scenario(f)


def _refused(tmp_path, text, *needles):
    with pytest.raises(ScenarioError) as err:
        _load(tmp_path, text)
    msg = str(err.value)
    assert "\n" not in msg
    for n in needles:
        assert n in msg, msg
    return msg


@pytest.mark.parametrize("text,needle", [
    ("name = \"t\"\nduration = true\n" + TARGET, "duration = True: must be a number"),
    (HEAD + "[params.overrides]\n\"arm.b1\" = true\n" + TARGET, "params.overrides.arm.b1"),
    (HEAD + "[sim]\nstep = true\n" + TARGET, "sim.step = True"),
    (HEAD + "[gains]\nkp_xy = true\n" + TARGET, "gains.kp_xy = True: must be a number"),
    (HEAD + "[sensors]\nseed = true\n" + TARGET, "sensors.seed = True"),
])
def test_booleans_are_not_numbers(tmp_path, text, needle):
    _refused(tmp_path, text, needle)


def test_boolean_parameter_override_refused():
    with pytest.raises(ParameterError, match=r"body\.m = True: must be a number"):
        with_overrides(thesis(), {"body.m": True})


def test_all_errors_of_a_file_on_one_line(tmp_path):
    msg = _refused(tmp_path, 'name = "t"\nduration = -1.0\n[sim]\nstep = 0.0\nmax_tilt = 9.0\n'
                   + TARGET, "duration = -1.0", "sim.step = 0.0", "sim.max_tilt = 9.0")
    assert msg.count("; ") >= 2


def test_cross_field_problems_joined(tmp_path):
    _refused(tmp_path, 'name = "t"\nduration = 20.0\n[initial]\n'
             'q = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 4.0, 0.0]\n'
             '[[target]]\nt_arrive = 5.0\nposition = [1e6, 1.0, 1.0]\n'
             'orientation = [0.2, 0.2, 0.2]\n',
             "initial.q[6] (theta1) = 4.0 rad: beyond the joint limits",
             "target[0].position[0] (X) = 1000000.0 m: outside the guard's envelope", "; ")


def test_target_needing_a_speed_beyond_the_guard(tmp_path):
    _refused(tmp_path, HEAD + "[sim]\nmax_speed = 0.1\n" + TARGET, "needs a peak speed of")


def test_duration_shorter_than_a_control_period(tmp_path):
    _refused(tmp_path, 'name = "t"\nduration = 0.001\n[[target]]\nt_arrive = 0.001\n'
             'position = [1.0, 1.0, 1.0]\norientation = [0.2, 0.2, 0.2]\n',
             "shorter than one control period")


def test_gains_of_a_controller_that_does_not_fly_are_checked(tmp_path):
    _refused(tmp_path, HEAD + 'controller = "fbl"\n[gains.fmrlc]\nlern = false\n' + TARGET,
             "gains.fmrlc.lern: unknown key")


def test_memory_is_planned_before_allocating(tmp_path, monkeypatch):
    monkeypatch.setenv(MEMORY_LIMIT_ENV, "1")
    _refused(tmp_path, 'name = "t"\nduration = 90000.0\n' + TARGET, "GiB", "above the 1.0 GiB")


def test_bom_is_stripped_and_binary_files_are_named(tmp_path):
    f = tmp_path / "bom.toml"
    f.write_bytes(b"\xef\xbb\xbf" + (HEAD + TARGET).encode())
    assert load_scenario(f).duration == 20.0
    f.write_bytes(b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR")
    with pytest.raises(ScenarioError, match="binary file"):
        load_scenario(f)


def test_deeply_nested_array(tmp_path):
    _refused(tmp_path, HEAD + "x = " + "[" * 5000 + "]" * 5000 + "\n" + TARGET, "")


def test_params_file_relative_to_the_scenario(tmp_path, monkeypatch):
    from quadmanip.params import dump_toml

    d = tmp_path / "mission"
    d.mkdir()
    (d / "p.toml").write_text(dump_toml(thesis()))
    (d / "s.toml").write_text(HEAD + '[params]\nfile = "p.toml"\n' + TARGET)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    sc = load_scenario(d / "s.toml")
    assert os.path.samefile(sc.params.file, d / "p.toml")


def test_unused_estimator_tables_are_warned(tmp_path):
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        _load(tmp_path, HEAD + "[sensors]\nseed = 3\n" + TARGET)
    notes = [str(x.message) for x in w if issubclass(x.category, QuadmanipWarning)]
    assert len(notes) == 1 and 'estimator = "none"' in notes[0]


def test_hdf5_fields_checked_by_name(tmp_path):
    from quadmanip.estimation.io import read_recording

    f = tmp_path / "b.hdf5"
    with h5py.File(f, "w") as h:
        h.create_group("imu_gyr")
        h["imu_acc"] = np.zeros((10, 3))
        h.attrs["sampling_rate"] = 100.0
    with pytest.raises(InputError, match="'imu_gyr' is a group, not a dataset"):
        read_recording(f)
    with h5py.File(f, "w") as h:
        h["imu_gyr"] = np.zeros((10, 3))
        h["imu_acc"] = np.zeros((9, 3))
        h.attrs["sampling_rate"] = 100.0
    with pytest.raises(InputError, match=r"'imu_acc' has shape \(9, 3\); expected \(10, 3\)"):
        read_recording(f)
    with h5py.File(f, "w") as h:
        h["imu_gyr"] = np.array([b"ab"] * 10)
        h["imu_acc"] = np.zeros((10, 3))
        h.attrs["sampling_rate"] = 100.0
    with pytest.raises(InputError, match="'imu_gyr' has type"):
        read_recording(f)
