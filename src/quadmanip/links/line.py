"""A serial line's timing and faults: baud rate, latency, byte errors, dropped bytes.

A UART at ``baud`` bit/s with 8N1 framing moves ``baud / 10`` bytes a second.
Budget for the thesis's 1.8 ms control period (one MSP_RAW_IMU read and one
MSP_SET_MOTOR write per period, MSP v1):

============================  =========  ==============  ===============
direction                      bytes      115200 baud     1 Mbaud
============================  =========  ==============  ===============
board -> master: IMU reply     6 + 18     2.08 ms         0.24 ms
board -> master: motor ack     6          0.52 ms         0.06 ms
master -> board: both requests 6 + 22     2.43 ms         0.28 ms
============================  =========  ==============  ===============

At the thesis's 115200 baud the board's replies alone (30 bytes, 2.6 ms) overrun
the 1.8 ms period, so reads spread over several periods; at 1 Mbaud a period's
traffic takes 0.3 ms of each direction.  Hence :data:`DEFAULT_BAUD` = 1 Mbaud
for the board and servo lines (``baud=115200`` stays selectable), and 9600 baud
for the GPS (the SKM53's default; a GGA+RMC+VTG burst of ~190 bytes takes ~0.2 s,
inside its 1 s period).

:class:`Line` schedules messages on one direction of a link (a message's last
byte arrives ``latency`` plus its wire time after it was sent, and no earlier
than the previous message has finished: the line is busy while it transmits)
and corrupts them: each byte is lost with probability ``drop_rate`` (a UART
overrun) and otherwise has one random bit flipped with probability
``byte_error_rate``, from a seeded Generator.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from ..errors import InputError
from ._framing import wire_time

__all__ = ["DEFAULT_BAUD", "THESIS_BAUD", "Line", "LineSpec", "LineStats"]

DEFAULT_BAUD = 1_000_000  #: carries a 1.8 ms period's MSP traffic in 0.3 ms (table above)
THESIS_BAUD = 115_200  #: the thesis's serial rate (Ch. 2)
GPS_BAUD = 9600  #: SKM53 default NMEA rate


class LineSpec(BaseModel):
    """Configuration of one serial line (both directions alike)."""

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)

    baud: float = Field(DEFAULT_BAUD, ge=300, le=12_000_000, description="bit/s (8N1)")
    latency: float = Field(0.0, ge=0, le=1.0, description="added delay per message [s]")
    byte_error_rate: float = Field(0.0, ge=0, le=1, description="P(one bit flipped) per byte")
    drop_rate: float = Field(0.0, ge=0, le=1, description="P(byte lost) per byte")


@dataclass
class LineStats:
    """What one direction of a line carried."""

    messages: int = 0
    bytes: int = 0
    corrupted_bytes: int = 0
    dropped_bytes: int = 0


class Line:
    """One direction of a serial line: delivery times and corruption."""

    def __init__(self, spec: LineSpec | None = None, *, rng: np.random.Generator) -> None:
        if not isinstance(rng, np.random.Generator):
            raise InputError(f"rng: {type(rng).__name__}; expected a seeded numpy.random.Generator")
        self.spec = spec or LineSpec()
        self._rng = rng
        self._busy_until = -np.inf
        self.stats = LineStats()

    def byte_time(self) -> float:
        """Seconds per byte on the wire."""
        return wire_time(1, self.spec.baud)

    def schedule(self, n_bytes: int, now: float) -> float:
        """When the last of ``n_bytes`` sent at ``now`` arrives [s, same clock as ``now``]."""
        start = max(now + self.spec.latency, self._busy_until)
        self._busy_until = start + wire_time(n_bytes, self.spec.baud)
        return self._busy_until

    def corrupt(self, data: bytes) -> bytes:
        """``data`` after the line's byte drops and bit errors."""
        self.stats.messages += 1
        self.stats.bytes += len(data)
        s = self.spec
        if not data or (s.drop_rate == 0.0 and s.byte_error_rate == 0.0):
            return bytes(data)
        a = np.frombuffer(bytes(data), dtype=np.uint8).copy()
        u = self._rng.random((2, a.size))
        flip = u[1] < s.byte_error_rate
        if flip.any():
            bits = self._rng.integers(0, 8, size=int(flip.sum()), dtype=np.uint8)
            a[flip] ^= (np.uint8(1) << bits).astype(np.uint8)
        keep = u[0] >= s.drop_rate
        self.stats.corrupted_bytes += int((flip & keep).sum())
        self.stats.dropped_bytes += int((~keep).sum())
        return a[keep].tobytes()
