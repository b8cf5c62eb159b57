"""quadmanip.atomic: outputs are complete or absent, inputs are never overwritten."""

from __future__ import annotations

import json
import math
import os

import numpy as np
import pytest

from quadmanip.atomic import (
    COMPLETE,
    PARTIAL,
    PROVENANCE,
    atomic_file,
    atomic_folder,
    atomic_path,
    check_output,
    is_complete,
    provenance,
    short_name,
    strict_json,
    write_json,
    write_text,
)
from quadmanip.errors import InputError, Interrupted


def _run(folder, text):
    with atomic_folder(folder, record={"run": text}) as d:
        (d / "summary.json").write_text(text)


def test_folder_is_swapped_in_complete(tmp_path):
    out = tmp_path / "run"
    _run(out, "old")
    assert is_complete(out) and (out / "summary.json").read_text() == "old"
    assert json.loads((out / PROVENANCE).read_text()) == {"run": "old"}
    _run(out, "new")
    assert (out / "summary.json").read_text() == "new"
    # nothing left beside it but the run (no staging, no lock, no old copy)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]


@pytest.mark.parametrize("exc,partial", [(KeyboardInterrupt(), True),
                                         (Interrupted(15), True),
                                         (RuntimeError("boom"), False)])
def test_interrupted_or_failed_write_keeps_the_previous_run(tmp_path, exc, partial):
    out = tmp_path / "run"
    _run(out, "old")
    with pytest.raises(type(exc)), atomic_folder(out) as d:
        (d / "timeseries.csv").write_text("half a file")
        raise exc
    assert (out / "summary.json").read_text() == "old" and is_complete(out)
    part = tmp_path / "run.partial"
    assert part.is_dir() == partial
    if partial:
        assert (part / PARTIAL).is_file() and not (part / COMPLETE).exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_two_writers_cannot_interleave(tmp_path):
    out = tmp_path / "run"
    with atomic_folder(out) as d:
        (d / "a").write_text("first")
        with pytest.raises(InputError, match="is being written by pid"), atomic_folder(out):
            pass
    assert (out / "a").read_text() == "first"
    _run(out, "after")  # the lock is released


def test_a_folder_that_is_not_a_run_is_not_replaced(tmp_path):
    home = tmp_path / "home"
    home.mkdir()
    (home / "thesis.tex").write_text("precious")
    with pytest.raises(InputError, match="not a quadmanip run folder"):
        check_output(home, kind="folder")
    assert (home / "thesis.tex").read_text() == "precious"


def test_output_equal_to_or_containing_an_input_is_refused(tmp_path):
    src = tmp_path / "in.csv"
    src.write_text("t\n0\n")
    link = tmp_path / "link.csv"
    link.symlink_to(src)
    for target in (src, link, tmp_path / "." / "in.csv"):
        with pytest.raises(InputError, match="also an input"):
            check_output(target, inputs=[src])
    with pytest.raises(InputError, match="contains the input"):
        check_output(tmp_path, inputs=[src], kind="folder")
    assert src.read_text() == "t\n0\n"


@pytest.mark.parametrize("target,why", [("/proc/quadmanip/out.csv", "cannot create|not writable"),
                                        ("FILE/out.csv", "is a file"),
                                        ("x" * 300 + ".csv", "path component of 304 bytes")])
def test_unwritable_outputs_are_refused_before_work(tmp_path, target, why):
    (tmp_path / "FILE").write_text("")
    t = target if target.startswith("/") else tmp_path / target
    with pytest.raises(InputError, match=why):
        check_output(t)


def test_atomic_file_and_path_leave_the_old_file_on_error(tmp_path):
    f = tmp_path / "out.csv"
    write_text(f, "old")
    with pytest.raises(RuntimeError), atomic_file(f) as fh:
        fh.write("new, half")
        raise RuntimeError
    with pytest.raises(RuntimeError), atomic_path(f) as p:
        np.savetxt(p, np.ones(3))
        raise RuntimeError
    assert f.read_text() == "old" and sorted(os.listdir(tmp_path)) == ["out.csv"]
    with atomic_path(f) as p:
        np.savetxt(p, np.ones(3))
    assert np.loadtxt(f).tolist() == [1.0, 1.0, 1.0]
    assert oct(f.stat().st_mode & 0o777) != oct(0o600)  # umask, not mkstemp's 0600


def test_strict_json_has_no_nan_tokens(tmp_path):
    obj = {"a": math.nan, "b": [1.0, math.inf], "c": np.float64(-np.inf), "d": np.arange(2),
           "e": {"f": np.nan}}
    out = strict_json(obj)
    assert out["a"] is None and out["b"] == [1.0, None] and out["d"] == [0, 1]
    assert out["nulls"] == {"a": "NaN", "b[1]": "Infinity", "c": "-Infinity", "e.f": "NaN"}
    write_json(tmp_path / "s.json", obj)
    text = (tmp_path / "s.json").read_text()
    assert "NaN" not in text.replace('"NaN"', "") and "Infinity" not in text.replace(
        '"Infinity"', "").replace('"-Infinity"', "")
    json.loads(text, parse_constant=lambda c: pytest.fail(f"token {c}"))


def test_short_name_shortens_instead_of_refusing():
    long = "pick and place " * 20
    a, b = short_name(long), short_name(long + "!")
    assert len(a) <= 80 and a != b and a.startswith("pick-and-place")
    assert short_name("thesis pick and place") == "thesis-pick-and-place"


def test_provenance_names_version_commit_scenario_params_seeds():
    from quadmanip.params import thesis
    from quadmanip.sim import default_scenario

    rec = provenance(scenario=default_scenario(), params=thesis(), seeds={"sensors": 3})
    assert rec["version"] and "git_commit" in rec and rec["seeds"] == {"sensors": 3}
    assert rec["scenario"]["duration"] == 80.0 and rec["params"]["body"]["m"] == 1.0
    json.dumps(strict_json(rec), allow_nan=False)
