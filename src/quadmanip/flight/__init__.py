"""Flight software: the loop the thesis's Arduino runs, over serial ports (``docs/hardware.md``)."""

from .loop import FlightFailsafe, FlightPorts, FlightReport, FlightSoftware, Landing, SensorGate

__all__ = ["FlightFailsafe", "FlightPorts", "FlightReport", "FlightSoftware", "Landing",
           "SensorGate"]
