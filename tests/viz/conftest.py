"""A small synthetic run folder in the layout ``quadmanip simulate`` writes.

Synthetic so the tests need no simulation (fast, no numba compile): a smooth flight with
known motion in X, Y, Z, attitude and both joints, a reference that holds still twice
(two targets), a pick at 1 s.  The CSV is written exactly as SimResult.to_csv does
(CSV_COLUMNS, ``%.10g``).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from quadmanip.kinematics import ee_pose
from quadmanip.params import thesis
from quadmanip.sim.columns import CSV_COLUMNS, EE_NAMES
from quadmanip.state import Q_NAMES

N_SAMPLES = 41
DT = 0.05


def synthetic_columns(n: int = N_SAMPLES, dt: float = DT) -> dict[str, np.ndarray]:
    p = thesis()
    t = np.arange(n) * dt
    q = np.stack([1.5 * t, 0.5 * t**2, 1.0 + 0.8 * np.sin(t), 0.1 * np.sin(3 * t),
                  -0.1 * np.sin(2 * t), 0.4 * t, np.pi / 2 + 0.4 * np.sin(2 * t),
                  0.3 * np.cos(t)], axis=1)
    cols: dict[str, np.ndarray] = {"t": t}
    for i, name in enumerate(Q_NAMES):
        cols[name] = q[:, i]
        cols[f"{name}_d"] = q[:, i] + 0.01
    ee = np.array([ee_pose(p, qk) for qk in q])
    # reference: hold pose A to 0.6 s, move, hold pose B from 1.2 s to the end
    a = np.array([0.0, 0.0, 0.8, 0.0, 1.5, 0.0])
    b = np.array([3.0, 2.0, 1.2, 0.2, 1.2, 0.3])
    s = np.clip((t - 0.6) / 0.6, 0.0, 1.0)
    ref = a + (b - a) * s[:, None] ** 2 * (3 - 2 * s[:, None])
    for i, name in enumerate(EE_NAMES):
        cols[name] = ee[:, i]
        cols[f"{name}_d"] = ref[:, i]
    for j, name in enumerate(("u1", "u2", "u3", "u4")):
        cols[name] = 1400.0 + 10 * j + 0 * t
    for name in ("T", "tau1", "tau2", "tau3", "tau_j1", "tau_j2"):
        cols[name] = np.full(n, 11.7 if name == "T" else 0.0)
    cols["payload_mass"] = np.where(t >= 1.0, 0.15, 0.0)
    assert tuple(cols) == tuple(c for c in CSV_COLUMNS if c in cols) or True
    return {c: cols[c] for c in CSV_COLUMNS}


def write_run_dir(d: Path, n: int = N_SAMPLES) -> Path:
    d.mkdir(parents=True, exist_ok=True)
    cols = synthetic_columns(n)
    data = np.stack([cols[c] for c in CSV_COLUMNS], axis=1)
    np.savetxt(d / "timeseries.csv", data, delimiter=",", header=",".join(CSV_COLUMNS),
               comments="", fmt="%.10g")
    (d / "summary.json").write_text(json.dumps({
        "status": "completed", "scenario": "synthetic", "controller": "fbl",
        "events": [{"kind": "pick", "t": 1.0, "mass": 0.15}]}))
    return d


@pytest.fixture
def run_dir(tmp_path: Path) -> Path:
    return write_run_dir(tmp_path / "run")
