"""A robot as a description other tools read: URDF (ROS, RViz, Foxglove) and MJCF (MuJoCo), for
``parapose robot export ROBOT --format urdf|mjcf`` (docs/robot-export.md).

Both are written from one kinematic description (:func:`describe`): links built at a stated joint
configuration, the tree joints, and the loop closures a tree cannot hold. Each leg kind adds its
chain in :func:`_leg_chains`: the 6-RSS crank and coupler (:func:`_rss_chains`), or the 6-UPS strut
(:func:`_ups_chains`: a universal joint at ``B_i`` as two revolute joints ``strut_i_u1``,
``strut_i_u2`` about axes across the home strut direction, the prismatic ``strut_i`` whose value
**is** the strut reading ``q_i``, m, and the spherical joint at ``A_i`` as the loop closure). Frames
are SI (m, rad); the base frame is the robot's, the platform frame is the pose's.

The conventions (the same in both formats):

- ``crank_i`` is a revolute joint at ``B_i`` about ``u_i`` whose value **is** the actuator angle
  ``theta_i`` (URDF: zero at ``theta = 0``; MJCF: ``ref`` = the home angle, so ``qpos`` is
  ``theta`` too);
- the coupler's spherical joint at the crank tip ``T_i`` is, in URDF, three revolute joints
  ``coupler_i_x``, ``_y``, ``_z`` (intrinsic x-y-z, zero at the home configuration) and in MJCF one
  ball joint;
- the platform hangs from the base on a 6-DOF joint (URDF ``floating`` at the identity, so its value
  is the Parapose pose; MJCF a free joint built at the home pose);
- each loop closes where the frame ``coupler_i_end`` (the coupler's far end) meets the frame
  ``platform_joint_i`` (``a_i`` on the platform): URDF states it in a comment (URDF has no closed
  chains); MJCF enforces it with an equality ``connect`` constraint.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from .robot import Robot
from .stewart import StewartRobot

__all__ = ["Description", "Joint", "Link", "Loop", "describe", "pose_rotation", "urdf_joint_positions"]

ROD_RADIUS_M = 0.004
"""Radius of the drawn cranks, couplers and platform edges, m (a drawing and a nominal inertia)."""
DENSITY_KG_M3 = 2700.0
"""Nominal density of every part (aluminium), kg/m³: a robot file has no masses."""


@dataclass(frozen=True)
class Link:
    """A rigid body: ``segments`` (start, end) in its own frame, m, drawn as rods of
    :data:`ROD_RADIUS_M`; no segments for a frame only (a marker, a massless joint link)."""

    name: str
    segments: tuple[tuple[NDArray[np.float64], NDArray[np.float64]], ...] = ()


@dataclass(frozen=True)
class Joint:
    """A tree joint from ``parent`` to ``child``: the child's frame at ``origin`` (m) with
    ``rotation`` (3×3) in the parent's frame when the joint is at ``build_value``; ``axis`` in the
    child's frame; ``limits`` (rad or m) for a revolute or prismatic joint."""

    name: str
    kind: Literal["revolute", "spherical", "prismatic", "free", "fixed"]
    parent: str
    child: str
    origin: NDArray[np.float64]
    rotation: NDArray[np.float64] = field(default_factory=lambda: np.eye(3))
    axis: NDArray[np.float64] = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))
    limits: tuple[float, float] | None = None
    build_value: float = 0.0
    actuated: bool = False


@dataclass(frozen=True)
class Loop:
    """A closure a tree cannot hold: the origin of frame ``a`` coincides with the origin of frame ``b``."""

    a: str
    b: str


@dataclass(frozen=True)
class Description:
    """Links, tree joints (parents before children) and loop closures of one robot, built at
    the actuator angles ``build_angles_rad`` (6,) and the platform at ``build_pose`` (6,)."""

    name: str
    links: tuple[Link, ...]
    joints: tuple[Joint, ...]
    loops: tuple[Loop, ...]
    build_angles_rad: NDArray[np.float64]
    build_pose: NDArray[np.float64]


