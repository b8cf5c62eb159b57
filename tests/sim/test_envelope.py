"""The run's envelope: ``status = "lost"`` (issue 11, item 4)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from quadmanip.cli import main
from quadmanip.params import thesis
from quadmanip.sim import Scenario, default_scenario, simulate
from quadmanip.sim.columns import COL, N_LOG
from quadmanip.sim.envelope import Envelope, lost_radius


def _log(err: np.ndarray, dt: float) -> np.ndarray:
    log = np.zeros((err.size, N_LOG))
    log[:, COL["t"]] = np.arange(err.size) * dt
    log[:, COL["ee_pos_err"]] = err
    return log


def _first_lost(err: np.ndarray, radius: float, n: int) -> int | None:
    run = 0
    for k, e in enumerate(err):
        run = run + 1 if not e <= radius else 0
        if run >= n:
            return k
    return None


@settings(max_examples=60, deadline=None)
@given(err=st.lists(st.sampled_from([0.0, 0.5, 2.0, float("nan")]), min_size=1, max_size=80),
       cuts=st.lists(st.integers(1, 79), max_size=6), n=st.integers(1, 12))
def test_verdict_does_not_depend_on_the_chunks(err, cuts, n):
    """The incremental check gives the verdict of a plain sample-by-sample count,
    whatever the chunk boundaries."""
    e = np.array(err)
    log = _log(e, 0.1)
    env = Envelope(1.0, n * 0.1, 0.1, thesis())
    bounds = sorted({0, e.size, *[c for c in cuts if c < e.size]})
    got = None
    for k0, k1 in zip(bounds[:-1], bounds[1:], strict=True):
        v = env.update(log, k0, k1)
        if v is not None:
            got = v.k
            break
    assert got == _first_lost(e, 1.0, n)


def test_default_radius():
    assert lost_radius(None, "none") == 1.0
    assert lost_radius(None, "dcm") == 5.0
    assert lost_radius(0.3, "dcm") == 0.3


def _tight(tmp_path=None) -> Scenario:
    sc = default_scenario().with_controller("dflc")
    d = sc.model_dump()
    d["duration"] = 12.0
    d["target"] = d["target"][:1]
    d["payload"] = []
    d["sim"] = {**d["sim"], "lost_radius": 0.02, "lost_time": 0.5}
    return Scenario.model_validate(d)


def test_lost_run_stops_with_time_and_cause():
    r = simulate(_tight())
    assert r.status == "lost"
    assert r.message.startswith("lost at t = ")
    assert "output bound" in r.message
    t_lost = float(r.t[-1])
    assert t_lost < 12.0
    err = r["ee_pos_err"]
    n = round(0.5 / 1.8e-3)
    assert np.all(err[-n:] > 0.02)  # outside for the whole lost_time before the verdict
    s = r.summary()
    assert s["status"] == "lost" and not s["stable"]
    assert set(s["output_bound_s"]) == {"z", "phi", "theta", "psi", "theta1", "theta2"}


def test_lost_exits_3(tmp_path):
    path = tmp_path / "tight.toml"
    sc = _tight()
    import tomllib  # noqa: F401  (the writer below is the scenario's own dump)

    lines = ['name = "tight"', "duration = 12.0", 'controller = "dflc"',
             "[[target]]", "t_start = 0.0", "t_arrive = 10.0",
             f"position = {list(sc.target[0].position)}",
             f"orientation = {list(sc.target[0].orientation)}",
             "[sim]", "lost_radius = 0.02", "lost_time = 0.5"]
    path.write_text("\n".join(lines) + "\n")
    rc = main(["simulate", str(path), "--no-plots", "--out", str(tmp_path / "out")])
    assert rc == 3
    import json

    s = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert s["status"] == "lost" and s["message"].startswith("lost at t = ")


def test_completed_run_reports_output_bounds():
    sc = _tight()
    d = sc.model_dump()
    d["sim"] = {**d["sim"], "lost_radius": None, "lost_time": 2.0}
    r = simulate(Scenario.model_validate(d))
    assert r.status == "completed", r.message
    ob = r.summary()["output_bound_s"]
    assert all(v["time_s"] >= v["longest_s"] >= 0.0 for v in ob.values())
    pytest.importorskip("numpy")


def test_guard_stops_the_loop_and_changes_nothing():
    """run() checks the envelope between chunks and stops once lost; the result is bit
    for bit the one of flying the whole mission and judging afterwards."""
    from quadmanip.sim.engine import Engine

    guarded = Engine(_tight())
    r1 = guarded.run()
    whole = Engine(_tight())
    whole.advance()  # no guard: flown to the end
    r2 = whole.result()
    assert guarded.lost_stop and guarded.done and guarded.k < guarded.n_samples
    assert not whole.lost_stop and whole.k == whole.n_samples
    assert r1.status == r2.status == "lost" and r1.message == r2.message
    np.testing.assert_array_equal(r1.log, r2.log)
    assert r1.summary()["output_bound_s"] == r2.summary()["output_bound_s"]
