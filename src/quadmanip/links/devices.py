"""Virtual devices on POSIX pseudo-terminals: MultiWii board, SSC-32, GPS.

Each device owns a pty pair (``os.openpty``; the slave's path, e.g.
``/dev/pts/7``, is what a client opens with pyserial exactly as it would open
``/dev/ttyUSB0``), a thread that serves it, and two :class:`~.line.Line`
models (client -> device, device -> client) for baud rate, latency, byte errors
and drops.  Messages are store-and-forward: a request is acted on when its last
byte would have arrived, and the reply appears in the client's input when its
own last byte would have; a pty itself has no baud rate.

* :class:`MultiWiiBoard` answers MSP v1/v2 requests from the simulator's sensor
  models (:mod:`quadmanip.sensors`: ITG3205, BMA180, HMC5883L, BMP085) sampled at
  the request, in MultiWii raw units (:class:`~.msp.MultiWiiUnits`); it takes
  MSP_SET_MOTOR pulses to the plant's ESC inputs and MSP_SET_RAW_RC to its RC
  table.  MSP_ATTITUDE reports the *true* roll and pitch (MultiWii's own
  estimator is not simulated) and heading ``pi/2 - psi`` (compass heading of the
  body x axis; {I} is East-North-Up); MSP_ALTITUDE the barometer model and the
  true climb rate.
* :class:`Ssc32Device` runs SSC-32 commands on a :class:`~.ssc32.ServoBank`.
* :class:`GpsDevice` sends GGA+RMC+VTG at the GPS model's rate
  (:class:`quadmanip.sensors.Gps`: latency, noise), 9600 baud by default.

Only POSIX systems have ptys (Linux, macOS, the BSDs); see docs/hardware.md.
"""

from __future__ import annotations

import datetime as dt
import heapq
import math
import os
import select
import threading
import time
import tty
from typing import ClassVar

import numpy as np

from ..errors import InputError
from ..sensors import Accelerometer, Barometer, Gps, Gyro, Magnetometer, SensorSuite
from ..sensors.models import gps_delayed, gps_push, gps_state
from ..sensors.specs import THESIS_LOOP_DT, GpsSpec
from ..state import IPHI, IPSI, ITHETA, IX, IY, IZ, NQ, NV
from .line import GPS_BAUD, Line, LineSpec
from .msp import (
    ERROR,
    MSP_ALTITUDE,
    MSP_ATTITUDE,
    MSP_IDENT,
    MSP_MOTOR,
    MSP_RAW_IMU,
    MSP_RC,
    MSP_SET_MOTOR,
    MSP_SET_RAW_RC,
    MSP_STATUS,
    RESPONSE,
    SENSOR_ACC,
    SENSOR_BARO,
    SENSOR_MAG,
    Altitude,
    Attitude,
    Motors,
    MspDecoder,
    MspFrame,
    MultiWiiUnits,
    RawImu,
    Rc,
    SetMotor,
    SetRawRc,
    Status,
)
from .nmea import GeoOrigin, GpsFix, encode_fix, require_pynmeagps
from .plant import PlantSource
from .ssc32 import GroupMove, QueryMovement, QueryPulse, ServoBank, Ssc32Decoder

__all__ = ["DEVICES", "GpsDevice", "MultiWiiBoard", "Ssc32Device", "VirtualDevice"]

#: Longest the serving thread sleeps with nothing due (bounds how late close() and
#: the GPS's ticks are noticed).
_IDLE = 0.005


