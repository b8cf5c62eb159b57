"""Checksums of the link protocols (one implementation each).

* :func:`xor8` -- MSP v1: XOR of size, command and payload bytes (MultiWii
  ``Protocol.cpp``, ``headSerialResponse``/``tailSerialReply``);
* :func:`crc8_dvb_s2` -- MSP v2: CRC-8, polynomial 0xD5, initial value 0, no
  reflection (iNav wiki "MSP V2", ``crc8_dvb_s2``); table-driven (256 entries
  built once at import);
* :func:`crc16_ccitt` -- the project's telemetry frame: CRC-16/CCITT-FALSE
  (polynomial 0x1021, initial 0xFFFF, no reflection, check value 0x29B1 for
  ``b"123456789"``), computed by :func:`binascii.crc_hqx` (the standard library's C
  implementation).
"""

from __future__ import annotations

import binascii
from functools import reduce

__all__ = ["crc8_dvb_s2", "crc16_ccitt", "xor8"]


def xor8(data: bytes | bytearray | memoryview) -> int:
    """XOR of all bytes (MSP v1 checksum over size, command, payload)."""
    return reduce(int.__xor__, bytes(data), 0)


def _crc8_table(poly: int) -> tuple[int, ...]:
    table = []
    for byte in range(256):
        crc = byte
        for _ in range(8):
            crc = ((crc << 1) ^ poly) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
        table.append(crc)
    return tuple(table)


_CRC8_D5 = _crc8_table(0xD5)


def crc8_dvb_s2(data: bytes | bytearray | memoryview, crc: int = 0) -> int:
    """CRC-8/DVB-S2 of ``data`` (MSP v2 checksum over flag, function, size, payload)."""
    for b in bytes(data):
        crc = _CRC8_D5[crc ^ b]
    return crc


def crc16_ccitt(data: bytes | bytearray | memoryview, crc: int = 0xFFFF) -> int:
    """CRC-16/CCITT-FALSE of ``data`` (``binascii.crc_hqx`` with initial value 0xFFFF)."""
    return binascii.crc_hqx(bytes(data), crc)
