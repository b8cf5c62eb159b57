"""Lynxmotion SSC-32 servo controller: command language and servo motion model.

Commands are ASCII, end with a carriage return and ignore case and spaces
(Lynxmotion "SSC-32 Ver 2.0" manual, "Servo Move or Group Move", "Query Movement
Status", "Query Pulse Width"):

* ``#<ch>P<pw>S<spd>...T<time>\\r`` -- a (group) move: channels 0-31, pulse
  width 500-2500 us, optional speed per channel [us/s], optional time for the
  whole move [ms, <= 65535];
* ``Q\\r`` -- movement status: the board answers ``+`` while the previous move
  runs, ``.`` when it is complete;
* ``QP<ch>\\r`` (several allowed: ``QP0QP1\\r``) -- one binary byte per channel,
  the pulse width in units of 10 us (1500 us -> 150);
* ESC (0x1B) cancels the command being typed.

Group-move timing (SSC-32U user guide, "Multiple servo command"): all channels
start and end together; a channel with a speed moves no faster than it; the move
takes at least ``T``; so the move lasts ``max(T, max_i |pw_i - pw_i(now)| / S_i)``.
A move with neither is immediate.  A channel that has never been commanded has no
known position and goes straight to its first target.

:class:`ServoBank` is the motion model (linear ramps between pulse widths; the
real board updates its outputs every 20 ms frame, finer than the arm's servos
follow); pulse width maps to angle at ~180 deg over 500-2500 us
(:func:`pulse_to_angle`).
"""

from __future__ import annotations

import math
import re
import threading
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ._framing import DecoderStats

__all__ = [
    "N_CHANNELS",
    "GroupMove",
    "QueryMovement",
    "QueryPulse",
    "ServoBank",
    "ServoTarget",
    "Ssc32Command",
    "Ssc32Decoder",
    "angle_to_pulse",
    "parse_command",
    "pulse_to_angle",
]

N_CHANNELS = 32
PW_MIN = 500  #: shortest pulse [us]
PW_MAX = 2500  #: longest pulse [us]
PW_CENTRE = 1500  #: centre pulse [us]
T_MAX_MS = 65535  #: longest move time [ms]
#: Angle per microsecond of pulse: ~180 deg over 500-2500 us (thesis Ch. 2, SSC-32).
RAD_PER_US = math.pi / (PW_MAX - PW_MIN)
ESC = 0x1B
CR = 0x0D
#: Longest command line accepted; a longer one is garbage (no CR seen) and dropped.
MAX_LINE = 512


def pulse_to_angle(pw_us: float | np.ndarray) -> float | np.ndarray:
    """Servo angle [rad] from the centre (1500 us) for a pulse width [us]."""
    return (np.asarray(pw_us, dtype=np.float64) - PW_CENTRE) * RAD_PER_US


def angle_to_pulse(angle: float | np.ndarray) -> float | np.ndarray:
    """Pulse width [us] for a servo angle [rad] from the centre."""
    return PW_CENTRE + np.asarray(angle, dtype=np.float64) / RAD_PER_US


# --------------------------------------------------------------------------- commands
@dataclass(frozen=True)
class ServoTarget:
    """One channel of a move: pulse width [us] and optional speed limit [us/s]."""

    channel: int
    pulse_us: int
    speed_us_s: int | None = None

    def __post_init__(self) -> None:
        if not 0 <= self.channel < N_CHANNELS:
            raise InputError(f"channel={self.channel}: SSC-32 channels are 0..31")
        if not PW_MIN <= self.pulse_us <= PW_MAX:
            raise InputError(f"pulse_us={self.pulse_us}: expected {PW_MIN}..{PW_MAX} us")
        if self.speed_us_s is not None and not 0 < self.speed_us_s <= 65535:
            raise InputError(f"speed_us_s={self.speed_us_s}: expected 1..65535 us/s")


