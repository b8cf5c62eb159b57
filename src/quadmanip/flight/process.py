"""The flight software in its own process: ``hil`` spawns ``quadmanip fly --sync``.

Why a process: in one interpreter the flight loop, the plant's stepping thread and the
three virtual devices' threads share one GIL, and a thread that wants it waits for the
holder's switch interval; in real time that made 9.6 % of the cycles late (load 1.6-2.4,
docs/hardware.md).  In its own interpreter the flight loop waits only for the board's
reply over the pty, as it would on the Arduino.

The process is *spawned* (:mod:`subprocess`, a fresh interpreter with ``close_fds``),
not forked: a forked child inherits the parent's threads' locks and the ptys' master
descriptors, so closing a pty in the parent (``--pull-port``) left it open in the child
and the port never vanished (the earlier fork attempt hung in the pulled-servo test).

The protocol (:class:`SyncChannel` in the child, :class:`FlightProcess` in the parent),
one line each over the child's stdin and stdout:

1. child -> parent ``READY`` once the flight software is built and its compiled kernels
   are loaded (seconds; nothing real-time has started);
2. parent -> child ``START <t0>``: the :func:`time.monotonic` instant of the plant's
   start (CLOCK_MONOTONIC is one clock for all processes of the machine), which the
   flight's first period takes as its own;
3. parent -> child ``STOP`` (or the pipe closing, e.g. the parent killed): the flight
   ends at its next cycle (:attr:`FlightReport.stopped`), as ``run(stop=...)`` does
   in one process.

The child writes its :class:`~quadmanip.flight.FlightReport` to ``--report`` atomically
(:meth:`FlightReport.save`) whether the flight completed, stopped or ended in a failsafe
(exit 4), and the parent reads it after reaping the child.  The parent always reaps it:
:meth:`FlightProcess.close` asks it to stop, then SIGTERM, then SIGKILL, each with a
timeout, and is called on every exit path (``with``), Ctrl-C included.
"""

from __future__ import annotations

import os
import select
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from ..errors import InputError, QuadmanipError
from .loop import FlightPorts, FlightReport

__all__ = ["FlightProcess", "FlightProcessError", "FlightRun", "SyncChannel"]

READY = "READY"
START = "START"
STOP = "STOP"


class FlightProcessError(QuadmanipError):
    """The flight process did not start, answer or end as the protocol says."""


class SyncChannel:
    """The child's side of the protocol, on its stdin and stdout (``fly --sync``)."""

    def __init__(self, stdin=None, stdout=None) -> None:
        self._in = stdin if stdin is not None else sys.stdin
        self._out = stdout if stdout is not None else sys.stdout
        self._fd = self._in.fileno()
        self._stopped = False

    def ready(self) -> None:
        """Tell the parent the flight software is loaded."""
        self._out.write(f"{READY}\n")
        self._out.flush()

    def wait_start(self) -> float:
        """Block for the parent's ``START <t0>``; the first period's monotonic instant."""
        line = self._in.readline()
        parts = line.split()
        if len(parts) != 2 or parts[0] != START:
            raise InputError(f"--sync: expected '{START} <t0>' on stdin, got {line.strip()!r}")
        try:
            return float(parts[1])
        except ValueError:
            raise InputError(f"--sync: start time {parts[1]!r} is not a number") from None

    def stop_requested(self) -> bool:
        """True once the parent wrote anything more (``STOP``) or closed the pipe.

        One ``select`` with a zero timeout a cycle (a few microseconds)."""
        if not self._stopped:
            r, _, _ = select.select([self._fd], [], [], 0.0)
            self._stopped = bool(r)
        return self._stopped


@dataclass(frozen=True)
class FlightRun:
    """What ``fly`` flies in the child: the scenario as ``hil`` got it, and the run's
    options (passed on the child's command line)."""

    scenario: str
    controller: str | None
    duration: float
    preflight: float
    time_scale: float
    sensor_timeout: float

    def argv(self, ports: FlightPorts, report: Path) -> list[str]:
        """The child's command line (``quadmanip fly ... --sync``)."""
        a = [sys.executable, "-c", "from quadmanip.cli import _script; _script()", "fly",
             self.scenario, "--port-fc", ports.fc, "--port-servo", ports.servo,
             "--port-gps", ports.gps, "--baud", str(ports.baud),
             "--duration", repr(self.duration), "--preflight", repr(self.preflight),
             "--time-scale", repr(self.time_scale),
             "--sensor-timeout", repr(self.sensor_timeout), "--report", str(report),
             "--sync"]
        if ports.telemetry:
            a += ["--telemetry", ports.telemetry]
        if self.controller is not None:
            a += ["--controller", self.controller]
        return a


