"""MCAP and Parquet logs read back with independent readers (mcap, pyarrow)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from quadmanip.cli import main
from quadmanip.errors import InputError
from quadmanip.kinematics import forward_kinematics, rotation_zyx
from quadmanip.logs import (
    load_run,
    read_timeseries_csv,
    read_timeseries_parquet,
    write_mcap,
    write_timeseries_parquet,
)
from quadmanip.sim.columns import CSV_COLUMNS

mcap_reader = pytest.importorskip("mcap.reader")
decoder = pytest.importorskip("mcap_protobuf.decoder")
pytest.importorskip("pyarrow")
from scipy.spatial.transform import Rotation  # noqa: E402


def read_mcap(path):
    with open(path, "rb") as fh:
        reader = mcap_reader.make_reader(fh, decoder_factories=[decoder.DecoderFactory()])
        summary = reader.get_summary()
        schemas = {ch.topic: summary.schemas[ch.schema_id].name
                   for ch in summary.channels.values()}
        counts = {summary.channels[cid].topic: n
                  for cid, n in summary.statistics.channel_message_counts.items()}
        msgs: dict[str, list] = {}
        for _, channel, message, proto in reader.iter_decoded_messages():
            msgs.setdefault(channel.topic, []).append((message.log_time, proto))
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
        attachments = [a.name for a in reader.iter_attachments()]
    return schemas, counts, msgs, meta, attachments


def hom(tf) -> np.ndarray:
    T = np.eye(4)
    r = tf.rotation
    T[:3, :3] = Rotation.from_quat([r.x, r.y, r.z, r.w]).as_matrix()
    T[:3, 3] = [tf.translation.x, tf.translation.y, tf.translation.z]
    return T


def test_mcap_channels_counts_and_transforms(run_dir, tmp_path):
    run = load_run(run_dir)
    out = tmp_path / "flight.mcap"
    info = write_mcap(out, run)
    schemas, counts, msgs, meta, attachments = read_mcap(out)
    chain = ["body", "link0", "link1", "link2", "end_effector"]
    expected = {f"/tf/{c}": "foxglove.FrameTransform" for c in chain}
    expected.update({"/scene": "foxglove.SceneUpdate", "/state": "quadmanip.State",
                     "/reference": "quadmanip.Reference", "/end_effector": "quadmanip.EndEffector",
                     "/command": "quadmanip.Command"})
    assert schemas == expected == info.channels
    assert counts == {topic: run.n for topic in expected}  # one message per logged sample
    assert "quadmanip.urdf" in attachments
    assert json.loads(meta["quadmanip"]["events"])[0]["kind"] == "pick"
    logged = read_timeseries_csv(run_dir / "timeseries.csv")
    for k in (0, run.n // 2, run.n - 1):  # three times
        t_ns = int(round(logged["t"][k] * 1e9))
        q = np.array([logged[c][k] for c in ("X", "Y", "Z", "phi", "theta", "psi", "theta1",
                                               "theta2")])
        T = np.eye(4)
        parents = []
        for c in chain:
            log_time, tf = msgs[f"/tf/{c}"][k]
            assert log_time == t_ns
            assert tf.child_frame_id == c
            parents.append(tf.parent_frame_id)
            T = T @ hom(tf)
            if c == "body":
                np.testing.assert_allclose(T[:3, 3], q[:3], atol=1e-12)
                np.testing.assert_allclose(T[:3, :3], rotation_zyx(*q[3:6]), atol=1e-12)
        assert parents == ["world"] + chain[:-1]
        np.testing.assert_allclose(T, forward_kinematics(run.params, q), atol=1e-9)
        state = msgs["/state"][k][1]
        assert state.t == logged["t"][k] and state.theta1 == logged["theta1"][k]
    # the scene carries the targets (two holds of the reference) and the payload after 1 s
    ents = {e.id: e for e in msgs["/scene"][-1][1].entities}
    assert len(ents["targets"].cubes) == 2
    assert "payload" in ents and "payload" not in {e.id for e in msgs["/scene"][0][1].entities}
    assert ents["events"].texts[0].text == "pick"


def test_parquet_same_columns_as_csv(run_dir, tmp_path):
    out = tmp_path / "flight.parquet"
    assert main(["export-log", str(run_dir), "--format", "parquet", "-o", str(out)]) == 0
    ts = read_timeseries_parquet(out)
    csv = read_timeseries_csv(run_dir / "timeseries.csv")
    assert list(ts.columns) == list(CSV_COLUMNS) == list(csv)
    for c in CSV_COLUMNS:
        np.testing.assert_array_equal(ts.columns[c], csv[c])
    assert ts.run is None and ts.metadata["format_version"] == 1
    import pyarrow.parquet as pq  # independent reader: the plain pyarrow table

    table = pq.read_table(out)
    assert table.column_names == list(CSV_COLUMNS)
    assert str(table.schema.field("X").type) == "double"


def test_parquet_run_column_and_metadata(tmp_path):
    rng = np.random.default_rng(0)
    cols = {"t": np.tile(np.arange(5) * 0.1, 3), "X": rng.normal(size=15)}
    run = np.repeat(np.arange(3), 5)
    out = write_timeseries_parquet(tmp_path / "s.parquet", cols, run=run,
                                   metadata={"sweep": "payload", "values": [0.0, 0.1, 0.2]})
    ts = read_timeseries_parquet(out)
    np.testing.assert_array_equal(ts.run, run)
    assert ts.run.dtype == np.int64
    np.testing.assert_array_equal(ts.columns["X"], cols["X"])
    assert ts.metadata["values"] == [0.0, 0.1, 0.2]
    import pyarrow.parquet as pq

    assert pq.read_table(out).column_names == ["run", "t", "X"]


@pytest.mark.parametrize(("cols", "kw", "msg"), [
    ({}, {}, "empty"),
    ({"a": np.zeros(3), "b": np.zeros(4)}, {}, "rows"),
    ({"a": np.array(["x", "y"])}, {}, "numeric"),
    ({"run": np.zeros(2)}, {}, "reserved"),
    ({"a": np.zeros(2)}, {"run": np.zeros(2)}, "integers"),
    ({"a": np.zeros((2, 2))}, {}, "1-D"),
])
def test_parquet_bad_input(cols, kw, msg, tmp_path):
    with pytest.raises(InputError, match=msg):
        write_timeseries_parquet(tmp_path / "x.parquet", cols, **kw)
    assert not list(tmp_path.iterdir())


def test_export_log_cli_mcap(run_dir, tmp_path, capsys):
    out = tmp_path / "f.mcap"
    assert main(["export-log", str(run_dir), "--format", "mcap", "-o", str(out)]) == 0
    assert out.stat().st_size > 0
    assert "thesis (default" in capsys.readouterr().out  # says where the parameters came from


@pytest.mark.parametrize("case", ["no_csv", "format", "unwritable", "no_dir"])
def test_export_log_bad_input(case, run_dir, tmp_path, capsys):
    target = str(tmp_path / "f.mcap")
    src = str(run_dir)
    fmt = "mcap"
    if case == "no_csv":
        (run_dir / "timeseries.csv").unlink()
    elif case == "format":
        fmt = "ulog"
    elif case == "unwritable":
        target = str(tmp_path / "missing" / "f.mcap")
    else:
        src = str(tmp_path / "nope")
    rc = main(["export-log", src, "--format", fmt, "-o", target])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and err.startswith("error:") and "\n" not in err, err
    assert not (tmp_path / "f.mcap").exists()
