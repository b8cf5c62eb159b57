"""URDF export of the quadrotor with its 2-link arm, and a ``check_urdf``-style validator.

The root link ``body`` is the quadrotor at its centre of mass; load it with a floating
base, e.g. ``pinocchio.buildModelFromUrdf(path, pinocchio.JointModelFreeFlyer())``.
URDF carries no gravity: set ``model.gravity`` to ``-g e_Z`` (the thesis's g = 9.81 m/s^2
is Pinocchio's default).

Mapping to Pinocchio's free-flyer coordinates (``R = R_IB``, ``v_b = R^T [Xd, Yd, Zd]``):

* ``q_pin = [X, Y, Z, qx, qy, qz, qw, theta1, theta2]`` (quaternion of ``R_IB``, w last);
* ``v_pin = [v_b, p, q, r, theta1_dot, theta2_dot]`` (linear velocity in the body frame);
* ``tau_pin = [0, 0, T, tau1, tau2, tau3, tau_j1 - b1 theta1_dot, tau_j2 - b2 theta2_dot]``
  (Pinocchio's ABA ignores the URDF ``damping``: subtract it);
* from ``a_pin = aba(q_pin, v_pin, tau_pin)``: ``[Xdd, Ydd, Zdd] = R (a_pin[:3] + omega_b x
  v_b)``, the other six entries unchanged, gives :func:`quadmanip.dynamics.forward_dynamics`.

Joint zeros are the DH zeros (theta1 = pi/2 hangs the arm straight down), so the URDF's
joint angles are the thesis's.  The payload is the link ``payload`` (frame {2}, link 2's
tip), a point mass of ``payload_mass``; rotor frames ``rotor1``-``rotor4`` and the end
effector ``end_effector`` are massless links on fixed joints.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np

from ..params import SystemParams
from ._tree import BODY, Link, build_tree, fmt, fmt_vec, rpy

#: Relative tolerance of the validator's inertia checks.
_TOL = 1e-9


def _origin(parent: ET.Element, xyz: np.ndarray, R: np.ndarray | None = None) -> None:
    attrs = {"xyz": fmt_vec(xyz)}
    if R is not None:
        attrs["rpy"] = fmt_vec(rpy(R))
    ET.SubElement(parent, "origin", attrs)


def _link(robot: ET.Element, link: Link) -> None:
    el = ET.SubElement(robot, "link", name=link.name)
    inertial = ET.SubElement(el, "inertial")
    _origin(inertial, link.com)
    ET.SubElement(inertial, "mass", value=fmt(link.mass))
    i = link.inertia
    ET.SubElement(inertial, "inertia", ixx=fmt(i[0, 0]), ixy=fmt(i[0, 1]), ixz=fmt(i[0, 2]),
                  iyy=fmt(i[1, 1]), iyz=fmt(i[1, 2]), izz=fmt(i[2, 2]))
    # Visuals for viewers (rviz, viser, Foxglove); no collision geometry.
    if link.rod_axis is not None:
        vis = ET.SubElement(el, "visual")
        centre = np.zeros(3)
        sign = 1.0 if link.rod_axis == 0 else -1.0
        centre[link.rod_axis] = sign * link.length / 2
        R = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]]) if link.rod_axis == 0 \
            else np.eye(3)
        _origin(vis, centre, R)
        geom = ET.SubElement(vis, "geometry")
        ET.SubElement(geom, "cylinder", radius="0.006", length=fmt(link.length))
    elif link.name == BODY:
        vis = ET.SubElement(el, "visual")
        _origin(vis, np.zeros(3))
        geom = ET.SubElement(vis, "geometry")
        ET.SubElement(geom, "box", size="0.1 0.1 0.04")


def export_urdf(params: SystemParams, payload_mass: float = 0.0) -> str:
    """URDF text of the system (see the module docstring for the coordinates).

    Parameters
    ----------
    params : SystemParams
        Parameter records.
    payload_mass : float
        Mass of the ``payload`` link at link 2's tip [kg], >= 0 (Eqs. I22new-rc22new).

    Returns
    -------
    str
        A URDF document; :func:`validate_urdf` finds no problem in it.

    Raises
    ------
    quadmanip.errors.InputError
        If ``payload_mass`` is negative or not finite.
    """
    tree = build_tree(params, payload_mass)
    robot = ET.Element("robot", name=tree.name)
    for link in tree.links:
        _link(robot, link)
        if link.parent is None:
            continue
        if link.joint is None:
            joint = ET.SubElement(robot, "joint", name=f"{link.parent}_to_{link.name}",
                                  type="fixed")
        else:
            j = link.joint
            joint = ET.SubElement(robot, "joint", name=j.name, type="revolute")
        ET.SubElement(joint, "parent", link=link.parent)
        ET.SubElement(joint, "child", link=link.name)
        _origin(joint, link.xyz, link.R)
        if link.joint is not None:
            j = link.joint
            ET.SubElement(joint, "axis", xyz=fmt_vec(np.array(j.axis)))
            ET.SubElement(joint, "limit", lower=fmt(j.lower), upper=fmt(j.upper),
                          effort=fmt(j.effort), velocity=fmt(j.velocity))
            ET.SubElement(joint, "dynamics", damping=fmt(j.damping), friction="0")
    for s in tree.sites:
        ET.SubElement(robot, "link", name=s.name)
        joint = ET.SubElement(robot, "joint", name=f"{s.link}_to_{s.name}", type="fixed")
        ET.SubElement(joint, "parent", link=s.link)
        ET.SubElement(joint, "child", link=s.name)
        _origin(joint, s.xyz)
    ET.indent(robot)
    return ('<?xml version="1.0"?>\n<!-- quadmanip export-model: root link "body" (floating '
            'base at the CoM), joint angles = DH angles, payload mass = link "payload" -->\n'
            + ET.tostring(robot, encoding="unicode") + "\n")


@dataclass(frozen=True)
class UrdfProblem:
    """One problem :func:`validate_urdf` found: the element and what is wrong."""

    where: str
    message: str

    def __str__(self) -> str:
        return f"{self.where}: {self.message}"


def _floats(text: str | None, n: int, default: str) -> np.ndarray:
    vals = [float(x) for x in (text or default).split()]
    if len(vals) != n:
        raise ValueError(f"{text!r}: expected {n} numbers")
    return np.array(vals)


def validate_urdf(text: str) -> list[UrdfProblem]:
    """``check_urdf``-style checks of a URDF document; an empty list means it passed.

    Checks: one ``robot``; unique link and joint names; every joint's parent and child
    exist, each link has at most one parent, one root and no cycle; masses >= 0;
    inertia matrices symmetric positive semi-definite with principal moments obeying the
    triangle inequality (``I1 + I2 >= I3``: a slender rod's ``0, J, J`` passes); joint
    axes of unit length; revolute limits with ``lower <= upper`` and ``effort``,
    ``velocity`` >= 0.
    """
    problems: list[UrdfProblem] = []
    try:
        robot = ET.fromstring(text)
    except ET.ParseError as exc:
        return [UrdfProblem("document", f"not XML: {exc}")]
    if robot.tag != "robot":
        return [UrdfProblem("document", f"root element is <{robot.tag}>, must be <robot>")]
    links = robot.findall("link")
    joints = robot.findall("joint")
    names = [el.get("name") for el in links]
    jnames = [el.get("name") for el in joints]
    for kind, lst in (("link", names), ("joint", jnames)):
        for n in sorted({x for x in lst if lst.count(x) > 1 or x is None}, key=str):
            problems.append(UrdfProblem(f"{kind} {n!r}", "name missing or not unique"))
    for el in links:
        where = f"link {el.get('name')!r}"
        inertial = el.find("inertial")
        if inertial is None:
            continue
        mass_el = inertial.find("mass")
        mass = float(mass_el.get("value", "nan")) if mass_el is not None else math.nan
        if not (mass >= 0 and math.isfinite(mass)):
            problems.append(UrdfProblem(where, f"mass = {mass}: must be finite and >= 0"))
        ie = inertial.find("inertia")
        if ie is None:
            problems.append(UrdfProblem(where, "inertial without <inertia>"))
            continue
        g = {k: float(ie.get(k, "0")) for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")}
        inertia = np.array([[g["ixx"], g["ixy"], g["ixz"]], [g["ixy"], g["iyy"], g["iyz"]],
                            [g["ixz"], g["iyz"], g["izz"]]])
        if not np.all(np.isfinite(inertia)):
            problems.append(UrdfProblem(where, "inertia has non-finite entries"))
            continue
        ev = np.linalg.eigvalsh(inertia)
        scale = max(float(np.max(np.abs(ev))), 1e-300)
        if ev[0] < -_TOL * scale:
            problems.append(UrdfProblem(where, f"inertia eigenvalues {ev.tolist()}: must be >= 0"))
        if ev[0] + ev[1] < ev[2] - _TOL * scale:
            problems.append(UrdfProblem(where, f"principal moments {ev.tolist()} violate the "
                                               "triangle inequality I1 + I2 >= I3"))
    children: dict[str, str] = {}
    name_set = set(names)
    for el in joints:
        where = f"joint {el.get('name')!r}"
        jtype = el.get("type")
        if jtype not in ("revolute", "continuous", "prismatic", "fixed", "floating", "planar"):
            problems.append(UrdfProblem(where, f"type = {jtype!r} is not a URDF joint type"))
        p_el, c_el = el.find("parent"), el.find("child")
        parent = p_el.get("link") if p_el is not None else None
        child = c_el.get("link") if c_el is not None else None
        for role, n in (("parent", parent), ("child", child)):
            if n not in name_set:
                problems.append(UrdfProblem(where, f"{role} link {n!r} does not exist"))
        if child is not None:
            if child in children:
                problems.append(UrdfProblem(where, f"link {child!r} has two parents"))
            children[child] = parent or ""
        axis_el = el.find("axis")
        if jtype in ("revolute", "continuous", "prismatic"):
            axis = _floats(axis_el.get("xyz") if axis_el is not None else None, 3, "1 0 0")
            if abs(float(np.linalg.norm(axis)) - 1.0) > 1e-9:
                problems.append(UrdfProblem(where, f"axis {axis.tolist()} is not of unit length"))
        if jtype in ("revolute", "prismatic"):
            lim = el.find("limit")
            if lim is None:
                problems.append(UrdfProblem(where, f"{jtype} joint without <limit>"))
            else:
                lo, hi = float(lim.get("lower", "0")), float(lim.get("upper", "0"))
                if not lo <= hi:
                    problems.append(UrdfProblem(where, f"limit lower = {lo} > upper = {hi}"))
                for k in ("effort", "velocity"):
                    if not float(lim.get(k, "nan")) >= 0:
                        problems.append(UrdfProblem(where, f"limit {k} = {lim.get(k)!r}: "
                                                           "must be given and >= 0"))
    roots = [n for n in names if n not in children]
    if len(roots) != 1:
        problems.append(UrdfProblem("tree", f"roots {roots}: must be exactly one"))
    for n in names:
        seen = set()
        cur: str | None = n
        while cur in children:
            if cur in seen:
                problems.append(UrdfProblem("tree", f"cycle through link {n!r}"))
                break
            seen.add(cur)
            cur = children[cur]
    return problems