class FlightProcess:
    """``quadmanip fly --sync`` in a spawned child, driven by the protocol above.

    Parameters
    ----------
    run : FlightRun
    ports : FlightPorts
        The devices' pty paths.
    report : Path
        Where the child writes its report (a temporary file the caller owns).
    ready_timeout : float
        Seconds to wait for ``READY`` (loading the compiled kernels; a fresh worktree
        compiles them first, tens of seconds).
    new_session : bool
        Start the child in its own session (its own scheduler group, see below).

    Use as a context manager: leaving it reaps the child whatever happened.
    """

    def __init__(self, run: FlightRun, ports: FlightPorts, report: Path, *,
                 ready_timeout: float = 600.0, new_session: bool = True) -> None:
        self.run = run
        self.report_path = Path(report)
        self.ready_timeout = float(ready_timeout)
        # stdout a pipe (READY); stderr inherited: the child's warnings and errors show as
        # they happen; close_fds (the default) keeps the ptys' masters out of the child.
        # Its own session: Linux's scheduler (autogroup) shares the CPU between sessions
        # first, so the flight program gets its own share, as a program started from
        # another terminal would (see docs/hardware.md: in one session, 9-20 % late
        # cycles at load 3-4); a terminal's Ctrl-C then reaches only this process, which
        # stops the child (close())
        self.proc = subprocess.Popen(run.argv(ports, self.report_path), stdin=subprocess.PIPE,
                                     stdout=subprocess.PIPE, close_fds=True,
                                     start_new_session=new_session)
        self._stop_sent = False

    @property
    def pid(self) -> int:
        return self.proc.pid

    def wait_ready(self) -> None:
        """Block until the child says ``READY``; raises :class:`FlightProcessError` if it
        exits first or takes longer than ``ready_timeout``."""
        assert self.proc.stdout is not None
        fd = self.proc.stdout.fileno()
        buf = b""
        deadline = time.monotonic() + self.ready_timeout
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                raise FlightProcessError(f"flight process: no {READY} in "
                                         f"{self.ready_timeout:g} s")
            r, _, _ = select.select([fd], [], [], min(left, 0.5))
            if r:
                chunk = os.read(fd, 4096)
                if not chunk:  # the child closed stdout: it has ended
                    rc = self.proc.wait(timeout=30.0)
                    raise FlightProcessError(f"flight process exited {rc} before {READY}")
                buf += chunk
                if f"{READY}\n".encode() in buf:
                    return

    def _send(self, line: str) -> bool:
        assert self.proc.stdin is not None
        try:
            self.proc.stdin.write(f"{line}\n".encode())
            self.proc.stdin.flush()
            return True
        except (BrokenPipeError, ValueError, OSError):  # the child is gone
            return False

    def start(self, t0: float) -> None:
        """The flight's first period begins at monotonic instant ``t0``."""
        if not self._send(f"{START} {t0!r}"):
            raise FlightProcessError(f"flight process exited {self.proc.poll()} before "
                                     f"{START}")

    def stop(self) -> None:
        """Ask the flight to end at its next cycle (idempotent)."""
        if not self._stop_sent:
            self._stop_sent = True
            self._send(STOP)

    def poll(self) -> int | None:
        return self.proc.poll()

    def result(self) -> tuple[int, FlightReport]:
        """The exit code and the report of an ended child."""
        rc = self.proc.poll()
        if rc is None:
            raise FlightProcessError("flight process still running")
        if not self.report_path.is_file():
            raise FlightProcessError(f"flight process exited {rc} without a report")
        return rc, FlightReport.load(self.report_path)

    def close(self, grace: float = 3.0) -> None:
        """Reap the child: STOP, then SIGTERM, then SIGKILL, ``grace`` seconds apart."""
        p = self.proc
        try:
            if p.poll() is None:
                self.stop()
                for action in (None, p.terminate, p.kill):
                    if action is not None:
                        action()
                    try:
                        p.wait(timeout=grace)
                        break
                    except subprocess.TimeoutExpired:
                        continue
        finally:
            for f in (p.stdin, p.stdout):
                if f is not None:
                    try:
                        f.close()
                    except OSError:
                        pass
            if p.poll() is None:  # SIGKILL not yet reaped: wait for it
                p.wait()

    def __enter__(self) -> FlightProcess:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