@dataclass(frozen=True)
class GroupMove:
    """A (group) move: targets, and the time the whole move should take [ms]."""

    targets: tuple[ServoTarget, ...]
    time_ms: int | None = None

    def __post_init__(self) -> None:
        if not self.targets:
            raise InputError("targets: a move needs at least one channel")
        chans = [t.channel for t in self.targets]
        if len(set(chans)) != len(chans):
            raise InputError(f"targets: channel repeated in {chans}")
        if self.time_ms is not None and not 0 <= self.time_ms <= T_MAX_MS:
            raise InputError(f"time_ms={self.time_ms}: expected 0..{T_MAX_MS} ms")

    def encode(self) -> bytes:
        parts = []
        for t in self.targets:
            parts.append(f"#{t.channel}P{t.pulse_us}")
            if t.speed_us_s is not None:
                parts.append(f"S{t.speed_us_s}")
        if self.time_ms is not None:
            parts.append(f"T{self.time_ms}")
        return ("".join(parts) + "\r").encode("ascii")


@dataclass(frozen=True)
class QueryMovement:
    """``Q``: is the previous move still running? (reply ``+`` or ``.``)."""

    def encode(self) -> bytes:
        return b"Q\r"


@dataclass(frozen=True)
class QueryPulse:
    """``QP<ch>...``: current pulse widths, one byte each in 10 us units."""

    channels: tuple[int, ...]

    def __post_init__(self) -> None:
        if not self.channels or any(not 0 <= c < N_CHANNELS for c in self.channels):
            raise InputError(f"channels={self.channels}: expected one or more of 0..31")

    def encode(self) -> bytes:
        return ("".join(f"QP{c}" for c in self.channels) + "\r").encode("ascii")

    @staticmethod
    def decode_reply(reply: bytes) -> np.ndarray:
        """Pulse widths [us] from the reply bytes (10 us resolution)."""
        return np.frombuffer(bytes(reply), dtype=np.uint8).astype(np.float64) * 10.0


Ssc32Command = GroupMove | QueryMovement | QueryPulse

_TOKEN = re.compile(rb"(QP|[#PSTQ])(\d*)")


def parse_command(line: bytes) -> Ssc32Command:
    """Parse one command line (without its CR).  Raises InputError naming the fault."""
    text = bytes(line).upper().replace(b" ", b"").replace(b"\t", b"")
    if not text:
        raise InputError("command: empty line")
    pos = 0
    tokens: list[tuple[bytes, int | None]] = []
    for m in _TOKEN.finditer(text):
        if m.start() != pos:
            break
        tokens.append((m.group(1), int(m.group(2)) if m.group(2) else None))
        pos = m.end()
    if pos != len(text):
        raise InputError(f"command {line!r}: unknown token at {text[pos:pos + 8]!r}")
    kinds = [k for k, _ in tokens]
    if kinds == [b"Q"] and tokens[0][1] is None:
        return QueryMovement()
    if all(k == b"QP" for k in kinds):
        if any(v is None for _, v in tokens):
            raise InputError(f"command {line!r}: QP needs a channel")
        return QueryPulse(tuple(int(v) for _, v in tokens))  # type: ignore[arg-type]
    if any(v is None for _, v in tokens):
        raise InputError(f"command {line!r}: every # P S T needs a number")
    targets: list[ServoTarget] = []
    time_ms: int | None = None
    ch: int | None = None
    pw: int | None = None
    spd: int | None = None

    def close() -> None:
        if ch is not None:
            if pw is None:
                raise InputError(f"command {line!r}: channel {ch} has no P")
            targets.append(ServoTarget(ch, pw, spd))

    for k, v in tokens:
        if k == b"#":
            if time_ms is not None:
                raise InputError(f"command {line!r}: T must end the move")
            close()
            ch, pw, spd = v, None, None
        elif k == b"P" and ch is not None and pw is None:
            pw = v
        elif k == b"S" and pw is not None and spd is None:
            spd = v
        elif k == b"T" and time_ms is None and ch is not None:
            time_ms = v
        else:
            raise InputError(f"command {line!r}: {k.decode()} out of place")
    close()
    return GroupMove(tuple(targets), time_ms)


