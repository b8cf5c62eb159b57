"""MultiWii Serial Protocol (MSP) v1 and v2: framing, checksums and payload codecs.

Framing (request ``<`` from the master, response ``>`` from the board, error ``!``):

* **v1** ``$M<dir> size cmd payload xor`` -- ``size`` and ``cmd`` one byte each,
  ``xor`` the XOR of size, cmd and payload (MultiWii ``Protocol.cpp``).  The
  "jumbo" extension (size 255) is not supported: the thesis's messages are small.
* **v2** ``$X<dir> flag function(u16 LE) size(u16 LE) payload crc8`` -- the CRC-8
  (DVB-S2) covers flag, function, size and payload; functions 0-255 are the v1
  commands (iNav wiki "MSP V2").  A v2 frame carried inside a v1 frame (v1 command
  255) is decoded as the v1 frame it is; :func:`unwrap_v2_in_v1` opens it.

Payload codecs convert the board's raw integers to SI at this edge (little-endian,
as MultiWii's ``serialize16``/``serialize32``):

=============== ===== ====================================================== ==========
message          id   payload                                                 SI record
=============== ===== ====================================================== ==========
MSP_STATUS       101  cycleTime u16 [us], i2c errors u16, sensors u16,        :class:`Status`
                      flags u32, profile u8 (11 bytes)
MSP_RAW_IMU      102  acc[3], gyro[3], mag[3] int16 (raw sensor units,        :class:`RawImu`
                      :class:`MultiWiiUnits`)
MSP_MOTOR        104  8 x u16 [us]                                            :class:`Motors`
MSP_RC           105  n x u16 [us] (MultiWii: 8 channels)                     :class:`Rc`
MSP_ATTITUDE     108  roll, pitch int16 [0.1 deg], heading int16 [deg]        :class:`Attitude`
MSP_ALTITUDE     109  EstAlt int32 [cm], vario int16 [cm/s]                   :class:`Altitude`
MSP_SET_RAW_RC   200  n x u16 [us] (request)                                  :class:`SetRawRc`
MSP_SET_MOTOR    214  8 x u16 [us] (request)                                  :class:`SetMotor`
=============== ===== ====================================================== ==========

Pulse widths stay in microseconds (integers on the wire and in the project's
PWM columns ``u1..u4``); everything else is SI in the records.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from ..errors import InputError
from ..sensors.specs import G0
from ._framing import FrameScanner, Scan
from .checksums import crc8_dvb_s2, xor8

__all__ = [
    "MSP_ALTITUDE",
    "MSP_ATTITUDE",
    "MSP_IDENT",
    "MSP_MOTOR",
    "MSP_RAW_IMU",
    "MSP_RC",
    "MSP_SET_MOTOR",
    "MSP_SET_RAW_RC",
    "MSP_STATUS",
    "MESSAGES",
    "Altitude",
    "Attitude",
    "MspDecoder",
    "MspFrame",
    "MspMessage",
    "Motors",
    "MultiWiiUnits",
    "RawImu",
    "Rc",
    "SetMotor",
    "SetRawRc",
    "Status",
    "decode_message",
    "encode_v1",
    "encode_v2",
    "unwrap_v2_in_v1",
]

MSP_IDENT = 100
MSP_STATUS = 101
MSP_RAW_IMU = 102
MSP_MOTOR = 104
MSP_RC = 105
MSP_ATTITUDE = 108
MSP_ALTITUDE = 109
MSP_SET_RAW_RC = 200
MSP_SET_MOTOR = 214
#: v1 command that carries a v2 frame (iNav wiki "MSP V2", encapsulation over v1)
MSP_V2_FRAME = 255

REQUEST = "<"
RESPONSE = ">"
ERROR = "!"
_DIRS = {ord(REQUEST): REQUEST, ord(RESPONSE): RESPONSE, ord(ERROR): ERROR}

#: Largest v2 payload the decoder accepts: a corrupted size field must not make it
#: wait for 64 KiB before rescanning (the thesis's largest message is 18 bytes).
MAX_V2_PAYLOAD = 1024
#: Most RC channels accepted in MSP_RC / MSP_SET_RAW_RC (Betaflight sends up to 18).
MAX_RC_CHANNELS = 18


# --------------------------------------------------------------------------- framing
@dataclass(frozen=True)
class MspFrame:
    """One MSP frame: command/function id, payload bytes, direction and version."""

    cmd: int
    payload: bytes = b""
    direction: str = REQUEST
    version: int = 1
    flag: int = 0  #: v2 only (usage undefined; 0)

    def encode(self) -> bytes:
        """The frame's bytes on the wire (with checksum)."""
        if self.version == 1:
            return encode_v1(self.cmd, self.payload, self.direction)
        return encode_v2(self.cmd, self.payload, self.direction, self.flag)


