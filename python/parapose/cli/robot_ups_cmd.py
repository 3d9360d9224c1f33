"""``parapose robot show`` of a 6-UPS robot (``kind = "ups"``): its struts and their state at a pose.

:mod:`.robot_cmd` hands a 6-UPS preset or file here; lengths are mm, angles degrees, joint values
the strut readings in mm.
"""

from __future__ import annotations

import textwrap
from typing import Any

import numpy as np
from numpy.typing import NDArray

from parapose.errors import RobotConfigError, UnreachablePoseError
from parapose.robot.results import UPS_LEG_STATUS_NAMES
from parapose.robot.stewart import StewartRobot
from parapose.robot.ups_file import ups_preset_names

from .common import Report, format_table, pose_json, pose_text

__all__ = ["load_stewart_robot", "show_stewart"]


def load_stewart_robot(name_or_path: str, refusal: RobotConfigError | None = None) -> StewartRobot | None:
    """The 6-UPS robot of a CLI argument: a 6-UPS preset name, or a file that the 6-RSS reader
    refused as ``wrong_kind`` (``refusal``); None when it is neither."""
    if name_or_path in ups_preset_names():
        return StewartRobot.preset(name_or_path)
    if refusal is not None and refusal.code == "wrong_kind":
        return StewartRobot.from_toml(name_or_path)
    return None


def _geometry(robot: StewartRobot) -> list[dict[str, Any]]:
    return [
        {
            "leg": leg + 1,
            "base_joint_mm": robot.base_joints[leg] * 1e3,
            "platform_joint_mm": robot.platform_joints[leg] * 1e3,
            "stroke_mm": robot.strokes[leg] * 1e3,
            "strut_offset_mm": robot.strut_offsets[leg] * 1e3,
            "cone_limits_deg": np.degrees(robot.cone_limits[leg]),
        }
        for leg in range(6)
    ]


def _state(robot: StewartRobot, pose: NDArray[np.float64]) -> tuple[dict[str, Any], str | None]:
    joints, base_cone, platform_cone, status = (values[0] for values in robot.ik_details(pose))
    state: dict[str, Any] = {
        **pose_json(pose),
        "reachable": bool((status == 0).all()),
        "joints_mm": joints * 1e3,
        "base_cone_deg": np.degrees(base_cone),
        "platform_cone_deg": np.degrees(platform_cone),
        "leg_status": [UPS_LEG_STATUS_NAMES[code] for code in status],
        "condition_number": robot.condition_number(pose),
        "singularity": None,
    }
    try:
        robot.ik(pose)
    except UnreachablePoseError as error:
        return state, str(error)
    state["singularity"] = {"kind": robot.singularity(pose)[0]}
    return state, None


def _text(robot: StewartRobot, pose: NDArray[np.float64], data: dict[str, Any]) -> str:
    legs = format_table(
        ("leg", "B_i (mm)", "a_i (mm)", "stroke (mm)", "offset (mm)", "cones (deg)"),
        [
            (
                leg["leg"],
                np.round(leg["base_joint_mm"], 4),
                np.round(leg["platform_joint_mm"], 4),
                np.round(leg["stroke_mm"], 3),
                round(float(leg["strut_offset_mm"]), 4),
                np.round(leg["cone_limits_deg"], 2),
            )
            for leg in data["legs"]
        ],
        title="struts (6-UPS: universal joint at B_i, spherical at a_i):",
    )
    state = data["at_pose"]
    joints = format_table(
        ("leg", "strut (mm)", "base cone (deg)", "platform cone (deg)", "status"),
        [
            (
                leg + 1,
                round(float(state["joints_mm"][leg]), 4),
                round(float(state["base_cone_deg"][leg]), 3),
                round(float(state["platform_cone_deg"][leg]), 3),
                status,
            )
            for leg, status in enumerate(state["leg_status"])
        ],
        title=f"at pose {pose_text(pose)}:",
    )
    singularity = state["singularity"]
    summary = format_table(
        None,
        [
            ("home pose", pose_text(robot.home)),
            ("platform radius", f"{data['platform_radius_mm']:.6g} mm"),
            ("condition number", round(float(state["condition_number"]), 4)),
            ("singularity", "-" if singularity is None else singularity["kind"]),
        ],
    )
    head = f"robot '{robot.name}' (6-UPS, {robot.spec.source})" + (
        "\n" + textwrap.fill(" ".join(robot.description.split()), width=100) if robot.description else ""
    )
    return "\n\n".join([head, legs, summary, joints])


def show_stewart(robot: StewartRobot, pose: NDArray[np.float64] | None) -> Report:
    """``robot show`` of a 6-UPS robot at ``pose`` (default home)."""
    at = robot.home if pose is None else pose
    state, failure = _state(robot, at)
    data = {
        "robot": {
            "name": robot.name,
            "kind": "ups",
            "source": robot.spec.source,
            "description": robot.description,
        },
        "legs": _geometry(robot),
        "home": pose_json(robot.home),
        "platform_radius_mm": robot.platform_radius * 1e3,
        "at_pose": state,
        "files": [],
    }
    return Report(data, _text(robot, at, data), failure)
