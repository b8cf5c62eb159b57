"""One neutral description of the system's kinematic tree, written by both exporters.

The URDF (:mod:`.urdf`) and MJCF (:mod:`.mjcf`) writers serialise the same
:class:`ModelTree`, built here once from the parameter records, so the two files
cannot disagree about a mass, a frame or a limit.

Frames (thesis Chapter 4, Table D_H, as in :mod:`quadmanip.kinematics`):

* ``body``: {B} at the quadrotor's centre of mass (x to rotor 1, z up along the thrust);
* ``link0``: welded to {B}, a rod from the CoM down -z_B to joint 1 (Eq. Iii);
* ``link1``: frame {0} rotated by theta1 about z0, i.e. ``A^B_0 Rz(theta1)`` with
  ``A^B_0 = Rz(-pi/2) Tz(-L0) Rx(-pi/2)``; the rod runs along +x from joint 1 to joint 2;
* ``link2``: ``Tx(L1) Rx(pi/2) Rz(theta2)`` in link1 (``A^0_1`` then the joint); the rod runs
  along +x from joint 2 to the tip;
* ``payload``: ``Tx(L2)`` in link2, i.e. frame {2}, the end effector (Eqs. I22new-rc22new:
  the payload is a point mass at link 2's tip).

Every joint's zero is the DH zero, so exported joint angles are the thesis's theta1, theta2.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .._validate import scalar
from ..params import SystemParams

#: Names of the bodies/links, root first.  ``PAYLOAD`` carries the payload mass.
BODY, LINK0, LINK1, LINK2, PAYLOAD = "body", "link0", "link1", "link2", "payload"
#: Joint names: the free-flyer root (MJCF) and the two arm joints.
ROOT_JOINT, JOINT1, JOINT2 = "root", "theta1", "theta2"
#: Rotor frames (thesis numbering: rotor 1 on +x_B, 2 on -y_B, 3 on -x_B, 4 on +y_B).
ROTOR_NAMES: tuple[str, ...] = ("rotor1", "rotor2", "rotor3", "rotor4")
#: End-effector frame name (frame {2}, in the payload body at its origin).
END_EFFECTOR = "end_effector"
#: Rest angles used as MJCF ``ref`` (arm hanging straight down: theta1 = pi/2, theta2 = 0).
REST_ANGLES: tuple[float, float] = (math.pi / 2, 0.0)


def rot_x(a: float) -> np.ndarray:
    """Rotation about x by ``a`` [rad]."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_z(a: float) -> np.ndarray:
    """Rotation about z by ``a`` [rad]."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def clean_rotation(R: np.ndarray) -> np.ndarray:
    # The DH rotations are by multiples of pi/2: snap cos(pi/2) = 6e-17 to exact 0 so the
    # files read as the table does (changes no digit that matters).
    out = R.copy()
    out[np.abs(out) < 1e-15] = 0.0
    return out


@dataclass(frozen=True)
class Joint:
    """A revolute joint about its child frame's z axis."""

    name: str
    lower: float  #: [rad]
    upper: float  #: [rad]
    damping: float  #: viscous friction [N m s/rad] (Eqs. Tm1details-Tm2details)
    effort: float  #: torque limit [N m]
    velocity: float  #: speed limit [rad/s] (informative)
    rest: float  #: angle drawn in the MJCF's body frame (its ``ref``) [rad]
    axis: tuple[float, float, float] = (0.0, 0.0, 1.0)


@dataclass(frozen=True)
class Link:
    """One rigid body: its frame in the parent's (at joint angle 0) and its inertia.

    ``com`` and ``inertia`` (about the CoM, axes of the link frame) are in the link frame.
    """

    name: str
    parent: str | None
    xyz: np.ndarray  #: origin in the parent frame [m]
    R: np.ndarray  #: rotation parent <- link (3, 3)
    mass: float  #: [kg]
    com: np.ndarray  #: [m]
    inertia: np.ndarray  #: (3, 3) [kg m^2]
    joint: Joint | None = None  #: None: welded to the parent (root: free flyer)
    rod_axis: int | None = None  #: index of the axis a slender rod runs along (no inertia)
    length: float = 0.0  #: rod length [m], for drawing


@dataclass(frozen=True)
class Site:
    """A named frame on a link (rotors, end effector)."""

    name: str
    link: str
    xyz: np.ndarray


@dataclass(frozen=True)
class ModelTree:
    """The exported system: links root first, sites, gravity and actuator ranges."""

    name: str
    links: tuple[Link, ...]
    sites: tuple[Site, ...]
    gravity: float  #: [m/s^2] along -Z
    thrust_max: float  #: total thrust at every rotor's pwm_max [N]
    body_torque_max: tuple[float, float, float]  #: reachable |tau_a| of each axis alone [N m]
    rotor_radius: float = field(default=0.0)  #: for drawing [m]


def _rod_inertia(m: float, length: float, axis: int) -> np.ndarray:
    # Eq. (Iii): slender rod, m L^2 / 12 about the two transverse axes, 0 about its own.
    j = m * length * length / 12.0
    inertia = np.diag([j, j, j])
    inertia[axis, axis] = 0.0
    return inertia


