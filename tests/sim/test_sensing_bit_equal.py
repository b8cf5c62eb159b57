"""The sensing stage stays bit for bit what it was (issue 12, item 4: sensors as one table).

The reference in ``tests/data/sensing_reference.json`` was computed by main at b882863
(bit-equal, on the machine of that session, to main at 6aef82f before the sensor-table
rework): the streams of :func:`quadmanip.sensors.simulate_sensors` on a fixed trajectory,
and a short ``thesis_dcm`` run on estimates (sensor streams, the estimate the controller
was given, the true state, the summary's error figures).  The run pins the attitude preset
to ``thesis``: the flight default changed to ``robust`` in the same issue, and what is
checked here is the sensing and estimation plumbing, not the filter.

Each array is kept as 17 evenly spaced samples, its mean and its largest magnitude, and
compared to ``rtol = atol = 1e-9``, not by digest.  Why: numba compiles for the host CPU,
and the same commit gives runs that differ in the last bits on another processor (the
digests of 6aef82f, recorded on an Intel machine, failed for main itself on an AMD EPYC:
the dynamics' floating-point order differs, by ~1e-16 relative, and 4 s of closed-loop
flight carries that to ~1e-13).  A plumbing error (a stream delayed by a sample, a
measurement handed to the wrong update, a noise draw consumed out of turn) moves these
figures by 1e-4 or more.

Regenerate (only for a change that is meant to alter the numbers, and say so in the
commit): ``python tests/sim/test_sensing_bit_equal.py --write``.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np

from quadmanip.sensors import SensorSuite, simulate_sensors
from quadmanip.sim import load_scenario, simulate
from quadmanip.sim.columns import EST_NAMES
from quadmanip.state import IPHI, IPSI, ITHETA, IX, IY, IZ, NQ, NV, Q_NAMES, V_NAMES

REFERENCE = Path(__file__).resolve().parents[1] / "data" / "sensing_reference.json"
RTOL = ATOL = 1e-9
STREAM_FIELDS = ("t_imu", "gyro", "accel", "t_mag", "mag", "t_baro", "baro", "t_sonar",
                 "sonar", "t_gps", "gps", "gps_vel")


def _digest(a: np.ndarray) -> list[float]:
    """17 evenly spaced samples of the flattened array, its mean and its largest
    magnitude (NaN kept as NaN; the JSON writes them as ``NaN``)."""
    a = np.ascontiguousarray(a, dtype=np.float64).ravel()
    if a.size == 0:
        return []
    idx = np.unique(np.linspace(0, a.size - 1, 17).round().astype(int))
    fin = a[np.isfinite(a)]
    return [float(x) for x in a[idx]] + [float(np.mean(fin)) if fin.size else math.nan,
                                         float(np.max(np.abs(fin))) if fin.size else math.nan]


def _close(got: list[float] | float, want: list[float] | float) -> bool:
    g, w = np.atleast_1d(np.asarray(got, float)), np.atleast_1d(np.asarray(want, float))
    return g.shape == w.shape and bool(np.allclose(g, w, rtol=RTOL, atol=ATOL, equal_nan=True))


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


def stream_digests(streams) -> dict[str, list[float]]:
    return {f: _digest(getattr(streams, f)) for f in STREAM_FIELDS}


def compute() -> dict[str, dict[str, list[float]]]:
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
    run["summary_errors"] = _numbers([summ["errors"], summ["estimation"]])
    return {"simulate_sensors": stream_digests(s), "thesis_dcm_run": run}


def _numbers(tree) -> list[float]:
    """Every number of a JSON-like tree, in sorted-key order."""
    if isinstance(tree, dict):
        return [x for k in sorted(tree) for x in _numbers(tree[k])]
    if isinstance(tree, (list, tuple)):
        return [x for v in tree for x in _numbers(v)]
    if isinstance(tree, bool) or tree is None or isinstance(tree, str):
        return []
    return [float(tree)]


def test_sensor_streams_and_a_run_on_estimates_equal_main():
    expected = json.loads(REFERENCE.read_text())
    got = compute()
    for group, want in expected.items():
        diff = [k for k in want if k not in got[group] or not _close(got[group][k], want[k])]
        assert not diff, f"{group}: differs from main (rtol {RTOL}) in {diff}"


def test_the_comparison_can_fail():
    """A plumbing slip of the kind the test is for (a stream shifted by one sample)
    moves the figures far outside the tolerance."""
    t, q, v, vd = _trajectory()
    s = simulate_sensors(t, q, v, vd, SensorSuite(), rng=np.random.default_rng(7))
    assert not _close(_digest(np.roll(s.gyro, 1, axis=0)), _digest(s.gyro))
    assert _close(_digest(s.gyro * (1 + 1e-13)), _digest(s.gyro))


if __name__ == "__main__" and "--write" in sys.argv:
    REFERENCE.write_text(json.dumps(compute(), indent=1, sort_keys=True) + "\n")
