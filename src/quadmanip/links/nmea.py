"""NMEA-0183 GGA / RMC / VTG for the SKM53 GPS, generated and parsed by pynmeagps.

Sentence syntax, fields and checksums are pynmeagps's (a maintained NMEA
parser and generator; nothing here parses NMEA fields).  This module adds:

* the local frame: the simulator's {I} is East-North-Up about a geodetic origin
  (:class:`GeoOrigin`, default the thesis site, Alexandria); positions map to
  latitude/longitude on the WGS-84 ellipsoid's local tangent plane (meridian and
  prime-vertical radii at the origin: error < 1 mm within 100 m of it);
* SI at the edge: speed over ground in knots (RMC, VTG) and km/h (VTG) to m/s,
  course over ground (degrees true, clockwise from north) to an ENU velocity;
* :class:`NmeaDecoder`, a streaming sentence framer (``$`` ... CR LF, at most
  :data:`MAX_SENTENCE` bytes) that hands each candidate line to
  ``pynmeagps.NMEAReader.parse`` with checksum validation and counts what it drops.
  Sentences without a checksum are rejected (the SKM53 always sends one).
"""

from __future__ import annotations

import datetime as dt
import math
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ._framing import FrameScanner, Scan

try:  # the [hw] extra
    import pynmeagps
except ImportError:  # pragma: no cover - exercised only without the extra
    pynmeagps = None

__all__ = [
    "KNOT",
    "FixAssembler",
    "GeoOrigin",
    "GpsFix",
    "NmeaDecoder",
    "encode_fix",
    "fix_from_gga",
    "require_pynmeagps",
    "velocity_from_rmc",
    "velocity_from_vtg",
]

KNOT = 1852.0 / 3600.0  #: one knot [m/s]
WGS84_A = 6378137.0  #: semi-major axis [m]
WGS84_E2 = 6.69437999014e-3  #: first eccentricity squared
#: NMEA-0183 caps a sentence at 82 characters with $ and CR LF; leave room for
#: talkers that exceed it slightly (pynmeagps's high-precision mode).
MAX_SENTENCE = 120


def require_pynmeagps():
    """The pynmeagps module, or an InputError saying which extra to install."""
    if pynmeagps is None:
        raise InputError("NMEA needs pynmeagps: pip install 'quadmanip[hw]'")
    return pynmeagps


@dataclass(frozen=True)
class GeoOrigin:
    """Geodetic origin of the local ENU frame {I} (default: Alexandria, thesis site)."""

    lat_deg: float = 31.2001
    lon_deg: float = 29.9187
    alt_m: float = 0.0

    def __post_init__(self) -> None:
        if not (-89.0 <= self.lat_deg <= 89.0 and -180.0 <= self.lon_deg <= 180.0
                and math.isfinite(self.alt_m)):
            raise InputError(f"origin=({self.lat_deg}, {self.lon_deg}, {self.alt_m}): "
                             "latitude within +-89 deg, longitude within +-180 deg")

    def _radii(self) -> tuple[float, float]:
        s2 = math.sin(math.radians(self.lat_deg)) ** 2
        w = 1.0 - WGS84_E2 * s2
        r_meridian = WGS84_A * (1.0 - WGS84_E2) / w**1.5
        r_normal = WGS84_A / math.sqrt(w)
        return r_meridian, r_normal

    def to_geodetic(self, enu: np.ndarray) -> tuple[float, float, float]:
        """(lat [deg], lon [deg], alt [m]) of a local ENU position [m]."""
        e, n, u = (float(x) for x in enu)
        rm, rn = self._radii()
        lat = self.lat_deg + math.degrees(n / rm)
        lon = self.lon_deg + math.degrees(e / (rn * math.cos(math.radians(self.lat_deg))))
        return lat, lon, self.alt_m + u

    def to_enu(self, lat_deg: float, lon_deg: float, alt_m: float) -> np.ndarray:
        """Local ENU position [m] of a geodetic point (inverse of :meth:`to_geodetic`)."""
        rm, rn = self._radii()
        n = math.radians(lat_deg - self.lat_deg) * rm
        e = math.radians(lon_deg - self.lon_deg) * rn * math.cos(math.radians(self.lat_deg))
        return np.array([e, n, alt_m - self.alt_m])


