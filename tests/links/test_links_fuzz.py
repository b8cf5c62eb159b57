"""Fuzzed streams: random bytes, truncated frames, bit flips (seeded campaigns).

Each campaign sends a known sequence of frames through a fault model, feeds the
result to the decoder in random-sized chunks, and checks what came out against
what went in: decoders never raise, never return a frame with a bad checksum,
and recover every frame the faults did not touch.  ``-s`` prints the counts.
"""

from __future__ import annotations

import numpy as np
import pytest

from quadmanip.links import msp, nmea, telemetry
from quadmanip.links.msp import MspDecoder, MspFrame

pytest.importorskip("pynmeagps", reason="NMEA needs the [hw] extra (pynmeagps)")

# known messages whose sizes are unique per direction (a flipped size bit is then
# always an impossible size): RAW_IMU, STATUS, MOTOR, ATTITUDE replies; SET_MOTOR request
KNOWN = [(msp.MSP_RAW_IMU, ">", 18), (msp.MSP_STATUS, ">", 11), (msp.MSP_MOTOR, ">", 16),
         (msp.MSP_ATTITUDE, ">", 6), (msp.MSP_SET_MOTOR, "<", 16), (msp.MSP_RAW_IMU, "<", 0)]


def msp_frames(rng, n):
    out = []
    for _ in range(n):
        cmd, d, size = KNOWN[rng.integers(len(KNOWN))]
        out.append(MspFrame(cmd, rng.integers(0, 256, size, dtype=np.uint8).tobytes(), d,
                            int(rng.integers(1, 3))))
    return out


def feed_chunks(dec, raw, rng):
    got, i = [], 0
    while i < len(raw):
        k = int(rng.integers(1, 64))
        got += dec.feed(raw[i:i + k])
        i += k
    return got


def corrupt(raws, rng, kind, p):
    """Apply one fault to a fraction p of the encoded frames; return stream, touched flags."""
    out, touched = [], []
    for r in raws:
        hit = rng.random() < p
        if hit and kind == "flip":
            b = bytearray(r)
            i = int(rng.integers(len(b)))
            b[i] ^= 1 << int(rng.integers(8))
            r = bytes(b)
        elif hit and kind == "truncate":
            r = r[:int(rng.integers(1, len(r)))]
        out.append(r)
        touched.append(hit)
    return out, touched


def campaign(frames, encode, dec, kind, rng, p=0.3, garbage=0):
    raws = [encode(f) for f in frames]
    stream, touched = corrupt(raws, rng, kind, p)
    if garbage:
        stream = [s + rng.integers(0, 256, int(rng.integers(0, garbage)), dtype=np.uint8).tobytes()
                  for s in stream]
    got = feed_chunks(dec, b"".join(stream), rng)
    intact = [f for f, t in zip(frames, touched, strict=True) if not t]
    return got, intact, touched


def is_subsequence(sub, seq):
    it = iter(seq)
    return all(any(x == y for y in it) for x in sub)


@pytest.mark.parametrize("garbage", [0, 12])
def test_msp_bit_flips_always_detected(garbage):
    rng = np.random.default_rng(11)
    frames = msp_frames(rng, 1500)
    dec = MspDecoder()
    got, intact, touched = campaign(frames, MspFrame.encode, dec, "flip", rng, garbage=garbage)
    # XOR and CRC-8 catch every single flipped bit they cover; flipped sizes are impossible
    # sizes: so exactly the untouched frames come out, in order
    assert got == intact
    print(f"\nMSP bit flips (garbage<{garbage}): sent {len(frames)}, flipped {sum(touched)}, "
          f"recovered {len(got)}/{len(intact)} intact, stats {dec.stats.as_dict()}")


def test_msp_truncations_recover_next_frame():
    rng = np.random.default_rng(12)
    frames = msp_frames(rng, 3000)
    dec = MspDecoder()
    got, intact, touched = campaign(frames, MspFrame.encode, dec, "truncate", rng)
    sent = {f.encode() for f in frames}
    bogus = [f for f in got if f.encode() not in sent]
    recovered = sum(1 for f in got if f.encode() in sent)
    print(f"\nMSP truncations: sent {len(frames)}, truncated {sum(touched)}, intact "
          f"{len(intact)}, recovered {recovered}, accepted bogus {len(bogus)}, "
          f"stats {dec.stats.as_dict()}")
    # an 8-bit check passes a bogus frame (truncated header + next frame's bytes) 1 time
    # in 256 (v1 and v2 alike); each such frame can swallow the next one.  Expected ~0.4 %
    # of truncations; bound 2 %.
    assert len(bogus) <= 0.02 * sum(touched)
    assert recovered >= len(intact) - 2 * len(bogus)


def test_msp_random_bytes_rarely_form_frames():
    rng = np.random.default_rng(13)
    dec = MspDecoder()
    got = feed_chunks(dec, rng.integers(0, 256, 1 << 20, dtype=np.uint8).tobytes(), rng)
    print(f"\nMSP 1 MiB random: frames {len(got)}, stats {dec.stats.as_dict()}")
    assert len(got) <= 2 and dec.stats.dropped_bytes + dec.pending + sum(
        len(f.encode()) for f in got) == 1 << 20


def tele_frames(rng, n):
    return [(i, telemetry.StateSample(float(i), rng.standard_normal(8), rng.standard_normal(8))
             .to_payload()) for i in range(n)]


@pytest.mark.parametrize("kind", ["flip", "truncate"])
def test_telemetry_faults(kind):
    rng = np.random.default_rng(14)
    frames = tele_frames(rng, 1500)
    dec = telemetry.TelemetryDecoder()
    got, intact, touched = campaign(frames, lambda f: telemetry.encode_frame(f[0], 1, f[1]),
                                    dec, kind, rng, garbage=8)
    # CRC-16 misses a corruption 1 time in 65536: over 1500 frames expect none
    assert [(f.seq, f.payload) for f in got] == intact
    # lost = gaps in the sequence numbers between the first and last frame received
    idx = [i for i, t in enumerate(touched) if not t]
    assert dec.stats.lost_frames == idx[-1] - idx[0] + 1 - len(idx)
    print(f"\ntelemetry {kind}: sent {len(frames)}, touched {sum(touched)}, recovered "
          f"{len(got)}, stats {dec.stats.as_dict()}")


@pytest.mark.parametrize("kind", ["flip", "truncate"])
def test_nmea_faults(kind):
    import datetime as dt

    rng = np.random.default_rng(15)
    t0 = dt.datetime(2013, 6, 1, 12, tzinfo=dt.UTC)
    fixes = [nmea.GpsFix(t0 + dt.timedelta(seconds=i), rng.normal(0, 50, 3),
                         rng.normal(0, 3, 2)) for i in range(150)]
    sentences = [s + b"\n" for f in fixes for s in nmea.encode_fix(f).split(b"\n")[:-1]]
    dec = nmea.NmeaDecoder()
    got, intact, touched = campaign(sentences, lambda s: s, dec, kind, rng, garbage=6)
    got_raw = [m.serialize() for m in got]
    # NMEA's XOR checksum covers the characters between $ and *: a flipped bit in them is
    # always caught; one in "$", "*", the checksum digits or CR LF breaks the framing
    assert is_subsequence(intact, got_raw) and len(got) >= len(intact)
    extra = len(got) - len(intact)
    print(f"\nNMEA {kind}: sent {len(sentences)}, touched {sum(touched)}, recovered "
          f"{len(got)} (intact {len(intact)}, plus {extra} touched but still valid), "
          f"stats {dec.stats.as_dict()}")
    assert extra <= 0.02 * sum(touched)