class VirtualDevice:
    """A device on a pty: subclasses implement :meth:`_handle` (and :meth:`_tick`)."""

    kind: ClassVar[str] = ""

    def __init__(self, plant: PlantSource, line: LineSpec | None, rng: np.random.Generator
                 ) -> None:
        if not isinstance(rng, np.random.Generator):
            raise InputError(f"rng: {type(rng).__name__}; expected a seeded numpy.random.Generator")
        self.plant = plant
        rx_rng, tx_rng, self._rng = rng.spawn(3)
        self.line_spec = line or LineSpec()
        self.rx = Line(self.line_spec, rng=rx_rng)  # client -> device
        self.tx = Line(self.line_spec, rng=tx_rng)  # device -> client
        self._master, self._slave = os.openpty()
        tty.setraw(self._slave)
        os.set_blocking(self._master, False)
        self.path = os.ttyname(self._slave)
        self._events: list[tuple[float, int, str, bytes]] = []
        self._seq = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._serve, name=f"quadmanip-{self.kind}",
                                        daemon=True)
        self.overflow_bytes = 0  #: reply bytes lost because nobody read the port
        self.error: BaseException | None = None  #: what stopped the thread, if anything

    # ------------------------------------------------------------------ lifecycle
    def start(self) -> VirtualDevice:
        self.warm_up()
        self._thread.start()
        return self

    def warm_up(self) -> None:
        """Load the compiled kernels the device's thread calls (seconds each on a cold
        numba cache), on scratch copies, before it serves: compiled on the first
        request instead, the board answered nothing for seconds and the first ``hil``
        after an install or an edit ended in the sensor-timeout failsafe 0.25 s into
        its preflight."""

    def close(self) -> None:
        """Stop serving and close the pty (a connected client sees the port vanish)."""
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=2.0)
        for fd in (self._master, self._slave):
            try:
                os.close(fd)
            except OSError:
                pass

    def __enter__(self) -> VirtualDevice:
        return self.start()

    def __exit__(self, *exc) -> None:
        self.close()

    # ------------------------------------------------------------------ serving
    def _push(self, when: float, kind: str, data: bytes) -> None:
        self._seq += 1
        heapq.heappush(self._events, (when, self._seq, kind, data))

    def send(self, data: bytes, now: float | None = None) -> None:
        """Queue ``data`` to the client through the device -> client line."""
        now = time.monotonic() if now is None else now
        when = self.tx.schedule(len(data), now)
        self._push(when, "out", self.tx.corrupt(data))

    def _serve(self) -> None:
        from ..flight.realtime import request_short_slice

        # answered soon after a request arrives, on a busy machine
        request_short_slice()
        try:
            while not self._stop.is_set():
                now = time.monotonic()
                wait = _IDLE if not self._events else min(_IDLE, self._events[0][0] - now)
                ready, _, _ = select.select([self._master], [], [], max(wait, 0.0))
                now = time.monotonic()
                if ready:
                    try:
                        data = os.read(self._master, 4096)
                    except BlockingIOError:
                        data = b""
                    if data:
                        self._push(self.rx.schedule(len(data), now), "in", self.rx.corrupt(data))
                while self._events and self._events[0][0] <= now:
                    when, _, kind, data = heapq.heappop(self._events)
                    if kind == "in":
                        reply = self._handle(data, self.plant.now())
                        if reply:
                            self.send(reply, when)
                    else:
                        self._write(data)
                out = self._tick(self.plant.now())
                if out:
                    self.send(out, now)
        except OSError as exc:  # the pty was closed under us
            if not self._stop.is_set():
                self.error = exc
        except Exception as exc:  # noqa: BLE001 - kept for the owner to report
            self.error = exc

    def _write(self, data: bytes) -> None:
        try:
            n = os.write(self._master, data)
        except BlockingIOError:
            n = 0
        self.overflow_bytes += len(data) - n

    def _handle(self, data: bytes, t: float) -> bytes:
        raise NotImplementedError

    def _tick(self, t: float) -> bytes:
        return b""

    def link_stats(self) -> dict[str, dict[str, int]]:
        """Line and decoder counters: ``rx``/``tx`` lines, ``decoder``."""
        dec = getattr(self, "decoder", None)
        return {"rx": vars(self.rx.stats).copy(), "tx": vars(self.tx.stats).copy(),
                "decoder": dec.stats.as_dict() if dec is not None else {}}


