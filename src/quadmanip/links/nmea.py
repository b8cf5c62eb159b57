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
    "position_from_rmc",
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


def position_from_rmc(msg, origin: GeoOrigin | None = None) -> np.ndarray:
    """ENU position [m] of a parsed RMC message, Z NaN (the RMC has no altitude); NaN
    when the RMC is void."""
    if msg.status != "A" or msg.lat == "" or msg.lon == "":
        return np.full(3, np.nan)
    o = origin or GeoOrigin()
    p = o.to_enu(float(msg.lat), float(msg.lon), 0.0)
    p[2] = np.nan
    return p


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
    """One fix per receiver epoch, from whichever of the epoch's sentences arrived,
    cross-checked between them.

    The receiver sends GGA, RMC, VTG each epoch; at 9600 baud the burst spans
    ~0.2 s, so the position (GGA) arrives ~80 ms before the velocity (RMC, then
    VTG).  Using each sentence as it came applied last epoch's velocity with this
    epoch's position (1 s stale in flight).  Here an epoch is opened by its GGA, or by
    its RMC when the GGA was lost (the RMC has the position too, without altitude);
    the RMC of the same UTC time and the VTG that follows join it, and the epoch is
    handed out as one fix ``(X, Y, Z, Xd, Yd)`` when its VTG comes, when the next
    epoch opens, or ``hold`` seconds after it opened, whichever is first.  A VTG with
    no epoch open (its GGA and RMC both lost) is handed out alone, as a velocity-only
    fix (X, Y, Z NaN).  Z is NaN in a fix from an RMC.

    **Why every sentence counts.**  At 1 % byte errors about half of the sentences
    (70-75 bytes) are lost: GGAs alone gave a fix in about half the epochs, and HIL
    flights coasted 3-4 s between fixes (docs/hardware.md).  GGA or RMC gives a
    position in about three epochs in four, RMC or VTG a velocity in six in seven.

    **Cross-checks.**  NMEA's checksum is an XOR of the sentence's bytes: two bit
    errors in the same bit position of two bytes cancel, and the sentence passes with
    wrong digits.  Measured through :class:`~quadmanip.links.line.Line` at 1 % byte
    errors, 9600 baud (20,000 bursts, ``tests/links/test_nmea_crosscheck.py``): taking
    each sentence as it came, 0.48 % of the fixes handed out were wrong, by 0.07 m to
    4,000 km in position and 0.07 to 110 m/s in velocity -- the few-metre ones pass the
    estimator's innovation gate (a HIL flight was lost to one: the horizontal
    estimate pulled 1.4 m off, the gate then refusing the true fixes).  The RMC
    carries the GGA's latitude and longitude, the VTG the RMC's speed and course, both
    written by the receiver with the same digits, so:

    * an epoch whose RMC position differs from its GGA's is dropped (``rejected``);
    * with ``require_rmc``, only epochs with both their GGA and their RMC are handed
      out: every position is confirmed by a second sentence.  That leaves 0.04 % wrong
      (<= 0.1 m) but keeps 0.23 fixes per epoch at 1 % byte errors, and four HIL
      flights with it were all lost to coasting (docs/hardware.md), so it is off by
      default.  Without it: 0.91 fixes per epoch, 0.28 % of them wrong (20,000
      bursts; 0.25 % of 0.5 per epoch when only GGAs opened epochs): the positions of
      epochs that lost their GGA or their RMC are unconfirmed, and the estimator's
      innovation gate is then the only guard;
    * the velocity is the RMC's when the VTG agrees with it (or is lost), the VTG's
      when the RMC is lost (without ``require_rmc``), NaN when the two disagree.

    Parameters
    ----------
    origin : GeoOrigin
        Origin of {I} (ENU).
    hold : float
        Longest an epoch waits for its VTG after it opened [s] (of the caller's clock).
    require_rmc : bool
        Hand out only epochs whose GGA position its RMC confirms (above).
    """

    def __init__(self, origin: GeoOrigin | None = None, hold: float = 0.3,
                 require_rmc: bool = False) -> None:
        if not (hold > 0 and math.isfinite(hold)):
            raise InputError(f"hold = {hold}: must be a finite time > 0 s")
        self.origin = origin or GeoOrigin()
        self.hold = float(hold)
        self.require_rmc = bool(require_rmc)
        self._pending: _Epoch | None = None
        self.fixes = 0  #: fixes handed out
        self.without_velocity = 0  #: of which without velocity
        self.without_position = 0  #: of which velocity-only (a VTG alone)
        self.from_rmc = 0  #: of which with the RMC's position (the GGA lost)
        self.rejected = 0  #: epochs dropped by the cross-checks (position not confirmed)
        self.velocity_mismatch = 0  #: fixes handed out without velocity: RMC != VTG

    def _emit(self) -> np.ndarray | None:
        ep, self._pending = self._pending, None
        if ep is None:
            return None
        if ep.mismatch or (self.require_rmc and not (ep.from_gga and ep.rmc is not None)):
            self.rejected += 1
            return None
        vel = ep.rmc if ep.rmc is not None else ep.vtg
        if vel is None:
            vel = np.full(2, np.nan)
        elif ep.rmc is not None and ep.vtg is not None and not np.allclose(
                ep.rmc, ep.vtg, rtol=0.0, atol=1e-3, equal_nan=True):
            vel = np.full(2, np.nan)
            self.velocity_mismatch += 1
        self.fixes += 1
        if not ep.from_gga:
            self.from_rmc += 1
        if not np.all(np.isfinite(vel)):
            self.without_velocity += 1
        return np.concatenate([ep.position, vel])

    def feed(self, msg, t: float) -> np.ndarray | None:
        """Take one parsed sentence received at ``t``; a completed fix (5,) or None."""
        out = None
        mid = getattr(msg, "msgID", "")
        ep = self._pending
        if mid == "GGA":
            out = self._emit()
            pos = fix_from_gga(msg, self.origin)
            if np.all(np.isfinite(pos)):
                self._pending = _Epoch(msg.time, t, pos, msg.lat, msg.lon)
        elif mid == "RMC":
            if ep is not None and msg.time == ep.utc and ep.rmc is None:
                ep.rmc = velocity_from_rmc(msg)
                ep.mismatch = msg.lat != ep.lat or msg.lon != ep.lon
            elif ep is None or msg.time != ep.utc:
                # the GGA of this epoch was lost: the RMC opens it
                out = self._emit()
                pos = position_from_rmc(msg, self.origin)
                if np.all(np.isfinite(pos[:2])):
                    self._pending = _Epoch(msg.time, t, pos, msg.lat, msg.lon,
                                           rmc=velocity_from_rmc(msg), from_gga=False)
        elif mid == "VTG":
            if ep is not None:
                ep.vtg = velocity_from_vtg(msg)
                out = self._emit()
            elif not self.require_rmc:
                vel = velocity_from_vtg(msg)
                if np.all(np.isfinite(vel)):
                    self.fixes += 1
                    self.without_position += 1
                    out = np.concatenate([np.full(3, np.nan), vel])
        return out

    def poll(self, t: float) -> np.ndarray | None:
        """The waiting epoch once ``hold`` has passed since it opened (its VTG was lost)."""
        if self._pending is not None and t - self._pending.t > self.hold:
            return self._emit()
        return None


@dataclass
class _Epoch:
    """One receiver epoch being assembled (FixAssembler)."""

    utc: object
    t: float
    position: np.ndarray
    lat: object
    lon: object
    rmc: np.ndarray | None = None
    vtg: np.ndarray | None = None
    mismatch: bool = False
    from_gga: bool = True  #: opened by its GGA (False: by its RMC, the GGA lost)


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