def build_tree(params: SystemParams, payload_mass: float = 0.0) -> ModelTree:
    """The kinematic tree of ``params`` with a payload of ``payload_mass`` [kg].

    Raises
    ------
    quadmanip.errors.InputError
        If ``payload_mass`` is negative or not finite.
    """
    mp = scalar("payload_mass", payload_mass, lo=0.0)
    b, a = params.body, params.arm
    zero = np.zeros(3)
    body = Link(BODY, None, zero, np.eye(3), b.m, zero, np.diag([b.Ix, b.Iy, b.Iz]))
    link0 = Link(LINK0, BODY, zero, np.eye(3), a.m0, np.array([0.0, 0.0, -a.L0 / 2]),
                 _rod_inertia(a.m0, a.L0, 2), rod_axis=2, length=a.L0)
    # A^B_0 = Rz(-pi/2) Tz(-L0) Rx(-pi/2): origin (0, 0, -L0), R = Rz(-pi/2) Rx(-pi/2)
    r_b0 = clean_rotation(rot_z(-math.pi / 2) @ rot_x(-math.pi / 2))
    j1 = Joint(JOINT1, a.theta1_min, a.theta1_max, a.b1, a.tau1_max, a.servo_rate_max,
               REST_ANGLES[0])
    link1 = Link(LINK1, LINK0, np.array([0.0, 0.0, -a.L0]), r_b0, a.m1,
                 np.array([a.L1 / 2, 0.0, 0.0]), _rod_inertia(a.m1, a.L1, 0), joint=j1,
                 rod_axis=0, length=a.L1)
    j2 = Joint(JOINT2, a.theta2_min, a.theta2_max, a.b2, a.tau2_max, a.servo_rate_max,
               REST_ANGLES[1])
    link2 = Link(LINK2, LINK1, np.array([a.L1, 0.0, 0.0]), clean_rotation(rot_x(math.pi / 2)), a.m2,
                 np.array([a.L2 / 2, 0.0, 0.0]), _rod_inertia(a.m2, a.L2, 0), joint=j2,
                 rod_axis=0, length=a.L2)
    payload = Link(PAYLOAD, LINK2, np.array([a.L2, 0.0, 0.0]), np.eye(3), mp, zero,
                   np.zeros((3, 3)))
    d = b.d
    rotor_xyz = ((d, 0.0, 0.0), (0.0, -d, 0.0), (-d, 0.0, 0.0), (0.0, d, 0.0))
    sites = tuple(Site(n, BODY, np.array(x)) for n, x in zip(ROTOR_NAMES, rotor_xyz, strict=True))
    sites += (Site(END_EFFECTOR, PAYLOAD, zero),)
    f_max = [r.c * r.pwm_max + r.d for r in params.rotors]
    f_min = [max(0.0, r.c * r.pwm_min + r.d) for r in params.rotors]
    m_max = [r.e * r.pwm_max + r.h for r in params.rotors]
    m_min = [max(0.0, r.e * r.pwm_min + r.h) for r in params.rotors]
    # Eqs. Ta1-Ta3: tau1 = d (F4 - F2), tau2 = d (F1 - F3), tau3 = -M1 + M2 - M3 + M4
    tau1 = d * max(f_max[3] - f_min[1], f_max[1] - f_min[3])
    tau2 = d * max(f_max[0] - f_min[2], f_max[2] - f_min[0])
    tau3 = max(m_max[1] + m_max[3] - m_min[0] - m_min[2], m_max[0] + m_max[2] - m_min[1] - m_min[3])
    return ModelTree(
        name=f"quadmanip_{params.name}",
        links=(body, link0, link1, link2, payload),
        sites=sites,
        gravity=params.environment.g,
        thrust_max=float(sum(f_max)),
        body_torque_max=(tau1, tau2, tau3),
        rotor_radius=0.4 * d,
    )


def fmt(x: float) -> str:
    """A float as the shortest string that reads back to the same double."""
    x = float(x)
    if x == 0.0:
        return "0"
    if x.is_integer() and abs(x) < 1e15:
        return str(int(x))
    return repr(x)


def fmt_vec(v: np.ndarray) -> str:
    """Space-separated :func:`fmt` of a vector."""
    return " ".join(fmt(float(x)) for x in v)


def quat_wxyz(R: np.ndarray) -> np.ndarray:
    """Unit quaternion ``(w, x, y, z)`` of a rotation matrix (Shepperd's method)."""
    m = R
    tr = m[0, 0] + m[1, 1] + m[2, 2]
    if tr > 0:
        s = 2.0 * math.sqrt(1.0 + tr)
        q = [0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s]
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        q = [(m[2, 1] - m[1, 2]) / s, 0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s]
    elif m[1, 1] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        q = [(m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s]
    else:
        s = 2.0 * math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        q = [(m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s]
    qa = np.array(q)
    if qa[0] < 0:
        qa = -qa
    qa /= np.linalg.norm(qa)
    qa[np.abs(qa) < 1e-15] = 0.0
    return qa


def rpy(R: np.ndarray) -> np.ndarray:
    """URDF's fixed-axis roll-pitch-yaw ``(r, p, y)`` with ``R = Rz(y) Ry(p) Rx(r)``."""
    pitch = -math.asin(max(-1.0, min(1.0, R[2, 0])))
    if abs(R[2, 0]) < 1.0 - 1e-12:
        roll = math.atan2(R[2, 1], R[2, 2])
        yaw = math.atan2(R[1, 0], R[0, 0])
    else:
        roll = 0.0
        yaw = math.atan2(-R[0, 1], R[1, 1])
    return np.array([roll, pitch, yaw])
