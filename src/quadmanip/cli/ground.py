"""``quadmanip ground``: the ground station -- telemetry shown live and recorded.

The flight software (``quadmanip fly --telemetry PORT``) sends a
:class:`~quadmanip.links.telemetry.StateSample` frame every few cycles over any byte
stream (an XBee in transparent mode is a serial port at both ends).  This command
decodes them with :class:`~quadmanip.links.telemetry.TelemetryDecoder` (resynchronises
after garbage, counts CRC errors and frames lost from the sequence numbers), shows the
latest sample in a rich table, and records every sample.

The state recording uses the simulator's column names (:mod:`quadmanip.sim.columns`:
``t``, ``X`` ... ``theta2``, their rates ``Xd`` ... ``theta2d``, the ESC pulses ``u1``
... ``u4``) plus ``servo1_us``, ``servo2_us``, ``late_cycles``, ``flags`` and ``seq``:
CSV (a header row) or Parquet (:func:`quadmanip.logs.parquet.write_timeseries_parquet`),
chosen by the suffix.  The IMU frames go beside it to ``<stem>_imu.csv`` in the input
format of ``quadmanip estimate attitude`` (``t,gx,gy,gz,ax,ay,az,mx,my,mz``; s, rad/s,
m/s^2, T), so a flight's readings replay through the estimator and the identification
tools on the ground.  Both are written atomically when the recording ends
(``--duration`` reached, the port closed, or Ctrl-C / SIGTERM: what was received is
written, then exit 130 / 143).
"""

from __future__ import annotations

import signal
import time
from pathlib import Path
from typing import Annotated

import numpy as np
import typer
from rich.console import Console
from rich.live import Live
from rich.table import Table

from .._validate import scalar
from ..errors import InputError

err = Console(stderr=True, soft_wrap=True)

_STATE_NAMES = ("X", "Y", "Z", "phi", "theta", "psi", "theta1", "theta2")
#: Recorded columns, in order (one row per StateSample).
COLUMNS: tuple[str, ...] = (
    ("t", *_STATE_NAMES, *(f"{n}d" for n in _STATE_NAMES), "u1", "u2", "u3", "u4",
     "servo1_us", "servo2_us", "late_cycles", "flags", "seq"))


#: IMU recording columns (``quadmanip estimate attitude``'s CSV input).
IMU_COLUMNS: tuple[str, ...] = ("t", "gx", "gy", "gz", "ax", "ay", "az", "mx", "my", "mz")


def imu_path(target: Path) -> Path:
    """Where the IMU frames of a recording to ``target`` go."""
    return target.with_name(f"{target.stem}_imu.csv")


def _csv(path: Path, columns: tuple[str, ...], rows: list[list[float]]) -> Path:
    from ..atomic import write_text

    lines = [",".join(columns)] + [",".join(repr(float(x)) for x in row) for row in rows]
    return write_text(path, "\n".join(lines) + "\n")


def _row(seq: int, s) -> list[float]:
    return [s.t, *s.q, *s.v, *s.pwm_us, *s.servo_us, s.late_cycles, s.flags, seq]


def _table(rows: list[list[float]], stats: dict[str, int], port: str) -> Table:
    from ..links.telemetry import FLAG_LANDING

    tab = Table(title=f"telemetry on {port}", show_header=True)
    tab.add_column("signal")
    tab.add_column("value", justify="right")
    if rows:
        r = dict(zip(COLUMNS, rows[-1], strict=True))
        tab.add_row("t [s]", f"{r['t']:.3f}")
        tab.add_row("X Y Z [m]", f"{r['X']:+.3f} {r['Y']:+.3f} {r['Z']:+.3f}")
        tab.add_row("phi theta psi [deg]", " ".join(
            f"{np.degrees(r[n]):+.1f}" for n in ("phi", "theta", "psi")))
        tab.add_row("theta1 theta2 [deg]", " ".join(
            f"{np.degrees(r[n]):+.1f}" for n in ("theta1", "theta2")))
        tab.add_row("ESC [us]", " ".join(f"{int(r[f'u{i}'])}" for i in range(1, 5)))
        tab.add_row("servos [us]", f"{int(r['servo1_us'])} {int(r['servo2_us'])}")
        tab.add_row("late cycles", f"{int(r['late_cycles'])}")
        tab.add_row("mode", "LANDING (failsafe)" if int(r["flags"]) & FLAG_LANDING
                    else "mission")
    tab.add_row("frames / lost / CRC errors",
                f"{stats['frames']} / {stats['lost_frames']} / {stats['checksum_errors']}")
    return tab