def _check_dir(direction: str) -> int:
    if direction not in (REQUEST, RESPONSE, ERROR):
        raise InputError(f"direction={direction!r}: expected '<', '>' or '!'")
    return ord(direction)


def encode_v1(cmd: int, payload: bytes = b"", direction: str = REQUEST) -> bytes:
    """MSP v1 frame ``$M<dir> size cmd payload xor``."""
    d = _check_dir(direction)
    if not 0 <= cmd <= 255:
        raise InputError(f"cmd={cmd}: MSP v1 commands are 0..255")
    if len(payload) > 254:
        raise InputError(f"payload: {len(payload)} bytes; MSP v1 carries at most 254 "
                         "(255 is the unsupported jumbo marker)")
    body = bytes((len(payload), cmd)) + bytes(payload)
    return b"$M" + bytes((d,)) + body + bytes((xor8(body),))


def encode_v2(function: int, payload: bytes = b"", direction: str = REQUEST,
              flag: int = 0) -> bytes:
    """MSP v2 frame ``$X<dir> flag function size payload crc8``."""
    d = _check_dir(direction)
    if not 0 <= function <= 0xFFFF:
        raise InputError(f"function={function}: MSP v2 functions are 0..65535")
    if not 0 <= flag <= 255:
        raise InputError(f"flag={flag}: expected 0..255")
    if len(payload) > MAX_V2_PAYLOAD:
        raise InputError(f"payload: {len(payload)} bytes; at most {MAX_V2_PAYLOAD}")
    body = struct.pack("<BHH", flag, function, len(payload)) + bytes(payload)
    return b"$X" + bytes((d,)) + body + bytes((crc8_dvb_s2(body),))


def unwrap_v2_in_v1(frame: MspFrame) -> MspFrame | None:
    """The v2 frame inside a v1 frame of command 255, or None if it is not a valid one."""
    p = frame.payload
    if frame.version != 1 or frame.cmd != MSP_V2_FRAME or len(p) < 6:
        return None
    flag, function, size = struct.unpack_from("<BHH", p)
    if len(p) != 6 + size or crc8_dvb_s2(p[:-1]) != p[-1]:
        return None
    return MspFrame(function, bytes(p[5:5 + size]), frame.direction, 2, flag)


def _size_ok(cmd: int, direction: str, size: int) -> bool:
    """Whether ``size`` is possible for a known command (unknown commands: any size).

    Rejecting impossible sizes before the checksum makes every single-bit error of
    a known message detectable (XOR and CRC-8 catch every single flipped bit of
    the bytes they cover; a flipped size bit is caught here).
    """
    if direction == ERROR:
        return True
    spec = _SIZES.get(cmd)
    if spec is None:
        return True
    req, resp = spec
    allowed = req if direction == REQUEST else resp
    return allowed(size) if callable(allowed) else size in allowed


def _rc_size(size: int) -> bool:
    return size % 2 == 0 and 8 <= size <= 2 * MAX_RC_CHANNELS