class MultiWiiBoard(VirtualDevice):
    """A MultiWii board answering MSP from the sensor models (see the module docstring)."""

    kind: ClassVar[str] = "fc"

    def __init__(self, plant: PlantSource, *, rng: np.random.Generator,
                 suite: SensorSuite | None = None, units: MultiWiiUnits | None = None,
                 line: LineSpec | None = None, cycle_time: float = THESIS_LOOP_DT) -> None:
        super().__init__(plant, line, rng)
        suite = suite or SensorSuite()
        g, a, m, b = self._rng.spawn(4)
        self.gyro = Gyro(suite.gyro, rng=g)
        self.accel = Accelerometer(suite.accel, rng=a)
        self.mag = Magnetometer(suite.mag, rng=m)
        self.baro = Barometer(suite.baro, rng=b)
        self.units = units or MultiWiiUnits()
        self.cycle_time = float(cycle_time)
        self.decoder = MspDecoder(directions="<")
        self.rc_us: tuple[int, ...] = SetRawRc().pulses_us
        self.motors_us: tuple[int, ...] = (0,) * 8
        self.last_imu: RawImu | None = None  #: the last IMU reading sent (SI)

    def warm_up(self) -> None:
        scratch = np.random.default_rng(0)
        q, v = np.zeros(NQ), np.zeros(NV)
        for sensor in (self.gyro, self.accel, self.mag, self.baro):
            type(sensor)(sensor.spec, rng=scratch).sample(0.0, q, v, v)

    def _handle(self, data: bytes, t: float) -> bytes:
        return b"".join(self._reply(f) for f in self.decoder.feed(data))

    def _reply(self, f: MspFrame) -> bytes:
        payload = self._answer(f)
        if payload is None:
            return MspFrame(f.cmd, b"", ERROR, f.version).encode()
        return MspFrame(f.cmd, payload, RESPONSE, f.version).encode()

    def _answer(self, f: MspFrame) -> bytes | None:
        cmd, u = f.cmd, self.units
        if cmd == MSP_SET_MOTOR:
            if len(f.payload) != 16:
                return None
            self.motors_us = SetMotor.from_payload(f.payload).pulses_us
            self.plant.command_motors(self.plant.now(), np.array(self.motors_us[:4], float))
            return b""
        if cmd == MSP_SET_RAW_RC:
            self.rc_us = SetRawRc.from_payload(f.payload).pulses_us
            return b""
        if f.payload:
            return None
        if cmd == MSP_RAW_IMU:
            tr = self.plant.truth()
            imu = RawImu(self.accel.sample(tr.t, tr.q, tr.v, tr.v_dot),
                         self.gyro.sample(tr.t, tr.q, tr.v, tr.v_dot),
                         self.mag.sample(tr.t, tr.q, tr.v, tr.v_dot))
            self.last_imu = imu
            return imu.to_payload(u)
        if cmd == MSP_ATTITUDE:
            q = self.plant.truth().q
            return Attitude(q[IPHI], q[ITHETA], math.pi / 2 - q[IPSI]).to_payload(u)
        if cmd == MSP_ALTITUDE:
            tr = self.plant.truth()
            alt = float(self.baro.sample(tr.t, tr.q, tr.v, tr.v_dot)[0])
            return Altitude(alt, float(tr.v[IZ])).to_payload(u)
        if cmd == MSP_STATUS:
            return Status(self.cycle_time, 0, SENSOR_ACC | SENSOR_BARO | SENSOR_MAG).to_payload()
        if cmd == MSP_MOTOR:
            return Motors(self.motors_us).to_payload()
        if cmd == MSP_RC:
            return Rc(self.rc_us).to_payload()
        if cmd == MSP_IDENT:  # version 2.3, type QUADX (3), MSP version 0, no capabilities
            return bytes((230, 3, 0, 0, 0, 0, 0))
        return None


class Ssc32Device(VirtualDevice):
    """An SSC-32 whose outputs are a :class:`~.ssc32.ServoBank` (the plant is told of moves)."""

    kind: ClassVar[str] = "servo"

    def __init__(self, plant: PlantSource, *, rng: np.random.Generator,
                 line: LineSpec | None = None) -> None:
        super().__init__(plant, line, rng)
        self.decoder = Ssc32Decoder()
        self.servos = ServoBank()

    def _handle(self, data: bytes, t: float) -> bytes:
        out = bytearray()
        for cmd in self.decoder.feed(data):
            if isinstance(cmd, GroupMove):
                self.servos.command(t, cmd)
                self.plant.command_servos(t, self.servos)
            elif isinstance(cmd, QueryMovement):
                out += b"+" if self.servos.moving(t) else b"."
            elif isinstance(cmd, QueryPulse):
                out += self.servos.query_bytes(t, cmd.channels)
        return bytes(out)


