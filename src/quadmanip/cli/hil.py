"""``quadmanip fly`` (flight software on serial ports) and ``quadmanip hil`` (it against the
virtual devices on the closed-loop plant)."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.markup import escape

from .._validate import scalar
from ..control import CONTROLLERS
from ..errors import InputError
from ..sim import BUILTIN_SCENARIOS

err = Console(stderr=True, soft_wrap=True)

#: Exit code of a failsafe in flight (docs/hardware.md; beside 2 bad input, 3 diverged).
EXIT_FAILSAFE = 4

_SC_HELP = f"scenario TOML file or built-in name ({', '.join(BUILTIN_SCENARIOS)})"


def _scenario(src: str, controller: str | None):
    from ..sim import load_scenario

    if controller is not None and controller not in CONTROLLERS:
        raise InputError(f"--controller {controller!r}: allowed values are "
                         f"{', '.join(CONTROLLERS)}")
    sc = load_scenario(src)
    if sc.is_rig:
        raise InputError(f"scenario {sc.name!r}: a rig; fly and hil fly missions")
    return sc.with_controller(controller) if controller is not None else sc


def _failsafe(exc) -> None:
    err.print(f"FAILSAFE at t = {exc.t:.3f} s: {escape(exc.cause)} (motors idle sent)",
              highlight=False)
    raise typer.Exit(EXIT_FAILSAFE)


def _cpu_s() -> tuple[float, float]:
    """CPU seconds (user + system) of this process and of its reaped children."""
    import resource

    me, ch = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(
        resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime, ch.ru_utime + ch.ru_stime


def _await_flight(fp, plant, limit: float) -> None:
    """Wait for the flight process to end; tell it to stop once the plant is done
    (diverged, lost, the scenario's end); kill it ``limit`` wall seconds on."""
    import time

    from ..flight.process import FlightProcessError

    deadline = time.monotonic() + limit
    while fp.poll() is None:
        if plant.done:
            fp.stop()
        if time.monotonic() > deadline:
            raise FlightProcessError(f"flight process still running {limit:.0f} s after its "
                                     "start: killed")
        time.sleep(0.02)


def fly_cmd(
    scenario: Annotated[str, typer.Argument(help=_SC_HELP)] = "thesis_dcm",
    port_fc: Annotated[str, typer.Option(help="MultiWii board's MSP port")] = "",
    port_servo: Annotated[str, typer.Option(help="SSC-32 port")] = "",
    port_gps: Annotated[str, typer.Option(help="GPS (NMEA) port")] = "",
    telemetry: Annotated[str | None, typer.Option(help="telemetry port (XBee)")] = None,
    controller: Annotated[str | None, typer.Option(
        help=f"override the scenario's controller ({', '.join(CONTROLLERS)})")] = None,
    duration: Annotated[float | None, typer.Option(help="plant seconds to fly")] = None,
    time_scale: Annotated[float, typer.Option(help="plant seconds per wall second")] = 1.0,
    baud: Annotated[int, typer.Option(help="board and servo baud rate")] = 1_000_000,
    sensor_timeout: Annotated[float, typer.Option(
        help="seconds of control periods in a row without an IMU reply before the "
             "failsafe")] = 0.2,
    preflight: Annotated[float, typer.Option(
        help="seconds of estimating at rest before the mission")] = 0.0,
    report: Annotated[Path | None, typer.Option(
        help="write the flight report (.npz: counts, late cycles, link decoders, "
             "estimates, cycle timing) here, atomically")] = None,
    sync: Annotated[bool, typer.Option(
        hidden=True, help="hil's flight process: READY/START/STOP on stdin and stdout "
                          "(quadmanip.flight.process)")] = False,
) -> None:
    """Run the flight loop at the control period against serial ports; a failsafe (sensor
    timeout, port lost) logs its cause and exits 4."""
    from ..atomic import check_output
    from ..flight import FlightFailsafe, FlightPorts, FlightSoftware
    from ..flight.process import SyncChannel

    for name, v in (("--port-fc", port_fc), ("--port-servo", port_servo),
                    ("--port-gps", port_gps)):
        if not v:
            raise InputError(f"{name}: a serial port path is required")
    scalar("--time-scale", time_scale, lo=0.0, lo_open=True)
    scalar("--sensor-timeout", sensor_timeout, lo=0.0, lo_open=True)
    sc = _scenario(scenario, controller)
    dur = sc.duration if duration is None else scalar("--duration", duration, lo=0.0,
                                                       lo_open=True)
    scalar("--preflight", preflight, lo=0.0, hi=600.0)
    if report is not None:
        report = check_output(report, kind="file", what="--report")
    fs = FlightSoftware(sc, FlightPorts(port_fc, port_servo, port_gps, telemetry, baud),
                        time_scale=time_scale, sensor_timeout=sensor_timeout)
    chan = SyncChannel() if sync else None
    start = stop = None
    if chan is not None:
        chan.ready()
        start, stop = chan.wait_start(), chan.stop_requested
    failsafe = None
    try:
        rep = fs.run(dur, preflight, stop=stop, start=start)
    except FlightFailsafe as exc:
        failsafe, rep = exc, exc.report  # type: ignore[attr-defined]
    if report is not None:
        rep.save(report)
    if chan is not None:  # hil reports the flight (and its failsafe) itself
        raise typer.Exit(0 if failsafe is None else EXIT_FAILSAFE)
    if failsafe is not None:
        _failsafe(failsafe)
    err.print(f"flew {rep.cycles} cycles, late {rep.late} ({100 * rep.late_fraction:.2f} %), "
              f"GPS fixes {rep.gps_fixes}", highlight=False)


def hil_cmd(
    scenario: Annotated[str, typer.Argument(help=_SC_HELP)] = "thesis_dcm",
    duration: Annotated[float | None, typer.Option(help="plant seconds to fly")] = None,
    controller: Annotated[str | None, typer.Option(
        help=f"override the scenario's controller ({', '.join(CONTROLLERS)})")] = None,
    time_scale: Annotated[float, typer.Option(help="plant seconds per wall second")] = 1.0,
    out: Annotated[Path | None, typer.Option(help="output folder")] = None,
    byte_error_rate: Annotated[float, typer.Option(
        help="probability of a flipped bit per byte on every line")] = 0.0,
    gps_outage: Annotated[tuple[float, float], typer.Option(
        help="GPS reports no fix from START for LENGTH plant seconds")] = (0.0, 0.0),
    pull_port: Annotated[tuple[str, float] | None, typer.Option(
        help="close device KIND's pty (fc, servo, gps) at plant time T (failsafe test)")] = None,
    seed: Annotated[int, typer.Option(help="seed of the sensor noise and line faults")] = 0,
    sensor_timeout: Annotated[float, typer.Option(
        help="seconds of control periods in a row without an IMU reply before the "
             "failsafe")] = 0.2,
    preflight: Annotated[float | None, typer.Option(
        help="seconds of estimating at rest before the mission (default: the scenario's "
             "sensors.preflight)")] = None,
    flight_process: Annotated[str, typer.Option(
        help="where the flight software runs: 'process' (its own interpreter, `fly "
             "--sync`: no GIL shared with the plant and the devices) or 'thread' (in "
             "this process)")] = "process",
    telemetry: Annotated[str | None, typer.Option(
        help="the flight software's telemetry port (an XBee's, a pty's; 115200 baud, "
             "`quadmanip ground --port` on the other end)")] = None,
) -> None:
    """Hardware in the loop: the virtual devices on the simulator stepping in real time,
    and the flight software flying against them over the pseudo-terminals."""
    import tempfile
    import threading

    import numpy as np
    from pydantic import ValidationError

    from ..atomic import atomic_folder, check_output
    from ..errors import Interrupted
    from ..flight import FlightFailsafe, FlightPorts, FlightSoftware
    from ..flight.process import FlightProcess, FlightProcessError, FlightRun
    from ..links.line import GPS_BAUD, LineSpec
    from ..links.rig import RigLines, VirtualRig
    from ..links.step import StepPlant

    if flight_process not in ("process", "thread"):
        raise InputError(f"--flight-process {flight_process!r}: allowed values are "
                         "process, thread")
    # the plant's and the devices' threads share this process's GIL (and with
    # --flight-process thread the flight loop too); a thread that wants it waits up to
    # the switch interval (5 ms by default: longer than the 1.8 ms period, and the p95 of
    # the flight's sensor reads under load was 5.2 ms)
    sys.setswitchinterval(min(sys.getswitchinterval(), 2e-4))
    sc = _scenario(scenario, controller)
    dur = sc.duration if duration is None else min(sc.duration, scalar(
        "--duration", duration, lo=0.0, lo_open=True))
    scalar("--time-scale", time_scale, lo=0.0, lo_open=True)
    try:
        spec = LineSpec(byte_error_rate=byte_error_rate)
    except ValidationError as exc:
        raise InputError(f"--byte-error-rate = {byte_error_rate}: "
                         f"{exc.errors()[0]['msg']}") from None
    if telemetry is not None and not Path(telemetry).exists():
        raise InputError(f"--telemetry {telemetry!r}: no such port (a serial device or "
                         "pty path)")
    if pull_port is not None and pull_port[0] not in ("fc", "servo", "gps"):
        raise InputError(f"--pull-port {pull_port[0]!r}: allowed kinds are fc, servo, gps")
    out_dir = check_output(out if out is not None else Path("runs") / f"{sc.name}-hil",
                           kind="folder", what="--out")
    lines = RigLines(fc=spec, servo=spec, gps=spec.model_copy(update={"baud": GPS_BAUD}))
    pre = sc.sensors.preflight if preflight is None else scalar("--preflight", preflight,
                                                                 lo=0.0, hi=600.0)
    scalar("--sensor-timeout", sensor_timeout, lo=0.0, lo_open=True)
    # the plant flies what the flight software flies: ended at ``dur``, not the
    # scenario's end (it ran on under the last motor command until the flight process
    # had been reaped: at 1 % byte errors a 20 s flight tumbled 0.2 s after its end)
    plant = StepPlant(sc if dur >= sc.duration else sc.model_copy(update={"duration": dur}),
                      time_scale=time_scale, preflight=pre)
    fs = (FlightSoftware(sc, FlightPorts("", "", ""), time_scale=time_scale,
                         sensor_timeout=sensor_timeout) if flight_process == "thread" else None)
    run = FlightRun(scenario, controller, dur, pre, time_scale, sensor_timeout)
    failsafe = None
    timers: list[threading.Timer] = []
    cpu0: list[tuple[float, float]] = []

    def start_plant() -> None:
        """Start plant time, and the timers of the faults asked for (plant seconds)."""
        if gps_outage[1] > 0:
            gdev = rig.devices["gps"]
            timers.append(threading.Timer((pre + gps_outage[0]) / time_scale,
                                          lambda: gdev.outage(gps_outage[0] + gps_outage[1])))
        if pull_port is not None:
            timers.append(threading.Timer((pre + pull_port[1]) / time_scale,
                                          rig.devices[pull_port[0]].close))
        for tmr in timers:
            tmr.daemon = True
            tmr.start()
        cpu0.append(_cpu_s())
        plant.start()

    with VirtualRig(plant, rng=np.random.default_rng(seed), lines=lines,
                    suite=sc.sensors.suite()) as rig, \
            tempfile.TemporaryDirectory(prefix="quadmanip-hil-") as tmp:
        p = rig.paths
        ports = FlightPorts(p["fc"], p["servo"], p["gps"], telemetry=telemetry,
                            baud=lines.fc.baud)
        for kind, path in p.items():
            sys.stdout.write(f"{kind} {path}\n")
        sys.stdout.flush()
        try:
            if fs is not None:
                fs.ports = ports
                start_plant()
                try:
                    rep = fs.run(dur, pre, stop=lambda: plant.done)
                except FlightFailsafe as exc:
                    failsafe, rep = exc, exc.report  # type: ignore[attr-defined]
            else:
                with FlightProcess(run, ports, Path(tmp) / "flight.npz") as fp:
                    fp.wait_ready()
                    start_plant()
                    fp.start(plant.wall_start)
                    _await_flight(fp, plant, (pre + dur) / time_scale + 60.0)
                    rc, rep = fp.result()
                if rc in (130, 143):
                    raise Interrupted(rc - 128)
                if rc == EXIT_FAILSAFE and rep.failsafe is not None:
                    failsafe = FlightFailsafe(rep.failsafe, rep.t_end)
                elif rc != 0:
                    raise FlightProcessError(f"flight process exited {rc}")
        finally:
            for tmr in timers:
                tmr.cancel()
            plant.close()
        cpu1 = _cpu_s()
        stats = rig.link_stats()
        overflow = {k: d.overflow_bytes for k, d in rig.devices.items()}
        failed = {k: f"{type(e).__name__}: {e}" for k, e in rig.failed().items()}
    res = plant.result()
    links = {}
    for kind, st in stats.items():
        dec = st["decoder"]
        links[kind] = {"bytes_to_device": st["rx"]["bytes"], "bytes_from_device": st["tx"]["bytes"],
                       "frames": dec.get("frames", 0), "dropped": dec.get("dropped_bytes", 0),
                       "checksum_errors": dec.get("checksum_errors", 0),
                       "corrupted_bytes": st["rx"]["corrupted_bytes"] + st["tx"]["corrupted_bytes"],
                       "unread_bytes": overflow[kind]}  # replies the pty could not take
        if kind in failed:  # the device's serving thread stopped on an error
            links[kind]["device_error"] = failed[kind]
        if kind in rep.decoders:  # what the flight software's decoder made of the replies
            links[kind]["flight_decoder"] = rep.decoders[kind]
    late = {"count": rep.late, "fraction": rep.late_fraction, "cycles": rep.cycles,
            "plant_steps_late": plant.late_steps, "plant_steps": plant.steps,
            "cycle_timing": rep.timing_summary(),
            # CPU seconds (user + system) from the plant's start to the flight's end: this
            # process (plant + devices; + the flight with --flight-process thread), and the
            # flight process (its whole life, the loading included)
            "cpu_s": {"hil": cpu1[0] - cpu0[0][0] if cpu0 else 0.0,
                      "flight_process": cpu1[1] - cpu0[0][1] if cpu0 else 0.0}}
    xh = rep.x_hat_array()
    with atomic_folder(out_dir, what="--out",
                       record=res.provenance(command="hil")) as staging:
        res.write_files(staging, plots=False)
        sj = staging / "summary.json"
        s = json.loads(sj.read_text())
        # the flight software's estimate against the plant's truth (the plant runs no
        # estimator: its devices measure it)
        s["estimator"] = sc.estimator
        s["estimation"] = rep.estimation_errors(res.columns)
        s["sensor_seed"] = seed
        s["sensor_readings"] = {"imu": rep.cycles - rep.imu_timeouts, "gps": rep.gps_fixes}
        s["links"] = links
        s["late_cycles"] = late
        s["failsafe"] = None if failsafe is None else failsafe.cause
        s["flight_process"] = flight_process
        sj.write_text(json.dumps(s, indent=2))
        np.savetxt(staging / "flight_estimates.csv", xh, delimiter=",",
                   header=",".join(rep.X_HAT_COLUMNS), comments="")
        # per GPS fix: what the estimator was handed and which updates it applied
        np.savetxt(staging / "flight_gps.csv",
                   np.array(rep.gps_log, dtype=np.float64).reshape(
                       -1, len(rep.GPS_LOG_COLUMNS)), delimiter=",",
                   header=",".join(rep.GPS_LOG_COLUMNS), comments="", fmt="%.6g")
        # per cycle [s]: what late_cycles.cycle_timing summarises, for finding late cycles
        np.savetxt(staging / "flight_timing.csv",
                   np.array(rep.timing, dtype=np.float64).reshape(-1, 3), delimiter=",",
                   header="read_s,compute_s,start_delay_s", comments="", fmt="%.7f")
    err.print(f"hil: {rep.cycles} cycles, late {rep.late} ({100 * rep.late_fraction:.2f} %); "
              f"plant {res.status}; wrote {out_dir}", highlight=False)
    for kind, d in links.items():
        err.print(f"  {kind}: {d}", highlight=False)
    if failsafe is not None:
        _failsafe(failsafe)
    if not res.stable:
        raise typer.Exit(3)