_SIZES: dict[int, tuple] = {
    MSP_IDENT: ((0,), (7,)),
    MSP_STATUS: ((0,), (11,)),
    MSP_RAW_IMU: ((0,), (18,)),
    MSP_MOTOR: ((0,), (16,)),
    MSP_RC: ((0,), _rc_size),
    MSP_ATTITUDE: ((0,), (6, 8)),  # MultiWii 2.1 added headFreeModeHold (8 bytes)
    MSP_ALTITUDE: ((0,), (4, 6)),  # vario "added since r1172"
    MSP_SET_RAW_RC: (_rc_size, (0,)),
    MSP_SET_MOTOR: ((16,), (0,)),
}


class MspDecoder(FrameScanner[MspFrame]):
    """Streaming decoder of MSP v1 and v2 frames (both directions, mixed freely).

    ``directions`` limits what is accepted (a board accepts requests, a master
    responses and errors): a frame of another direction is a header error.
    ``known_only`` (a master that knows what it asked for) also rejects commands
    without a known size and error frames with a payload: a header whose command byte
    was corrupted otherwise makes the decoder wait for up to 255 (v1) or
    ``max_v2_payload`` (v2) bytes before its checksum fails -- at 1 % byte errors over
    the flight's ~30 reply bytes a period, that held every IMU reply behind it for 34
    periods, past the sensor timeout (measured in ``quadmanip hil``).
    """

    sync = ord("$")

    def __init__(self, directions: str = "<>!", *, max_v2_payload: int = MAX_V2_PAYLOAD,
                 known_only: bool = False) -> None:
        super().__init__()
        self._dirs = {ord(c) for c in directions}
        self._max_v2 = int(max_v2_payload)
        self._known_only = bool(known_only)

    def _size_ok(self, cmd: int, direction: str, size: int) -> bool:
        if self._known_only and (cmd not in _SIZES or (direction == ERROR and size != 0)):
            return False
        return _size_ok(cmd, direction, size)

    def _scan(self, buf: bytearray) -> tuple[Scan, int, MspFrame | None]:
        n = len(buf)
        if n < 3:
            # a partial magic that cannot become "$M" / "$X" is garbage right away
            if n == 2 and buf[1] not in (0x4D, 0x58):
                return Scan.BAD_HEADER, 0, None
            return Scan.MORE, 0, None
        if buf[1] not in (0x4D, 0x58) or buf[2] not in self._dirs:
            return Scan.BAD_HEADER, 0, None
        direction = _DIRS[buf[2]]
        if buf[1] == 0x4D:  # 'M': v1
            if n < 5:
                return Scan.MORE, 0, None
            size, cmd = buf[3], buf[4]
            if size == 255 or not self._size_ok(cmd, direction, size):
                return Scan.BAD_HEADER, 0, None
            total = 6 + size
            if n < total:
                return Scan.MORE, 0, None
            if xor8(buf[3:total - 1]) != buf[total - 1]:
                return Scan.BAD_CHECKSUM, 0, None
            return Scan.OK, total, MspFrame(cmd, bytes(buf[5:total - 1]), direction, 1)
        if n < 8:  # 'X': v2
            return Scan.MORE, 0, None
        flag, function, size = struct.unpack_from("<BHH", buf, 3)
        if size > self._max_v2 or not self._size_ok(function, direction, size):
            return Scan.BAD_HEADER, 0, None
        total = 9 + size
        if n < total:
            return Scan.MORE, 0, None
        if crc8_dvb_s2(buf[3:total - 1]) != buf[total - 1]:
            return Scan.BAD_CHECKSUM, 0, None
        return Scan.OK, total, MspFrame(function, bytes(buf[8:total - 1]), direction, 2, flag)


# --------------------------------------------------------------------------- raw units
_CONFIG = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)
DEG = math.pi / 180.0


