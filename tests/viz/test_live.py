"""``simulate --view``: the viewer follows a running simulation live.

Checked while the run goes on: the number of samples the viewer holds grows, the scene's
frames at the time shown equal forward kinematics of the run's state at that time (the
state taken from the finished result, which equals ``simulate()`` bit for bit), and when
the run ends the viewer holds all of it.  End to end: the console script serves the
live run on a free port, writes the run folder, and stops on Ctrl-C with exit 0.
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import threading
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from quadmanip.cli import main
from quadmanip.export.frames import frame_poses, quat_xyzw
from quadmanip.kinematics import forward_kinematics
from quadmanip.sim import load_scenario, simulate
from quadmanip.state import Q_NAMES

pytest.importorskip("viser")
from quadmanip.viz.live import simulate_live  # noqa: E402


def get(url: str) -> dict:
    with urllib.request.urlopen(url, timeout=20) as r:
        return json.loads(r.read())


def short(duration: float):
    sc = load_scenario("thesis")
    return sc.model_copy(update={"duration": duration})


def composed(frames: dict, names: list[str]) -> np.ndarray:
    T = np.eye(4)
    for name in names:
        f = frames[name]
        w, x, y, z = f["wxyz"]
        A = np.eye(4)
        A[:3, :3] = Rotation.from_quat([x, y, z, w]).as_matrix()
        A[:3, 3] = f["position"]
        T = T @ A
    return T


def test_viewer_follows_the_running_simulation():
    sc = short(16.0)  # the pick at 15 s included
    seen: list[tuple[dict, dict]] = []
    done = threading.Event()

    def poll(viewer) -> None:
        def loop() -> None:
            while not done.is_set():
                try:
                    st = get(viewer.api_url + "/state")  # then /run: holds at least as much
                    seen.append((get(viewer.api_url + "/run"), st))
                except OSError:
                    pass
                time.sleep(0.05)
        threading.Thread(target=loop, daemon=True).start()

    res, viewer = simulate_live(sc, speed=6.0, port=0, api_port=0, on_ready=poll)
    done.set()
    try:
        final = get(viewer.api_url + "/run")
        assert final["live"] is False and final["samples"] == res.columns["t"].shape[0]
        live = [(info, st) for info, st in seen if info["live"]]
        counts = sorted({info["samples"] for info, _ in live})
        assert len(counts) >= 5, counts  # the viewer grew while the run went on
        assert counts[0] < final["samples"] // 2
        t_run = res.columns["t"]
        q_run = np.stack([res.columns[c] for c in Q_NAMES], axis=1)
        names = final["frames"]
        checked = 0
        for info, st in live[:: max(1, len(live) // 6)]:
            assert st["t"] <= t_run[info["samples"] - 1] + 1e-12  # never ahead of the run
            k = st["index"]
            assert st["t"] == t_run[k]  # the same sample times as the finished run
            # viser keeps a node's pose when the new one is np.allclose to it (rtol 1e-5,
            # atol 1e-8): each frame shown is the run's within that rule, not closer
            fp = frame_poses(res.params, q_run[k])
            for c in names:
                shown = st["frames"][c]
                exact_p = fp.local[c][0, :3, 3]
                exact_q = quat_xyzw(fp.local[c][:, :3, :3])[0]
                exact_wxyz = np.r_[exact_q[3], exact_q[:3]]
                for a, b in ((np.array(shown["position"]), exact_p),
                             (np.array(shown["wxyz"]), exact_wxyz)):
                    assert np.all(np.abs(b - a) <= 1e-8 + 1e-5 * np.abs(a) + 1e-15), (c, a, b)
            np.testing.assert_allclose(composed(st["frames"], names),
                                       forward_kinematics(res.params, q_run[k]), atol=1e-3)
            checked += 1
        assert checked >= 3
    finally:
        viewer.close()
    ref = simulate(sc)  # the live run is the same run
    for c in ref.columns:
        np.testing.assert_array_equal(res.columns[c], ref.columns[c], err_msg=c)


def test_live_options_refused_before_the_run(capsys):
    assert main(["simulate", "--view", "--view-speed", "-1"]) == 2
    err = capsys.readouterr().err.strip()
    assert "--view-speed" in err and "\n" not in err
    assert main(["simulate", "rig_roll", "--view"]) == 2
    assert "test rig" in capsys.readouterr().err


def test_simulate_view_end_to_end(tmp_path: Path):
    """The console script: serves live, writes the folder, Ctrl-C ends it with exit 0."""
    scen = tmp_path / "short.toml"
    scen.write_text("\n".join([
        'name = "short"', "duration = 3.0", "[[target]]", "t_start = 0.0", "t_arrive = 3.0",
        "position = [0.3, 0.2, 0.1]", "orientation = [0.0, 0.5, 0.0]"]) + "\n")
    out = tmp_path / "run"
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    proc = subprocess.Popen(
        [sys.executable, "-c", "import sys; sys.argv[0] = 'quadmanip'; "
         "from quadmanip.cli import _script; _script()", "simulate", str(scen), "--no-plots",
         "--view", "--view-speed", "0", "--view-port", "0", "--out", str(out)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    try:
        lines: list[str] = []
        api = None
        deadline = time.monotonic() + 240
        while time.monotonic() < deadline:
            line = proc.stdout.readline()  # type: ignore[union-attr]
            if not line:
                break
            lines.append(line)
            m = re.search(r"JSON: (http://\S+/api)/state", line)
            if m:
                api = m.group(1)
            if "showing the finished run" in line:
                break
        assert api is not None, "".join(lines)
        info = get(api + "/run")
        assert info["live"] is False and info["samples"] > 1000
        assert (out / "COMPLETE").exists() and (out / "timeseries.csv").exists()
        proc.send_signal(signal.SIGINT)
        rc = proc.wait(60)
        err = proc.stderr.read()  # type: ignore[union-attr]
        assert rc == 0, err
        assert "Traceback" not in err
    finally:
        if proc.poll() is None:
            proc.kill()