class Ssc32Decoder:
    """Streaming parser of SSC-32 command lines (the board's side of the link).

    Lines end at CR (LF ignored); ESC drops the line being typed; a line that
    does not parse, or one longer than :data:`MAX_LINE` bytes, is dropped and
    counted -- the next CR resynchronises; ``last_error`` keeps the last reason.
    """

    def __init__(self) -> None:
        self.stats = DecoderStats()
        self._line = bytearray()
        self._overflow = False
        self.last_error = ""

    def feed(self, data: bytes) -> list[Ssc32Command]:
        self.stats.bytes_in += len(data)
        out: list[Ssc32Command] = []
        for b in bytes(data):
            if b == CR:
                line, self._line = bytes(self._line), bytearray()
                if self._overflow:
                    self._overflow = False
                    self.stats.header_errors += 1
                    self.stats.dropped_bytes += 1
                    continue
                if not line.strip():
                    continue
                try:
                    out.append(parse_command(line))
                    self.stats.frames += 1
                except InputError as exc:
                    self.last_error = str(exc)
                    self.stats.header_errors += 1
                    self.stats.dropped_bytes += len(line) + 1
            elif b == ESC:
                self.stats.dropped_bytes += len(self._line) + 1
                self._line.clear()
            elif b == 0x0A:
                continue
            elif self._overflow:
                self.stats.dropped_bytes += 1
            else:
                self._line.append(b)
                if len(self._line) > MAX_LINE:
                    self.stats.dropped_bytes += len(self._line)
                    self._line.clear()
                    self._overflow = True
        return out


# --------------------------------------------------------------------------- motion model
class ServoBank:
    """The SSC-32's 32 pulse outputs over time (thread-safe).

    Each channel ramps linearly from where it was when a move arrived to its
    target, over the move's duration (see the module docstring for the rule).
    ``pulse_us(t)`` is the output at time ``t`` [s] (NaN: never commanded, no
    pulse).
    """

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._p0 = np.full(N_CHANNELS, np.nan)  # pulse at move start
        self._p1 = np.full(N_CHANNELS, np.nan)  # target
        self._t0 = np.zeros(N_CHANNELS)
        self._t1 = np.zeros(N_CHANNELS)
        self.last_move: tuple[float, float] = (0.0, 0.0)  #: (start, end) of the last move [s]

    def _at(self, t: float) -> np.ndarray:
        span = self._t1 - self._t0
        with np.errstate(invalid="ignore", divide="ignore"):
            a = np.where(span > 0, np.clip((t - self._t0) / np.where(span > 0, span, 1), 0, 1),
                         1.0)
        return self._p0 + a * (self._p1 - self._p0)

    def pulse_us(self, t: float) -> np.ndarray:
        """Pulse widths (32,) [us] at time ``t`` [s]."""
        with self._lock:
            return self._at(t)

    def moving(self, t: float) -> bool:
        """Whether the last move is still running at ``t`` (the ``Q`` reply)."""
        with self._lock:
            return t < self.last_move[1]

    def command(self, t: float, move: GroupMove) -> float:
        """Start ``move`` at time ``t`` [s]; return its duration [s]."""
        with self._lock:
            now = self._at(t)
            duration = 0.0 if move.time_ms is None else move.time_ms * 1e-3
            known = [tg for tg in move.targets if math.isfinite(now[tg.channel])]
            if not known:  # no channel has a position yet: every one jumps
                duration = 0.0
            for tg in known:
                if tg.speed_us_s is not None:
                    duration = max(duration, abs(tg.pulse_us - now[tg.channel]) / tg.speed_us_s)
            for tg in move.targets:
                c = tg.channel
                cur = now[c]
                known = math.isfinite(cur)
                self._p0[c] = cur if known else tg.pulse_us
                self._p1[c] = tg.pulse_us
                self._t0[c] = t
                self._t1[c] = t + duration if known else t
            self.last_move = (t, t + duration)
            return duration

    def query_bytes(self, t: float, channels: tuple[int, ...]) -> bytes:
        """The ``QP`` reply: one byte per channel, pulse width / 10 us (0: no pulse)."""
        p = self.pulse_us(t)
        return bytes(0 if not math.isfinite(p[c]) else min(255, round(p[c] / 10.0))
                     for c in channels)
