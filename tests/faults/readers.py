"""Every file reader of the package, for the fuzz layer (``test_fuzz.py``).

A new reader is added here once (name, callable taking a path, file suffix, a valid
example's bytes): it then inherits the random-bytes and mutation fuzzing, which
requires that any input either reads or raises
:class:`~quadmanip.errors.QuadmanipError` (a one-line reason in the CLI), never
another exception.
"""

from __future__ import annotations

import io
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np


@dataclass(frozen=True)
class Reader:
    name: str
    read: Callable[[Path], Any]
    suffix: str
    example: bytes


def _scenario() -> bytes:
    from importlib import resources

    return resources.files("quadmanip").joinpath("data", "scenarios", "thesis.toml").read_bytes()


def _params() -> bytes:
    from importlib import resources

    return resources.files("quadmanip").joinpath("data", "thesis.toml").read_bytes()


def _imu_csv() -> bytes:
    t = np.arange(50) * 0.01
    rows = np.column_stack([t, 0.1 * np.sin(t), 0 * t, 0 * t, 0 * t, 0 * t, 9.81 + 0 * t,
                            0 * t, 25 + 0 * t, -40 + 0 * t])
    buf = io.StringIO()
    np.savetxt(buf, rows, delimiter=",", header="t,gx,gy,gz,ax,ay,az,mx,my,mz", comments="",
               fmt="%.6g")
    return buf.getvalue().encode()


def _rig_csv() -> bytes:
    lines = ["pwm_us,omega_rad_s,thrust_gf,voltage_V,current_A"]
    for i in range(9):
        u = 1100 + 100 * i
        lines.append(f"{u},{300 + 60 * i},{100 + 40 * i},11.1,{1 + i}")
    return ("\n".join(lines) + "\n").encode()


def _wav() -> bytes:
    from scipy.io import wavfile

    buf = io.BytesIO()
    t = np.arange(4000) / 8000
    wavfile.write(buf, 8000, (8000 * np.sin(2 * np.pi * 200 * t)).astype(np.int16))
    return buf.getvalue()


def _hdf5() -> bytes:
    import tempfile

    import h5py

    with tempfile.TemporaryDirectory() as d:
        f = Path(d) / "x.hdf5"
        with h5py.File(f, "w") as h:
            h["imu_gyr"] = np.zeros((20, 3))
            h["imu_acc"] = np.tile([0.0, 0.0, 9.81], (20, 1))
            h.attrs["sampling_rate"] = 100.0
        return f.read_bytes()


def readers() -> list[Reader]:
    from quadmanip.estimation.io import read_recording
    from quadmanip.identification import read_rig, read_wav
    from quadmanip.params import load_params
    from quadmanip.sim import load_scenario

    return [
        Reader("scenario", load_scenario, ".toml", _scenario()),
        Reader("params", load_params, ".toml", _params()),
        Reader("imu-csv", read_recording, ".csv", _imu_csv()),
        Reader("imu-broad", read_recording, ".hdf5", _hdf5()),
        Reader("rig-csv", read_rig, ".csv", _rig_csv()),
        Reader("wav", read_wav, ".wav", _wav()),
    ]
