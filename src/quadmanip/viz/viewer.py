"""Browser viewer of a run (viser): the 3-D scene, a time slider, play/pause, time series.

``quadmanip view RUN_DIR`` serves viser's page on ``--port`` (default 8080) and, beside it,
a small JSON API on ``--api-port`` (default: the viser port + 1) so scripts and tests can
read what the scene shows without a browser (viser's own scene stream is a msgpack
websocket):

* ``GET /api/run``: name, samples, time range, frame names, parameters;
* ``GET /api/state``: the time shown and every frame's parent-relative ``position`` and
  ``wxyz`` as held by the viser scene handles (not recomputed; viser keeps a node's pose
  when the new one is ``np.allclose`` to it, rtol 1e-5, so between nearby samples the
  scene may hold the previous pose, within that tolerance);
* ``GET /api/seek?t=T``: move the slider to ``T`` [s] (the scene follows), then the state.

Live (``quadmanip simulate --view``, :func:`quadmanip.viz.live.fly_live`): the viewer
starts before the run with its first sample; :meth:`RunViewer.extend` appends the
samples run since (poses computed once per sample, buffers grown by doubling), the
slider's end follows the run and, while "follow the run" is ticked, the scene shows
the newest sample; :meth:`RunViewer.finish` swaps in the complete run (targets, trail,
pick/place labels, time series).  ``GET /api/run`` then says ``"live": false``.

The scene is the exported model's frame tree (``/body/link0/link1/link2/end_effector``,
:mod:`quadmanip.export.frames`) with the same local transforms the MCAP log holds.
"""

from __future__ import annotations

import json
import math
import socket
import threading
import time
from collections.abc import Callable
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Any
from urllib.parse import parse_qs, urlparse

import numpy as np

from ..errors import InputError
from ..export._tree import BODY, END_EFFECTOR, LINK0, LINK1, LINK2
from ..export.frames import FRAME_CHAIN, frame_poses, quat_xyzw
from ..logs.run import EE_REF_NAMES, RunLog
from ..state import Q_NAMES

#: Scene node path of each frame (viser nests nodes by name).
NODE_PATHS: dict[str, str] = {}
_path = ""
for _parent, _child in FRAME_CHAIN:
    _path += f"/{_child}"
    NODE_PATHS[_child] = _path
del _path, _parent, _child

#: Points of each time series sent to the browser (the plots are decimated to this).
PLOT_POINTS = 2000


def require_viewer() -> Any:
    """The ``viser`` module, or a one-line error naming the extra."""
    try:
        import viser
    except ImportError:
        raise InputError("the viewer needs viser: pip install 'quadmanip[viz]'") from None
    return viser