def pose_rotation(pose: ArrayLike) -> NDArray[np.float64]:
    """``R = Rz(gamma)·Ry(beta)·Rx(alpha)`` of a pose (6,) (docs/design.md §2), 3×3."""
    alpha, beta, gamma = np.asarray(pose, dtype=np.float64)[3:6]
    return np.asarray(Rotation.from_euler("ZYX", [gamma, beta, alpha]).as_matrix())


def _axis_rotation(axis: NDArray[np.float64], angle_rad: float) -> NDArray[np.float64]:
    return np.asarray(Rotation.from_rotvec(axis * angle_rad).as_matrix())


def _rss_chains(robot: Robot, build: Literal["zero", "home"]) -> tuple[list[Link], list[Joint], list[Loop]]:
    """The 6-RSS legs: crank (revolute at ``B_i``), coupler (spherical at ``T_i``), closed at ``A_i``.

    ``build`` ``"zero"``: each crank built at ``theta = 0`` (URDF: joint value = theta); ``"home"``: at
    the home angle (MJCF, with ``ref``). The coupler frame is base-aligned when its crank is at the
    build angle and the spherical joint at zero; it points at ``A_i`` with the crank at home.
    """
    home = robot.home
    home_angles = np.asarray(robot.ik(home), dtype=np.float64)
    build_angles = np.zeros(6) if build == "zero" else home_angles
    tips = robot.crank_tips(build_angles)
    home_tips, home_points = robot.crank_tips(home_angles), robot.platform_points(home)
    links: list[Link] = []
    joints: list[Joint] = []
    loops: list[Loop] = []
    for leg in range(6):
        number = leg + 1
        axis, base = robot.crank_axes[leg], robot.base_joints[leg]
        post = robot.crank_offsets[leg] * axis
        crank, coupler, end = f"crank_{number}", f"coupler_{number}", f"coupler_{number}_end"
        low, high = (float(value) for value in robot.joint_limits[leg])
        links.append(Link(crank, ((np.zeros(3), post), (post, tips[leg] - base))))
        joints.append(
            Joint(
                crank,
                "revolute",
                "base",
                crank,
                base.copy(),
                axis=axis.copy(),
                limits=(low, high),
                build_value=float(build_angles[leg]),
                actuated=True,
            )
        )
        # The coupler at home, seen from a crank frame turned back to the build angle.
        back = _axis_rotation(axis, float(build_angles[leg] - home_angles[leg]))
        direction = back @ (home_points[leg] - home_tips[leg])
        links.append(Link(coupler, ((np.zeros(3), direction),)))
        joints.append(Joint(coupler, "spherical", crank, coupler, tips[leg] - base))
        links.append(Link(end))
        joints.append(Joint(end, "fixed", coupler, end, direction))
        loops.append(Loop(end, f"platform_joint_{number}"))
    return links, joints, loops


def _strut_frame(robot: StewartRobot, leg: int) -> NDArray[np.float64]:
    """The universal joint's frame of ``leg`` (3×3, columns ``u1, u2, n``): ``n`` the strut direction at
    home, ``u1`` across it (horizontal when the strut is not vertical), ``u2 = n × u1``."""
    home_point = robot.platform_points(robot.home)[leg]
    direction = home_point - robot.base_joints[leg]
    direction = direction / np.linalg.norm(direction)
    across = np.cross([0.0, 0.0, 1.0], direction)
    if np.linalg.norm(across) < 1e-9:
        across = np.array([1.0, 0.0, 0.0])
    across = across / np.linalg.norm(across)
    return np.column_stack([across, np.cross(direction, across), direction])


