"""``quadmanip simulate --log-format mcap|parquet --animate`` on a short flight."""

from __future__ import annotations

import numpy as np
import pytest

from quadmanip.cli import main
from quadmanip.logs import read_timeseries_csv, read_timeseries_parquet
from quadmanip.sim.columns import CSV_COLUMNS, EST_NAMES

pytest.importorskip("mcap")
pytest.importorskip("imageio_ffmpeg")

SCENARIO = """
name = "short test flight"
duration = 0.2
controller = "fbl"
[[target]]
t_start = 0.0
t_arrive = 0.2
position = [0.2, 0.1, 0.1]
orientation = [0.5, 0.5, 0.5]
[[payload]]
mass = 0.1
pick = 0.1
"""


@pytest.fixture(scope="module")
def scenario(tmp_path_factory):
    p = tmp_path_factory.mktemp("sc") / "short.toml"
    p.write_text(SCENARIO)
    return p


def test_simulate_writes_mcap_and_animation(scenario, tmp_path):
    from test_logs import read_mcap

    out = tmp_path / "run"
    assert main(["simulate", str(scenario), "--no-plots", "--out", str(out), "--log-format",
                 "mcap", "--animate"]) == 0
    n = read_timeseries_csv(out / "timeseries.csv")["t"].shape[0]
    schemas, counts, msgs, _, _ = read_mcap(out / "flight.mcap")
    assert set(counts.values()) == {n}
    # a run in memory has the columns timeseries.csv drops: velocities and estimates
    assert schemas["/estimate"] == "quadmanip.Estimate"
    est = msgs["/estimate"][-1][1]
    assert {f.name for f in est.DESCRIPTOR.fields} == {"t", *EST_NAMES}
    assert hasattr(msgs["/state"][0][1], "theta1_dot")
    assert (out / "flight.mp4").stat().st_size > 0


def test_simulate_writes_parquet(scenario, tmp_path):
    out = tmp_path / "run"
    assert main(["simulate", str(scenario), "--no-plots", "--out", str(out), "--log-format",
                 "parquet"]) == 0
    ts = read_timeseries_parquet(out / "flight.parquet")
    csv = read_timeseries_csv(out / "timeseries.csv")
    assert list(ts.columns) == list(CSV_COLUMNS)
    for c in CSV_COLUMNS:  # the CSV keeps 10 significant digits, Parquet all of them
        np.testing.assert_allclose(ts.columns[c], csv[c], rtol=1e-9, atol=1e-12)


def test_simulate_bad_log_format_fails_before_the_run(scenario, tmp_path, capsys):
    assert main(["simulate", str(scenario), "--out", str(tmp_path / "r"), "--log-format",
                 "ulog"]) == 2
    assert "allowed values are mcap, parquet" in capsys.readouterr().err
    assert not (tmp_path / "r").exists()
