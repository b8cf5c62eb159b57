"""``quadmanip estimate``: run the estimators on recorded files."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console

from ..atomic import check_output
from ..errors import InputError
from ..estimation import estimate_attitude, to_euler
from ..estimation.io import (
    ACCEL_UNITS,
    FORMATS,
    GYRO_UNITS,
    TIME_UNITS,
    read_recording,
    write_attitude_csv,
)

app = typer.Typer(help="Estimate attitude (and more) from recorded sensor data.",
                  no_args_is_help=True)


def _gain(name: str, value: float | None, into: dict[str, float]) -> None:
    if value is not None:
        into[name] = value


@app.command("attitude")
def attitude(
    input_path: Annotated[Path, typer.Argument(
        metavar="INPUT", help="CSV (t,gx,gy,gz,ax,ay,az[,mx,my,mz]; s, rad/s, m/s^2), "
                              "BROAD HDF5, or x-io Fusion CSV")],
    output: Annotated[Path, typer.Option("-o", "--output", help="output CSV "
                                         "(t,qw,qx,qy,qz,phi,theta,psi)")],
    fmt: Annotated[str, typer.Option("--format", help=f"input format: {', '.join(FORMATS)}")
                   ] = "auto",
    no_mag: Annotated[bool, typer.Option("--no-mag", help="ignore magnetometer columns")
                      ] = False,
    kp_rp: Annotated[float | None, typer.Option(help="roll/pitch P gain (rad/s per rad)")] = None,
    ki_rp: Annotated[float | None, typer.Option(help="roll/pitch I gain (rad/s^2 per rad)")] = None,
    kp_yaw: Annotated[float | None, typer.Option(help="yaw P gain (rad/s per rad)")] = None,
    ki_yaw: Annotated[float | None, typer.Option(help="yaw I gain (rad/s^2 per rad)")] = None,
    time_unit: Annotated[str, typer.Option(
        help=f"unit of a CSV's t column: {', '.join(TIME_UNITS)}")] = "s",
    gyro_unit: Annotated[str, typer.Option(
        help=f"unit of a CSV's gyro columns: {', '.join(GYRO_UNITS)}")] = "rad/s",
    accel_unit: Annotated[str, typer.Option(
        help=f"unit of a CSV's accelerometer columns: {', '.join(ACCEL_UNITS)} (auto: m/s^2, "
             "or g / mg converted with a warning when the norm at rest says so)")] = "auto",
) -> None:
    """Attitude with the DCM complementary filter (ENU frame, y = magnetic north)."""
    if fmt not in FORMATS:
        raise InputError(f"--format={fmt!r}: expected one of {', '.join(FORMATS)}")
    # before reading: an output equal to the input (it was destroyed) or unwritable
    check_output(output, inputs=[input_path], what="-o")
    rec = read_recording(input_path, fmt, time_unit=time_unit, gyro_unit=gyro_unit,
                         accel_unit=accel_unit)
    err = Console(stderr=True, soft_wrap=True)
    for note in rec.notes:
        err.print(f"warning: {note}", highlight=False, markup=False)
    gains: dict[str, float] = {}
    for name, value in (("kp_rp", kp_rp), ("ki_rp", ki_rp), ("kp_yaw", kp_yaw),
                        ("ki_yaw", ki_yaw)):
        _gain(name, value, gains)
    mag = None if no_mag else rec.mag
    q = estimate_attitude(rec.t, rec.gyro, rec.accel, mag, **gains)
    write_attitude_csv(output, rec.t, q, to_euler(q), inputs=(input_path,))
    err.print(
        f"{rec.source}: {rec.t.size} samples, {'with' if mag is not None else 'without'} "
        f"magnetometer -> {output}", highlight=False)
