"""The sensing stage stays bit for bit what it was (issue 12, item 4: sensors as one table).

The digests in ``tests/data/sensing_digests.json`` were computed by main at 6aef82f, before
the sensor-table rework: the streams of :func:`quadmanip.sensors.simulate_sensors` on a fixed
trajectory, and a short ``thesis_dcm`` run on estimates (sensor streams, the estimate the
controller was given, the true state, the summary's error figures).  The run pins the
attitude preset to ``thesis``: the flight default changed to ``robust`` in the same issue,
and what is checked here is the sensing and estimation plumbing, not the filter.

Regenerate (only for a change that is meant to alter the numbers, and say so in the
commit): ``python tests/sim/test_sensing_bit_equal.py --write``.
"""

from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path

import numpy as np

from quadmanip.sensors import SensorSuite, simulate_sensors
from quadmanip.sim import load_scenario, simulate
from quadmanip.sim.columns import EST_NAMES
from quadmanip.state import IPHI, IPSI, ITHETA, IX, IY, IZ, NQ, NV, Q_NAMES, V_NAMES

DIGESTS = Path(__file__).resolve().parents[1] / "data" / "sensing_digests.json"
STREAM_FIELDS = ("t_imu", "gyro", "accel", "t_mag", "mag", "t_baro", "baro", "t_sonar",
                 "sonar", "t_gps", "gps", "gps_vel")


def _digest(a: np.ndarray) -> str:
    return hashlib.sha256(np.ascontiguousarray(a, dtype=np.float64).tobytes()).hexdigest()[:32]


def _trajectory() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """3 s at 1 kHz: a climb with a swaying attitude (closed form, differentiated)."""
    t = np.arange(0.0, 3.0 + 1e-9, 1e-3)
    q, v, vd = np.zeros((t.size, NQ)), np.zeros((t.size, NV)), np.zeros((t.size, NV))
    w = 2.0 * np.pi * 0.7
    q[:, IX], v[:, IX], vd[:, IX] = 0.5 * np.sin(w * t), 0.5 * w * np.cos(w * t), \
        -0.5 * w * w * np.sin(w * t)
    q[:, IY] = 0.2 * t * t
    v[:, IY] = 0.4 * t
    vd[:, IY] = 0.4
    q[:, IZ] = 1.0 + 0.3 * t
    v[:, IZ] = 0.3
    q[:, IPHI] = 0.2 * np.sin(w * t)
    v[:, IPHI] = 0.2 * w * np.cos(w * t)
    q[:, ITHETA] = 0.1 * np.cos(w * t)
    v[:, ITHETA] = -0.1 * w * np.sin(w * t)
    q[:, IPSI] = 0.5 * t
    v[:, IPSI] = 0.5
    return t, q, v, vd


def stream_digests(streams) -> dict[str, str]:
    return {f: _digest(getattr(streams, f)) for f in STREAM_FIELDS}


def compute() -> dict[str, dict[str, str]]:
    t, q, v, vd = _trajectory()
    s = simulate_sensors(t, q, v, vd, SensorSuite(), rng=np.random.default_rng(7))
    sc = load_scenario("thesis_dcm")
    sc = sc.model_copy(update={
        "duration": 4.0, "payload": (), "target": sc.target[:1],
        "sensors": sc.sensors.model_copy(update={"preflight": 2.0, "seed": 5}),
        "estimator_gains": {"attitude": {"preset": "thesis"}}})
    r = simulate(sc)
    run = {f"stream_{k}": d for k, d in stream_digests(r.sensor_streams()).items()}
    for name in EST_NAMES + Q_NAMES[:6] + V_NAMES[:6]:
        run[f"column_{name}"] = _digest(r[name])
    summ = r.summary()
    run["summary_errors"] = hashlib.sha256(
        json.dumps([summ["errors"], summ["estimation"]], sort_keys=True).encode()
    ).hexdigest()[:32]
    return {"simulate_sensors": stream_digests(s), "thesis_dcm_run": run}


def test_sensor_streams_and_a_run_on_estimates_are_bit_equal_to_main():
    expected = json.loads(DIGESTS.read_text())
    got = compute()
    for group, want in expected.items():
        diff = [k for k in want if got[group].get(k) != want[k]]
        assert not diff, f"{group}: not bit-equal to main in {diff}"


if __name__ == "__main__" and "--write" in sys.argv:
    DIGESTS.write_text(json.dumps(compute(), indent=1, sort_keys=True) + "\n")