class MultiWiiUnits(BaseModel):
    """Raw units of MSP_RAW_IMU on a MultiWii board with the thesis's sensors.

    MultiWii sends its internal sensor integers, whose scale depends on the
    chip and on MultiWii's own shifts (``Sensors.cpp``, ``def.h``):

    * accelerometer BMA180: ``ACC_1G = 255`` counts per g (MultiWii ``def.h``:
      +-8 g, 14 bit, shifted);
    * gyro ITG3205: 14.375 LSB/(deg/s) from the chip, shifted right by 2 in
      ``GYRO_ORIENTATION(... >> 2)``: one count = 4 / 14.375 deg/s;
    * magnetometer HMC5883L: chip counts, 1090 LSB/Gauss at the +-1.3 Ga gain of
      :class:`quadmanip.sensors.MagSpec` (1 Gauss = 1e-4 T).

    A board with other chips or firmware (Betaflight sends gyro in deg/s and acc
    at 512 per g) needs its own numbers here.
    """

    model_config = _CONFIG

    acc_1g: float = Field(255.0, gt=0, description="accelerometer counts per g (BMA180)")
    gyro_lsb: float = Field(4.0 / 14.375 * DEG, gt=0,
                            description="gyro count [rad/s] (ITG3205 >> 2)")
    mag_lsb: float = Field(1e-4 / 1090.0, gt=0, description="magnetometer count [T] (HMC5883L)")
    gravity: float = Field(G0, gt=0, description="g used for the accelerometer scale [m/s^2]")


#: The thesis board's units (built once: a pydantic record costs ~20 us to construct).
DEFAULT_UNITS = MultiWiiUnits()

_I16 = (-32768, 32767)


def _ints(x: np.ndarray, scale: float, lo: int, hi: int) -> list[int]:
    """Round ``x / scale`` to integers, saturated at the wire type's range."""
    # on Python floats (tolist): rounding numpy scalars one by one cost 4x as much
    return [min(max(round(v / scale), lo), hi) for v in x.tolist()]


def _vec3(x, name: str) -> np.ndarray:
    a = np.asarray(x, dtype=np.float64)
    if a.shape != (3,) or not math.isfinite(a.sum()):
        raise InputError(f"{name}: {a!r}; expected 3 finite values")
    return a


class MspMessage:
    """A payload codec: ``to_payload(units)`` and ``from_payload(payload, units)``.

    ``CMD`` is the command id; ``REQUEST`` says whether the payload travels in
    the request (``MSP_SET_*``) or in the response.
    """

    CMD: ClassVar[int]
    REQUEST: ClassVar[bool] = False

    def to_payload(self, units: MultiWiiUnits | None = None) -> bytes:
        raise NotImplementedError

    @classmethod
    def from_payload(cls, payload: bytes, units: MultiWiiUnits | None = None) -> MspMessage:
        raise NotImplementedError

    def frame(self, units: MultiWiiUnits | None = None, version: int = 1) -> MspFrame:
        """The frame carrying this message (request for SET_*, response otherwise)."""
        return MspFrame(self.CMD, self.to_payload(units),
                        REQUEST if self.REQUEST else RESPONSE, version)

    @classmethod
    def request(cls, version: int = 1) -> MspFrame:
        """The empty request that asks the board for this message."""
        return MspFrame(cls.CMD, b"", REQUEST, version)


def _need(payload: bytes, sizes: tuple[int, ...], name: str) -> None:
    if len(payload) not in sizes:
        raise InputError(f"{name} payload: {len(payload)} bytes; expected {sizes}")


@dataclass(frozen=True, eq=False)
class RawImu(MspMessage):
    """MSP_RAW_IMU: specific force [m/s^2], body rate [rad/s], field [T], body axes."""

    CMD: ClassVar[int] = MSP_RAW_IMU
    accel_b: np.ndarray = field(default_factory=lambda: np.zeros(3))
    gyro_b: np.ndarray = field(default_factory=lambda: np.zeros(3))
    mag_b: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def to_payload(self, units: MultiWiiUnits | None = None) -> bytes:
        u = units or DEFAULT_UNITS
        raw = (_ints(_vec3(self.accel_b, "accel_b"), u.gravity / u.acc_1g, *_I16)
               + _ints(_vec3(self.gyro_b, "gyro_b"), u.gyro_lsb, *_I16)
               + _ints(_vec3(self.mag_b, "mag_b"), u.mag_lsb, *_I16))
        return struct.pack("<9h", *raw)

    @classmethod
    def from_payload(cls, payload: bytes, units: MultiWiiUnits | None = None) -> RawImu:
        u = units or DEFAULT_UNITS
        _need(payload, (18,), "MSP_RAW_IMU")
        r = np.array(struct.unpack("<9h", payload), dtype=np.float64)
        return cls(r[0:3] * (u.gravity / u.acc_1g), r[3:6] * u.gyro_lsb, r[6:9] * u.mag_lsb)


