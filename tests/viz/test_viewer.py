"""Browser viewer: served on a free port; page and scene state over HTTP match the run."""

from __future__ import annotations

import json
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


def test_screenshot_in_headless_browser(viewer, tmp_path):
    sync_api = pytest.importorskip("playwright.sync_api", reason="playwright not installed")
    try:
        with sync_api.sync_playwright() as p:
            browser = p.chromium.launch()
            page = browser.new_page(viewport={"width": 800, "height": 600})
            page.goto(viewer.url)
            page.wait_for_timeout(3000)
            shot = tmp_path / "viewer.png"
            page.screenshot(path=str(shot))
            browser.close()
    except Exception as exc:  # noqa: BLE001 - no chromium build: skip, not fail
        pytest.skip(f"chromium not available: {exc}")
    import imageio.v2 as iio

    img = iio.imread(shot)
    assert img.std() > 5  # not a blank page