def _ups_chains(
    robot: StewartRobot, build: Literal["zero", "home"]
) -> tuple[list[Link], list[Joint], list[Loop]]:
    """The 6-UPS legs: universal at ``B_i`` (``strut_i_u1`` about ``u1``, then ``strut_i_u2`` about
    ``u2``, both zero along the home strut), the prismatic ``strut_i`` along the strut (value = the
    reading ``q_i = |A_i - B_i| + o_i``), closed at ``A_i`` (the spherical joint).

    ``build`` ``"zero"``: the strut at ``q = 0`` (URDF: joint value = reading); ``"home"``: at the home
    reading (MJCF, with ``ref``).
    """
    home_struts = np.asarray(robot.ik(robot.home), dtype=np.float64)
    links: list[Link] = []
    joints: list[Joint] = []
    loops: list[Loop] = []
    for leg in range(6):
        number = leg + 1
        strut, cross, rod = f"strut_{number}", f"strut_{number}_cross", f"strut_{number}_rod"
        offset = float(robot.strut_offsets[leg])
        build_value = 0.0 if build == "zero" else float(home_struts[leg])
        sleeve = 0.5 * float(robot.strokes[leg, 0] - offset)  # the outer tube: half the shortest strut
        links.append(Link(f"{strut}_base", ((np.zeros(3), np.array([0.0, 0.0, sleeve])),)))
        joints.append(
            Joint(
                f"{strut}_u1",
                "revolute",
                "base",
                f"{strut}_base",
                robot.base_joints[leg].copy(),
                _strut_frame(robot, leg),
                axis=np.array([1.0, 0.0, 0.0]),
                limits=(-float(robot.cone_limits[leg, 0]), float(robot.cone_limits[leg, 0])),
            )
        )
        links.append(Link(cross, ((np.zeros(3), np.array([0.0, 0.0, sleeve])),)))
        joints.append(
            Joint(
                f"{strut}_u2",
                "revolute",
                f"{strut}_base",
                cross,
                np.zeros(3),
                axis=np.array([0.0, 1.0, 0.0]),
                limits=(-float(robot.cone_limits[leg, 0]), float(robot.cone_limits[leg, 0])),
            )
        )
        links.append(Link(rod, ((np.array([0.0, 0.0, -sleeve]), np.zeros(3)),)))
        joints.append(
            Joint(
                strut,
                "prismatic",
                cross,
                rod,
                np.array([0.0, 0.0, build_value - offset]),
                axis=np.array([0.0, 0.0, 1.0]),
                limits=(float(robot.strokes[leg, 0]), float(robot.strokes[leg, 1])),
                build_value=build_value,
                actuated=True,
            )
        )
        links.append(Link(f"{strut}_end"))
        joints.append(Joint(f"{strut}_end", "fixed", rod, f"{strut}_end", np.zeros(3)))
        loops.append(Loop(f"{strut}_end", f"platform_joint_{number}"))
    return links, joints, loops


def _leg_chains(
    robot: Robot | StewartRobot, build: Literal["zero", "home"]
) -> tuple[list[Link], list[Joint], list[Loop]]:
    """The legs of ``robot``'s kind: cranks and couplers, or struts."""
    return _ups_chains(robot, build) if isinstance(robot, StewartRobot) else _rss_chains(robot, build)


def _outline(name: str, corners: NDArray[np.float64]) -> Link:
    """The link drawn as the polygon through ``corners`` in leg order, without the zero-length edges
    of joints that coincide (a 3-6 hexapod's base pairs)."""
    edges = ((corners[leg], corners[(leg + 1) % 6]) for leg in range(6))
    return Link(name, tuple((start, end) for start, end in edges if np.linalg.norm(end - start) > 0.0))


def describe(robot: Robot | StewartRobot, build: Literal["zero", "home"]) -> Description:
    """The kinematic description of ``robot`` (either kind): base, legs (built per ``build``, see
    :func:`_rss_chains`, :func:`_ups_chains`), the platform (built at the identity for ``"zero"``, at
    home for ``"home"``) with a frame ``platform_joint_i`` at each ``a_i``, and the tool frame when
    the robot has one."""
    links, joints, loops = _leg_chains(robot, build)
    points = robot.platform_joints
    base, platform = _outline("base", robot.base_joints), _outline("platform", points)
    pose = np.zeros(6) if build == "zero" else robot.home.copy()
    tree = [
        Joint("platform", "free", "base", "platform", pose[:3].copy(), pose_rotation(pose)),
        *(
            Joint(
                f"platform_joint_{leg + 1}",
                "fixed",
                "platform",
                f"platform_joint_{leg + 1}",
                points[leg].copy(),
            )
            for leg in range(6)
        ),
    ]
    markers = [Link(f"platform_joint_{leg + 1}") for leg in range(6)]
    if robot.tool is not None:
        tree.append(
            Joint("tool", "fixed", "platform", "tool", robot.tool[:3].copy(), pose_rotation(robot.tool))
        )
        markers.append(Link("tool"))
    angles = np.zeros(6) if build == "zero" else np.asarray(robot.ik(robot.home), dtype=np.float64)
    return Description(
        robot.name, (base, *links, platform, *markers), (*joints, *tree), tuple(loops), angles, pose
    )