def free_port(host: str = "127.0.0.1") -> int:
    """A TCP port free on ``host`` now (for tests and ``--port 0``)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind((host, 0))
        return int(s.getsockname()[1])


def _check_port(host: str, port: int, option: str) -> None:
    if not 1 <= port <= 65535:
        raise InputError(f"{option} {port}: must be in 1..65535")
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        try:
            s.bind((host, port))
        except OSError as exc:
            raise InputError(f"{option} {port}: cannot listen on {host}:{port} ({exc.strerror})"
                             ) from None


def _wxyz(xyzw: np.ndarray) -> tuple[float, float, float, float]:
    return (float(xyzw[3]), float(xyzw[0]), float(xyzw[1]), float(xyzw[2]))


class RunViewer:
    """A viser server showing ``run``, with the JSON API beside it.

    Parameters
    ----------
    run : RunLog
    host : str
        Interface to listen on (default loopback only).
    port : int
        viser's port; 0 picks a free one.
    api_port : int or None
        The JSON API's port (default ``port + 1``; 0 picks a free one).
    targets : numpy.ndarray, optional
        End-effector targets (k, >= 3) to draw (default: where the run's reference
        holds still, :meth:`RunLog.targets`); a live view passes the scenario's.
    live : bool
        The run goes on: :meth:`extend` appends samples, :meth:`finish` ends it.
    period : float, optional
        The slider's step [s] (default: the run's median sample spacing).
    """

    def __init__(self, run: RunLog, host: str = "127.0.0.1", port: int = 8080,
                 api_port: int | None = None, *, targets: np.ndarray | None = None,
                 live: bool = False, period: float | None = None) -> None:
        viser = require_viewer()
        if port == 0:
            port = free_port(host)
        _check_port(host, port, "--port")
        api = port + 1 if api_port is None else (free_port(host) if api_port == 0 else api_port)
        _check_port(host, api, "--api-port")
        self.host = host
        self.is_live = live
        self._fixed_targets = targets
        self._period = period
        self._lock = threading.RLock()
        self._k = 0
        self._run_nodes: list[Any] = []
        self._plots: list[Any] = []
        self._set_run(run)
        self.server = viser.ViserServer(host=host, port=port, verbose=False)
        self.port = int(self.server.get_port())
        self._build_scene()
        self._build_gui()
        self._build_run_nodes()
        if not live:
            self._build_plots()
        self._stop = threading.Event()
        self._player = threading.Thread(target=self._play_loop, daemon=True)
        self._player.start()
        self.set_time(float(run.t[0]))
        self._api = ThreadingHTTPServer((host, api), _handler(self))
        self.api_port = int(self._api.server_address[1])
        self._api_thread = threading.Thread(target=self._api.serve_forever, daemon=True)
        self._api_thread.start()

    # --- data ------------------------------------------------------------------------
    def _set_run(self, run: RunLog) -> None:
        """Hold ``run`` and the frames' poses at its samples (buffers with room to grow)."""
        fp = frame_poses(run.params, run.q())
        n = run.n
        self._n = n
        self._cols = {c: np.array(v, dtype=np.float64) for c, v in run.columns.items()}
        self._pos = {c: fp.local[c][:, :3, 3].copy() for _, c in FRAME_CHAIN}
        self._quat = {c: quat_xyzw(fp.local[c][:, :3, :3]) for _, c in FRAME_CHAIN}
        self._ee_world = fp.world[END_EFFECTOR][:, :3, 3].copy()
        self.run = run
        assert n >= 1

    def _grow(self, need: int) -> None:
        """Room for ``need`` samples in every buffer (capacity doubled as needed)."""
        cap = self._ee_world.shape[0]
        if need <= cap:
            return
        new = max(need, 2 * cap)

        def grown(a: np.ndarray) -> np.ndarray:
            b = np.empty((new,) + a.shape[1:], dtype=a.dtype)
            b[:self._n] = a[:self._n]
            return b

        self._cols = {c: grown(v) for c, v in self._cols.items()}
        self._pos = {c: grown(v) for c, v in self._pos.items()}
        self._quat = {c: grown(v) for c, v in self._quat.items()}
        self._ee_world = grown(self._ee_world)

    def extend(self, columns: dict[str, np.ndarray]) -> None:
        """Append samples (equal-length columns, at least this run's columns) to a live
        view: the slider's range grows, and with "follow the run" ticked the scene
        shows the newest sample."""
        m = int(np.asarray(columns["t"]).shape[0])
        if m == 0:
            return
        with self._lock:
            n = self._n
            q = np.stack([np.asarray(columns[c], dtype=np.float64) for c in Q_NAMES], axis=1)
            fp = frame_poses(self.run.params, q)
            self._grow(n + m)
            for c, buf in self._cols.items():
                buf[n:n + m] = columns[c]
            for _, c in FRAME_CHAIN:
                self._pos[c][n:n + m] = fp.local[c][:, :3, 3]
                self._quat[c][n:n + m] = quat_xyzw(fp.local[c][:, :3, :3])
            self._ee_world[n:n + m] = fp.world[END_EFFECTOR][:, :3, 3]
            self._n = n + m
            r = self.run
            self.run = RunLog(name=r.name, columns={c: v[:self._n] for c, v in self._cols.items()},
                              params=r.params, params_source=r.params_source, events=r.events,
                              summary=r.summary)
            t_end = float(self.run.t[-1])
            self.slider.max = max(t_end, float(self.slider.min) + float(self.slider.step))
            now = time.monotonic()
            if now - self._trail_at > 0.25:  # the trail is redrawn a few times a second
                self._trail_at = now
                self._draw_trail()
            if self.follow_run.value:
                self.set_time(t_end)

    def finish(self, run: RunLog) -> None:
        """Show the complete ``run`` (the end of a live view): its targets, trail,
        pick/place labels and time series."""
        with self._lock:
            self._set_run(run)
            self.is_live = False
            t0, t1 = float(run.t[0]), float(run.t[-1])
            self.slider.max = max(t1, t0 + float(self.slider.step))
            for h in self._run_nodes:
                h.remove()
            self._run_nodes = []
            self._build_run_nodes()
            self._build_plots()
            self.set_time(t1 if self.follow_run.value else float(self.slider.value))

    # --- scene -----------------------------------------------------------------------
    def _build_scene(self) -> None:
        sc = self.server.scene
        p = self.run.params
        a, b = p.arm, p.body
        sc.add_grid("/grid", width=10.0, height=10.0, cell_size=1.0)
        self.frames = {c: sc.add_frame(NODE_PATHS[c], show_axes=c in (BODY, END_EFFECTOR),
                                       axes_length=0.08, axes_radius=0.004)
                       for _, c in FRAME_CHAIN}
        body = NODE_PATHS[BODY]
        sc.add_box(f"{body}/hull", color=(20, 60, 230), dimensions=(0.1, 0.1, 0.04))
        for i, (x, y) in enumerate(((b.d, 0), (0, -b.d), (-b.d, 0), (0, b.d)), start=1):
            sc.add_cylinder(f"{body}/rotor{i}", radius=0.4 * b.d, height=0.005,
                            color=(60, 60, 60), opacity=0.6, position=(x, y, 0.02))
        for seg in ((b.d, 0, -b.d, 0), (0, b.d, 0, -b.d)):
            pts = np.array([[[seg[0], seg[1], 0.0], [seg[2], seg[3], 0.0]]])
            sc.add_line_segments(f"{body}/arm{seg[0]:+.0e}", pts, (60, 60, 60), thickness=0.008)
        orange = (225, 125, 15)
        sc.add_cylinder(f"{NODE_PATHS[LINK0]}/rod", radius=0.006, height=a.L0, color=orange,
                        position=(0, 0, -a.L0 / 2))
        along_x = (math.sqrt(0.5), 0.0, math.sqrt(0.5), 0.0)  # cylinder z -> link x
        for name, length in ((LINK1, a.L1), (LINK2, a.L2)):
            sc.add_cylinder(f"{NODE_PATHS[name]}/rod", radius=0.006, height=length,
                            color=orange, wxyz=along_x, position=(length / 2, 0, 0))
        self.payload = sc.add_icosphere(f"{NODE_PATHS[END_EFFECTOR]}/payload", radius=0.02,
                                        color=(20, 170, 50), visible=False)
        self.ref = None
        if self.run.has(*EE_REF_NAMES[:3]):
            self.ref = sc.add_icosphere("/ee_reference", radius=0.015, color=(210, 20, 20))
        self._trail: Any = None
        self._trail_at = 0.0

    def _draw_trail(self) -> None:
        """The end effector's path so far (decimated to :data:`PLOT_POINTS` points)."""
        n = self._n
        step = max(1, n // PLOT_POINTS)
        trail = self._ee_world[:n:step]
        if len(trail) < 2:
            return
        segs = np.stack([trail[:-1], trail[1:]], axis=1)
        if self._trail is not None:
            self._trail.remove()
        self._trail = self.server.scene.add_line_segments(
            "/ee_trail", segs, (145, 65, 160), thickness=2.0, thickness_units="screen")

    def _build_run_nodes(self) -> None:
        """Targets and pick/place labels of the run shown, and its trail."""
        sc = self.server.scene
        run = self.run
        targets = run.targets() if self._fixed_targets is None else self._fixed_targets
        for i, tg in enumerate(targets):
            self._run_nodes.append(sc.add_box(
                f"/targets/{i}", color=(225, 195, 0), dimensions=(0.05, 0.05, 0.05),
                wireframe=True, position=tuple(float(x) for x in tg[:3])))
        self._draw_trail()
        if self.is_live:  # the events' places are known once the run has passed them
            return
        q = run.q()
        for i, ev in enumerate(run.events):
            k = run.index_at(ev.t)
            pos = frame_poses(run.params, q[k]).world[END_EFFECTOR][0, :3, 3]
            self._run_nodes.append(sc.add_label(f"/events/{i}", f"{ev.kind} {ev.t:g} s",
                                                position=tuple(float(x) for x in pos)))

    # --- gui -------------------------------------------------------------------------
    def _build_gui(self) -> None:
        gui = self.server.gui
        run = self.run
        t0, t1 = float(run.t[0]), float(run.t[-1])
        dt = (self._period if self._period is not None
              else float(np.median(np.diff(run.t))) if run.n > 1 else 1.0)
        self.slider = gui.add_slider("time [s]", min=t0, max=max(t1, t0 + dt), step=dt,
                                     initial_value=t0)
        self.play = gui.add_checkbox("play", initial_value=False)
        self.speed = gui.add_number("speed", initial_value=1.0, min=0.01, max=1000.0)
        self.follow = gui.add_checkbox("follow the body", initial_value=False)
        self.follow_run = gui.add_checkbox("follow the run", initial_value=self.is_live)
        self.readout = gui.add_markdown("")

        @self.slider.on_update
        def _(_: Any) -> None:
            self._apply(self.run.index_at(float(self.slider.value)))

    def _build_plots(self) -> None:
        """The time series beside the scene (decimated to :data:`PLOT_POINTS`)."""
        gui = self.server.gui
        run = self.run
        for h in self._plots:
            h.remove()
        self._plots = []
        step = max(1, run.n // PLOT_POINTS)
        t = run.t[::step]
        groups = [("position [m]", ("X", "Y", "Z", "X_d", "Y_d", "Z_d")),
                  ("attitude [rad]", ("phi", "theta", "psi")),
                  ("joints [rad]", ("theta1", "theta2", "theta1_d", "theta2_d")),
                  ("end-effector error", ("ee_pos_err", "ee_rot_err"))]
        from viser import uplot

        colours = ("#1f77b4", "#ff7f0e", "#2ca02c", "#7f7f7f", "#bcbd22", "#17becf")
        for title, names in groups:
            present = [n for n in names if n in run.columns]
            if not present:
                continue
            data = (t,) + tuple(run.columns[n][::step] for n in present)
            series = (uplot.Series(label="t [s]"),) + tuple(
                uplot.Series(label=n, stroke=colours[i % len(colours)], width=1.5)
                for i, n in enumerate(present))
            self._plots.append(gui.add_uplot(data, series, title=title, aspect=1.6,
                                             scales={"x": uplot.Scale(time=False)}))

    def _apply(self, k: int) -> None:
        with self._lock:
            self._k = k
            with self.server.atomic():
                for _, c in FRAME_CHAIN:
                    h = self.frames[c]
                    h.position = tuple(float(x) for x in self._pos[c][k])
                    h.wxyz = _wxyz(self._quat[c][k])
                carried = self.run.columns.get("payload_mass")
                self.payload.visible = bool(carried is not None and carried[k] > 0)
                if self.ref is not None:
                    c = self.run.columns
                    self.ref.position = tuple(float(c[n][k]) for n in EE_REF_NAMES[:3])
            body = self._pos[BODY][k]
            t = float(self.run.t[k])
            self.readout.content = (f"**t = {t:.3f} s**  \nX, Y, Z = {body[0]:.3f}, "
                                    f"{body[1]:.3f}, {body[2]:.3f} m")
            if self.follow.value:
                for client in self.server.get_clients().values():
                    client.camera.look_at = tuple(body)
                    client.camera.position = tuple(body + np.array([1.0, -1.0, 0.6]))

    def set_time(self, t: float) -> float:
        """Show the sample at (or last before) ``t`` [s]; returns its time."""
        if not math.isfinite(t):
            raise InputError(f"t = {t}: must be finite")
        k = self.run.index_at(t)
        self._apply(k)
        with self._lock:
            self.slider.value = float(self.run.t[k])
        return float(self.run.t[k])

    def _play_loop(self) -> None:
        last = time.perf_counter()
        while not self._stop.is_set():
            time.sleep(1 / 30)
            now = time.perf_counter()
            if self.play.value:
                t = float(self.slider.value) + (now - last) * float(self.speed.value)
                if t > float(self.run.t[-1]):
                    t = float(self.run.t[0])
                    if self.is_live:  # a live run: play stops at the newest sample
                        t = float(self.run.t[-1])
                self.set_time(t)
            last = now

    # --- api -------------------------------------------------------------------------
    def state(self) -> dict[str, Any]:
        """The time shown and each frame's parent-relative pose as the viser handles hold it."""
        with self._lock:
            k = self._k
            frames = {}
            for parent, c in FRAME_CHAIN:
                h = self.frames[c]
                frames[c] = {"parent": parent, "path": NODE_PATHS[c],
                             "position": [float(x) for x in h.position],
                             "wxyz": [float(x) for x in h.wxyz]}
            return {"t": float(self.run.t[k]), "index": k, "frames": frames,
                    "payload_visible": bool(self.payload.visible)}

    def info(self) -> dict[str, Any]:
        """What ``GET /api/run`` returns."""
        run = self.run
        return {"name": run.name, "samples": run.n, "t_start": float(run.t[0]),
                "t_end": float(run.t[-1]), "frames": [c for _, c in FRAME_CHAIN],
                "params": run.params.name, "params_source": run.params_source,
                "targets": (run.targets() if self._fixed_targets is None
                            else self._fixed_targets).tolist(),
                "viser_port": self.port, "live": self.is_live}

    @property
    def url(self) -> str:
        """The viewer page."""
        return f"http://{self.host}:{self.port}/"

    @property
    def api_url(self) -> str:
        """The JSON API's base URL."""
        return f"http://{self.host}:{self.api_port}/api"

    def close(self) -> None:
        """Stop the player, the API and viser."""
        self._stop.set()
        self._api.shutdown()
        self._api.server_close()
        self.server.stop()


def _handler(viewer: RunViewer) -> type[BaseHTTPRequestHandler]:
    class Handler(BaseHTTPRequestHandler):
        def _send(self, code: int, body: dict[str, Any]) -> None:
            data = json.dumps(body).encode()
            self.send_response(code)
            self.send_header("Content-Type", "application/json")
            self.send_header("Content-Length", str(len(data)))
            self.send_header("Access-Control-Allow-Origin", "*")
            self.end_headers()
            self.wfile.write(data)

        def do_GET(self) -> None:  # noqa: N802 - http.server's name
            url = urlparse(self.path)
            routes: dict[str, Callable[[], dict[str, Any]]] = {
                "/api/run": viewer.info, "/api/state": viewer.state}
            if url.path in routes:
                self._send(200, routes[url.path]())
            elif url.path == "/api/seek":
                try:
                    t = float(parse_qs(url.query)["t"][0])
                    viewer.set_time(t)
                except (KeyError, ValueError, InputError) as exc:
                    self._send(400, {"error": f"seek needs ?t=<seconds>: {exc}"})
                    return
                self._send(200, viewer.state())
            else:
                self._send(404, {"error": f"{url.path}: not found (try /api/run, /api/state, "
                                          "/api/seek?t=1.0)"})

        def log_message(self, format: str, *args: Any) -> None:  # noqa: A002
            return  # quiet: the CLI prints the URLs once

    return Handler


def serve(run: RunLog, host: str = "127.0.0.1", port: int = 8080,
          api_port: int | None = None, on_ready: Callable[[RunViewer], None] | None = None
          ) -> None:
    """Serve ``run`` until interrupted (Ctrl-C)."""
    viewer = RunViewer(run, host, port, api_port)
    try:
        if on_ready is not None:
            on_ready(viewer)
        while True:
            time.sleep(3600)
    finally:
        viewer.close()
