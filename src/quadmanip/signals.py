"""Every signal passed between the loop's stages, declared once (the role PX4's ``msg/``
definitions play).

Each flat float64 signal is a :class:`Layout`: an ordered list of ``(field, size)``
whose offsets are chained from the sizes by :func:`chain` -- never typed by hand,
so two fields cannot overlap (``tests/test_signals.py`` checks every layout here).
The module-level ``<PREFIX>_<FIELD>`` integers are what the compiled kernels index
with (numba reads module globals as compile-time constants); ``<PREFIX>_SIZE`` is
the signal's length.  Prefixes are unique across the package:

=========  ===============================  ==========================================
prefix     signal                           written by -> read by
=========  ===============================  ==========================================
``M_``     measurement ``meas``             measurement stage -> controller
``REF_``   reference ``ref``                reference stage -> controller, log
``RV_``    reference variables (in blocks)  (offsets inside ``REF_POS/VEL/ACC``)
``RA_``    attitude axes (in ``REF_ATT*``)  (offsets inside the attitude blocks)
``C_``     command ``cmd``                  controller -> allocation, log
``A_``     actuation ``act``                allocation -> dynamics, log
``LM_``    loop memory ``mem``              carried between samples and chunks
``STATUS`` loop status codes + texts        guard -> driver
``G_``     guard limits ``guard``           driver -> guard
=========  ===============================  ==========================================

The state ``x = [q, v]`` is :mod:`quadmanip.state` (``I*`` offsets, ``NX``); the
parameter vector :mod:`quadmanip.params.layout` (``P_*``); the log's columns
:mod:`quadmanip.sim.columns` (``L_*``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from .params.layout import N_ROTORS
from .state import IPSI, ITH1, ITH2, IX, IY, IZ, NQ, NU, NV, NX

__all__ = [
    "ACTUATION",
    "COMMAND",
    "GUARD",
    "LAYOUTS",
    "LOOP_MEMORY",
    "Layout",
    "MEASUREMENT",
    "REFERENCE",
    "REF_NAMES",
    "REF_Q_INDEX",
    "STATUS_TEXT",
    "chain",
]


@dataclass(frozen=True)
class Layout:
    """An ordered flat layout: field names, their offsets and sizes.

    Attributes
    ----------
    name : str
        The signal's name (for messages).
    fields : tuple of str
    offsets, sizes : tuple of int
    size : int
        Total length (the last offset plus its size).
    """

    name: str
    fields: tuple[str, ...]
    offsets: tuple[int, ...]
    sizes: tuple[int, ...]
    size: int

    def offset(self, field: str) -> int:
        """Offset of ``field``; ``KeyError`` naming the fields otherwise."""
        try:
            return self.offsets[self.fields.index(field)]
        except ValueError:
            raise KeyError(f"{self.name} has no field {field!r}; fields: "
                           f"{', '.join(self.fields)}") from None

    def width(self, field: str) -> int:
        """Size of ``field``."""
        return self.sizes[self.fields.index(field)]

    def slice(self, field: str) -> slice:
        """``slice(offset, offset + size)`` of ``field``."""
        o = self.offset(field)
        return slice(o, o + self.width(field))


def chain(name: str, fields: Sequence[tuple[str, int]]) -> Layout:
    """The :class:`Layout` whose offsets follow each other in the order given.

    >>> lay = chain("demo", [("q", 8), ("v", 8), ("omega", 4)])
    >>> lay.offset("omega"), lay.size
    (16, 20)
    """
    names, offs, sizes = [], [], []
    o = 0
    for f, n in fields:
        if f in names:
            raise ValueError(f"{name}: field {f!r} declared twice")
        if n < 0:
            raise ValueError(f"{name}: field {f!r} has negative size {n}")
        names.append(f)
        offs.append(o)
        sizes.append(int(n))
        o += int(n)
    return Layout(name, tuple(names), tuple(offs), tuple(sizes), o)


def enum(name: str, fields: Sequence[str]) -> Layout:
    """A layout of unit-size fields (an enumeration: offset = index)."""
    return chain(name, [(f, 1) for f in fields])


# ---------------------------------------------------------------- measurement
#: What the controller is given: the state (estimate or truth, layout of
#: :mod:`quadmanip.state`) and the rotor speeds at the last command [rad/s]
#: (the gyroscopic terms of Eqs. FBL_Ta1-FBL_Ta2).
MEASUREMENT = chain("measurement", [("q", NQ), ("v", NV), ("omega", N_ROTORS)])
M_Q = MEASUREMENT.offset("q")
M_V = MEASUREMENT.offset("v")
M_OMEGA = MEASUREMENT.offset("omega")
M_SIZE = MEASUREMENT.size

# ---------------------------------------------------------------- reference
#: The reference variables of the mission (Chapter 5): end-effector targets through
#: inverse kinematics to ``X, Y, Z, psi, theta1, theta2``.
REF_VARIABLES = enum("reference variables", ("X", "Y", "Z", "psi", "theta1", "theta2"))
RV_X = REF_VARIABLES.offset("X")
RV_Y = REF_VARIABLES.offset("Y")
RV_Z = REF_VARIABLES.offset("Z")
RV_PSI = REF_VARIABLES.offset("psi")
RV_TH1 = REF_VARIABLES.offset("theta1")
RV_TH2 = REF_VARIABLES.offset("theta2")
NRV = REF_VARIABLES.size
#: Names of the reference variables, in order.
REF_NAMES: tuple[str, ...] = REF_VARIABLES.fields
#: Their indices in the configuration ``q``.
REF_Q_INDEX: tuple[int, ...] = (IX, IY, IZ, IPSI, ITH1, ITH2)
#: The attitude axes of the rigs' reference (Chapter 3): roll, pitch, yaw.
REF_AXES = enum("attitude axes", ("phi", "theta", "psi"))
RA_PHI = REF_AXES.offset("phi")
RA_THETA = REF_AXES.offset("theta")
RA_PSI = REF_AXES.offset("psi")
NRA = REF_AXES.size
#: The reference vector: positions, velocities and accelerations of the mission's
#: variables, then desired attitude angles, rates and accelerations (the rigs'
#: setpoints; zero on a mission, where the controller derives ``phi_d, theta_d``).
REFERENCE = chain("reference", [("pos", NRV), ("vel", NRV), ("acc", NRV),
                                ("att", NRA), ("att_vel", NRA), ("att_acc", NRA)])
REF_POS = REFERENCE.offset("pos")
REF_VEL = REFERENCE.offset("vel")
REF_ACC = REFERENCE.offset("acc")
REF_ATT = REFERENCE.offset("att")
REF_ATT_VEL = REFERENCE.offset("att_vel")
REF_ATT_ACC = REFERENCE.offset("att_acc")
REF_SIZE = REFERENCE.size

# ---------------------------------------------------------------- command
#: The controller's output: the input ``u`` (layout ``quadmanip.state.U*``: thrust,
#: body torques, joint torques) and the desired roll and pitch it derived (logged).
COMMAND = chain("command", [("u", NU), ("phi_d", 1), ("theta_d", 1)])
C_U = COMMAND.offset("u")
C_PHI_D = COMMAND.offset("phi_d")
C_THETA_D = COMMAND.offset("theta_d")
C_SIZE = COMMAND.size
#: Names of the command's entries (a diverged run's message names the bad one).
C_NAMES: tuple[str, ...] = ("T", "tau1", "tau2", "tau3", "tau_j1", "tau_j2", "phi_d", "theta_d")

# ---------------------------------------------------------------- actuation
#: The allocation stage's output: PWM per rotor [us], the applied input ``u`` (layout
#: ``quadmanip.state.U*``: the rotors' wrench, then the servo-limited joint torques;
#: the dynamics integrate it held over the period) and the saturation flags.
ACTUATION = chain("actuation", [("pwm", N_ROTORS), ("u", NU), ("sat_rotor", 1), ("sat_servo", 1)])
A_PWM = ACTUATION.offset("pwm")
A_U = ACTUATION.offset("u")
A_SAT_ROTOR = ACTUATION.offset("sat_rotor")
A_SAT_SERVO = ACTUATION.offset("sat_servo")
A_SIZE = ACTUATION.size

# ---------------------------------------------------------------- loop memory
#: What the loop carries from one sample (and one chunk) to the next besides the
#: plant's state and the controller's memory: the payload mass [kg] and the index of
#: the next payload event, the actuation held over the last period (the
#: accelerometer's reading at ``t`` is under it), the rotor speeds [rad/s] and their
#: ``Omega_bar``.  Then the loop's scratch, rewritten every sample: the measurement,
#: reference and command of the sample, the state derivative and the next state (here
#: so that the loop allocates nothing and runs without numba's reference counting:
#: ``quadmanip.sim._loop``).
LOOP_MEMORY = chain("loop memory", [("payload", 1), ("next_event", 1), ("act", A_SIZE),
                                    ("omega", N_ROTORS), ("omega_bar", 1),
                                    ("meas", M_SIZE), ("ref", REF_SIZE), ("cmd", C_SIZE),
                                    ("xdot", NX), ("xn", NX)])
LM_PAYLOAD = LOOP_MEMORY.offset("payload")
LM_NEXT_EVENT = LOOP_MEMORY.offset("next_event")
LM_ACT = LOOP_MEMORY.offset("act")
LM_U = LM_ACT + A_U
LM_OMEGA = LOOP_MEMORY.offset("omega")
LM_OMEGA_BAR = LOOP_MEMORY.offset("omega_bar")
LM_MEAS = LOOP_MEMORY.offset("meas")
LM_REF = LOOP_MEMORY.offset("ref")
LM_CMD = LOOP_MEMORY.offset("cmd")
LM_XDOT = LOOP_MEMORY.offset("xdot")
LM_XN = LOOP_MEMORY.offset("xn")
LM_SIZE = LOOP_MEMORY.size

# ---------------------------------------------------------------- status codes
#: Status codes the loop returns, and the text a diverged run's message gives.
STATUS = enum("status", ("ok", "nonfinite", "tilt", "position", "speed", "rate", "command"))
STATUS_OK = STATUS.offset("ok")
STATUS_NONFINITE = STATUS.offset("nonfinite")
STATUS_TILT = STATUS.offset("tilt")
STATUS_POSITION = STATUS.offset("position")
STATUS_SPEED = STATUS.offset("speed")
STATUS_RATE = STATUS.offset("rate")
STATUS_COMMAND = STATUS.offset("command")
STATUS_TEXT: dict[int, str] = {
    STATUS_OK: "completed",
    STATUS_NONFINITE: "state is not finite",
    STATUS_TILT: "attitude beyond the guard |phi|, |theta| <= max_tilt",
    STATUS_POSITION: "position beyond the guard max_position",
    STATUS_SPEED: "speed beyond the guard max_speed",
    STATUS_RATE: "rate beyond the guard max_rate",
    STATUS_COMMAND: "controller output is not finite",
}

# ---------------------------------------------------------------- guard limits
#: The guard's limits (``[sim]`` max_tilt [rad], max_position [m], max_speed [m/s],
#: max_rate [rad/s]).
GUARD = enum("guard", ("tilt", "position", "speed", "rate"))
G_TILT = GUARD.offset("tilt")
G_POS = GUARD.offset("position")
G_SPEED = GUARD.offset("speed")
G_RATE = GUARD.offset("rate")
G_SIZE = GUARD.size

#: Every layout declared here (the overlap test walks them).
LAYOUTS: tuple[Layout, ...] = (MEASUREMENT, REF_VARIABLES, REF_AXES, REFERENCE, COMMAND,
                               ACTUATION, LOOP_MEMORY, STATUS, GUARD)