def _ups_joint_positions(robot: StewartRobot, pose: NDArray[np.float64]) -> dict[str, float]:
    struts = np.asarray(robot.ik(pose), dtype=np.float64)
    points = robot.platform_points(pose)
    values: dict[str, float] = {}
    for leg in range(6):
        # In the frame (u1, u2, n): Rx(t1) Ry(t2) z = (sin t2, -sin t1 cos t2, cos t1 cos t2).
        local = _strut_frame(robot, leg).T @ (points[leg] - robot.base_joints[leg])
        x, y, z = local / np.linalg.norm(local)
        values[f"strut_{leg + 1}_u1"] = math.atan2(-y, z)
        values[f"strut_{leg + 1}_u2"] = math.asin(max(-1.0, min(1.0, float(x))))
        values[f"strut_{leg + 1}"] = float(struts[leg])
    return values


def urdf_joint_positions(robot: Robot | StewartRobot, pose: ArrayLike) -> dict[str, float]:
    """The URDF's tree joint values that put ``robot`` at ``pose`` (6,) (m, rad): ``crank_i`` = theta_i
    (IK), the couplers' ``coupler_i_x/_y/_z`` (rad) so that each ``coupler_i_end`` lands on ``A_i``,
    the coupler turned by the shortest rotation (no spin about its own axis). The platform's floating
    joint takes ``pose`` itself. A 6-UPS robot: ``strut_i`` = q_i (IK), ``strut_i_u1``, ``_u2`` (rad)
    pointing the strut at ``A_i``. Raises what ``ik`` raises for an unreachable pose."""
    target = np.asarray(pose, dtype=np.float64)
    if isinstance(robot, StewartRobot):
        return _ups_joint_positions(robot, target)
    theta = np.asarray(robot.ik(target), dtype=np.float64)
    description = describe(robot, "zero")
    rest = {
        link.name: link.segments[0][1]
        for link in description.links
        if link.name.startswith("coupler_") and link.segments
    }
    tips, points = robot.crank_tips(theta), robot.platform_points(target)
    values: dict[str, float] = {}
    for leg in range(6):
        number = leg + 1
        values[f"crank_{number}"] = float(theta[leg])
        crank = _axis_rotation(robot.crank_axes[leg], float(theta[leg]))
        wanted = crank.T @ (points[leg] - tips[leg])
        start = rest[f"coupler_{number}"]
        turn = _shortest_rotation(start, wanted)
        x, y, z = Rotation.from_matrix(turn).as_euler("XYZ")  # URDF: x, then y, then z
        values.update(
            {
                f"coupler_{number}_x": float(x),
                f"coupler_{number}_y": float(y),
                f"coupler_{number}_z": float(z),
            }
        )
    return values


def _shortest_rotation(start: NDArray[np.float64], end: NDArray[np.float64]) -> NDArray[np.float64]:
    """The rotation (3×3) by the smallest angle that turns the direction of ``start`` into ``end``'s."""
    a, b = start / np.linalg.norm(start), end / np.linalg.norm(end)
    cross = np.cross(a, b)
    sine, cosine = float(np.linalg.norm(cross)), float(np.dot(a, b))
    if sine < 1e-15:
        return np.eye(3)  # the couplers never fold back onto themselves (a closure would fail first)
    return _axis_rotation(cross / sine, math.atan2(sine, cosine))
