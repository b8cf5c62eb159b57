"""Sweep runner: same rows on every backend, resume after an interruption, failures
recorded without stopping the sweep, CLI on random missions."""

from __future__ import annotations

import copy

import numpy as np
import pandas as pd
import pytest

from quadmanip.cli import main
from quadmanip.sim import simulate
from quadmanip.sim.missions import MissionKnobs
from quadmanip.sweep import MACHINE_DEPENDENT, collect, mission_runs, run_sweep
from quadmanip.sweep.runner import flatten
from quadmanip.sweep.spec import sweep_from_dict

pytest.importorskip("pyarrow")

# short missions (about 10 s flown): the backends' plumbing, not the flight, is tested
KN = MissionKnobs.make(targets=(1, 2), distance=(0.0, 3.0), altitude=(1.0, 2.0),
                       hold=(2.0, 3.0), event_hold=(6.5, 7.0), event_delay=0.5,
                       payloads=(0, 1))


def _comparable(df: pd.DataFrame) -> pd.DataFrame:
    return df.drop(columns=[c for c in MACHINE_DEPENDENT if c in df.columns])


@pytest.fixture(scope="module")
def runs():
    return mission_runs(5, seed=2, knobs=KN)


@pytest.fixture(scope="module")
def reference(runs, tmp_path_factory):
    out = tmp_path_factory.mktemp("ref")
    run_sweep(runs, out, backend="inprocess", chunk_size=2)
    return pd.read_parquet(out / "runs.parquet")


def test_rows_are_the_summaries_of_simulate(runs, reference):
    assert len(reference) == 5 and list(reference["run"]) == list(range(5))
    for i in (0, 3):
        s = flatten(simulate(runs[i].scenario).summary())
        row = reference.iloc[i]
        assert row["status"] == s["status"]
        for k, v in s.items():
            if k in MACHINE_DEPENDENT or k in ("status", "message"):
                continue
            if isinstance(v, float):
                assert row[k] == v or (np.isnan(v) and np.isnan(row[k])), k
            elif v is not None:
                assert row[k] == v, k
    assert (reference["mission.index"] == np.arange(5)).all()


@pytest.mark.parametrize(("backend", "chunk"), [("inprocess", 5), ("pool", 1), ("dask", 1)])
def test_backends_give_identical_rows(backend, chunk, runs, reference, tmp_path):
    """Two threads of the in-process batch, two worker processes (pool; Dask
    LocalCluster) give the rows of one thread exactly."""
    if backend == "dask":
        pytest.importorskip("distributed")
    run_sweep(runs, tmp_path, backend=backend, workers=2, chunk_size=chunk)
    df = pd.read_parquet(tmp_path / "runs.parquet")
    pd.testing.assert_frame_equal(_comparable(df), _comparable(reference), check_exact=True)


def test_interrupted_sweep_resumes(runs, reference, tmp_path):
    calls = []

    def stop_after_two_chunks(done, total, steps, elapsed):
        calls.append(done)
        if len(calls) == 3:  # the first call reports the start
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_sweep(runs, tmp_path, backend="inprocess", chunk_size=2,
                  progress=stop_after_two_chunks)
    assert not (tmp_path / "runs.parquet").exists()
    assert len(collect(tmp_path)) == 4  # two finished chunks kept
    with pytest.raises(Exception, match="--resume"):
        run_sweep(runs, tmp_path, backend="inprocess", chunk_size=2)
    with pytest.raises(Exception, match="other runs"):
        run_sweep(runs[:3], tmp_path, backend="inprocess", chunk_size=2, resume=True)
    out = run_sweep(runs, tmp_path, backend="inprocess", chunk_size=3, resume=True)
    assert out.n_resumed == 4  # the sweep's own chunk size is kept
    df = pd.read_parquet(tmp_path / "runs.parquet")
    pd.testing.assert_frame_equal(_comparable(df), _comparable(reference), check_exact=True)
    assert not list(tmp_path.rglob("*.part*"))  # no temporary file left


def test_a_diverged_run_is_recorded_and_the_sweep_goes_on(tmp_path):
    data = {"name": "short", "duration": 6.0,
            "target": [{"t_start": 0.0, "t_arrive": 4.0, "position": [0.5, 0.0, 1.0],
                        "orientation": [0.0, 0.6, 0.0]}],
            "sweep": {"grid": {"sim.max_tilt": [1e-4, 1.5]}}}
    spec = sweep_from_dict(copy.deepcopy(data), "t.toml")
    out = run_sweep(spec.runs(), tmp_path)
    df = pd.read_parquet(out.runs_path)
    assert list(df["status"]) == ["diverged", "completed"]
    assert "diverged at t" in df["message"][0]
    assert list(df["sim.max_tilt"]) == [1e-4, 1.5]
    assert out.status_counts == {"diverged": 1, "completed": 1}


def test_cli_missions(tmp_path, capsys):
    out = tmp_path / "m"
    assert main(["sweep", "--missions", "2", "--seed", "4", "--out", str(out),
                 "--no-plots"]) == 0
    df = pd.read_parquet(out / "runs.parquet")
    assert len(df) == 2 and set(df["status"]) <= {"completed", "diverged", "lost"}
    assert (out / "summary.md").read_text().startswith("# sweep missions-2-seed4-fbl")
    text = capsys.readouterr().out
    assert "vehicle-steps/s" in text


def test_decimated_time_series_with_a_run_column(runs, tmp_path):
    from quadmanip.sim.columns import CSV_COLUMNS

    run_sweep(runs[:3], tmp_path, chunk_size=2, timeseries_every=50)
    ts = pd.read_parquet(tmp_path / "timeseries")
    assert list(ts.columns) == ["run", *CSV_COLUMNS]
    assert sorted(set(ts["run"])) == [0, 1, 2]
    for i in (0, 2):
        res = simulate(runs[i].scenario)
        got = ts[ts["run"] == i].sort_values("t")
        np.testing.assert_array_equal(got["t"].to_numpy(), res["t"][::50])
        np.testing.assert_array_equal(got["x_ee"].to_numpy(), res["x_ee"][::50])
    with pytest.raises(Exception, match="--timeseries"):
        run_sweep(runs[:3], tmp_path, chunk_size=2, resume=True)