def _wrap_deg(x: float) -> float:
    return (x + 180.0) % 360.0 - 180.0


@dataclass(frozen=True)
class Attitude(MspMessage):
    """MSP_ATTITUDE: roll, pitch [rad] (0.1 deg on the wire), heading [rad] (1 deg).

    MultiWii's heading is the compass heading, -180..180 deg.
    """

    CMD: ClassVar[int] = MSP_ATTITUDE
    roll: float = 0.0
    pitch: float = 0.0
    heading: float = 0.0

    def to_payload(self, units: MultiWiiUnits | None = None) -> bytes:
        vals = (self.roll, self.pitch, self.heading)
        if not all(math.isfinite(v) for v in vals):
            raise InputError(f"attitude: {vals}; expected finite angles")
        r = _ints(np.array([_wrap_deg(math.degrees(self.roll)),
                            _wrap_deg(math.degrees(self.pitch))]), 0.1, *_I16)
        h = round(_wrap_deg(math.degrees(self.heading)))
        return struct.pack("<3h", r[0], r[1], -180 if h == 180 else h)

    @classmethod
    def from_payload(cls, payload: bytes, units: MultiWiiUnits | None = None) -> Attitude:
        _need(payload, (6, 8), "MSP_ATTITUDE")
        r, p, h = struct.unpack_from("<3h", payload)
        return cls(math.radians(r * 0.1), math.radians(p * 0.1), math.radians(h))


@dataclass(frozen=True)
class Altitude(MspMessage):
    """MSP_ALTITUDE: estimated altitude [m] (cm, int32), climb rate [m/s] (cm/s, int16)."""

    CMD: ClassVar[int] = MSP_ALTITUDE
    altitude: float = 0.0
    vario: float = 0.0

    def to_payload(self, units: MultiWiiUnits | None = None) -> bytes:
        if not (math.isfinite(self.altitude) and math.isfinite(self.vario)):
            raise InputError(f"altitude={self.altitude}, vario={self.vario}: expected finite")
        (a,) = _ints(np.array([self.altitude]), 0.01, -(2**31), 2**31 - 1)
        (v,) = _ints(np.array([self.vario]), 0.01, *_I16)
        return struct.pack("<ih", a, v)

    @classmethod
    def from_payload(cls, payload: bytes, units: MultiWiiUnits | None = None) -> Altitude:
        _need(payload, (4, 6), "MSP_ALTITUDE")
        (a,) = struct.unpack_from("<i", payload)
        v = struct.unpack_from("<h", payload, 4)[0] if len(payload) == 6 else 0
        return cls(a * 0.01, v * 0.01)


#: MSP_STATUS sensor bits (MultiWii: ACC | BARO<<1 | MAG<<2 | GPS<<3 | SONAR<<4)
SENSOR_ACC, SENSOR_BARO, SENSOR_MAG, SENSOR_GPS, SENSOR_SONAR = 1, 2, 4, 8, 16


@dataclass(frozen=True)
class Status(MspMessage):
    """MSP_STATUS: loop cycle time [s] (us on the wire), I2C errors, sensors, flags."""

    CMD: ClassVar[int] = MSP_STATUS
    cycle_time: float = 0.0
    i2c_errors: int = 0
    sensors: int = 0
    flags: int = 0
    profile: int = 0

    def to_payload(self, units: MultiWiiUnits | None = None) -> bytes:
        if not (math.isfinite(self.cycle_time) and 0 <= self.cycle_time <= 0.065535):
            raise InputError(f"cycle_time={self.cycle_time}: expected 0..0.065535 s (u16 us)")
        return struct.pack("<HHHIB", round(self.cycle_time * 1e6), self.i2c_errors & 0xFFFF,
                           self.sensors & 0xFFFF, self.flags & 0xFFFFFFFF, self.profile & 0xFF)

    @classmethod
    def from_payload(cls, payload: bytes, units: MultiWiiUnits | None = None) -> Status:
        _need(payload, (11,), "MSP_STATUS")
        c, e, s, f, p = struct.unpack("<HHHIB", payload)
        return cls(c * 1e-6, e, s, f, p)


