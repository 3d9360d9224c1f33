"""The URDF and MJCF text of a robot's kinematic description (:mod:`.export`), written with
``xml.etree.ElementTree`` (which escapes names and comments)."""

from __future__ import annotations

import warnings
import xml.etree.ElementTree as ET
from collections.abc import Iterable
from typing import Literal

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from ..errors import InvalidInputError
from .export import DENSITY_KG_M3, ROD_RADIUS_M, Description, Joint, Link, describe
from .robot import Robot
from .stewart import StewartRobot

__all__ = ["EXPORT_FORMATS", "export_robot", "to_mjcf", "to_urdf"]

EXPORT_FORMATS = ("urdf", "mjcf")
"""What :func:`export_robot` writes."""
ACTUATOR_KP_NM_PER_RAD = 20.0
"""Stiffness of the MJCF's position actuators on the cranks, N·m/rad (a servo holding its setpoint)."""
ACTUATOR_KP_N_PER_M = 2.0e4
"""Stiffness of the position actuators on the struts, N/m (a screw drive holding its reading)."""
LOOP_SOLREF = "0.002 1"
LOOP_SOLIMP = "0.99 0.999 0.001"
"""MuJoCo's softness of the loop constraints: the stiffest the 1 ms step allows (time constant 2 ms,
critically damped; impedance 0.99–0.999): under gravity the loops stay closed to about 1 µm."""
JOINT_DAMPING = 0.02
"""Damping of every MJCF joint, N·m·s/rad (N·s/m for the platform's translation): settles the idle
coupler spins and lets the constraint solver come to rest."""


def _numbers(values: Iterable[float]) -> str:
    return " ".join(f"{float(value) + 0.0:.12g}" for value in values)


def _rpy(rotation: NDArray[np.float64]) -> str:
    """URDF's fixed-axis roll, pitch, yaw of a rotation (R = Rz(yaw)·Ry(pitch)·Rx(roll))."""
    with warnings.catch_warnings():  # pitch ±90 deg (a rod along x): SciPy sets roll 0, still exact
        warnings.simplefilter("ignore", UserWarning)
        yaw, pitch, roll = Rotation.from_matrix(rotation).as_euler("ZYX")
    return _numbers((roll, pitch, yaw))


def _quat(rotation: NDArray[np.float64]) -> str:
    """MuJoCo's quaternion ``w x y z``."""
    x, y, z, w = Rotation.from_matrix(rotation).as_quat()
    return _numbers((w, x, y, z))


def _text(root: ET.Element) -> str:
    ET.indent(root, space="  ")
    return '<?xml version="1.0"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


_JOINT_NOTE = {
    "crank": "crank_i: the actuator angle theta_i.",
    "strut": "strut_i: the strut reading q_i (m) between the universal joint strut_i_u1/_u2 and the "
    "spherical joint at platform_joint_i.",
}
"""What the actuated joints' values are, by the first joint's name (the leg kind)."""


def _header(description: Description, what: str) -> str:
    loops = "; ".join(f"{loop.a} = {loop.b}" for loop in description.loops)
    return (
        f" robot '{description.name}' written by parapose robot export ({what}); SI (m, rad). "
        f"{_JOINT_NOTE[description.joints[0].name.split('_')[0]]} "
        "Closed loops (frame origins that coincide): "
        f"{loops}. Conventions: docs/robot-export.md "
    )


# --- URDF ---------------------------------------------------------------------------------------------


def _urdf_visuals(element: ET.Element, link: Link) -> None:
    for start, end in link.segments:
        vector = end - start
        length = float(np.linalg.norm(vector))
        if length <= 0.0:
            continue
        visual = ET.SubElement(element, "visual")
        along = Rotation.align_vectors([vector / length], [[0.0, 0.0, 1.0]])[0].as_matrix()
        ET.SubElement(visual, "origin", xyz=_numbers((start + end) / 2), rpy=_rpy(along))
        geometry = ET.SubElement(visual, "geometry")
        ET.SubElement(geometry, "cylinder", radius=f"{ROD_RADIUS_M:g}", length=f"{length:.12g}")


def _urdf_joint(root: ET.Element, name: str, kind: str, parent: str, child: str) -> ET.Element:
    element = ET.SubElement(root, "joint", name=name, type=kind)
    ET.SubElement(element, "parent", link=parent)
    ET.SubElement(element, "child", link=child)
    return element


