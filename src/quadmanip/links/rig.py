"""The thesis's three serial devices together, on one plant: board, SSC-32, GPS."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..sensors import SensorSuite
from .devices import GpsDevice, MultiWiiBoard, Ssc32Device, VirtualDevice
from .line import GPS_BAUD, LineSpec
from .nmea import GeoOrigin
from .plant import PlantSource

__all__ = ["RigLines", "VirtualRig"]


@dataclass(frozen=True)
class RigLines:
    """One line configuration per device (defaults: 1 Mbaud board and servo, 9600 GPS)."""

    fc: LineSpec = field(default_factory=LineSpec)
    servo: LineSpec = field(default_factory=LineSpec)
    gps: LineSpec = field(default_factory=lambda: LineSpec(baud=GPS_BAUD))


class VirtualRig:
    """A MultiWii board (``fc``), an SSC-32 (``servo``) and a GPS (``gps``) on ``plant``.

    Each device gets its own child of ``rng`` (spawned in that order), so changing one
    device's line does not change the others' noise.
    """

    def __init__(self, plant: PlantSource, *, rng: np.random.Generator,
                 lines: RigLines | None = None, suite: SensorSuite | None = None,
                 origin: GeoOrigin | None = None) -> None:
        lines = lines or RigLines()
        suite = suite or SensorSuite()
        r_fc, r_servo, r_gps = rng.spawn(3)
        self.devices: dict[str, VirtualDevice] = {}
        try:
            self.devices["fc"] = MultiWiiBoard(plant, rng=r_fc, suite=suite, line=lines.fc)
            self.devices["servo"] = Ssc32Device(plant, rng=r_servo, line=lines.servo)
            self.devices["gps"] = GpsDevice(plant, rng=r_gps, spec=suite.gps, origin=origin,
                                            line=lines.gps)
        except BaseException:
            self.close()
            raise

    def start(self) -> VirtualRig:
        for d in self.devices.values():
            d.start()
        return self

    def close(self) -> None:
        for d in self.devices.values():
            d.close()

    def __enter__(self) -> VirtualRig:
        return self.start()

    def __exit__(self, *exc) -> None:
        self.close()

    @property
    def paths(self) -> dict[str, str]:
        """Pseudo-terminal path per device kind."""
        return {k: d.path for k, d in self.devices.items()}

    def link_stats(self) -> dict[str, dict]:
        """Per device: line and decoder counters (:meth:`VirtualDevice.link_stats`)."""
        return {k: d.link_stats() for k, d in self.devices.items()}

    def failed(self) -> dict[str, BaseException]:
        """Devices whose serving thread stopped on an error."""
        return {k: d.error for k, d in self.devices.items() if d.error is not None}
