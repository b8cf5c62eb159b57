"""``quadmanip export-model`` and ``quadmanip export-log``: the model and runs for other tools."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.markup import escape

from .._atomic import check_writable
from .._validate import scalar
from ..errors import InputError
from ..params import NAMED_SETS, load_params

console = Console(soft_wrap=True)


def export_model_cmd(
    fmt: Annotated[str, typer.Option("--format", help="urdf or mjcf")],
    output: Annotated[Path, typer.Option("-o", "--output", help="file to write")],
    params: Annotated[str, typer.Option(
        "--params", help=f"parameter set: TOML file or {', '.join(NAMED_SETS)}")] = "thesis",
    payload_mass: Annotated[float, typer.Option(
        "--payload-mass", help="mass of the payload body at link 2's tip (kg)")] = 0.0,
) -> None:
    """Write the system as URDF (Pinocchio, ROS) or MJCF (MuJoCo): masses, inertias, DH
    frames, joint limits, payload body, rotor sites and (MJCF) motors."""
    from ..export import FORMATS, write_model

    if fmt not in FORMATS:
        raise InputError(f"--format {fmt!r}: allowed values are {', '.join(FORMATS)}")
    scalar("--payload-mass", payload_mass, lo=0.0)
    check_writable(output)
    p = load_params(params)
    path = write_model(output, p, fmt, payload_mass)
    console.print(f"wrote {escape(str(path))} ({fmt}, {path.stat().st_size} bytes, "
                  f"payload {payload_mass:g} kg)")


def export_log_cmd(
    run_dir: Annotated[Path, typer.Argument(help="run folder written by quadmanip simulate")],
    fmt: Annotated[str, typer.Option("--format", help="mcap (Foxglove, PlotJuggler) or parquet")],
    output: Annotated[Path, typer.Option("-o", "--output", help="file to write")],
    params: Annotated[str | None, typer.Option(
        "--params", help="parameters the run was flown with (TOML file or "
        f"{', '.join(NAMED_SETS)}; default: from summary.json's scenario, else thesis)")] = None,
) -> None:
    """Write an existing run as MCAP (Foxglove schemas: transforms, scene, signals) or
    Parquet (the columns of timeseries.csv)."""
    from ..logs import export_log, load_run, require_format

    require_format(fmt)
    check_writable(output)
    run = load_run(run_dir, params)
    path = export_log(run, fmt, output)
    console.print(f"wrote {escape(str(path))} ({fmt}, {run.n} samples, "
                  f"{path.stat().st_size / 1e6:.1f} MB; parameters: {escape(run.params_source)})")