def to_urdf(robot: Robot | StewartRobot) -> str:
    """The URDF of ``robot`` (tree joints at ``theta = 0``, the loops stated in a comment)."""
    description = describe(robot, "zero")
    root = ET.Element("robot", name=description.name)
    root.append(ET.Comment(_header(description, "URDF: a tree; the loops are not enforced")))
    for link in description.links:
        _urdf_visuals(ET.SubElement(root, "link", name=link.name), link)
    for joint in description.joints:
        if joint.kind == "spherical":  # three revolute joints x, y, z through two frames
            frames = [joint.parent, f"{joint.child}_x_link", f"{joint.child}_y_link", joint.child]
            for index, axis in enumerate("xyz"):
                if index < 2:
                    ET.SubElement(root, "link", name=frames[index + 1])
                element = _urdf_joint(
                    root, f"{joint.child}_{axis}", "continuous", frames[index], frames[index + 1]
                )
                ET.SubElement(
                    element, "origin", xyz=_numbers(joint.origin if index == 0 else np.zeros(3)), rpy="0 0 0"
                )
                ET.SubElement(element, "axis", xyz=_numbers(np.eye(3)[index]))
            continue
        kind = {"revolute": "revolute", "prismatic": "prismatic", "free": "floating", "fixed": "fixed"}[
            joint.kind
        ]
        element = _urdf_joint(root, joint.name, kind, joint.parent, joint.child)
        ET.SubElement(element, "origin", xyz=_numbers(joint.origin), rpy=_rpy(joint.rotation))
        if joint.kind in ("revolute", "prismatic"):
            ET.SubElement(element, "axis", xyz=_numbers(joint.axis))
            low, high = joint.limits or (-np.pi, np.pi)
            # effort and velocity are not in a robot file: 0 says "not given"
            ET.SubElement(
                element, "limit", lower=f"{low:.12g}", upper=f"{high:.12g}", effort="0", velocity="0"
            )
    return _text(root)


# --- MJCF ---------------------------------------------------------------------------------------------


def _mjcf_body(parent: ET.Element, description: Description, joint: Joint, links: dict[str, Link]) -> None:
    """The body of ``joint.child`` inside ``parent``, with its joint, rods, sites and children."""
    body = ET.SubElement(
        parent, "body", name=joint.child, pos=_numbers(joint.origin), quat=_quat(joint.rotation)
    )
    if joint.kind in ("revolute", "prismatic"):
        low, high = joint.limits or (-np.pi, np.pi)
        ET.SubElement(
            body,
            "joint",
            name=joint.name,
            type="hinge" if joint.kind == "revolute" else "slide",
            axis=_numbers(joint.axis),
            ref=f"{joint.build_value:.12g}",
            range=f"{low:.12g} {high:.12g}",
        )
    elif joint.kind == "spherical":
        ET.SubElement(body, "joint", name=joint.name, type="ball")
    elif joint.kind == "free":
        ET.SubElement(body, "joint", name=joint.name, type="free")
    _mjcf_contents(body, description, links[joint.child], links)


def _mjcf_contents(body: ET.Element, description: Description, link: Link, links: dict[str, Link]) -> None:
    for start, end in link.segments:
        number = len(body.findall("geom")) + 1
        ET.SubElement(body, "geom", name=f"{link.name}_{number}", fromto=_numbers([*start, *end]))
    for child in (j for j in description.joints if j.parent == link.name):
        if child.kind == "fixed":
            ET.SubElement(
                body, "site", name=child.child, pos=_numbers(child.origin), quat=_quat(child.rotation)
            )
        else:
            _mjcf_body(body, description, child, links)


def to_mjcf(robot: Robot | StewartRobot) -> str:
    """The MJCF of ``robot``: built at home, the loops closed by equality ``connect`` constraints, a
    position actuator per crank (``ctrl`` = theta, rad) or per strut (``ctrl`` = q, m)."""
    description = describe(robot, "home")
    links = {link.name: link for link in description.links}
    root = ET.Element("mujoco", model=description.name)
    root.append(ET.Comment(_header(description, "MJCF: the loops closed by equality constraints")))
    ET.SubElement(root, "compiler", angle="radian", autolimits="true")
    ET.SubElement(root, "option", timestep="0.001", integrator="implicitfast")
    default = ET.SubElement(root, "default")
    ET.SubElement(
        default,
        "geom",
        type="capsule",
        size=f"{ROD_RADIUS_M:g}",
        density=f"{DENSITY_KG_M3:g}",
        contype="0",
        conaffinity="0",
    )
    ET.SubElement(default, "joint", damping=f"{JOINT_DAMPING:g}")
    world = ET.SubElement(root, "worldbody")  # the base: the world body (a free joint is top level)
    _mjcf_contents(world, description, links["base"], links)
    equality = ET.SubElement(root, "equality")
    for number, loop in enumerate(description.loops, 1):
        coupler = next(j for j in description.joints if j.child == loop.a)
        ET.SubElement(
            equality,
            "connect",
            name=f"loop_{number}",
            body1=coupler.parent,
            body2="platform",
            anchor=_numbers(coupler.origin),
            solref=LOOP_SOLREF,
            solimp=LOOP_SOLIMP,
        )
    actuators = ET.SubElement(root, "actuator")
    for joint in description.joints:
        if joint.actuated:
            low, high = joint.limits or (-np.pi, np.pi)
            ET.SubElement(
                actuators,
                "position",
                name=joint.name,
                joint=joint.name,
                kp=f"{ACTUATOR_KP_N_PER_M if joint.kind == 'prismatic' else ACTUATOR_KP_NM_PER_RAD:g}",
                ctrlrange=f"{low:.12g} {high:.12g}",
            )
    return _text(root)


def export_robot(robot: Robot | StewartRobot, format: Literal["urdf", "mjcf"]) -> str:
    """``robot`` as URDF or MJCF text (docs/robot-export.md)."""
    if format == "urdf":
        return to_urdf(robot)
    if format == "mjcf":
        return to_mjcf(robot)
    raise InvalidInputError(
        f"export format {format!r}: give one of {', '.join(EXPORT_FORMATS)}", code="bad_format"
    )
