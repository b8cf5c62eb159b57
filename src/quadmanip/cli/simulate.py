"""``quadmanip simulate`` and ``quadmanip compare``: fly a scenario, write data and figures."""

from __future__ import annotations

import re
import time
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.console import Console
from rich.markup import escape
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

from ..control import CONTROLLERS
from ..errors import QuadmanipError
from ..sim import BUILTIN_SCENARIOS, SimResult, simulate
from ..sim.compare import comparison_markdown

console = Console(soft_wrap=True)

#: Exit code of a run that diverged (its data are still written).
EXIT_DIVERGED = 3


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


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9]+", "-", text).strip("-").lower() or "run"


_ESTIMATORS = ("none", "dcm")


def _run(scenario_src: str, controller: str | None, estimator: str | None = None) -> SimResult:
    from ..sweep.spec import load_base

    sc, had_sweep = load_base(scenario_src)
    if had_sweep:
        console.print("note: the file's [sweep] table was ignored (flying the base scenario; "
                      "`quadmanip sweep` runs the sweep)", markup=False)
    if estimator is not None:
        if estimator not in _ESTIMATORS:
            raise QuadmanipError(f"--estimator {estimator!r}: allowed values are "
                                 f"{', '.join(_ESTIMATORS)}")
        sc = sc.model_copy(update={"estimator": estimator})
    if controller is not None:
        if controller not in CONTROLLERS:
            raise QuadmanipError(f"--controller {controller!r}: allowed values are "
                                 f"{', '.join(CONTROLLERS)}")
        sc = sc.with_controller(controller)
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
) -> None:
    """Fly a scenario (default: the thesis mission; rig_roll, rig_pitch, rig_yaw: the
    thesis's test rigs) and write timeseries.csv, summary.json and figures."""
    res = _run(scenario, controller, estimator)
    suffix = "-dcm" if res.scenario.estimator == "dcm" and estimator is not None else ""
    out_dir = out if out is not None else Path("runs") / (
        _slug(res.scenario.name) + suffix if res.scenario.is_rig
        else f"{_slug(res.scenario.name)}-{res.scenario.controller}{suffix}")
    files = res.write(out_dir, plots=not no_plots)
    _print_summary(res, files)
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
    out_dir = out if out is not None else Path("runs") / f"{_slug(base.name)}-compare"
    results = []
    for name in CONTROLLERS:
        res = _run(scenario, name, estimator)
        res.write(out_dir / name, plots=not no_plots)
        results.append(res)
        console.print(f"{name}: {res.status} {res.message}")
    md = comparison_markdown(results)
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "comparison.md").write_text(md)
    if not no_plots:
        from ..sim.plots import plot_overlay

        for f in plot_overlay(results, out_dir):
            console.print(f"  wrote {f}")
    console.print(md, markup=False)
    console.print(f"  wrote {out_dir / 'comparison.md'}")
