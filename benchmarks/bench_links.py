"""MSP_RAW_IMU round trip through the virtual MultiWii board, at 1 Mbaud and 115200 baud.

A raw pyserial client (hand-written request bytes, fixed-length read) asks the
board for MSP_RAW_IMU ``N`` times at each rate.  Printed per rate: the wire-time
floor (6-byte request + 24-byte reply on an 8N1 line), the measured round trip
(median, 95th percentile, worst), the ratio measured / floor, and the same
round trip against a baseline device on the same pty and line model that
answers with a fixed 24-byte reply (no sensor models, no MSP codec): their ratio
is the cost of the board's own work.  Whether a 1.8 ms period's reads fit is the
median against 1.8 ms.

Client and devices share one process here, so the interpreter's thread switch
interval (``sys.setswitchinterval``, 5 ms by default) matters: a thread that wants
the GIL can wait that long.  Each rate is run at the default and at 0.1 ms.

Run: ``python benchmarks/bench_links.py [N]``
"""

from __future__ import annotations

import sys
import time

import numpy as np
import serial

from quadmanip.links import LineSpec, StaticPlant, wire_time
from quadmanip.links.devices import MultiWiiBoard, VirtualDevice

REQUEST = b"$M<\x00\x66\x66"
PERIOD = 1.8e-3


class FixedReply(VirtualDevice):
    """Baseline: the same pty and line, a constant 24-byte reply per 6-byte request."""

    kind = "fixed"
    reply = b"$M>\x12\x66" + bytes(18) + b"\x74"

    def _handle(self, data: bytes, t: float) -> bytes:
        return self.reply * (len(data) // 6)


def round_trips(dev: VirtualDevice, n: int) -> np.ndarray:
    out = np.empty(n)
    with serial.Serial(dev.path, 115200, timeout=5.0) as port:
        for _ in range(20):  # warm-up: kernels compiled/loaded, caches hot
            port.write(REQUEST)
            port.read(24)
        for i in range(n):
            t0 = time.perf_counter()
            port.write(REQUEST)
            got = port.read(24)
            out[i] = time.perf_counter() - t0
            assert len(got) == 24
    return out


def stats(x: np.ndarray) -> str:
    return (f"median {np.median(x) * 1e3:6.3f} ms, p95 {np.percentile(x, 95) * 1e3:6.3f} ms, "
            f"worst {x.max() * 1e3:6.3f} ms")


def main(n: int = 500) -> None:
    plant = StaticPlant()
    default = sys.getswitchinterval()
    for switch, baud in ((default, 1_000_000), (1e-4, 1_000_000), (default, 115_200),
                         (1e-4, 115_200)):
        sys.setswitchinterval(switch)
        spec = LineSpec(baud=baud)
        floor = wire_time(6, baud) + wire_time(24, baud)
        with MultiWiiBoard(plant, rng=np.random.default_rng(0), line=spec) as board:
            rt = round_trips(board, n)
        with FixedReply(plant, spec, np.random.default_rng(0)) as base:
            rb = round_trips(base, n)
        print(f"{baud:>9} baud, switch interval {switch * 1e3:.1f} ms: wire floor "
              f"{floor * 1e3:.3f} ms")
        print(f"   board    {stats(rt)}; median / floor {np.median(rt) / floor:5.2f}")
        print(f"   baseline {stats(rb)}; board / baseline (median) "
              f"{np.median(rt) / np.median(rb):5.2f}")
        print(f"   fits a {PERIOD * 1e3:.1f} ms period: median {np.median(rt) < PERIOD}, "
              f"fraction of reads over the period {np.mean(rt > PERIOD):.3f}")
    sys.setswitchinterval(default)


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 500)
