"""The project's telemetry frame, carried over any byte stream (XBee transparent mode).

Layout (little-endian)::

    0xA5 0x5A | version u8 | seq u16 | type u8 | length u16 | payload | crc u16

The CRC is CRC-16/CCITT-FALSE (:func:`~quadmanip.links.checksums.crc16_ccitt`)
over version..payload.  The sequence number counts frames modulo 65536, so the
receiver counts lost frames from the gaps (``stats.lost_frames``).  Payloads are
at most :data:`MAX_PAYLOAD` bytes, so a corrupted length costs at most that much
look-ahead before the decoder rescans.

A CRC-16 misses a random corruption with probability 2^-16 (MSP's 8-bit sums:
2^-8), which is why this link, the one crossing the radio, gets the longer CRC.

Payload type :data:`T_STATE` is :class:`StateSample` (the vehicle's state, motor
and servo pulses, late-cycle count, status flags), :data:`T_IMU` is
:class:`ImuSample` (the IMU and magnetometer readings); their fields are declared
once (:data:`STATE_FIELDS`, :data:`IMU_FIELDS`) and the struct formats derived from
them.  One sequence number runs over both types.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError
from ..state import NQ, NV
from ._framing import FrameScanner, Scan
from .checksums import crc16_ccitt

__all__ = [
    "FLAG_LANDING",
    "IMU_FIELDS",
    "STATE_FIELDS",
    "T_IMU",
    "T_STATE",
    "VERSION",
    "ImuSample",
    "StateSample",
    "TelemetryDecoder",
    "TelemetryFrame",
    "encode_frame",
]

SYNC = b"\xa5\x5a"
VERSION = 1
MAX_PAYLOAD = 1024
_HEADER = struct.Struct("<2sBHBH")  # sync, version, seq, type, length
HEADER_SIZE = _HEADER.size
T_STATE = 1

#: StateSample fields: (name, struct code, count).
STATE_FIELDS: tuple[tuple[str, str, int], ...] = (
    ("t", "d", 1),  # [s]
    ("q", "f", NQ),  # quadmanip.state layout
    ("v", "f", NV),
    ("pwm_us", "H", 4),  # ESC pulses [us]
    ("servo_us", "H", 2),  # arm servo pulses [us]
    ("late_cycles", "I", 1),
    ("flags", "I", 1),
)
_STATE = struct.Struct("<" + "".join(f"{n}{c}" for _, c, n in STATE_FIELDS))
FLAG_LANDING = 1  #: ``flags`` bit: the land failsafe is flying the vehicle down
T_IMU = 2
#: ImuSample fields: (name, struct code, count).
IMU_FIELDS: tuple[tuple[str, str, int], ...] = (
    ("t", "d", 1), ("gyro_b", "f", 3), ("accel_b", "f", 3), ("mag_b", "f", 3))
_IMU = struct.Struct("<" + "".join(f"{n}{c}" for _, c, n in IMU_FIELDS))


@dataclass(frozen=True)
class TelemetryFrame:
    """A decoded frame: sequence number, payload type and bytes."""

    seq: int
    type: int
    payload: bytes
    version: int = VERSION


def encode_frame(seq: int, type_: int, payload: bytes, version: int = VERSION) -> bytes:
    """The bytes of one telemetry frame."""
    if len(payload) > MAX_PAYLOAD:
        raise InputError(f"payload: {len(payload)} bytes; at most {MAX_PAYLOAD}")
    if not 0 <= type_ <= 255:
        raise InputError(f"type={type_}: expected 0..255")
    head = _HEADER.pack(SYNC, version, seq & 0xFFFF, type_, len(payload))
    body = head[2:] + bytes(payload)
    return head + bytes(payload) + struct.pack("<H", crc16_ccitt(body))


def _pack(obj, fields: tuple[tuple[str, str, int], ...], st: struct.Struct) -> bytes:
    vals: list = []
    for name, _, n in fields:
        x = getattr(obj, name)
        if n == 1:
            vals.append(x)
        else:
            seq = list(np.asarray(x).ravel())
            if len(seq) != n:
                raise InputError(f"{name}: {len(seq)} values; expected {n}")
            vals.extend(seq)
    return st.pack(*vals)


def _unpack(cls, payload: bytes, fields: tuple[tuple[str, str, int], ...], st: struct.Struct,
            what: str):
    if len(payload) != st.size:
        raise InputError(f"{what} payload: {len(payload)} bytes; expected {st.size}")
    vals = st.unpack(payload)
    kw: dict = {}
    i = 0
    for name, code, n in fields:
        chunk = vals[i:i + n]
        i += n
        if n == 1:
            kw[name] = chunk[0]
        elif code == "f":
            kw[name] = np.array(chunk, dtype=np.float64)
        else:
            kw[name] = tuple(chunk)
    return cls(**kw)


@dataclass(frozen=True, eq=False)
class StateSample:
    """Telemetry payload :data:`T_STATE` (SI; pulses in us)."""

    t: float
    q: np.ndarray = field(default_factory=lambda: np.zeros(NQ))
    v: np.ndarray = field(default_factory=lambda: np.zeros(NV))
    pwm_us: tuple[int, ...] = (1000, 1000, 1000, 1000)
    servo_us: tuple[int, ...] = (1500, 1500)
    late_cycles: int = 0
    flags: int = 0

    def to_payload(self) -> bytes:
        return _pack(self, STATE_FIELDS, _STATE)

    @classmethod
    def from_payload(cls, payload: bytes) -> StateSample:
        return _unpack(cls, payload, STATE_FIELDS, _STATE, "state")


@dataclass(frozen=True, eq=False)
class ImuSample:
    """Telemetry payload :data:`T_IMU`: the readings the estimator got (SI, body axes), the
    input of ``quadmanip estimate attitude`` (a ground recording replays through it)."""

    t: float
    gyro_b: np.ndarray = field(default_factory=lambda: np.zeros(3))  #: [rad/s]
    accel_b: np.ndarray = field(default_factory=lambda: np.zeros(3))  #: [m/s^2]
    mag_b: np.ndarray = field(default_factory=lambda: np.zeros(3))  #: [T] (NaN: none)

    def to_payload(self) -> bytes:
        return _pack(self, IMU_FIELDS, _IMU)

    @classmethod
    def from_payload(cls, payload: bytes) -> ImuSample:
        return _unpack(cls, payload, IMU_FIELDS, _IMU, "imu")


class TelemetryDecoder(FrameScanner[TelemetryFrame]):
    """Streaming decoder of telemetry frames; counts sequence gaps as lost frames."""

    sync = SYNC[0]

    def __init__(self) -> None:
        super().__init__()
        self._last_seq: int | None = None

    def _scan(self, buf: bytearray):
        if len(buf) >= 2 and buf[1] != SYNC[1]:
            return Scan.BAD_HEADER, 0, None
        if len(buf) < HEADER_SIZE:
            return Scan.MORE, 0, None
        _, version, seq, type_, length = _HEADER.unpack_from(buf)
        if version != VERSION or length > MAX_PAYLOAD:
            return Scan.BAD_HEADER, 0, None
        total = HEADER_SIZE + length + 2
        if len(buf) < total:
            return Scan.MORE, 0, None
        (crc,) = struct.unpack_from("<H", buf, total - 2)
        if crc16_ccitt(buf[2:total - 2]) != crc:
            return Scan.BAD_CHECKSUM, 0, None
        if self._last_seq is not None:
            self.stats.lost_frames += (seq - self._last_seq - 1) & 0xFFFF
        self._last_seq = seq
        return Scan.OK, total, TelemetryFrame(seq, type_, bytes(buf[HEADER_SIZE:total - 2]),
                                              version)