def _pulses(values, n: int | None, name: str) -> tuple[int, ...]:
    v = tuple(int(x) for x in values)
    if n is not None and len(v) != n:
        raise InputError(f"{name}: {len(v)} values; expected {n}")
    if n is None and not 4 <= len(v) <= MAX_RC_CHANNELS:
        raise InputError(f"{name}: {len(v)} channels; expected 4..{MAX_RC_CHANNELS}")
    bad = [x for x in v if not 0 <= x <= 0xFFFF]
    if bad:
        raise InputError(f"{name}: {bad[0]}; pulse widths are 0..65535 us")
    return v


@dataclass(frozen=True)
class _Pulses(MspMessage):
    """Pulse widths [us], one u16 each."""

    N: ClassVar[int | None] = 8
    pulses_us: tuple[int, ...] = (1000,) * 8

    def to_payload(self, units: MultiWiiUnits | None = None) -> bytes:
        v = _pulses(self.pulses_us, self.N, type(self).__name__)
        return struct.pack(f"<{len(v)}H", *v)

    @classmethod
    def from_payload(cls, payload: bytes, units: MultiWiiUnits | None = None) -> _Pulses:
        if len(payload) % 2 or (cls.N is not None and len(payload) != 2 * cls.N):
            raise InputError(f"{cls.__name__} payload: {len(payload)} bytes; expected "
                             f"{'2 per channel' if cls.N is None else 2 * cls.N}")
        return cls(struct.unpack(f"<{len(payload) // 2}H", payload))


@dataclass(frozen=True)
class Motors(_Pulses):
    """MSP_MOTOR: the 8 motor outputs [us] (unused ones 0)."""

    CMD: ClassVar[int] = MSP_MOTOR


@dataclass(frozen=True)
class SetMotor(_Pulses):
    """MSP_SET_MOTOR (request): 8 motor pulse widths [us] for the ESCs."""

    CMD: ClassVar[int] = MSP_SET_MOTOR
    REQUEST: ClassVar[bool] = True


@dataclass(frozen=True)
class Rc(_Pulses):
    """MSP_RC: RC channel pulse widths [us] (MultiWii: 8 channels, roll pitch yaw throttle aux)."""

    CMD: ClassVar[int] = MSP_RC
    N: ClassVar[int | None] = None
    pulses_us: tuple[int, ...] = (1500, 1500, 1500, 1000, 1000, 1000, 1000, 1000)


@dataclass(frozen=True)
class SetRawRc(_Pulses):
    """MSP_SET_RAW_RC (request): RC channel pulse widths [us]."""

    CMD: ClassVar[int] = MSP_SET_RAW_RC
    REQUEST: ClassVar[bool] = True
    N: ClassVar[int | None] = None
    pulses_us: tuple[int, ...] = (1500, 1500, 1500, 1000, 1000, 1000, 1000, 1000)


#: The payload codecs, by command id (one registry).
MESSAGES: dict[int, type[MspMessage]] = {
    c.CMD: c for c in (Status, RawImu, Motors, Rc, Attitude, Altitude, SetRawRc, SetMotor)
}


def decode_message(frame: MspFrame, units: MultiWiiUnits | None = None) -> MspMessage | None:
    """The SI record of a frame's payload, or None (unknown command, empty request, error).

    Raises :class:`~quadmanip.errors.InputError` if a known message has a payload
    of the wrong length (only possible for frames not checked by :class:`MspDecoder`).
    """
    cls = MESSAGES.get(frame.cmd)
    if cls is None or frame.direction == ERROR:
        return None
    if (frame.direction == REQUEST) != cls.REQUEST:
        return None
    return cls.from_payload(frame.payload, units)
