"""The resynchronising frame scanner shared by every byte-stream decoder.

A decoder is fed arbitrary chunks of a byte stream (what a serial port's
``read`` returns) and returns the complete, checksum-valid frames found so far.
Garbage, truncated and corrupted frames never raise and are never returned: the
scanner looks for the protocol's first sync byte, asks the protocol whether a
frame starts there, and on a bad header or checksum drops **one** byte and looks
again.  Dropping one byte (not the whole bad frame) is what recovers a good frame
that begins inside a truncated one: a frame cut short is followed by the next
frame's bytes, which the truncated header counts as its own payload; the checksum
then fails and the rescan finds the next frame's sync a few bytes further on.

Every decoder keeps :class:`DecoderStats` (bytes in, frames, bytes dropped,
checksum and header errors), the numbers the links report per port.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from enum import IntEnum
from typing import Generic, Protocol, TypeVar, runtime_checkable

__all__ = ["DecoderStats", "FrameScanner", "Scan", "StreamDecoder", "wire_time"]

F = TypeVar("F")
F_co = TypeVar("F_co", covariant=True)

#: UART 8N1: a start bit, 8 data bits, a stop bit per byte.
BITS_PER_BYTE = 10


def wire_time(n_bytes: int, baud: float) -> float:
    """Seconds ``n_bytes`` take on an 8N1 serial line at ``baud`` bit/s (10 bits a byte).

    At 115200 baud one byte takes 86.8 us, so a 24-byte MSP_RAW_IMU reply takes
    2.08 ms, longer than the thesis's 1.8 ms control period.
    """
    return n_bytes * BITS_PER_BYTE / float(baud)


@dataclass
class DecoderStats:
    """What a decoder saw: bytes fed, frames returned and what it threw away."""

    bytes_in: int = 0  #: bytes fed
    frames: int = 0  #: valid frames returned
    dropped_bytes: int = 0  #: bytes discarded while resynchronising (garbage, bad frames)
    checksum_errors: int = 0  #: candidate frames whose checksum failed
    header_errors: int = 0  #: candidate frames with an impossible header (size, type)
    lost_frames: int = 0  #: frames missing from the sequence numbers (telemetry only)

    def as_dict(self) -> dict[str, int]:
        return asdict(self)


class Scan(IntEnum):
    """Verdict on the bytes at the start of the buffer."""

    OK = 0  #: a complete valid frame starts here
    MORE = 1  #: could be a frame; more bytes needed
    BAD_HEADER = 2  #: not a frame (wrong magic, impossible size)
    BAD_CHECKSUM = 3  #: a complete frame whose checksum fails


@runtime_checkable
class StreamDecoder(Protocol[F_co]):
    """A byte-stream decoder: ``feed`` chunks, get the complete valid frames."""

    stats: DecoderStats

    def feed(self, data: bytes) -> list[F_co]:
        """Consume ``data``; return the frames completed by it (never raises on garbage)."""
        ...


class FrameScanner(Generic[F]):
    """Base of the decoders: the resynchronising loop, written once.

    Subclasses set :attr:`sync` (the byte every frame starts with) and implement
    :meth:`_scan`, which looks at a buffer starting with that byte and returns
    ``(verdict, frame_length, frame)``.
    """

    sync: int = 0x24  #: first byte of every frame ('$' for MSP and NMEA)

    def __init__(self) -> None:
        self.stats = DecoderStats()
        self._buf = bytearray()

    @property
    def pending(self) -> int:
        """Bytes buffered that do not (yet) form a complete frame."""
        return len(self._buf)

    def _scan(self, buf: bytearray) -> tuple[Scan, int, F | None]:
        raise NotImplementedError

    def _drop(self, n: int) -> None:
        del self._buf[:n]
        self.stats.dropped_bytes += n

    def feed(self, data: bytes) -> list[F]:
        """Consume ``data``; return the complete, checksum-valid frames it completes."""
        self.stats.bytes_in += len(data)
        self._buf += data
        out: list[F] = []
        buf = self._buf
        while buf:
            i = buf.find(self.sync)
            if i < 0:
                self._drop(len(buf))
                break
            if i > 0:
                self._drop(i)
            verdict, n, frame = self._scan(buf)
            if verdict is Scan.MORE:
                break
            if verdict is Scan.OK:
                assert frame is not None
                out.append(frame)
                del buf[:n]
                self.stats.frames += 1
                continue
            if verdict is Scan.BAD_CHECKSUM:
                self.stats.checksum_errors += 1
            else:
                self.stats.header_errors += 1
            self._drop(1)
        return out
