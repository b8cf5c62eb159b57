"""Faults of real processes (issue 16, parts 1 and 4): signals, full disk, two writers,
read-only caches and folders, Ctrl-C during the first compilation.

Each test runs the ``quadmanip`` command in a subprocess.  The number of kill runs
is small by default (the suite's time budget); ``QUADMANIP_FAULT_RUNS=40`` runs the
acceptance-size batch.
"""

from __future__ import annotations

import functools
import json
import os
import resource
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

import quadmanip
from quadmanip.atomic import atomic_folder, is_complete

HERE = Path(__file__).resolve().parent
SHORT = HERE / "short.toml"
SRC = Path(quadmanip.__file__).resolve().parents[1]
LAUNCH = ("import sys; sys.argv[0] = 'quadmanip'; from quadmanip.cli import _script; "
          "_script()")
RUNS = int(os.environ.get("QUADMANIP_FAULT_RUNS", "4"))
# 130/143: handled; -2/-15: the signal came while Python was still importing (before the
# command could install its handlers); nothing was written then either
INTERRUPTED = {signal.SIGINT: {130, -2}, signal.SIGTERM: {143, -15}}
ROOT = os.geteuid() == 0


@functools.cache
def _nobody_can_run() -> bool:
    """Root can drop to 'nobody' -- if nobody can also run this Python (a venv under
    /root cannot)."""
    if not ROOT:
        return False
    try:
        r = subprocess.run([sys.executable, "-c", "import quadmanip"], env=_env(),
                           preexec_fn=_as_nobody, capture_output=True, timeout=300,
                           check=False)
    except (OSError, subprocess.SubprocessError):
        return False
    return r.returncode == 0


NOBODY = pytest.mark.skipif("not _nobody_can_run()",
                            reason="needs a user without write access: run as root, with a "
                                   "Python that user 'nobody' can execute")


def _env(**extra: str) -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(SRC) + os.pathsep + env.get("PYTHONPATH", "")
    env.pop("QUADMANIP_DEBUG", None)
    env.update(extra)
    return env


def _popen(args, cwd=None, env=None, preexec_fn=None):
    return subprocess.Popen([sys.executable, "-c", LAUNCH, *map(str, args)], cwd=cwd,
                            env=env or _env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, preexec_fn=preexec_fn)


def _run(args, timeout=900, **kw):
    p = _popen(args, **kw)
    out, err = p.communicate(timeout=timeout)
    return p.returncode, out, err


def _as_nobody() -> None:
    os.setgid(65534)
    os.setuid(65534)


def _simulate(out: Path, **kw):
    return _run(["simulate", SHORT, "--out", out, "--no-plots"], **kw)


def _check_complete(out: Path, rows: int) -> None:
    assert is_complete(out)
    summary = json.loads((out / "summary.json").read_text(),
                         parse_constant=lambda c: pytest.fail(f"JSON token {c}"))
    assert summary["stable"] is True
    prov = json.loads((out / "provenance.json").read_text())
    assert prov["scenario"]["name"] == "short" and prov["version"] == quadmanip.__version__
    assert (out / "timeseries.csv").read_text().count("\n") == rows


@pytest.fixture(scope="module")
def previous(tmp_path_factory):
    """A completed run (the results an interrupted rerun must not damage) and its timing."""
    base = tmp_path_factory.mktemp("runs")
    out = base / "run"
    t0 = time.perf_counter()
    rc, _, err = _simulate(out)
    elapsed = time.perf_counter() - t0
    assert rc == 0, err
    rows = (out / "timeseries.csv").read_text().count("\n")
    return out, rows, elapsed


def test_signals_while_writing_over_a_previous_run(previous):
    out, rows, elapsed = previous
    rng = np.random.default_rng(16)
    outcomes: Counter[str] = Counter()
    for i in range(RUNS):
        sig = signal.SIGINT if i % 2 == 0 else signal.SIGTERM
        old = (out / "provenance.json").read_bytes()
        p = _popen(["simulate", SHORT, "--out", out, "--no-plots"])
        # most kills late in the run, where the results are written
        time.sleep(elapsed * rng.uniform(0.3, 1.05))
        p.send_signal(sig)
        _, err = p.communicate(timeout=900)
        assert "Traceback" not in err, err
        assert p.returncode == 0 or p.returncode in INTERRUPTED[sig], (p.returncode, err)
        _check_complete(out, rows)  # old results intact, or the new ones complete
        new = (out / "provenance.json").read_bytes() != old
        outcomes[f"{sig.name} rc={p.returncode} {'new' if new else 'old'}"] += 1
        leftovers = [q.name for q in out.parent.iterdir() if q.name.startswith(".")]
        assert not leftovers, leftovers
        partial = out.parent / "run.partial"
        if partial.exists():
            assert not is_complete(partial) and (partial / "PARTIAL").is_file()
            shutil.rmtree(partial)
    print(dict(outcomes))


