"""MJCF (MuJoCo) export of the quadrotor with its 2-link arm.

Coordinates (chosen so that MuJoCo's ``qacc`` is :func:`quadmanip.dynamics.forward_dynamics`'
output with no conversion):

* ``qpos = [X, Y, Z, qw, qx, qy, qz, theta1, theta2]``: the free joint ``root`` of body
  ``body`` (the quadrotor's centre of mass), the quaternion of ``R_IB`` (w first), the DH
  joint angles (each hinge's ``ref`` is the rest angle its child body is drawn at, so
  MuJoCo's joint angle is the thesis's angle);
* ``qvel = [Xd, Yd, Zd, p, q, r, theta1_dot, theta2_dot]``: MuJoCo's free joint keeps the
  linear velocity in the world frame and the angular velocity in the body frame, exactly
  :mod:`quadmanip.state`'s ``v``.

Actuators (``motor``, ``gear`` 1, so ``ctrl`` is the force or torque itself and
``ctrl = 0`` means no input): ``thrust`` [N] along +z_B at the centre of mass (Eq.
thrust_sum), ``tau1``, ``tau2``, ``tau3`` [N m] about the body axes (Eqs. Ta1-Ta3),
``tau_j1``, ``tau_j2`` [N m] at the joints (Eqs. Tm1details-Tm2details).  Their
``ctrlrange`` is what each can reach alone (thrust: every rotor at ``pwm_max``; body
torques: the two rotors of that axis at the extremes; joints: the servo limits).

The payload is the body named ``payload`` (frame {2}, link 2's tip), a point mass of
``payload_mass`` (default 0).  Change it after loading with
``model.body("payload").mass[0] = m`` (MuJoCo recomputes the composite inertias on every
step).  Joint friction ``b1``, ``b2`` is the hinges' ``damping``; rotor gyroscopic torques
are not modelled (as in ``forward_dynamics``).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np

from ..params import SystemParams
from ._tree import (
    BODY,
    END_EFFECTOR,
    JOINT1,
    JOINT2,
    ROOT_JOINT,
    Link,
    ModelTree,
    build_tree,
    clean_rotation,
    fmt,
    fmt_vec,
    quat_wxyz,
    rot_z,
)

#: Actuator names in ``ctrl`` order (the layout of :data:`quadmanip.state.U_NAMES`).
ACTUATOR_NAMES: tuple[str, ...] = ("thrust", "tau1", "tau2", "tau3", "tau_j1", "tau_j2")
#: Name of the body carrying the payload mass.
PAYLOAD_BODY = "payload"
#: Site at the centre of mass where the thrust and body torques act.
WRENCH_SITE = "wrench"
#: Inertia about a moving rod's own axis in the MJCF [kg m^2] (0 in the thesis, Eq. Iii).
ROD_AXIAL_INERTIA = 2e-15


def _inertial(parent: ET.Element, link: Link) -> None:
    # MuJoCo refuses a moving body with a zero principal moment (compiler: "mass and
    # inertia of moving bodies must be larger than mjMINVAL"), so a rod gets
    # ROD_AXIAL_INERTIA (twice mjMINVAL) about its own axis; measured: it moves
    # qacc by ~5e-11 relative to max(1, |qacc|) (1e-12 moved it by 2e-8).
    inertia = link.inertia
    if np.any(np.abs(inertia - np.diag(np.diag(inertia))) > 0):
        raise AssertionError(f"{link.name}: inertia must be diagonal in the link frame")
    diag = np.diag(inertia).copy()
    if link.rod_axis is not None and link.joint is not None:
        diag[link.rod_axis] = ROD_AXIAL_INERTIA
    ET.SubElement(parent, "inertial", pos=fmt_vec(link.com), mass=fmt(link.mass),
                  diaginertia=fmt_vec(diag))


def _visual(body: ET.Element, link: Link, tree: ModelTree) -> None:
    # Visual geoms only: no contacts (contype = conaffinity = 0) and no mass (inertial is
    # explicit, inertiafromgeom = false).
    if link.rod_axis is not None:
        tip = np.zeros(3)
        tip[link.rod_axis] = link.length if link.rod_axis == 0 else -link.length
        ET.SubElement(body, "geom", name=f"{link.name}_rod", type="capsule", size="0.006",
                      fromto=f"0 0 0 {fmt_vec(tip)}", rgba="0.85 0.45 0.1 1")
    elif link.name == BODY:
        ET.SubElement(body, "geom", name="body_box", type="box", size="0.05 0.05 0.02",
                      rgba="0.2 0.3 0.8 1")
        d = max(abs(float(s.xyz[0])) + abs(float(s.xyz[1])) for s in tree.sites[:4])
        for s in tree.sites[:4]:
            ET.SubElement(body, "geom", name=f"{s.name}_arm", type="capsule", size="0.005",
                          fromto=f"0 0 0 {fmt_vec(s.xyz)}", rgba="0.3 0.3 0.3 1")
            ET.SubElement(body, "geom", name=f"{s.name}_disc", type="cylinder",
                          size=f"{fmt(tree.rotor_radius)} 0.002", pos=fmt_vec(s.xyz + [0, 0, 0.02]),
                          rgba="0.1 0.1 0.1 0.5")
        del d
    elif link.name == PAYLOAD_BODY:
        ET.SubElement(body, "geom", name="payload_sphere", type="sphere", size="0.012",
                      rgba="0.1 0.7 0.2 1")


def export_mjcf(params: SystemParams, payload_mass: float = 0.0) -> str:
    """MJCF text of the system (see the module docstring for coordinates and names).

    Parameters
    ----------
    params : SystemParams
        Parameter records (masses, inertias, DH lengths, joint limits, friction, rotors).
    payload_mass : float
        Mass of the ``payload`` body at link 2's tip [kg] (Eqs. I22new-rc22new), >= 0.

    Returns
    -------
    str
        An MJCF document that ``mujoco.MjModel.from_xml_string`` loads.

    Raises
    ------
    quadmanip.errors.InputError
        If ``payload_mass`` is negative or not finite.
    """
    tree = build_tree(params, payload_mass)
    root = ET.Element("mujoco", model=tree.name)
    ET.SubElement(root, "compiler", angle="radian", inertiafromgeom="false", autolimits="true",
                  fusestatic="false", boundmass="0", boundinertia="0")
    # The simulator's RK4 step (scenario default 1.8 ms).
    ET.SubElement(root, "option", timestep="0.0018", integrator="RK4",
                  gravity=f"0 0 {fmt(-tree.gravity)}")
    default = ET.SubElement(root, "default")
    ET.SubElement(default, "geom", contype="0", conaffinity="0", group="1")
    world = ET.SubElement(root, "worldbody")
    ET.SubElement(world, "light", pos="0 0 5", dir="0 0 -1", directional="true")
    ET.SubElement(world, "geom", name="floor", type="plane", size="5 5 0.05",
                  rgba="0.8 0.8 0.8 1", group="0")
    elements: dict[str, ET.Element] = {}
    for link in tree.links:
        parent_el = world if link.parent is None else elements[link.parent]
        R = link.R
        rest = 0.0 if link.joint is None else link.joint.rest
        if rest != 0.0:
            R = clean_rotation(R @ rot_z(rest))  # draw the child at its rest angle; ref = rest
        attrs = {"name": link.name}
        if link.parent is None:
            attrs["pos"] = "0 0 1"
        else:
            attrs["pos"] = fmt_vec(link.xyz)
            if not np.allclose(R, np.eye(3), atol=0.0):
                attrs["quat"] = fmt_vec(quat_wxyz(R))
        el = ET.SubElement(parent_el, "body", attrs)
        elements[link.name] = el
        if link.parent is None:
            ET.SubElement(el, "freejoint", name=ROOT_JOINT)
        elif link.joint is not None:
            j = link.joint
            ET.SubElement(el, "joint", name=j.name, type="hinge", axis=fmt_vec(np.array(j.axis)),
                          ref=fmt(j.rest), range=f"{fmt(j.lower)} {fmt(j.upper)}",
                          damping=fmt(j.damping))
        _inertial(el, link)
        _visual(el, link, tree)
    ET.SubElement(elements[BODY], "site", name=WRENCH_SITE, pos="0 0 0", size="0.005")
    for s in tree.sites:
        ET.SubElement(elements[s.link], "site", name=s.name, pos=fmt_vec(s.xyz), size="0.006",
                      rgba="0.9 0.1 0.1 1" if s.name == END_EFFECTOR else "0.5 0.5 0.5 1")
    act = ET.SubElement(root, "actuator")
    t1, t2, t3 = tree.body_torque_max
    ET.SubElement(act, "motor", name=ACTUATOR_NAMES[0], site=WRENCH_SITE, gear="0 0 1 0 0 0",
                  ctrlrange=f"0 {fmt(tree.thrust_max)}")
    for name, gear, lim in zip(ACTUATOR_NAMES[1:4], ("0 0 0 1 0 0", "0 0 0 0 1 0",
                                                      "0 0 0 0 0 1"), (t1, t2, t3), strict=True):
        ET.SubElement(act, "motor", name=name, site=WRENCH_SITE, gear=gear,
                      ctrlrange=f"{fmt(-lim)} {fmt(lim)}")
    for name, joint, link in ((ACTUATOR_NAMES[4], JOINT1, tree.links[2]),
                              (ACTUATOR_NAMES[5], JOINT2, tree.links[3])):
        assert link.joint is not None
        lim = link.joint.effort
        ET.SubElement(act, "motor", name=name, joint=joint, gear="1",
                      ctrlrange=f"{fmt(-lim)} {fmt(lim)}")
    ET.indent(root)
    return ('<?xml version="1.0"?>\n<!-- quadmanip export-model: qpos = [X Y Z qw qx qy qz '
            'theta1 theta2], qvel = [Xd Yd Zd p q r theta1_dot theta2_dot]; payload mass = '
            'body "payload" -->\n' + ET.tostring(root, encoding="unicode") + "\n")