def write_recording(path: Path, rows: list[list[float]], port: str) -> Path:
    """The samples ``rows`` (COLUMNS) to ``path`` (.csv or .parquet), atomically."""
    a = np.array(rows, dtype=np.float64).reshape(-1, len(COLUMNS))
    if path.suffix == ".parquet":
        from ..logs.parquet import write_timeseries_parquet

        if a.shape[0] == 0:  # the format holds no empty series: nothing was received
            raise InputError(f"--out {path}: no telemetry frame received; nothing recorded")
        return write_timeseries_parquet(path, {n: a[:, j] for j, n in enumerate(COLUMNS)},
                                        metadata={"source": "quadmanip ground", "port": port})
    return _csv(path, COLUMNS, rows)


def ground_cmd(
    port: Annotated[str, typer.Option(help="telemetry serial port (e.g. the XBee's)")] = "",
    out: Annotated[Path | None, typer.Option(
        help="record to this .csv or .parquet file (default: telemetry.csv)")] = None,
    baud: Annotated[int, typer.Option(help="baud rate")] = 115200,
    duration: Annotated[float | None, typer.Option(
        help="stop after this many seconds (default: until the port closes or Ctrl-C)")] = None,
) -> None:
    """Show the flight software's telemetry live and record it (CSV or Parquet)."""
    import serial

    from ..atomic import check_output
    from ..links.telemetry import T_IMU, T_STATE, ImuSample, StateSample, TelemetryDecoder

    if not port:
        raise InputError("--port: a serial port path is required")
    scalar("--baud", baud, lo=300, hi=12_000_000)
    if duration is not None:
        scalar("--duration", duration, lo=0.0, lo_open=True)
    target = out if out is not None else Path("telemetry.csv")
    if target.suffix not in (".csv", ".parquet"):
        raise InputError(f"--out {target}: the suffix must be .csv or .parquet")
    target = check_output(target, kind="file", what="--out")
    if target.suffix == ".parquet":
        from ..logs import require_format

        require_format("parquet")  # the extra's message before any work
    try:
        link = serial.Serial(port, baud, timeout=0.1)
    except (OSError, serial.SerialException) as exc:
        raise InputError(f"--port {port}: cannot open ({exc})") from None
    dec = TelemetryDecoder()
    rows: list[list[float]] = []
    imu_rows: list[list[float]] = []
    code = {"rc": 0}

    def on_term(signum, frame):  # noqa: ARG001
        code["rc"] = 143

    old = signal.signal(signal.SIGTERM, on_term)
    why = "duration reached"
    t_stop = None if duration is None else time.monotonic() + duration
    try:
        with Live(_table(rows, dec.stats.as_dict(), port), refresh_per_second=4,
                  console=Console()) as live:
            last = 0.0
            while code["rc"] == 0 and (t_stop is None or time.monotonic() < t_stop):
                try:
                    data = link.read(link.in_waiting or 1)
                except (OSError, serial.SerialException) as exc:
                    why = f"port closed ({type(exc).__name__})"
                    break
                for f in dec.feed(data):
                    try:
                        if f.type == T_STATE:
                            rows.append(_row(f.seq, StateSample.from_payload(f.payload)))
                        elif f.type == T_IMU:
                            m = ImuSample.from_payload(f.payload)
                            imu_rows.append([m.t, *m.gyro_b, *m.accel_b, *m.mag_b])
                    except InputError:
                        continue  # a payload of another length: another version
                now = time.monotonic()
                if now - last > 0.25:
                    live.update(_table(rows, dec.stats.as_dict(), port))
                    last = now
            live.update(_table(rows, dec.stats.as_dict(), port))
    except KeyboardInterrupt:
        code["rc"] = 130
    finally:
        signal.signal(signal.SIGTERM, old)
        link.close()
    if code["rc"]:
        why = "interrupted"
    st = dec.stats.as_dict()
    if rows or target.suffix == ".csv":
        write_recording(target, rows, port)
        if imu_rows:
            _csv(imu_path(target), IMU_COLUMNS, imu_rows)
        err.print(f"ground: {len(rows)} samples recorded to {target}, {len(imu_rows)} IMU "
                  f"readings to {imu_path(target).name} ({why}); frames "
                  f"{st['frames']}, lost {st['lost_frames']}, CRC errors "
                  f"{st['checksum_errors']}, dropped {st['dropped_bytes']} B", highlight=False)
    else:
        err.print(f"ground: no telemetry received ({why}); nothing recorded", highlight=False)
    if code["rc"]:
        raise typer.Exit(code["rc"])