def test_full_disk_is_one_line_and_keeps_the_previous_run(previous):
    out, rows, _ = previous
    old = (out / "timeseries.csv").read_bytes()

    def small_files() -> None:  # ulimit -f: the CSV (~425 kB) cannot be written
        resource.setrlimit(resource.RLIMIT_FSIZE, (100_000, 100_000))

    rc, _, err = _simulate(out, preexec_fn=small_files)
    assert rc == 2, err
    assert err.count("\n") == 1 and "timeseries.csv" in err and "file size limit" in err
    assert (out / "timeseries.csv").read_bytes() == old
    _check_complete(out, rows)
    assert not [q for q in out.parent.iterdir() if q.name.startswith(".")]


def test_second_writer_is_refused(previous):
    out, rows, _ = previous
    with atomic_folder(out) as staging:  # this process is writing the folder
        (staging / "marker").write_text("first writer")
        rc, _, err = _simulate(out)
    assert rc == 2 and "is being written by pid" in err, err
    assert (out / "marker").read_text() == "first writer"


@pytest.mark.parametrize("case", ["file", "proc", "input"])
def test_unusable_out_refused_before_the_run(tmp_path, case):
    f = tmp_path / "a-file"
    f.write_text("x")
    out = {"file": f, "proc": Path("/proc/quadmanip-run"), "input": HERE}[case]
    rc, _, err = _run(["simulate", SHORT, "--out", out, "--no-plots"])
    assert rc == 2 and err.count("\n") == 1, err
    assert f.read_text() == "x"


@NOBODY
def test_read_only_current_folder_writes_nothing_and_says_so(tmp_path):
    ro = Path(tempfile.mkdtemp(prefix="quadmanip-ro-"))  # root-owned 0755: nobody cannot write
    ro.chmod(0o755)
    try:
        rc, _, err = _run(["simulate", SHORT, "--no-plots"], cwd=ro, preexec_fn=_as_nobody)
        assert rc == 2 and "give --out" in err and "Traceback" not in err, err
        assert list(ro.iterdir()) == []
    finally:
        shutil.rmtree(ro)


def _imu_csv(folder: Path) -> Path:
    t = np.arange(400) * 0.01
    rows = np.column_stack([t, 0.1 * np.sin(t), 0 * t, 0 * t, 0 * t, 0 * t, 9.81 + 0 * t])
    f = folder / "imu.csv"
    np.savetxt(f, rows, delimiter=",", header="t,gx,gy,gz,ax,ay,az", comments="", fmt="%.6g")
    return f


@NOBODY
def test_read_only_numba_cache_falls_back_with_one_warning():
    work = Path(tempfile.mkdtemp(prefix="quadmanip-rocache-"))
    try:
        work.chmod(0o777)
        ro = work / "ro"
        ro.mkdir(mode=0o555)
        ro.chmod(0o555)
        csv = _imu_csv(work)
        env = _env(NUMBA_CACHE_DIR=str(ro), HOME=str(ro), XDG_CACHE_HOME=str(ro))
        rc, _, err = _run(["estimate", "attitude", csv, "-o", work / "q.csv"], env=env,
                          preexec_fn=_as_nobody)
        assert rc == 0, err
        assert err.count("warning: numba cache") == 1 and "Traceback" not in err, err
        assert (work / "q.csv").is_file()
    finally:
        shutil.rmtree(work, ignore_errors=True)


def test_ctrl_c_during_the_first_compilation(tmp_path):
    """Exit 130 (or death by SIGINT while importing), no traceback, no crash, and the
    cache left behind is usable by the next run."""
    csv = _imu_csv(tmp_path)
    rng = np.random.default_rng(130)
    outcomes: Counter[int] = Counter()
    for i in range(max(1, RUNS // 3)):
        cache = tmp_path / f"cache{i}"
        env = _env(NUMBA_CACHE_DIR=str(cache))
        p = _popen(["estimate", "attitude", csv, "-o", tmp_path / "q.csv"], env=env)
        time.sleep(rng.uniform(1.0, 8.0))
        p.send_signal(signal.SIGINT)
        _, err = p.communicate(timeout=900)
        outcomes[p.returncode] += 1
        assert p.returncode in {0, 130, -2}, (p.returncode, err)
        assert "Traceback" not in err, err
        rc, _, err = _run(["estimate", "attitude", csv, "-o", tmp_path / "q.csv"], env=env)
        assert rc == 0 and "Traceback" not in err, err
    print(dict(outcomes))


def test_unwritable_numba_cache_dir_is_no_traceback(tmp_path):
    """NUMBA_CACHE_DIR that cannot be created (under /proc: even root cannot): the run
    completes (numba falls back to another location, or to a temporary cache)."""
    csv = _imu_csv(tmp_path)
    env = _env(NUMBA_CACHE_DIR="/proc/quadmanip-cache")
    rc, _, err = _run(["estimate", "attitude", csv, "-o", tmp_path / "q.csv"], env=env)
    assert rc == 0 and "Traceback" not in err and err.count("warning:") <= 1, err