class GpsDevice(VirtualDevice):
    """An SKM53-like receiver sending GGA, RMC and VTG at the GPS model's rate.

    The position is the :class:`quadmanip.sensors.Gps` model's (delay line fed
    every ``push_dt`` of plant time, noise from ``spec``); the velocity is the true
    horizontal velocity as old as the position (its own delay line, as the
    simulator's sensing stage keeps) plus ``spec.velocity_sigma`` noise.

    ``spec.latency`` is the fix's age when the flight software has it -- what the
    in-process sensing stage delivers.  The burst's own time on the line is part of
    it (GGA + RMC + VTG, ~185 bytes: 0.19 s at 9600 baud; the line is
    store-and-forward, so the burst arrives whole), so the model samples the vehicle
    ``latency - wire time`` before the burst starts (0 when the wire alone is
    longer).  Without this the fix reached the estimator 0.36 s
    old while it compensates 0.2 s.  Call :meth:`outage` to make the receiver report
    no fix for a while.
    """

    #: bytes of a GGA + RMC + VTG burst as :func:`~.nmea.encode_fix` writes them
    #: (measured: 70-73 + 74 + 40 within km of the origin)
    BURST_BYTES: ClassVar[int] = 185

    kind: ClassVar[str] = "gps"

    def __init__(self, plant: PlantSource, *, rng: np.random.Generator,
                 spec: GpsSpec | None = None, origin: GeoOrigin | None = None,
                 line: LineSpec | None = None,
                 utc0: dt.datetime = dt.datetime(2013, 6, 1, 12, 0, 0, tzinfo=dt.UTC),
                 push_dt: float = 0.01) -> None:
        require_pynmeagps()
        super().__init__(plant, line or LineSpec(baud=GPS_BAUD), rng)
        self.spec = spec or GpsSpec()
        g, self._vel_rng = self._rng.spawn(2)
        self.model_latency = max(0.0, self.spec.latency
                                 - self.tx.byte_time() * self.BURST_BYTES)
        self.gps = Gps(self.spec.model_copy(update={"latency": self.model_latency}), rng=g,
                       push_dt=push_dt)
        self._vline = gps_state(self.model_latency, push_dt)
        self._vel = np.zeros(3)
        self.origin = origin or GeoOrigin()
        self.utc0 = utc0
        self._push_dt = float(push_dt)
        self._next_push = -math.inf
        # the first fix at the first tick, whatever the plant time: a preflight runs at
        # negative plant times, and the estimator's GPS filter needs its fixes there
        # (a first fix at t = 0 started the flight on one unaveraged fix, metres off)
        self._next_fix = -math.inf
        self._outage_until = -math.inf
        self.fixes_sent = 0

    def warm_up(self) -> None:
        q, v = np.zeros(NQ), np.zeros(NV)
        gps = Gps(self.gps.spec, rng=np.random.default_rng(0), push_dt=self._push_dt)
        gps.observe(0.0, q)
        pos = gps.sample(0.0, q, v, v)
        line = gps_state(self.model_latency, self._push_dt)
        gps_push(line, 0.0, v)
        gps_delayed(line, 0.0, np.zeros(3))
        encode_fix(GpsFix(self.utc0, np.nan_to_num(pos), np.zeros(2)), self.origin)

    def outage(self, t_until: float) -> None:
        """Report no fix (GGA quality 0, RMC status V) until plant time ``t_until``."""
        self._outage_until = float(t_until)

    def _handle(self, data: bytes, t: float) -> bytes:
        return b""  # configuration sentences to the receiver are ignored

    def _tick(self, t: float) -> bytes:
        if t < self._next_push and t < self._next_fix:
            return b""
        tr = self.plant.truth()
        if t >= self._next_push:
            self.gps.observe(tr.t, tr.q)
            gps_push(self._vline, tr.t, tr.v)  # v[IX], v[IY] are Xd, Yd: same delay line
            self._next_push = t + self._push_dt
        if t < self._next_fix:
            return b""
        period = 1.0 / self.spec.rate_hz
        self._next_fix = (t + period if self._next_fix == -math.inf
                          else max(self._next_fix + period, t))
        pos = self.gps.sample(tr.t, tr.q, tr.v, tr.v_dot)
        gps_push(self._vline, tr.t, tr.v)
        gps_delayed(self._vline, tr.t - self.model_latency, self._vel)
        vel = self._vel[[IX, IY]] + self.spec.velocity_sigma * self._vel_rng.standard_normal(2)
        ok = t >= self._outage_until and bool(np.all(np.isfinite(pos)))
        fix = GpsFix(self.utc0 + dt.timedelta(seconds=tr.t), pos if ok else np.zeros(3),
                     vel if ok else np.zeros(2), num_sv=8 if ok else 0,
                     hdop=1.0 if ok else 99.9, quality=1 if ok else 0)
        self.fixes_sent += 1
        return encode_fix(fix, self.origin)


#: The virtual devices by kind (one registry).
DEVICES: dict[str, type[VirtualDevice]] = {
    c.kind: c for c in (MultiWiiBoard, Ssc32Device, GpsDevice)
}
