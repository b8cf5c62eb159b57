"""Follow a running simulation in the browser viewer (``quadmanip simulate --view``).

:func:`fly_live` advances an :class:`~quadmanip.sim.engine.Engine` in chunks of about
one viewer frame and hands each chunk's samples to a live
:class:`~quadmanip.viz.viewer.RunViewer` (:meth:`Engine.log_columns` of the new rows
only: each sample is converted once, ~0.3 us, plus the frame poses), pacing the run to
``speed`` simulated seconds per wall second so the flight can be watched as it
happens (the compiled loop alone runs the thesis mission ~500x faster than real
time; ``speed = 0`` does not pace).  When the run ends the viewer gets the complete
run (:meth:`RunViewer.finish`: targets, trail, pick/place labels, time series) and
keeps serving it.

The result is the same :class:`~quadmanip.sim.SimResult` ``simulate()`` gives (same
loop, same chunks continue exactly, ``tests/viz/test_live.py``); only its wall time
includes the pacing.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from ..errors import InputError
from ..logs.run import EE_REF_NAMES, RunLog, run_from_result
from ..sim.engine import Engine
from ..sim.result import SimResult
from ..sim.scenario import Scenario
from ..state import Q_NAMES
from .viewer import RunViewer

__all__ = ["LIVE_COLUMNS", "check_speed", "fly_live", "live_viewer", "simulate_live"]

#: Columns a live view draws while the run goes on (the rest come with the result).
LIVE_COLUMNS: tuple[str, ...] = ("t",) + Q_NAMES + EE_REF_NAMES + ("payload_mass",)
#: Viewer frames per wall second a live run is cut into.
LIVE_FPS = 30.0


def check_speed(speed: float) -> float:
    """``speed`` if it is a valid pace (>= 0 simulated seconds per wall second)."""
    if not (np.isfinite(speed) and speed >= 0):
        raise InputError(f"--view-speed {speed}: must be a number >= 0 (simulated seconds "
                         "per wall second; 0: as fast as possible)")
    return float(speed)


def _live_columns(engine: Engine, k0: int) -> dict[str, np.ndarray]:
    cols = engine.log_columns(k0)
    return {c: cols[c] for c in LIVE_COLUMNS if c in cols}


def live_viewer(engine: Engine, host: str = "127.0.0.1", port: int = 8080,
                api_port: int | None = None) -> RunViewer:
    """A live viewer of ``engine``'s run, showing its first sample (runs it if needed).

    Raises
    ------
    InputError
        For a rig scenario (no arm to draw) or a port that cannot be listened on.
    """
    sc = engine.scenario
    if sc.is_rig:
        raise InputError(f"--view: {sc.name!r} is a test rig (one free axis, no arm): the "
                         "viewer draws missions")
    if engine.k == 0:
        engine.advance(1)
    first = _live_columns(engine, 0)
    run = RunLog(name=sc.name, columns=first, params=engine.params,
                 params_source="the run's scenario")
    targets = np.array([tg.position for tg in sc.target], dtype=float).reshape(-1, 3)
    return RunViewer(run, host, port, api_port, targets=targets, live=True, period=engine.Tc)


def fly_live(engine: Engine, viewer: RunViewer, speed: float = 1.0,
             progress: Callable[[float], None] | None = None) -> SimResult:
    """Run ``engine`` to the end, feeding ``viewer`` (from :func:`live_viewer`).

    Parameters
    ----------
    engine : Engine
    viewer : RunViewer
        A live viewer of this engine.
    speed : float
        Simulated seconds per wall second (default 1: real time); 0 runs as fast as
        the loop goes.
    progress : callable, optional
        Called with the fraction done after each chunk.

    Returns
    -------
    SimResult
        The run's result; the viewer then shows it whole.
    """
    check_speed(speed)
    Tc = engine.Tc
    # a viewer frame's worth of simulated time per chunk; unpaced, one simulated second
    # (each update costs ~2-5 ms of poses and scene messages: 30 per simulated second
    # made an unpaced thesis mission 20x slower than simulate())
    chunk = max(1, int(round((speed / LIVE_FPS if speed > 0 else 1.0) / Tc)))
    shown = viewer.run.n
    t_wall0 = time.monotonic()
    t_sim0 = engine.t
    while not engine.done:
        engine.advance(chunk)
        viewer.extend(_live_columns(engine, shown))
        shown = viewer.run.n
        if progress is not None:
            progress(min(1.0, engine.k / engine.n_samples))
        if speed > 0:
            lag = t_wall0 + (engine.t - t_sim0) / speed - time.monotonic()
            if lag > 0:
                time.sleep(lag)
    result = engine.result()
    viewer.finish(run_from_result(result))
    return result


def simulate_live(scenario: Scenario, speed: float = 1.0, host: str = "127.0.0.1",
                  port: int = 8080, api_port: int | None = None,
                  on_ready: Callable[[RunViewer], None] | None = None,
                  progress: Callable[[float], None] | None = None
                  ) -> tuple[SimResult, RunViewer]:
    """Fly ``scenario`` with a live viewer; returns the result and the viewer (still
    serving: close it when done)."""
    check_speed(speed)
    engine = Engine(scenario)
    viewer = live_viewer(engine, host, port, api_port)
    try:
        if on_ready is not None:
            on_ready(viewer)
        return fly_live(engine, viewer, speed, progress), viewer
    except BaseException:
        viewer.close()
        raise
