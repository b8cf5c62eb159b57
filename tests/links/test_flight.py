"""Flight software over the virtual devices: bad input, and a pulled port -> failsafe."""

from __future__ import annotations

import sys
import threading

import numpy as np
import pytest

from quadmanip.cli import main

serial = pytest.importorskip("serial", reason="the flight software needs pyserial ([hw] extra)")
pytest.importorskip("pynmeagps", reason="the GPS port needs pynmeagps ([hw] extra)")


@pytest.mark.parametrize("args, field", [
    (["fly", "--port-servo", "x", "--port-gps", "y"], "--port-fc"),
    (["fly", "--port-fc", "a", "--port-servo", "x", "--port-gps", "y", "--controller", "pid"],
     "--controller"),
    (["hil", "--time-scale", "0"], "--time-scale"),
    (["hil", "--pull-port", "xbee", "1"], "--pull-port"),
    (["hil", "rig_roll"], "rig"),
])
def test_flight_bad_input(args, field, capsys):
    assert main(args) == 2
    msg = capsys.readouterr().err.strip()
    assert field in msg and "\n" not in msg


@pytest.mark.skipif(not sys.platform.startswith(("linux", "darwin")), reason="POSIX ptys")
def test_pulled_port_is_a_failsafe_with_its_cause():
    from quadmanip.flight import FlightFailsafe, FlightPorts, FlightSoftware
    from quadmanip.links.plant import StaticPlant
    from quadmanip.links.rig import VirtualRig
    from quadmanip.sim import load_scenario

    sc = load_scenario("thesis_dcm")
    plant = StaticPlant()
    with VirtualRig(plant, rng=np.random.default_rng(1)) as rig:
        p = rig.paths
        fs = FlightSoftware(sc, FlightPorts(p["fc"], p["servo"], p["gps"]), time_scale=1.0)
        threading.Timer(1.5, rig.devices["fc"].close).start()  # after the preflight
        with pytest.raises(FlightFailsafe) as info:
            fs.run(5.0, preflight=0.5)
    cause = info.value.cause
    assert "port lost" in cause or "sensor timeout" in cause
    rep = info.value.report
    assert 0 < rep.cycles < 5.0 / sc.sim.control_period
    assert len(plant.motor_log) > 0  # it flew (commanded the ESCs) before the port went