@dataclass(frozen=True, eq=False)
class GpsFix:
    """One receiver output: UTC time, ENU position [m], horizontal ENU velocity [m/s]."""

    time_utc: dt.datetime
    position: np.ndarray  #: (3,) East, North, Up [m] in {I}
    velocity_en: np.ndarray  #: (2,) East, North [m/s]
    num_sv: int = 8
    hdop: float = 1.0
    quality: int = 1  #: GGA fix quality (0 invalid, 1 GPS fix)


def encode_fix(fix: GpsFix, origin: GeoOrigin | None = None, talker: str = "GP") -> bytes:
    """GGA + RMC + VTG sentences (bytes, CR LF terminated) for one fix."""
    nm = require_pynmeagps()
    o = origin or GeoOrigin()
    lat, lon, alt = o.to_geodetic(fix.position)
    ve, vn = (float(x) for x in fix.velocity_en)
    speed = math.hypot(ve, vn)
    cog = math.degrees(math.atan2(ve, vn)) % 360.0
    t = fix.time_utc
    valid = fix.quality > 0
    common = {"lat": lat, "lon": lon, "NS": "N" if lat >= 0 else "S",
              "EW": "E" if lon >= 0 else "W"}
    gga = nm.NMEAMessage(talker, "GGA", nm.GET, time=t.time(), quality=fix.quality,
                         numSV=fix.num_sv, HDOP=fix.hdop, alt=round(alt, 2), altUnit="M",
                         sep=0.0, sepUnit="M", diffAge="", diffStation="", **common)
    rmc = nm.NMEAMessage(talker, "RMC", nm.GET, time=t.time(), date=t.date(),
                         status="A" if valid else "V", spd=round(speed / KNOT, 3),
                         cog=round(cog, 2), mv="", mvEW="", posMode="A" if valid else "N",
                         **common)
    vtg = nm.NMEAMessage(talker, "VTG", nm.GET, cogt=round(cog, 2), cogtUnit="T", cogm="",
                         cogmUnit="M", sogn=round(speed / KNOT, 3), sognUnit="N",
                         sogk=round(speed * 3.6, 3), sogkUnit="K",
                         posMode="A" if valid else "N")
    return gga.serialize() + rmc.serialize() + vtg.serialize()


def fix_from_gga(msg, origin: GeoOrigin | None = None) -> np.ndarray:
    """ENU position [m] of a parsed GGA message (NaN when the fix is invalid)."""
    if not msg.quality or msg.lat == "" or msg.lon == "":
        return np.full(3, np.nan)
    o = origin or GeoOrigin()
    return o.to_enu(float(msg.lat), float(msg.lon), float(msg.alt or 0.0))


def _velocity(speed_ms: float, course_deg: float) -> np.ndarray:
    c = math.radians(course_deg)
    return np.array([speed_ms * math.sin(c), speed_ms * math.cos(c)])


def velocity_from_rmc(msg) -> np.ndarray:
    """Horizontal ENU velocity [m/s] from a parsed RMC message (NaN if void)."""
    if msg.status != "A" or msg.spd == "":
        return np.full(2, np.nan)
    return _velocity(float(msg.spd) * KNOT, float(msg.cog or 0.0))


def velocity_from_vtg(msg) -> np.ndarray:
    """Horizontal ENU velocity [m/s] from a parsed VTG message (knots field)."""
    if msg.sogn == "":
        return np.full(2, np.nan)
    return _velocity(float(msg.sogn) * KNOT, float(msg.cogt or 0.0))


