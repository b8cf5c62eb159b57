"""``quadmanip animate`` and ``quadmanip view``: see a run in 3-D (headless video, browser)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.markup import escape

from ..atomic import check_output
from ..params import NAMED_SETS

console = Console(soft_wrap=True)

RunDirArg = Annotated[Path, typer.Argument(help="run folder written by quadmanip simulate")]
ParamsOpt = Annotated[str | None, typer.Option(
    "--params", help="parameters the run was flown with (TOML file or "
    f"{', '.join(NAMED_SETS)}; default: from summary.json's scenario, else thesis)")]


def animate_cmd(
    run_dir: RunDirArg,
    output: Annotated[Path | None, typer.Option(
        "-o", "--output", help="flight.mp4 or .gif (with --frame: a .png); default "
        "RUN_DIR/flight.mp4 (RUN_DIR/frame.png)")] = None,
    fps: Annotated[float, typer.Option(help="frames per second")] = 30.0,
    speed: Annotated[float, typer.Option(help="simulated seconds per video second")] = 1.0,
    follow: Annotated[bool, typer.Option("--follow", help="the view follows the body")] = False,
    frame: Annotated[float | None, typer.Option(
        "--frame", help="write one PNG at this simulated time (s) instead of a video")] = None,
    start: Annotated[float, typer.Option(help="first simulated time (s)")] = 0.0,
    duration: Annotated[float | None, typer.Option(
        help="simulated seconds to render (default: to the end)")] = None,
    width: Annotated[int, typer.Option(help="frame width (pixels)")] = 640,
    height: Annotated[int, typer.Option(help="frame height (pixels)")] = 480,
    params: ParamsOpt = None,
) -> None:
    """Render a run in 3-D without a display: body, rotors, arm, payload, end-effector
    reference and trail, targets, pick/place markers, time stamp."""
    from ..logs import load_run
    from ..viz import AnimationOptions, animate_run, render_frame, require_video

    opt = AnimationOptions(fps=fps, speed=speed, follow=follow, start=start, duration=duration,
                           width=width, height=height).validated()
    if frame is None:
        out = output if output is not None else run_dir / "flight.mp4"
        require_video(out)
    else:
        out = output if output is not None else run_dir / "frame.png"
        if out.suffix.lower() != ".png":
            from ..errors import InputError

            raise InputError(f"-o {str(out)!r}: with --frame the output must be a .png")
    if output is not None or run_dir.is_dir():
        check_output(out, inputs=[run_dir / "timeseries.csv"], what="-o")
    run = load_run(run_dir, params)
    if frame is not None:
        path = render_frame(run, frame, out, opt)
        console.print(f"wrote {escape(str(path))} (t = {frame:g} s)")
        return
    info = animate_run(run, out, opt)
    console.print(f"wrote {escape(str(info.path))} ({info.frames} frames at {fps:g} fps, "
                  f"{info.path.stat().st_size / 1e6:.2f} MB, rendered in {info.seconds:.1f} s)")


def check_run_outputs(log_format: str | None, animate: bool, view: bool,
                      view_speed: float = 1.0) -> None:
    """Before a run: the options of ``simulate --log-format/--animate/--view`` are valid and
    their packages installed (one-line error naming the extra otherwise)."""
    if log_format is not None:
        from ..logs import require_format

        require_format(log_format)
    if animate:
        from ..viz import require_video

        require_video("flight.mp4")
    if view:
        from ..viz.viewer import require_viewer

        require_viewer()
        from ..viz.live import check_speed

        check_speed(view_speed)


def write_run_outputs(result: object, out_dir: Path, log_format: str | None,
                      animate: bool) -> list[Path]:
    """After a run: ``flight.<log_format>`` and ``flight.mp4`` in ``out_dir``."""
    from ..logs import export_log, run_from_result

    if log_format is None and not animate:
        return []
    run = run_from_result(result)  # type: ignore[arg-type]
    files = []
    if log_format is not None:
        files.append(export_log(run, log_format, out_dir / f"flight.{log_format}"))
    if animate:
        from ..viz import animate_run

        files.append(animate_run(run, out_dir / "flight.mp4").path)
    return files


def _announce(viewer: object) -> None:
    v = viewer  # RunViewer
    console.print(f"viewer: {escape(v.url)}  (JSON: {escape(v.api_url)}/state; "  # type: ignore[attr-defined]
                  "Ctrl-C to stop)")


def view_cmd(
    run_dir: RunDirArg,
    host: Annotated[str, typer.Option(help="interface to listen on")] = "127.0.0.1",
    port: Annotated[int, typer.Option(help="viewer port (0: any free port)")] = 8080,
    api_port: Annotated[int | None, typer.Option(
        "--api-port", help="JSON API port (default: --port + 1; 0: any free port)")] = None,
    params: ParamsOpt = None,
) -> None:
    """Serve a run in the browser (viser): 3-D scene, time slider, play/pause, time series."""
    from ..logs import load_run
    from ..viz.viewer import require_viewer, serve

    require_viewer()
    run = load_run(run_dir, params)
    try:
        serve(run, host, port, api_port, on_ready=_announce)
    except KeyboardInterrupt:  # the way to stop a server: not an error
        console.print("viewer stopped")


def run_live(scenario: object, speed: float, port: int) -> tuple[object, object]:
    """``simulate --view``: fly ``scenario`` with the viewer following it live (a
    progress bar beside it); returns ``(result, viewer)``, the viewer still serving."""
    from ..viz.live import simulate_live
    from .simulate import _LazyProgress

    bar = _LazyProgress(f"{scenario.name} [live]")  # type: ignore[attr-defined]
    try:
        return simulate_live(scenario, speed, port=port, on_ready=_announce,  # type: ignore[arg-type]
                             progress=bar)
    finally:
        bar.close()


def keep_serving(viewer: object) -> None:
    """After ``simulate --view``'s files are written: serve the finished run until
    Ctrl-C (which keeps the run's own exit code)."""
    import time

    try:  # a Ctrl-C during the announcement is the same request to stop
        console.print("viewer: showing the finished run (Ctrl-C to stop)")
        while True:
            time.sleep(3600)
    except KeyboardInterrupt:
        console.print("viewer stopped")
    finally:
        viewer.close()  # type: ignore[attr-defined]
