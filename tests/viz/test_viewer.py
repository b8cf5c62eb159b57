"""Browser viewer: served on a free port; page and scene state over HTTP match the run."""

from __future__ import annotations

import json
import time
import urllib.error
import urllib.request

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from quadmanip.cli import main
from quadmanip.kinematics import forward_kinematics
from quadmanip.logs import load_run, read_timeseries_csv
from quadmanip.state import Q_NAMES

pytest.importorskip("viser")
from quadmanip.viz.viewer import RunViewer, free_port  # noqa: E402


def get(url: str) -> bytes:
    with urllib.request.urlopen(url, timeout=20) as r:
        return r.read()


@pytest.fixture
def viewer(run_dir):
    v = RunViewer(load_run(run_dir), port=0, api_port=0)
    yield v
    v.close()


def test_page_and_scene_over_http(viewer, run_dir):
    page = get(viewer.url).decode()
    assert "<html" in page.lower()
    info = json.loads(get(viewer.api_url + "/run"))
    assert info["frames"] == ["body", "link0", "link1", "link2", "end_effector"]
    assert info["samples"] == 41 and len(info["targets"]) == 2
    logged = read_timeseries_csv(run_dir / "timeseries.csv")
    for t in (0.35, 1.0, 1.95):
        st = json.loads(get(f"{viewer.api_url}/seek?t={t}"))
        k = int(np.searchsorted(logged["t"], t, side="right")) - 1
        assert st["t"] == pytest.approx(logged["t"][k])
        q = np.array([logged[c][k] for c in Q_NAMES])
        T = np.eye(4)
        for name in info["frames"]:
            f = st["frames"][name]
            w, x, y, z = f["wxyz"]
            A = np.eye(4)
            A[:3, :3] = Rotation.from_quat([x, y, z, w]).as_matrix()
            A[:3, 3] = f["position"]
            T = T @ A
            if name == "body":
                np.testing.assert_allclose(A[:3, 3], q[:3], atol=1e-12)
        np.testing.assert_allclose(T, forward_kinematics(viewer.run.params, q), atol=1e-9)
        assert st["payload_visible"] == (logged["payload_mass"][k] > 0)
    # the state endpoint reports the same as the last seek
    assert json.loads(get(viewer.api_url + "/state"))["t"] == pytest.approx(1.95)


def test_play_advances_time(viewer):
    json.loads(get(f"{viewer.api_url}/seek?t=0"))
    viewer.speed.value = 2.0
    viewer.play.value = True  # what the browser's checkbox sets
    deadline = time.monotonic() + 10.0
    t = 0.0
    while time.monotonic() < deadline and t == 0.0:
        time.sleep(0.1)
        t = json.loads(get(viewer.api_url + "/state"))["t"]
    viewer.play.value = False
    assert t > 0.0


def test_api_errors(viewer):
    for path, code in (("/seek?t=abc", 400), ("/nothing", 404)):
        with pytest.raises(urllib.error.HTTPError) as exc:
            get(viewer.api_url + path)
        assert exc.value.code == code


def test_view_port_in_use(run_dir, capsys):
    import socket

    port = free_port()
    with socket.socket() as s:
        s.bind(("127.0.0.1", port))
        s.listen()
        assert main(["view", str(run_dir), "--port", str(port)]) == 2
    err = capsys.readouterr().err.strip()
    assert "--port" in err and "\n" not in err


def test_view_missing_csv(tmp_path, capsys):
    assert main(["view", str(tmp_path)]) == 2
    assert "no timeseries.csv" in capsys.readouterr().err


#: Chromium flags for a closed network (background services would try to connect).
CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update",
                 "--disable-sync"]


def _chromium() -> str | None:
    """A Chromium for playwright: the system's (Debian's ``chromium``), else playwright's."""
    import shutil

    return shutil.which("chromium") or shutil.which("chromium-browser")


def test_screenshot_in_headless_browser(viewer, tmp_path):
    """The page renders the scene in a real browser: the 3-D canvas is drawn (WebGL,
    software) and moving the time changes the pixels."""
    sync_api = pytest.importorskip("playwright.sync_api", reason="playwright not installed")
    exe = _chromium()
    shots = []
    try:
        with sync_api.sync_playwright() as p:
            browser = p.chromium.launch(executable_path=exe, args=CHROMIUM_ARGS,
                                        headless=True)
            page = browser.new_page(viewport={"width": 800, "height": 600})
            page.goto(viewer.url)
            page.wait_for_selector("canvas", timeout=30000)
            for t in (0.0, 1.95):
                get(f"{viewer.api_url}/seek?t={t}")
                page.wait_for_timeout(2500)
                shot = tmp_path / f"viewer_{t}.png"
                page.screenshot(path=str(shot))
                shots.append(shot)
            browser.close()
    except sync_api.Error as exc:  # no browser build on this machine: skip, not fail
        if "Executable doesn't exist" in str(exc) or "Failed to launch" in str(exc):
            pytest.skip(f"chromium not available: {str(exc).splitlines()[0]}")
        raise
    import imageio.v2 as iio

    a, b = (iio.imread(s).astype(float) for s in shots)
    assert a.std() > 5  # not a blank page
    assert np.abs(a - b).mean() > 0.05  # the scene moved with the time