class FixAssembler:
    """One fix per receiver epoch: a GGA's position with the velocity of its burst.

    The receiver sends GGA, RMC, VTG each epoch; at 9600 baud the burst spans
    ~0.2 s, so the position (GGA) arrives ~80 ms before the velocity (RMC, then
    VTG).  Using each sentence as it came applied last epoch's velocity with this
    epoch's position (1 s stale in flight).  Here a valid GGA waits for the RMC of
    the same UTC time, or for the VTG that follows it (when the RMC was lost to a
    line error), and the pair is one fix ``(X, Y, Z, Xd, Yd)``; a GGA whose velocity
    does not come within ``hold`` seconds is handed out alone (velocity NaN), as is
    one followed by the next epoch's GGA.

    Parameters
    ----------
    origin : GeoOrigin
        Origin of {I} (ENU).
    hold : float
        Longest a GGA waits for its velocity [s] (of the caller's clock).
    """

    def __init__(self, origin: GeoOrigin | None = None, hold: float = 0.3) -> None:
        if not (hold > 0 and math.isfinite(hold)):
            raise InputError(f"hold = {hold}: must be a finite time > 0 s")
        self.origin = origin or GeoOrigin()
        self.hold = float(hold)
        self._pending: tuple[object, float, np.ndarray] | None = None  # (utc, t, enu)
        self.fixes = 0  #: fixes handed out
        self.without_velocity = 0  #: of which without velocity

    def _emit(self, vel: np.ndarray) -> np.ndarray:
        assert self._pending is not None
        pos = self._pending[2]
        self._pending = None
        self.fixes += 1
        if not np.all(np.isfinite(vel)):
            self.without_velocity += 1
        return np.concatenate([pos, vel])

    def feed(self, msg, t: float) -> np.ndarray | None:
        """Take one parsed sentence received at ``t``; a completed fix (5,) or None."""
        out = None
        mid = getattr(msg, "msgID", "")
        if mid == "GGA":
            if self._pending is not None:
                out = self._emit(np.full(2, np.nan))
            pos = fix_from_gga(msg, self.origin)
            if np.all(np.isfinite(pos)):
                self._pending = (msg.time, t, pos)
        elif self._pending is not None and mid == "RMC" and msg.time == self._pending[0]:
            out = self._emit(velocity_from_rmc(msg))
        elif self._pending is not None and mid == "VTG":
            out = self._emit(velocity_from_vtg(msg))
        return out

    def poll(self, t: float) -> np.ndarray | None:
        """The waiting GGA alone once it has waited ``hold`` (its velocity was lost)."""
        if self._pending is not None and t - self._pending[1] > self.hold:
            return self._emit(np.full(2, np.nan))
        return None


class NmeaDecoder(FrameScanner):
    """Streaming NMEA decoder: returns ``pynmeagps.NMEAMessage`` objects.

    A candidate runs from ``$`` to the first LF; one with another ``$`` inside
    (a sentence cut short) or longer than :data:`MAX_SENTENCE` is a header error,
    one pynmeagps rejects is a checksum error (or a header error when it has no
    checksum or the fields do not parse).
    """

    sync = ord("$")

    def __init__(self) -> None:
        super().__init__()
        self._nm = require_pynmeagps()

    def _scan(self, buf: bytearray):
        end = buf.find(b"\n", 1, MAX_SENTENCE)
        nxt = buf.find(b"$", 1, MAX_SENTENCE if end < 0 else end)
        if nxt > 0:
            return Scan.BAD_HEADER, 0, None
        if end < 0:
            return (Scan.MORE if len(buf) < MAX_SENTENCE else Scan.BAD_HEADER), 0, None
        line = bytes(buf[:end + 1])
        if not line.endswith(b"\r\n") or b"*" not in line:
            return Scan.BAD_HEADER, 0, None
        nm = self._nm
        try:
            msg = nm.NMEAReader.parse(line, validate=nm.VALCKSUM)
        except nm.NMEAParseError as exc:
            bad_sum = "checksum" in str(exc)
            return (Scan.BAD_CHECKSUM if bad_sum else Scan.BAD_HEADER), 0, None
        except Exception:  # noqa: BLE001 - a third-party parser fed hostile bytes
            return Scan.BAD_HEADER, 0, None
        if msg is None:
            return Scan.BAD_HEADER, 0, None
        return Scan.OK, end + 1, msg
