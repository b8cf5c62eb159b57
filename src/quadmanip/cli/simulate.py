"""``quadmanip simulate`` and ``quadmanip compare``: fly a scenario, write data and figures."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.console import Console
from rich.markup import escape
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

from ..atomic import atomic_folder, check_output, provenance, short_name
from ..control import CONTROLLERS
from ..errors import EXIT_DIVERGED, QuadmanipError
from ..estimation.registry import check_estimator
from ..params import NAMED_SETS
from ..sim import BUILTIN_SCENARIOS, Scenario, SimResult, simulate
from ..sim.compare import comparison_markdown

console = Console(soft_wrap=True)

__all__ = ["EXIT_DIVERGED", "compare_cmd", "simulate_cmd"]


class _LazyProgress:
    """A progress bar that appears only once a run has taken more than a second."""

    def __init__(self, label: str) -> None:
        self.label = label
        self.t0 = time.perf_counter()
        self.bar: Progress | None = None
        self.task: Any = None

    def __call__(self, fraction: float) -> None:
        if self.bar is None:
            if time.perf_counter() - self.t0 < 1.0:
                return
            self.bar = Progress(TextColumn("{task.description}"), BarColumn(),
                                TextColumn("{task.percentage:>3.0f}%"), TimeElapsedColumn(),
                                console=console, transient=True)
            self.bar.start()
            self.task = self.bar.add_task(self.label, total=1.0)
        self.bar.update(self.task, completed=fraction)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.stop()




def _inputs(scenario_src: str, sc: Scenario) -> list[Path]:
    """The files a run reads (an output must not be, or contain, one of them)."""
    out = []
    if scenario_src not in BUILTIN_SCENARIOS:
        out.append(Path(scenario_src))
    if sc.params.file not in NAMED_SETS:
        out.append(Path(sc.params.file))
    return out


def _out_folder(out: Path | None, default: str, inputs: list[Path]) -> Path:
    """The output folder, checked before the run (a read-only current folder, a file,
    an input inside it: refused now, not after the run was computed)."""
    if out is not None:
        return check_output(out, inputs=inputs, kind="folder", what="--out")
    target = Path("runs") / default
    try:
        return check_output(target, inputs=inputs, kind="folder", what="default output")
    except QuadmanipError as err:
        raise QuadmanipError(f"{err} (nothing written; give --out)") from None




def _scenario(scenario_src: str, controller: str | None,
              estimator: str | None = None) -> Scenario:
    from ..sweep.spec import load_base

    sc, had_sweep = load_base(scenario_src)
    if had_sweep:
        console.print("note: the file's [sweep] table was ignored (flying the base scenario; "
                      "`quadmanip sweep` runs the sweep)", markup=False)
    if estimator is not None:
        check_estimator(estimator)
        sc = sc.model_copy(update={"estimator": estimator})
    if controller is not None:
        if controller not in CONTROLLERS:
            raise QuadmanipError(f"--controller {controller!r}: allowed values are "
                                 f"{', '.join(CONTROLLERS)}")
        sc = sc.with_controller(controller)
    return sc


def _run(sc: Scenario) -> SimResult:
    bar = _LazyProgress(f"{sc.name} [{sc.controller}]")
    try:
        return simulate(sc, progress=bar)
    finally:
        bar.close()


def _band(b: dict[str, float]) -> str:
    return f"{b['min']:+.3f} / {b['max']:+.3f}"


def _print_rig(res: SimResult, table: Table, s: dict[str, Any]) -> None:
    def row(label: str, value: str) -> None:
        table.add_row(escape(label), escape(value))

    if s["band_est_deg"] is not None:
        row(f"steady band, estimated {s['angle']} - setpoint [deg] (from "
            f"t = {s['holds'][-1]['band_from_s']:g} s)", _band(s["band_est_deg"]))
        row(f"steady band, true {s['angle']} - setpoint [deg]", _band(s["band_true_deg"]))
    tb = s["thesis_band_deg"]
    row("thesis measured band [deg]", _band(tb) if tb else "not given")
    for h in s["holds"]:
        if "step_deg" in h:
            st = h["settling_time_s"]
            row(f"step to {h['setpoint_deg']:g} deg at {h['t0']:g} s: overshoot [%], "
                "5 % settling [s]",
                f"{h['overshoot_pct']:.1f}, {'-' if st is None else f'{st:.2f}'}")
    row("rotor saturation time [s]", f"{s['saturation_time_s']['rotors']:.3f}")


def _print_estimation(table: Table, s: dict[str, Any]) -> None:
    import math

    e = s.get("estimation")
    if e is None or s.get("estimator") != "dcm":
        return

    def row(label: str, value: str) -> None:
        table.add_row(escape(label), value)

    row("estimation error attitude RMS / max [deg]",
        f"{math.degrees(e['attitude']['rms']):.3f} / {math.degrees(e['attitude']['max']):.3f}")
    row("estimation error altitude RMS / max [m]",
        f"{e['altitude']['rms']:.3f} / {e['altitude']['max']:.3f}")
    row("estimation error horizontal RMS / max [m]",
        f"{e['horizontal']['rms']:.3f} / {e['horizontal']['max']:.3f}")


def _print_summary(res: SimResult, files: list[Path]) -> None:
    s = res.summary()
    sc = res.scenario
    what = f"{sc.rig} rig" if sc.is_rig else sc.controller
    table = Table(title=escape(f"{sc.name} — {what}, estimator {sc.estimator}: {res.status}"))
    table.add_column("figure")
    table.add_column("value", justify="right")
    add = table.add_row

    def row(label: str, value: str) -> None:
        add(escape(label), value)

    if sc.is_rig:
        _print_rig(res, table, s)
        _print_estimation(table, s)
        row("simulated / wall time [s]", f"{s['sim_time_s']:.2f} / {s['wall_time_s']:.2f}")
        console.print(table)
        for f in files:
            console.print(f"  wrote {f}")
        return
    e = s["errors"]
    row("end-effector position error RMS / max [m]",
                  f"{e['ee_position']['rms']:.4f} / {e['ee_position']['max']:.4f}")
    row("end-effector orientation error RMS / max [rad]",
                  f"{e['ee_orientation']['rms']:.4f} / {e['ee_orientation']['max']:.4f}")
    for ev in s["events"]:
        if ev["peak_ee_position_deviation"] is not None:
            row(f"peak deviation after {ev['kind']} at {ev['t']:g} s [m, rad]",
                          f"{ev['peak_ee_position_deviation']:.4f}, "
                          f"{ev['peak_ee_orientation_deviation']:.4f}")
    if s["final_hold"]:
        fh = s["final_hold"]
        row("final hold: mean position / orientation error [m, rad]",
                      f"{fh['ee_position_error_mean']:.4f}, {fh['ee_orientation_error_mean']:.4f}")
    sat = s["saturation_time_s"]
    row("saturation time rotors / servos [s]",
        f"{sat['rotors']:.3f} / {sat['servos']:.3f}")
    _print_estimation(table, s)
    row("simulated / wall time [s]", f"{s['sim_time_s']:.2f} / {s['wall_time_s']:.2f}")
    console.print(table)
    for f in files:
        console.print(f"  wrote {f}")


def simulate_cmd(
    scenario: Annotated[str, typer.Argument(
        help=f"scenario TOML file or built-in name ({', '.join(BUILTIN_SCENARIOS)})")] = "thesis",
    controller: Annotated[str | None, typer.Option(
        help=f"override the scenario's controller ({', '.join(CONTROLLERS)})")] = None,
    out: Annotated[Path | None, typer.Option(
        help="output folder (default runs/<name>-<controller>/)")] = None,
    no_plots: Annotated[bool, typer.Option("--no-plots", help="skip the figures")] = False,
    estimator: Annotated[str | None, typer.Option(
        help="override the scenario's estimator: none (true state) or dcm (simulated "
             "sensors)")] = None,
    log_format: Annotated[str | None, typer.Option(
        "--log-format", help="also write flight.mcap (Foxglove, PlotJuggler) or "
        "flight.parquet")] = None,
    animate: Annotated[bool, typer.Option("--animate", help="also render flight.mp4")] = False,
    view: Annotated[bool, typer.Option(
        "--view", help="follow the run live in the browser viewer (it keeps serving the "
        "finished run until Ctrl-C)")] = False,
    view_speed: Annotated[float, typer.Option(
        "--view-speed", help="with --view: simulated seconds per wall second (0: as fast as "
        "possible)")] = 1.0,
    view_port: Annotated[int, typer.Option(
        "--view-port", help="with --view: the viewer's port (0: any free port; its JSON API "
        "listens on the next one)")] = 8080,
) -> None:
    """Fly a scenario (default: the thesis mission; rig_roll, rig_pitch, rig_yaw: the
    thesis's test rigs) and write timeseries.csv, summary.json and figures.

    The folder is written atomically (``docs/faults.md``): built beside the target
    and swapped in when complete (``COMPLETE`` marker, ``provenance.json``); Ctrl-C
    or SIGTERM leave the previous results intact (exit 130 / 143).
    """
    from .viz import check_run_outputs, keep_serving, run_live, write_run_outputs

    check_run_outputs(log_format, animate, view, view_speed)
    sc = _scenario(scenario, controller, estimator)
    if view and sc.is_rig:
        raise QuadmanipError(f"--view: {sc.name!r} is a test rig (one free axis, no arm): the "
                             "viewer draws missions")
    suffix = "-dcm" if sc.estimator == "dcm" and estimator is not None else ""
    default = (short_name(sc.name) + suffix if sc.is_rig
               else f"{short_name(sc.name)}-{sc.controller}{suffix}")
    inputs = _inputs(scenario, sc)
    out_dir = _out_folder(out, default, inputs)
    viewer = None
    if view:
        res, viewer = run_live(sc, view_speed, view_port)
    else:
        res = _run(sc)
    with atomic_folder(out_dir, inputs=inputs, what="--out",
                       record=res.provenance(command="simulate")) as staging:
        written = res.write_files(staging, plots=not no_plots)
        written += write_run_outputs(res, staging, log_format, animate)
    files = [out_dir / f.relative_to(staging) for f in written]
    _print_summary(res, files)
    if viewer is not None:
        keep_serving(viewer)
    if not res.stable:
        console.print(f"[bold red]{escape(res.message)}[/] (data up to then written)")
        raise typer.Exit(EXIT_DIVERGED)


def compare_cmd(
    scenario: Annotated[str, typer.Argument(
        help=f"scenario TOML file or built-in name ({', '.join(BUILTIN_SCENARIOS)})")] = "thesis",
    out: Annotated[Path | None, typer.Option(
        help="output folder (default runs/<name>-compare/)")] = None,
    no_plots: Annotated[bool, typer.Option("--no-plots", help="skip the figures")] = False,
    estimator: Annotated[str | None, typer.Option(
        help="override the scenario's estimator: none or dcm")] = None,
) -> None:
    """Fly every available controller on one scenario; write a markdown table and overlays."""
    from ..sweep.spec import load_base

    base = load_base(scenario)[0]
    if base.is_rig:
        raise QuadmanipError(f"compare: {scenario!r} is a rig scenario (rig = {base.rig!r}); "
                             "compare flies the controllers on a mission")
    scenarios = [_scenario(scenario, name, estimator) for name in CONTROLLERS]
    inputs = _inputs(scenario, base)
    out_dir = _out_folder(out, f"{short_name(base.name)}-compare", inputs)
    results = []
    for sc in scenarios:
        res = _run(sc)
        results.append(res)
        console.print(f"{sc.controller}: {res.status} {res.message}")
    md = comparison_markdown(results)
    with atomic_folder(out_dir, inputs=inputs, what="--out",
                       record=provenance(scenario=base, params=results[0].params,
                                         command="compare",
                                         controllers=list(CONTROLLERS))) as staging:
        for res in results:
            res.write_files(staging / res.scenario.controller, plots=not no_plots)
        (staging / "comparison.md").write_text(md)
        overlays = []
        if not no_plots:
            from ..sim.plots import plot_overlay

            overlays = plot_overlay(results, staging)
    for f in overlays:
        console.print(f"  wrote {out_dir / f.relative_to(staging)}")
    console.print(md, markup=False)
    console.print(f"  wrote {out_dir / 'comparison.md'}")
