"""Headless 3-D animation of a run (matplotlib Agg, MP4 through imageio-ffmpeg, GIF, PNG).

Drawn at each frame: the quadrotor body (a blue marker, :data:`BODY_RGB`, used by nothing
else so tests can find it), the two rotor arms and the four rotor discs, link 0, links 1
and 2, the gripper (and the payload while carried, green), the end-effector reference
(red x) and the trail of the end effector, the targets (gold squares), the pick/place
markers once they have happened, and the time stamp.  Geometry comes from the exported
model's frames (:func:`quadmanip.export.frames.frame_poses`), the same the MCAP log and
the viewer use.

Without ``follow`` the axes hold the whole flight (equal scale); the vehicle is then
small against a 60 m mission, its marker stays visible.  With ``follow`` the axes move
with the body, :attr:`AnimationOptions.window` metres either side.

Measured (thesis mission, 10 s clip at 30 fps, 640x480, this 2-core machine): see
docs/visualisation.md.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .._atomic import atomic_path
from ..errors import InputError
from ..export._tree import BODY, END_EFFECTOR, LINK1, LINK2
from ..export.frames import frame_poses
from ..logs.run import EE_REF_NAMES, RunLog

#: Colour of the body marker (RGB 0-255); no other artist uses it.
BODY_RGB: tuple[int, int, int] = (20, 60, 230)
_BODY = tuple(c / 255 for c in BODY_RGB)
_ARM = "#e07b10"
_ROTOR = "#404040"
_REF = "#d01010"
_TRAIL = "#9040a0"
_TARGET = "#e0c000"
_PAYLOAD = "#10a030"
#: Output suffixes :func:`animate_run` writes.
VIDEO_SUFFIXES: tuple[str, ...] = (".mp4", ".gif")


@dataclass(frozen=True)
class AnimationOptions:
    """How to render.

    Attributes
    ----------
    fps : float
        Frames per second of the output.
    speed : float
        Simulated seconds per second of video.
    follow : bool
        Axes follow the body (``window`` m either side) instead of holding the flight.
    start : float
        First simulated time [s].
    duration : float or None
        Simulated seconds to render (default: to the end).
    width, height : int
        Frame size in pixels (MP4 needs multiples of 16; others are rounded down to them).
    window : float
        Half-width of the followed view [m].
    trail : float
        Seconds of end-effector trail drawn.
    """

    fps: float = 30.0
    speed: float = 1.0
    follow: bool = False
    start: float = 0.0
    duration: float | None = None
    width: int = 640
    height: int = 480
    window: float = 0.6
    trail: float = 10.0

    def validated(self) -> AnimationOptions:
        """Self, after checking every field (one-line :class:`InputError` otherwise)."""
        def bad(name: str, value: object, rule: str) -> InputError:
            return InputError(f"--{name} {value!r}: must be {rule}")

        if not (math.isfinite(self.fps) and 0 < self.fps <= 240):
            raise bad("fps", self.fps, "in (0, 240]")
        if not (math.isfinite(self.speed) and 0 < self.speed <= 1000):
            raise bad("speed", self.speed, "in (0, 1000]")
        if not (math.isfinite(self.start) and self.start >= 0):
            raise bad("start", self.start, ">= 0 s")
        if self.duration is not None and not (math.isfinite(self.duration) and self.duration > 0):
            raise bad("duration", self.duration, "> 0 s")
        for name in ("width", "height"):
            v = getattr(self, name)
            if not 64 <= v <= 4096:
                raise bad(name, v, "between 64 and 4096 pixels")
        if not (self.window > 0 and self.trail >= 0):
            raise InputError(f"window = {self.window}, trail = {self.trail}: must be > 0, >= 0")
        return self


@dataclass(frozen=True)
class AnimationInfo:
    """What :func:`animate_run` wrote: path, frame count, wall seconds."""

    path: Path
    frames: int
    seconds: float


def frame_times(run: RunLog, options: AnimationOptions) -> np.ndarray:
    """Simulated times of the frames: ``start + k speed / fps`` up to the end of the clip."""
    t0 = max(options.start, float(run.t[0]))
    t_end = float(run.t[-1])
    if options.duration is not None:
        t_end = min(t_end, options.start + options.duration)
    if t0 > t_end:
        raise InputError(f"--start {options.start} s is after the run's end "
                         f"({float(run.t[-1]):g} s)")
    step = options.speed / options.fps
    n = int(math.floor((t_end - t0) / step + 1e-9)) + 1
    return t0 + step * np.arange(n)


def _mpl():
    import matplotlib

    matplotlib.use("Agg", force=True)  # headless: never needs a display
    import matplotlib.pyplot as plt

    return plt


class Animator:
    """Draws frames of ``run`` into an Agg canvas; reused artists, one figure.

    ``draw(k)`` returns the RGB image (height, width, 3) of sample ``k``;
    ``project(points)`` gives the pixel coordinates (x right, y down) of world points in
    the current view, so tests can check what is drawn where.
    """

    def __init__(self, run: RunLog, options: AnimationOptions) -> None:
        self.run = run
        self.opt = options.validated()
        plt = _mpl()
        self.plt = plt
        w = self.opt.width - self.opt.width % 16
        h = self.opt.height - self.opt.height % 16
        dpi = 100
        self.fig = plt.figure(figsize=(w / dpi, h / dpi), dpi=dpi)
        self.ax = self.fig.add_subplot(111, projection="3d")
        self.ax.set_xlabel("X [m]")
        self.ax.set_ylabel("Y [m]")
        self.ax.set_zlabel("Z [m]")
        self.fig.subplots_adjust(left=0, right=1, bottom=0, top=1)
        c = run.columns
        self.ee = np.stack([c["x_ee"], c["y_ee"], c["z_ee"]], axis=1) if run.has(
            "x_ee", "y_ee", "z_ee") else None
        self.ref = np.stack([c[n] for n in EE_REF_NAMES[:3]], axis=1) if run.has(
            *EE_REF_NAMES[:3]) else None
        self.targets = run.targets()
        self.q = run.q()
        self._artists()
        if not self.opt.follow:
            self._fixed_limits()

    def _artists(self) -> None:
        ax = self.ax
        self.l_arms = [ax.plot([], [], [], color=_ROTOR, lw=1.5)[0] for _ in range(2)]
        self.l_rotors = [ax.plot([], [], [], color=_ROTOR, lw=1.0)[0] for _ in range(4)]
        self.l_link0 = ax.plot([], [], [], color=_ARM, lw=2.5)[0]
        self.l_links = ax.plot([], [], [], color=_ARM, lw=2.5, marker=".", ms=4)[0]
        self.m_body = ax.plot([], [], [], ls="", marker="s", ms=9, color=_BODY, mec=_BODY,
                              label="body")[0]
        self.m_grip = ax.plot([], [], [], ls="", marker="v", ms=5, color="#606060",
                              label="gripper")[0]
        self.m_payload = ax.plot([], [], [], ls="", marker="o", ms=7, color=_PAYLOAD,
                                 label="payload")[0]
        self.m_ref = ax.plot([], [], [], ls="", marker="x", ms=7, mew=2, color=_REF,
                             label="EE reference")[0]
        self.l_trail = ax.plot([], [], [], color=_TRAIL, lw=1.0, label="EE trail")[0]
        if len(self.targets):
            tg = self.targets
            # hollow, so the gripper and the reference stay visible on a reached target
            ax.plot(tg[:, 0], tg[:, 1], tg[:, 2], ls="", marker="s", ms=11, mfc="none",
                    mew=1.8, color=_TARGET, label="targets")
        self.ev = []
        q = self.q
        for ev in self.run.events:
            k = self.run.index_at(ev.t)
            p = frame_poses(self.run.params, q[k]).world[END_EFFECTOR][0, :3, 3]
            marker = "^" if ev.kind == "pick" else "v"
            colour = _PAYLOAD if ev.kind == "pick" else "#c000c0"
            art = ax.plot([p[0]], [p[1]], [p[2]], ls="", marker=marker, ms=8, color=colour)[0]
            txt = ax.text(p[0], p[1], p[2], f" {ev.kind} {ev.t:g} s", fontsize=7, color=colour)
            self.ev.append((ev.t, art, txt))
        self.txt_time = self.fig.text(0.02, 0.95, "", fontsize=9, family="monospace")
        self.fig.text(0.02, 0.91, self.run.name, fontsize=7, color="#505050")
        self.legend = ax.legend(loc="upper right", fontsize=6, framealpha=0.6, markerscale=0.7)

    def _fixed_limits(self) -> None:
        pts = [self.q[:, :3]]
        if self.ee is not None:
            pts.append(self.ee)
        if len(self.targets):
            pts.append(self.targets[:, :3])
        allp = np.concatenate(pts)
        lo, hi = allp.min(axis=0), allp.max(axis=0)
        centre = (lo + hi) / 2
        half = max(float(np.max(hi - lo)) / 2 * 1.1, 0.5)
        self._set_limits(centre, half)

    def _set_limits(self, centre: np.ndarray, half: float) -> None:
        self.ax.set_xlim(centre[0] - half, centre[0] + half)
        self.ax.set_ylim(centre[1] - half, centre[1] + half)
        self.ax.set_zlim(centre[2] - half, centre[2] + half)
        self.ax.set_box_aspect((1, 1, 1))

    def draw(self, k: int) -> np.ndarray:
        """Render sample ``k``; returns the RGB image (h, w, 3) uint8."""
        run, p = self.run, self.run.params
        fp = frame_poses(p, self.q[k])
        Tb = fp.world[BODY][0]
        rot = fp.rotors_world[0]
        body = Tb[:3, 3]
        for i, (a, b) in enumerate(((0, 2), (1, 3))):
            seg = np.stack([rot[a], rot[b]])
            self.l_arms[i].set_data_3d(seg[:, 0], seg[:, 1], seg[:, 2])
        ang = np.linspace(0, 2 * np.pi, 25)
        r = 0.4 * p.body.d
        circle = np.stack([r * np.cos(ang), r * np.sin(ang), np.zeros_like(ang)], axis=1)
        circle_w = circle @ Tb[:3, :3].T
        for i in range(4):
            c = rot[i] + circle_w
            self.l_rotors[i].set_data_3d(c[:, 0], c[:, 1], c[:, 2])
        j1 = fp.world[LINK1][0, :3, 3]
        j2 = fp.world[LINK2][0, :3, 3]
        ee = fp.world[END_EFFECTOR][0, :3, 3]
        self.l_link0.set_data_3d([body[0], j1[0]], [body[1], j1[1]], [body[2], j1[2]])
        chain = np.stack([j1, j2, ee])
        self.l_links.set_data_3d(chain[:, 0], chain[:, 1], chain[:, 2])
        self.m_body.set_data_3d([body[0]], [body[1]], [body[2]])
        self.m_grip.set_data_3d([ee[0]], [ee[1]], [ee[2]])
        carried = run.columns.get("payload_mass")
        if carried is not None and carried[k] > 0:
            self.m_payload.set_data_3d([ee[0]], [ee[1]], [ee[2]])
        else:
            self.m_payload.set_data_3d([], [], [])
        if self.ref is not None:
            rf = self.ref[k]
            self.m_ref.set_data_3d([rf[0]], [rf[1]], [rf[2]])
        t = float(run.t[k])
        if self.ee is not None:
            k0 = run.index_at(t - self.opt.trail)
            tr = self.ee[k0:k + 1]
            self.l_trail.set_data_3d(tr[:, 0], tr[:, 1], tr[:, 2])
        for t_ev, art, txt in self.ev:
            art.set_visible(t >= t_ev)
            txt.set_visible(t >= t_ev)
        self.txt_time.set_text(f"t = {t:7.2f} s")
        if self.opt.follow:
            self._set_limits(body, self.opt.window)
        self.fig.canvas.draw()
        return np.asarray(self.fig.canvas.buffer_rgba())[..., :3].copy()

    def project(self, points: np.ndarray) -> np.ndarray:
        """Pixel coordinates (n, 2) (x right, y down) of world points (n, 3) in the last
        drawn view."""
        from mpl_toolkits.mplot3d import proj3d

        pts = np.atleast_2d(points)
        x, y, _ = proj3d.proj_transform(pts[:, 0], pts[:, 1], pts[:, 2], self.ax.get_proj())
        disp = self.ax.transData.transform(np.stack([x, y], axis=1))
        h = self.fig.canvas.get_width_height()[1]
        return np.stack([disp[:, 0], h - disp[:, 1]], axis=1)

    def legend_box(self) -> tuple[float, float, float, float]:
        """The legend's pixel box ``(x0, y0, x1, y1)`` (y down) in the last drawn frame
        (its body entry has the body's colour: pixel tests mask it)."""
        bb = self.legend.get_window_extent()
        h = self.fig.canvas.get_width_height()[1]
        return (bb.x0, h - bb.y1, bb.x1, h - bb.y0)

    def close(self) -> None:
        """Free the figure."""
        self.plt.close(self.fig)


def _check_output(path: Path, suffixes: tuple[str, ...]) -> None:
    if path.suffix.lower() not in suffixes:
        raise InputError(f"-o {str(path)!r}: suffix must be one of {', '.join(suffixes)}")


def _imageio():
    try:
        import imageio.v2 as iio
    except ImportError:
        raise InputError("animation needs imageio and imageio-ffmpeg: pip install "
                         "'quadmanip[viz]'") from None
    return iio


def require_video(path: str | Path) -> None:
    """Check, before any work, the output suffix and that its writer is installed."""
    p = Path(path)
    _check_output(p, VIDEO_SUFFIXES)
    _imageio()
    if p.suffix.lower() == ".mp4":
        try:
            import imageio_ffmpeg

            imageio_ffmpeg.get_ffmpeg_exe()
        except (ImportError, RuntimeError):
            raise InputError("MP4 needs imageio-ffmpeg: pip install 'quadmanip[viz]' "
                             "(or write a .gif)") from None


def animate_run(run: RunLog, path: str | Path, options: AnimationOptions | None = None
                ) -> AnimationInfo:
    """Render ``run`` to an MP4 (H.264 through imageio-ffmpeg) or GIF, atomically.

    Raises
    ------
    InputError
        Bad options, an unsupported suffix or a missing package (naming the extra).
    """
    opt = (options or AnimationOptions()).validated()
    target = Path(path)
    require_video(target)
    iio = _imageio()
    times = frame_times(run, opt)
    t_wall = time.perf_counter()
    anim = Animator(run, opt)
    try:
        with atomic_path(target) as tmp:
            if target.suffix.lower() == ".mp4":
                writer = iio.get_writer(tmp, format="FFMPEG", mode="I", fps=opt.fps,
                                        codec="libx264", quality=7, macro_block_size=16,
                                        ffmpeg_log_level="error")
            else:
                writer = iio.get_writer(tmp, format="GIF", mode="I", duration=1000 / opt.fps,
                                        loop=0)
            try:
                for tf in times:
                    writer.append_data(anim.draw(run.index_at(float(tf))))
            finally:
                writer.close()
    finally:
        anim.close()
    return AnimationInfo(path=target, frames=len(times), seconds=time.perf_counter() - t_wall)


def render_frame(run: RunLog, at: float, path: str | Path,
                 options: AnimationOptions | None = None) -> Path:
    """Write one PNG of ``run`` at simulated time ``at`` [s], atomically.

    Raises
    ------
    InputError
        ``at`` outside the run, a suffix other than ``.png``, or bad options.
    """
    opt = (options or AnimationOptions()).validated()
    target = Path(path)
    _check_output(target, (".png",))
    if not (math.isfinite(at) and float(run.t[0]) <= at <= float(run.t[-1])):
        raise InputError(f"--frame {at!r}: must be within the run, "
                         f"[{float(run.t[0]):g}, {float(run.t[-1]):g}] s")
    anim = Animator(run, opt)
    try:
        img = anim.draw(run.index_at(at))
        with atomic_path(target) as tmp:
            anim.plt.imsave(tmp, img, format="png")
    finally:
        anim.close()
    return target
