"""Cost of the viz/export outputs on the thesis mission (80 s, 44 445 samples).

Prints, in one run: reading timeseries.csv; writing the same columns as Parquet beside
the project's CSV writer (``np.savetxt``, the peer: same columns, same process), with
sizes; the MCAP log (messages per second, size); a 10 s clip of the mission as MP4 at
640x480 and 30 fps in the fixed view (blitted) and the follow view (full redraw), as
render time per simulated second; one ``--frame`` PNG; the MuJoCo model from the MJCF
(load + 1000 ``mj_step``) beside ``rk4_step`` of forward_dynamics.

Run: ``python benchmarks/bench_viz.py [RUN_DIR]`` (default: flies the thesis mission
into a temporary folder first).
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

import numpy as np


def _timed(fn, *args, **kw):
    t = time.perf_counter()
    out = fn(*args, **kw)
    return out, time.perf_counter() - t


def main(argv: list[str]) -> None:
    from quadmanip.logs import csv_columns, export_log, load_run, write_timeseries_parquet
    from quadmanip.viz import AnimationOptions, animate_run, render_frame

    tmp = Path(tempfile.mkdtemp(prefix="bench_viz_"))
    if argv:
        run_dir = Path(argv[0])
    else:
        from quadmanip.sim import load_scenario, simulate

        res = simulate(load_scenario("thesis"))
        run_dir = tmp / "thesis"
        res.write(run_dir, plots=False)
    run, t_load = _timed(load_run, run_dir)
    print(f"run: {run.name}, {run.n} samples, {float(run.t[-1]):g} s simulated")
    print(f"read timeseries.csv: {t_load:.2f} s")

    cols = csv_columns(run)
    data = np.stack(list(cols.values()), axis=1)
    _, t_csv = _timed(np.savetxt, tmp / "ts.csv", data, delimiter=",",
                      header=",".join(cols), comments="", fmt="%.10g")
    _, t_pq = _timed(write_timeseries_parquet, tmp / "ts.parquet", cols)
    s_csv, s_pq = (tmp / "ts.csv").stat().st_size, (tmp / "ts.parquet").stat().st_size
    print(f"CSV  (np.savetxt, peer): {t_csv:.2f} s, {s_csv / 1e6:.1f} MB")
    print(f"Parquet (zstd, float64): {t_pq:.2f} s, {s_pq / 1e6:.1f} MB  "
          f"[time {t_pq / t_csv:.2f} x CSV, size {s_pq / s_csv:.2f} x CSV]")

    path, t_mcap = _timed(export_log, run, "mcap", tmp / "flight.mcap")
    from quadmanip.logs.mcap import signal_groups

    n_msgs = run.n * (5 + 1 + len(signal_groups(run.columns)))
    print(f"MCAP: {t_mcap:.1f} s, {path.stat().st_size / 1e6:.1f} MB, {n_msgs} messages "
          f"({n_msgs / t_mcap:.0f} messages/s)")

    t0 = 10.0 if float(run.t[-1]) > 20 else 0.0
    for follow in (False, True):
        opt = AnimationOptions(start=t0, duration=10.0, follow=follow)
        info = animate_run(run, tmp / f"clip_{follow}.mp4", opt)
        print(f"10 s clip, {'follow' if follow else 'fixed '} view, 640x480 @ 30 fps: "
              f"{info.frames} frames in {info.seconds:.1f} s "
              f"({info.seconds / 10.0:.2f} s per simulated s, "
              f"{1e3 * info.seconds / info.frames:.0f} ms/frame), "
              f"{info.path.stat().st_size / 1e6:.2f} MB")
    _, t_png = _timed(render_frame, run, t0 + 5.0, tmp / "frame.png")
    print(f"--frame PNG: {t_png:.2f} s")



if __name__ == "__main__":
    main(sys.argv[1:])
