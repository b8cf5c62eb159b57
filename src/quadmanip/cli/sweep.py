"""``quadmanip sweep``: many runs from a scenario's ``[sweep]`` table or random missions."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.console import Console
from rich.markup import escape
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

from ..atomic import write_text
from ..errors import InputError
from ..estimation.registry import check_estimator

console = Console(soft_wrap=True)


def _need_extra() -> None:
    try:
        import pandas  # noqa: F401
        import pyarrow  # noqa: F401
    except ImportError:
        raise InputError("quadmanip sweep needs pandas and pyarrow: pip install "
                         "'quadmanip[sweep]'") from None


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9]+", "-", text).strip("-").lower() or "sweep"


class _Bar:
    """Runs done, vehicle-steps per wall second and the time left."""

    def __init__(self, label: str) -> None:
        self.bar = Progress(TextColumn("{task.description}"), BarColumn(),
                            MofNCompleteColumn(), TextColumn("runs"),
                            TextColumn("{task.fields[rate]}"), TextColumn("ETA"),
                            TimeRemainingColumn(), console=console, transient=False)
        self.task: Any = None
        self.label = label

    def __call__(self, done: int, total: int, steps: int, elapsed: float) -> None:
        rate = f"{steps / elapsed:,.0f} vehicle-steps/s" if elapsed > 0 else "-"
        if self.task is None:
            self.bar.start()
            self.task = self.bar.add_task(self.label, total=total, completed=done, rate=rate)
        self.bar.update(self.task, completed=done, rate=rate)

    def close(self) -> None:
        if self.task is not None:
            self.bar.stop()


def sweep_cmd(
    scenario: Annotated[str | None, typer.Argument(
        help="scenario TOML with a [sweep] table (omit with --missions)")] = None,
    missions: Annotated[int | None, typer.Option(
        help="fly N random missions (quadmanip.sim.missions defaults) instead of a file")
    ] = None,
    seed: Annotated[int | None, typer.Option(
        help="seed of the random missions (default 0), or override [sweep] seed")] = None,
    controller: Annotated[str | None, typer.Option(
        help="controller of every run (fbl, dflc, fmrlc)")] = None,
    estimator: Annotated[str | None, typer.Option(
        help="estimator of every run: none (true state) or dcm")] = None,
    n: Annotated[int | None, typer.Option("--n", help="override [sweep] n (random samples)")
                 ] = None,
    workers: Annotated[int, typer.Option(
        help="threads of the in-process batch, or worker processes (pool, Dask "
             "LocalCluster)")] = 1,
    backend: Annotated[str | None, typer.Option(
        help="inprocess, pool or dask (default: dask with --scheduler, else inprocess: "
             "a compiled batch over --workers threads)")] = None,
    scheduler: Annotated[str | None, typer.Option(
        help="Dask scheduler address, e.g. tcp://host:8786")] = None,
    out: Annotated[Path | None, typer.Option(help="output folder (default runs/sweep-<name>/)")
                   ] = None,
    resume: Annotated[bool, typer.Option("--resume", help="continue the sweep in --out")
                      ] = False,
    chunk_size: Annotated[int | None, typer.Option(
        help="runs per task (default 16 per thread in-process, 4 per worker process)")
    ] = None,
    timeseries: Annotated[int | None, typer.Option(
        help="also write DIR/timeseries/ (Parquet, a run column): every N-th logged "
             "sample of the timeseries.csv columns")] = None,
    no_plots: Annotated[bool, typer.Option("--no-plots", help="skip the figures")] = False,
) -> None:
    """Run a sweep (grid, random samples, sensor seeds) or N random missions; write
    runs.parquet (one row per run), summary.md and figures.  Exit 0 once every run was
    attempted, whatever the runs' statuses."""
    from ..control import CONTROLLERS
    from ..sweep import load_sweep, mission_runs, run_sweep
    from ..sweep.report import plot_runs, summary_markdown
    from ..sweep.spec import apply_values

    _need_extra()
    if (scenario is None) == (missions is None):
        raise InputError("sweep: give a SCENARIO file or --missions N (one of them)")
    if controller is not None and controller not in CONTROLLERS:
        raise InputError(f"--controller {controller!r}: allowed values are "
                         f"{', '.join(CONTROLLERS)}")
    if estimator is not None:
        check_estimator(estimator)
    if timeseries is not None and timeseries < 1:
        raise InputError(f"--timeseries {timeseries}: must be >= 1 (every N-th logged sample)")
    if workers < 1:
        raise InputError(f"--workers {workers}: must be >= 1")
    if scheduler is not None and backend not in (None, "dask"):
        raise InputError(f"--scheduler needs the dask backend (got --backend {backend})")
    be = backend or ("dask" if scheduler else "inprocess")
    if missions is not None:
        if n is not None:
            raise InputError("--n: only with a SCENARIO file (--missions gives the count)")
        if missions < 1:
            raise InputError(f"--missions {missions}: must be >= 1")
        s = 0 if seed is None else seed
        runs = mission_runs(missions, seed=s, controller=controller, estimator=estimator)
        name = f"missions-{missions}-seed{s}-{controller or 'fbl'}"
        keys = ["mission.targets", "mission.payloads", "mission.payload_mass_max"]
    else:
        spec = load_sweep(scenario, n=n, seed=seed)
        runs = spec.runs()
        if controller is not None or estimator is not None:
            upd = ({"controller": controller} if controller else {}) | (
                {"estimator": estimator} if estimator else {})
            runs = [type(r)(r.index, apply_values(r.scenario, upd), r.values, r.cell)
                    for r in runs]
        name = _slug(spec.base.name) + (f"-{controller}" if controller else "")
        keys = spec.keys
    out_dir = out if out is not None else Path("runs") / f"sweep-{name}"
    what = "thread" if be == "inprocess" else "worker"
    console.print(f"sweep: {len(runs)} runs on {be} ({workers} {what}"
                  f"{'s' if workers > 1 else ''}) -> {escape(str(out_dir))}")
    bar = _Bar(name)
    try:
        res = run_sweep(runs, out_dir, backend=be, workers=workers, scheduler=scheduler,
                        chunk_size=chunk_size, resume=resume, origin=str(scenario or name),
                        timeseries_every=timeseries or 0,
                        progress=bar)
    finally:
        bar.close()
    import pandas as pd

    df = pd.read_parquet(res.runs_path)
    md = summary_markdown(df, keys, title=f"sweep {name}")
    write_text(out_dir / "summary.md", md + "\n")
    files = [res.runs_path, out_dir / "summary.md"] + (
        [out_dir / "timeseries"] if timeseries else [])
    if not no_plots:
        files += plot_runs(df, keys, out_dir)
    console.print(md, markup=False)
    rate = res.vehicle_steps / res.wall_time if res.wall_time > 0 else float("nan")
    new = res.n_runs - res.n_resumed
    console.print(f"{new} runs in {res.wall_time:.1f} s ({new / max(res.wall_time, 1e-9):.2f} "
                  f"runs/s, {rate:,.0f} vehicle-steps/s)"
                  + (f"; {res.n_resumed} resumed from before" if res.n_resumed else ""))
    for f in files:
        console.print(f"  wrote {escape(str(f))}")
