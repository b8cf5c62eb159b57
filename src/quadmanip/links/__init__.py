"""The thesis's serial links as software (thesis Chapter 2: MultiWii board, SSC-32, GPS, XBee).

* :mod:`~quadmanip.links.msp` -- MultiWii Serial Protocol v1/v2 framing and the
  payload codecs (raw board units to SI);
* :mod:`~quadmanip.links.ssc32` -- the SSC-32 command language and servo motion model;
* :mod:`~quadmanip.links.nmea` -- NMEA-0183 GGA/RMC/VTG via pynmeagps, ENU <-> geodetic;
* :mod:`~quadmanip.links.telemetry` -- the project's telemetry frame (CRC-16);
* :mod:`~quadmanip.links.line` -- serial line timing and faults;
* :mod:`~quadmanip.links.devices` -- virtual devices on pseudo-terminals, fed by a
  :class:`~quadmanip.links.plant.PlantSource`.

Every streaming decoder implements :class:`StreamDecoder` (``feed(bytes) ->
frames``, ``stats``) and is listed in :data:`DECODERS`.  The NMEA parts and the
GPS device need the ``[hw]`` extra (pynmeagps); clients of the virtual devices use
pyserial (also in ``[hw]``).
"""

from __future__ import annotations

from ._framing import DecoderStats, StreamDecoder, wire_time
from .line import DEFAULT_BAUD, THESIS_BAUD, Line, LineSpec
from .msp import MspDecoder, MspFrame, MultiWiiUnits
from .nmea import NmeaDecoder
from .plant import PlantSource, PlantTruth, StaticPlant
from .ssc32 import ServoBank, Ssc32Decoder
from .telemetry import TelemetryDecoder

#: The streaming decoders by protocol name (one registry).
DECODERS: dict[str, type] = {
    "msp": MspDecoder,
    "ssc32": Ssc32Decoder,
    "nmea": NmeaDecoder,
    "telemetry": TelemetryDecoder,
}

__all__ = [
    "DECODERS",
    "DEFAULT_BAUD",
    "THESIS_BAUD",
    "DecoderStats",
    "Line",
    "LineSpec",
    "MspDecoder",
    "MspFrame",
    "MultiWiiUnits",
    "NmeaDecoder",
    "PlantSource",
    "PlantTruth",
    "ServoBank",
    "Ssc32Decoder",
    "StaticPlant",
    "StreamDecoder",
    "TelemetryDecoder",
    "wire_time",
]
