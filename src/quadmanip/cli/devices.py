"""``quadmanip devices``: the virtual MultiWii board, SSC-32 and GPS on pseudo-terminals."""

from __future__ import annotations

import signal
import sys
import threading
from typing import Annotated

import typer
from rich.console import Console
from rich.markup import escape

from .._validate import scalar
from ..control import CONTROLLERS
from ..errors import InputError
from ..sim import BUILTIN_SCENARIOS

err = Console(stderr=True, soft_wrap=True)

#: Plants the devices can run on: a replay of a simulated run, or the engine stepping in
#: real time under the commands (``quadmanip.links.step``).
PLANTS = ("replay", "step")


def devices_cmd(
    scenario: Annotated[str, typer.Argument(
        help=f"scenario TOML file or built-in name ({', '.join(BUILTIN_SCENARIOS)})")] = "thesis",
    plant: Annotated[str, typer.Option(
        help="replay: fly the scenario in the simulator first, then replay its true state "
             "in real time (commands are received and counted, not applied); step: the "
             "simulator steps in real time and applies MSP_SET_MOTOR and the SSC-32 "
             "outputs as they arrive")] = "replay",
    controller: Annotated[str | None, typer.Option(
        help=f"override the scenario's controller ({', '.join(CONTROLLERS)})")] = None,
    duration: Annotated[float | None, typer.Option(
        help="stop after this much plant time (s; default: the whole run)")] = None,
    time_scale: Annotated[float, typer.Option(
        help="plant seconds per wall second")] = 1.0,
    baud: Annotated[float, typer.Option(
        help="board and servo line rate (bit/s; the thesis's 115200 is selectable)")] = 1e6,
    gps_baud: Annotated[float, typer.Option(help="GPS line rate (bit/s)")] = 9600.0,
    latency: Annotated[float, typer.Option(help="added delay per message (s)")] = 0.0,
    byte_error_rate: Annotated[float, typer.Option(
        help="probability of a flipped bit per byte")] = 0.0,
    drop_rate: Annotated[float, typer.Option(help="probability of a lost byte")] = 0.0,
    seed: Annotated[int | None, typer.Option(
        help="seed of the sensor noise and line faults (default: the scenario's sensor "
             "seed)")] = None,
) -> None:
    """Start the virtual devices and print one line per device (``fc PATH``, ``servo PATH``,
    ``gps PATH``) on stdout, so any program can connect; serve until the run ends or
    Ctrl-C (exit 130; SIGTERM 143).  Link statistics go to stderr at the end."""
    import numpy as np
    from pydantic import ValidationError

    from ..links.line import LineSpec
    from ..links.nmea import require_pynmeagps
    from ..links.plant import ReplayPlant
    from ..links.rig import RigLines, VirtualRig
    from ..links.step import StepPlant
    from ..sim import load_scenario, simulate

    require_pynmeagps()
    if plant not in PLANTS:
        raise InputError(f"--plant {plant!r}: allowed values are {', '.join(PLANTS)}")
    if controller is not None and controller not in CONTROLLERS:
        raise InputError(f"--controller {controller!r}: allowed values are "
                         f"{', '.join(CONTROLLERS)}")
    if seed is not None and seed < 0:
        raise InputError(f"--seed = {seed}: must be >= 0")
    if duration is not None:
        scalar("--duration", duration, lo=0.0, lo_open=True)
    scalar("--time-scale", time_scale, lo=0.0, lo_open=True)
    try:
        spec = LineSpec(baud=baud, latency=latency, byte_error_rate=byte_error_rate,
                        drop_rate=drop_rate)
        lines = RigLines(fc=spec, servo=spec, gps=spec.model_copy(update={"baud": gps_baud}))
        LineSpec(baud=gps_baud)
    except ValidationError as exc:
        e = exc.errors()[0]
        name = {"baud": "--baud/--gps-baud", "latency": "--latency",
                "byte_error_rate": "--byte-error-rate", "drop_rate": "--drop-rate"}.get(
            str(e["loc"][0]), str(e["loc"][0]))
        raise InputError(f"{name} = {e.get('input')!r}: {e['msg']}") from None

    sc = load_scenario(scenario)
    if controller is not None:
        sc = sc.with_controller(controller)
    if plant == "step":
        if sc.is_rig:
            raise InputError(f"--plant step: scenario {sc.name!r} is a rig; the step plant "
                             "flies missions")
        src: ReplayPlant | StepPlant = StepPlant(sc, time_scale=time_scale)
        t_end = sc.duration
    else:
        err.print(escape(f"flying {sc.name} [{sc.controller}] to replay ..."), highlight=False)
        res = simulate(sc)
        if not res.stable:
            err.print(f"note: the run diverged ({escape(res.message)}); replaying up to then",
                      highlight=False)
        src = ReplayPlant.from_result(res, time_scale=time_scale)
        t_end = src.t_end

    stop = threading.Event()
    code = {"rc": 0}

    def on_term(signum, frame):  # noqa: ARG001
        code["rc"] = 143
        stop.set()

    old = signal.signal(signal.SIGTERM, on_term)
    try:
        rng = np.random.default_rng(sc.sensors.seed if seed is None else seed)
        with VirtualRig(src, rng=rng, lines=lines, suite=sc.sensors.suite()) as rig:
            if isinstance(src, StepPlant):
                src.start()
            t_stop = t_end if duration is None else min(t_end, src.now() + duration)
            for kind, path in rig.paths.items():
                sys.stdout.write(f"{kind} {path}\n")
                sys.stdout.flush()
            try:
                while not stop.is_set() and src.now() < t_stop:
                    if isinstance(src, StepPlant) and src.done:
                        break
                    failed = rig.failed()
                    if failed:
                        k, e = next(iter(failed.items()))
                        raise InputError(f"device {k} stopped: {type(e).__name__}: {e}")
                    stop.wait(0.05)
            except KeyboardInterrupt:
                code["rc"] = 130
            for kind, st in rig.link_stats().items():
                dec = st["decoder"]
                err.print(f"{kind}: rx {st['rx']['bytes']} B, tx {st['tx']['bytes']} B, "
                          f"frames {dec.get('frames', 0)}, dropped {dec.get('dropped_bytes', 0)}"
                          f" B, checksum errors {dec.get('checksum_errors', 0)}", highlight=False)
            if isinstance(src, StepPlant):
                src.close()
                err.print(f"commands: {len(src.motor_log)} motor, {src.servo_moves} servo "
                          f"(applied); plant steps {src.steps}, late {src.late_steps}; "
                          f"{src.result().status}", highlight=False)
            else:
                err.print(f"commands: {len(src.motor_log)} motor, {src.servo_moves} servo "
                          "(received, not applied: replay)", highlight=False)
    finally:
        signal.signal(signal.SIGTERM, old)
    if code["rc"]:
        err.print("interrupted")
        raise typer.Exit(code["rc"])
