"""``quadmanip identify``: rotor speed from recordings, rotor parameters from rig logs."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.table import Table

from ..atomic import atomic_path, check_output, write_text
from ..errors import InputError
from ..identification import (
    FIT_NAMES,
    THESIS_REPETITIONS,
    THESIS_SKIP_S,
    THESIS_WINDOW_S,
    combine_repetitions,
    estimate_rotor_speed,
    identified_params,
    identified_toml,
    identify_rotor,
    plot_identification,
    read_rig,
    read_wav,
)
from ..params import NAMED_SETS, load_params

app = typer.Typer(
    help="Identify rotor assemblies (Chapter 3): acoustic tachometer and thrust/moment rigs.",
    no_args_is_help=True,
)
_out = Console()
_err = Console(stderr=True)


def _parse_mains(text: str) -> tuple[float, ...]:
    if text.strip().lower() in ("", "none", "off"):
        return ()
    try:
        vals = tuple(float(v) for v in text.split(","))
    except ValueError:
        raise InputError(f"--mains = {text!r}: give comma-separated frequencies in Hz "
                         "(e.g. 50,60) or 'none'") from None
    if any(not (math.isfinite(v) and 10.0 <= v <= 500.0) for v in vals):
        raise InputError(f"--mains = {text!r}: each frequency must be 10-500 Hz")
    return vals


@app.command("rotor-speed")
def rotor_speed(
    recordings: Annotated[list[Path], typer.Argument(
        help="WAV recording(s) of the rotor at one PWM; several are averaged as repetitions")],
    blades: Annotated[int, typer.Option(help="blades per propeller (pulses per revolution)")] = 2,
    skip: Annotated[float | None, typer.Option(help="seconds skipped at the start (s)")] = None,
    window: Annotated[float | None, typer.Option(help="analysis window length (s)")] = None,
    windows: Annotated[int | None, typer.Option(
        help="number of consecutive windows per file (default: all that fit)")] = None,
    thesis: Annotated[bool, typer.Option(
        "--thesis", help=f"the thesis's procedure: skip {THESIS_SKIP_S:g} s, "
        f"{THESIS_WINDOW_S:g} s windows, {THESIS_REPETITIONS} windows per file")] = False,
    rpm_min: Annotated[float | None, typer.Option(help="lowest allowed speed (rpm)")] = None,
    rpm_max: Annotated[float | None, typer.Option(help="highest allowed speed (rpm)")] = None,
    mains: Annotated[str, typer.Option(
        help="mains frequencies to remove (Hz), or 'none'")] = "50,60",
    as_json: Annotated[bool, typer.Option(
        "--json", help='print {"omega_rad_s", "rpm", "uncertainty_rad_s"} only')] = False,
) -> None:
    """Rotor speed from the blade-passage period (Eq. (w): Omega = 2 pi / (n T_p))."""
    skip_s = skip if skip is not None else (THESIS_SKIP_S if thesis else 0.0)
    window_s = window if window is not None else THESIS_WINDOW_S
    n_win = windows if windows is not None else (THESIS_REPETITIONS if thesis else None)
    rpm_range = None
    if rpm_min is not None or rpm_max is not None:
        rpm_range = (rpm_min if rpm_min is not None else 600.0,
                     rpm_max if rpm_max is not None else 60000.0)
    mains_hz = _parse_mains(mains)
    results = [
        estimate_rotor_speed(read_wav(p), blades=blades, skip_s=skip_s, window_s=window_s,
                             windows=n_win, rpm_range=rpm_range, mains_hz=mains_hz)
        for p in recordings
    ]
    res = combine_repetitions(results)
    for w in res.warnings:
        _err.print(f"warning: {w}", highlight=False, markup=False)
    if as_json:
        typer.echo(json.dumps({"omega_rad_s": res.omega_rad_s, "rpm": res.rpm,
                               "uncertainty_rad_s": res.uncertainty_rad_s}))
        return
    table = Table(title=f"rotor speed ({res.blades} blades)", show_header=True)
    table.add_column("quantity")
    table.add_column("value", justify="right")
    table.add_column("unit")
    table.add_row("Omega", f"{res.omega_rad_s:.2f} +- {res.uncertainty_rad_s:.2f}", "rad/s")
    table.add_row("speed", f"{res.rpm:.0f} +- {res.uncertainty_rpm:.0f}", "rpm")
    table.add_row("blade rate 1/T_p", f"{res.blade_rate_hz:.2f}", "Hz")
    table.add_row("periodicity", f"{res.clarity:.2f}", "0..1")
    for i, om in enumerate(res.window_omegas_rad_s, start=1):
        table.add_row(f"window/repetition {i}", f"{om:.2f}", "rad/s")
    _out.print(table)
    for n in res.notes:
        _out.print(f"note: {n}", highlight=False, markup=False)


def _parse_rotors(text: str) -> tuple[int, ...]:
    t = text.strip().lower()
    if t == "all":
        return (1, 2, 3, 4)
    try:
        out = tuple(sorted({int(v) for v in t.split(",")}))
    except ValueError:
        out = ()
    if not out or any(r not in (1, 2, 3, 4) for r in out):
        raise InputError(f"--rotor = {text!r}: give 'all' or rotor numbers 1-4 (e.g. 1 or 1,3)")
    return out


@app.command("rotor")
def rotor(
    rig: Annotated[Path, typer.Argument(help="rig log: project CSV or RCbenchmark step test")],
    output: Annotated[Path, typer.Option("-o", "--output",
                                         help="parameter TOML to write")] = Path("rotor.toml"),
    fmt: Annotated[str, typer.Option("--format",
                                     help="auto, project or rcbenchmark")] = "auto",
    base: Annotated[str, typer.Option(
        help=f"parameter set the rotors are put into (TOML file or {', '.join(NAMED_SETS)})")
    ] = "thesis",
    rotor_sel: Annotated[str, typer.Option(
        "--rotor", help="which rotors get the identified values: all, or numbers 1-4")] = "all",
    motor_efficiency: Annotated[float | None, typer.Option(
        help="eta for M = eta V I / Omega when the moment comes from power")] = None,
    moment_from: Annotated[str, typer.Option(help="auto, torque or power")] = "auto",
    pwm_min: Annotated[float | None, typer.Option(
        help="fit only rows from this PWM (us); also the rotor's pwm_min")] = None,
    pwm_max: Annotated[float | None, typer.Option(
        help="fit only rows up to this PWM (us); also the rotor's pwm_max")] = None,
    blades: Annotated[int | None, typer.Option(
        help="blades per propeller, for a wav column (project format)")] = None,
    plot: Annotated[Path | None, typer.Option(
        help="plot of the fits (default: next to the output, <name>_fits.png)")] = None,
    no_plot: Annotated[bool, typer.Option("--no-plot", help="do not write the plot")] = False,
    fill_from_base: Annotated[bool, typer.Option(
        "--fill-from-base", help="take parameters that cannot be fitted from the base set")
    ] = False,
    as_json: Annotated[bool, typer.Option("--json", help="print the fits as JSON")] = False,
) -> None:
    """Fit Omega^2 = a u + b, F = c u + d, M = e u + h, K_F, K_M; write a parameter TOML."""
    rotors = _parse_rotors(rotor_sel)
    # before any work: -o (or the plot) must not be an input, and must be writable
    inputs = [rig] + ([] if base in NAMED_SETS else [Path(base)])
    check_output(output, inputs=inputs, what="-o")
    if not no_plot:
        check_output(plot if plot is not None else output.with_name(output.stem + "_fits.png"),
                     inputs=inputs + [output], what="--plot")
    base_params = load_params(base if base in NAMED_SETS else Path(base))
    data = read_rig(rig, fmt, blades=blades)
    pwm_range = None
    if pwm_min is not None or pwm_max is not None:
        pwm_range = (pwm_min if pwm_min is not None else 0.0,
                     pwm_max if pwm_max is not None else 5000.0)
    res = identify_rotor(data, motor_efficiency=motor_efficiency,
                         moment_from=moment_from,  # type: ignore[arg-type]
                         pwm_range=pwm_range)
    plot_path = None
    if not no_plot and res.fits:
        plot_path = plot if plot is not None else output.with_name(output.stem + "_fits.png")
        with atomic_path(plot_path, inputs=inputs, what="--plot") as tmp:
            plot_identification(res, tmp)
    if as_json:
        typer.echo(json.dumps(res.to_dict(), indent=2))
    else:
        table = Table(title=f"rotor fits: {rig.name} (PWM {res.pwm_range_us[0]:g}-"
                      f"{res.pwm_range_us[1]:g} us, moment from {res.moment_source})")
        for col in ("relation", "slope", "intercept", "R^2", "n"):
            table.add_column(col, justify="left" if col == "relation" else "right")
        for key, name in FIT_NAMES.items():
            f = res.fits.get(key)
            if f is None:
                table.add_row(name, "not fitted", "", "", "")
                continue
            ci = f"{f.slope:.5g} +- {f.slope_ci[1] - f.slope:.2g}"
            half = f.intercept_ci[1] - f.intercept
            icpt = "" if f.through_origin else f"{f.intercept:.5g} +- {half:.2g}"
            table.add_row(name, ci, icpt, f"{f.r2:.4f}", str(f.n))
        _out.print(table)
        _out.print("units: u [us], Omega^2 [rad^2/s^2], F [N], M [N m]; +- is the "
                   "95 % confidence half-width", highlight=False, markup=False)
        for k, why in res.unfitted.items():
            _out.print(f"not fitted: {FIT_NAMES[k]}: {why}", highlight=False, markup=False)
        for n in res.notes:
            _out.print(f"note: {n}", highlight=False, markup=False)
    for w in res.warnings:
        _err.print(f"warning: {w}", highlight=False, markup=False)
    if plot_path is not None:
        _err.print(f"plot: {plot_path}", highlight=False, markup=False)
    params = identified_params(res, base_params, rotors, pwm_min=pwm_min, pwm_max=pwm_max,
                               fill_from_base=fill_from_base)
    write_text(output, identified_toml(res, params, rotors), inputs=inputs, what="-o")
    _err.print(f"wrote {output} (base {base_params.name!r}, rotor(s) "
               f"{', '.join(str(r) for r in rotors)} identified)", highlight=False, markup=False)
