"""``quadmanip size``: Chapter 2's design calculations, each figure with its inputs and unit."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.table import Table

from ..atomic import dumps_strict
from ..errors import InputError
from ..params import GRAM_FORCE_N, NAMED_SETS, SystemParams, load_params
from ..sizing import (
    EPP1045_CP,
    EPP1045_CT,
    EPP1045_RADIUS_M,
    THESIS_BATTERY_MAH,
    THESIS_BATTERY_V,
    THESIS_MAX_MASS_KG,
    THESIS_SERVO_INPUTS,
    ServoSizingInputs,
    SizingFigure,
    flight_time,
    hover_from_propeller,
    hover_from_rotors,
    liftoff_thrust,
    max_payload,
    propeller_power,
    propeller_thrust,
    servo_torques,
    speed_for_thrust,
    thesis_report,
)

app = typer.Typer(help="Design calculations of Chapter 2 (servos, rotors, hover, payload).",
                  no_args_is_help=True)
_out = Console()
_S = THESIS_SERVO_INPUTS

JsonOpt = Annotated[bool, typer.Option("--json", help="print the figures as JSON")]
ParamsOpt = Annotated[str, typer.Option(
    "--params", help=f"parameter set: TOML file or {', '.join(NAMED_SETS)}")]


def _show(figs: Sequence[SizingFigure], title: str, as_json: bool) -> None:
    if as_json:
        typer.echo(dumps_strict([f.to_dict() for f in figs], indent=2))
        return
    table = Table(title=title, show_lines=True)
    table.add_column("figure")
    table.add_column("value", justify="right")
    table.add_column("unit")
    table.add_column("equation and inputs")
    for f in figs:
        text = f"{f.description}\n{f.equation}\n{f.inputs_text()}"
        if f.note:
            text += f"\n({f.note})"
        table.add_row(f.name, f"{f.value:.4g}", f.unit, text)
    _out.print(table)


def _params(source: str) -> SystemParams:
    return load_params(source if source in NAMED_SETS else Path(source))


@app.command("servos")
def servos(
    L1: Annotated[float, typer.Option("--L1", help="link 1 length (m)")] = _S.L1,
    L2: Annotated[float, typer.Option("--L2", help="link 2 length (m)")] = _S.L2,
    Le: Annotated[float, typer.Option("--Le", help="end-effector length (m)")] = _S.Le,
    m1: Annotated[float, typer.Option(help="mass at the end of link 1 (kg)")] = _S.m1,
    m2: Annotated[float, typer.Option(help="mass at the end of link 2 (kg)")] = _S.m2,
    m_e: Annotated[float, typer.Option("--me", help="end-effector mass (kg)")] = _S.m_e,
    payload: Annotated[float, typer.Option(help="payload (kg)")] = _S.m_p,
    g: Annotated[float, typer.Option(help="gravity (m/s^2)")] = _S.g,
    safety: Annotated[float, typer.Option(help="safety factor")] = _S.safety,
    tau0: Annotated[float, typer.Option(help="rated torque of the joint-1 servo (N m)")] = 0.63,
    tau1: Annotated[float, typer.Option(help="rated torque of the joint-2 servo (N m)")] = 0.32,
    as_json: JsonOpt = False,
) -> None:
    """Servo torques T_mtr0, T_mtr1 (Eqs. torque_mtr0-torque_mtr1) x safety factor."""
    inp = ServoSizingInputs(L1=L1, L2=L2, Le=Le, m1=m1, m2=m2, m_e=m_e, m_p=payload, g=g,
                            safety=safety)
    _show(servo_torques(inp, available=(tau0, tau1)), "arm servo sizing", as_json)


@app.command("liftoff")
def liftoff(
    mass: Annotated[float, typer.Option(help="total system mass (kg)")] = THESIS_MAX_MASS_KG,
    rotors: Annotated[int, typer.Option(help="number of rotors")] = 4,
    g: Annotated[float, typer.Option(help="gravity (m/s^2)")] = 9.81,
    as_json: JsonOpt = False,
) -> None:
    """Thrust each rotor must give to lift the system off."""
    _show(liftoff_thrust(mass, rotors, g), "lift-off thrust", as_json)


@app.command("propeller")
def propeller(
    c_t: Annotated[float, typer.Option("--ct", help="thrust coefficient c_T")] = EPP1045_CT,
    c_p: Annotated[float, typer.Option("--cp", help="power coefficient c_P")] = EPP1045_CP,
    radius: Annotated[float, typer.Option(help="propeller radius r (m)")] = EPP1045_RADIUS_M,
    rho: Annotated[float, typer.Option(help="air density (kg/m^3)")] = 1.225,
    thrust_g: Annotated[float | None, typer.Option(
        "--thrust-g", help="thrust wanted (gf): gives the speed and power (default 375)")] = None,
    omega: Annotated[float | None, typer.Option(
        help="speed (rad/s): gives the thrust and power")] = None,
    as_json: JsonOpt = False,
) -> None:
    """Propeller thrust and power (Eqs. F_thrust, P_power) and the speed for a thrust."""
    if thrust_g is not None and omega is not None:
        raise InputError("--thrust-g and --omega: give one of them")
    if omega is None:
        f_n = (thrust_g if thrust_g is not None else 375.0) * GRAM_FORCE_N
        w = speed_for_thrust(f_n, c_T=c_t, r=radius, rho=rho)
        figs = [w, propeller_power(w.value, c_P=c_p, r=radius, rho=rho)]
    else:
        figs = [propeller_thrust(omega, c_T=c_t, r=radius, rho=rho),
                propeller_power(omega, c_P=c_p, r=radius, rho=rho)]
    _show(figs, "propeller (defaults: EPP1045, c_T and c_P reconstructed from the thesis)",
          as_json)


@app.command("hover")
def hover(
    params: ParamsOpt = "thesis",
    payload: Annotated[float, typer.Option(help="payload carried (kg)")] = 0.0,
    model: Annotated[str, typer.Option(
        help="rotor model: pwm (c u + d, e u + h) or omega (K_F, K_M)")] = "pwm",
    propeller_model: Annotated[bool, typer.Option(
        "--propeller", help="use Eqs. F_thrust/P_power (EPP1045) instead of the rotor fits")
    ] = False,
    capacity_mah: Annotated[float, typer.Option(
        help="battery capacity (mAh)")] = THESIS_BATTERY_MAH,
    voltage: Annotated[float, typer.Option(help="battery voltage (V)")] = THESIS_BATTERY_V,
    usable: Annotated[float, typer.Option(help="usable fraction of the capacity")] = 1.0,
    efficiency: Annotated[float, typer.Option(
        help="motor+ESC efficiency applied to the hover power")] = 1.0,
    as_json: JsonOpt = False,
) -> None:
    """Hover power per rotor and flight time from the battery."""
    p = _params(params)
    if propeller_model:
        figs = list(hover_from_propeller(p.total_mass + payload, g=p.environment.g))
    else:
        figs = list(hover_from_rotors(p, payload, model))  # type: ignore[arg-type]
    figs += flight_time(figs[-1].value, capacity_mAh=capacity_mah, voltage_V=voltage,
                        usable_fraction=usable, efficiency=efficiency)
    _show(figs, f"hover of {p.name!r} (m = {p.total_mass + payload:.3f} kg)", as_json)


@app.command("payload")
def payload(
    params: ParamsOpt = "thesis",
    margin_us: Annotated[float, typer.Option(
        "--margin-us", help="PWM headroom kept for control (us)")] = 100.0,
    model: Annotated[str, typer.Option(help="rotor model: pwm or omega")] = "pwm",
    as_json: JsonOpt = False,
) -> None:
    """Largest payload a PWM margin allows (equal-thrust hover, weakest rotor limits)."""
    p = _params(params)
    _show(max_payload(p, margin_us, model), f"payload of {p.name!r}",  # type: ignore[arg-type]
          as_json)


@app.command("report")
def report(params: ParamsOpt = "thesis", as_json: JsonOpt = False) -> None:
    """Every Chapter 2 figure with the thesis's inputs."""
    _show(thesis_report(_params(params)), "Chapter 2 design figures", as_json)
