"""``parapose robot list``, ``show`` and ``export``: the robots, their geometry (a 6-UPS robot's in
:mod:`.robot_ups_cmd`), their URDF or MJCF."""

from __future__ import annotations

import argparse
import textwrap
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from parapose.errors import RobotConfigError, UnreachablePoseError
from parapose.robot.export_xml import EXPORT_FORMATS, export_robot
from parapose.robot.results import LEG_STATUS_NAMES
from parapose.robot.robot import Robot
from parapose.robot.robot_file import preset_names
from parapose.robot.stewart import StewartRobot
from parapose.robot.ups_file import ups_preset_names

from .common import (
    POSE_HELP,
    Report,
    add_common_arguments,
    add_pose_option,
    format_table,
    load_robot,
    output_dir,
    pose_from_cli,
    pose_json,
    pose_text,
)
from .robot_ups_cmd import load_stewart_robot, show_stewart

__all__ = ["register", "run_export", "run_list", "run_show"]

_SHOW_EXAMPLE = """\
Lengths are mm and angles degrees; the pose is x y z (mm) alpha beta gamma (deg).

examples:
  parapose robot show thesis
  parapose robot show my-robot.toml --pose 10 0 120 0 0 5 --out out/robot
"""


def register(commands: argparse._SubParsersAction[Any]) -> None:
    """Add ``robot list``, ``robot show`` and ``robot export`` to the top-level sub-commands."""
    robot = commands.add_parser(
        "robot", help="list the built-in robots, show one's geometry, export it (URDF, MJCF)"
    )
    actions = robot.add_subparsers(dest="robot_command", metavar="ACTION", required=True)
    listing = actions.add_parser(
        "list",
        help="the built-in robot presets",
        description="List the built-in robot presets with descriptions.",
        epilog="Any command's --robot (and robot show's ROBOT) takes one of these names or a .toml file.\n\n"
        "example:\n  parapose robot list --json",
    )
    add_common_arguments(listing, robot=False)
    listing.set_defaults(run=run_list)
    show = actions.add_parser(
        "show",
        help="geometry of a robot and its state at a pose",
        description="Show a robot's geometry per leg, its home pose, and its joint angles, margins, "
        "conditioning and singularity at a pose (default: home).",
        epilog=_SHOW_EXAMPLE,
    )
    show.add_argument(
        "robot",
        metavar="ROBOT",
        help=f"preset name ({', '.join(preset_names() + ups_preset_names())}) or .toml robot file (any kind)",
    )
    add_pose_option(show, "--pose", f"{POSE_HELP}; default home")
    show.add_argument("--out", metavar="DIR", help="also write DIR/robot.png: the robot drawn at the pose")
    add_common_arguments(show, robot=False)
    show.set_defaults(run=run_show)
    export = actions.add_parser(
        "export",
        help="the robot as URDF or MJCF (MuJoCo)",
        description="Write a robot as URDF (tree joints, the closed loops stated in a comment) or MJCF "
        "(the loops closed by equality constraints, so MuJoCo simulates it): docs/robot-export.md.",
        epilog="examples:\n  parapose robot export thesis --format urdf --out thesis.urdf\n"
        "  parapose robot export my-robot.toml --format mjcf --out my-robot.xml",
    )
    export.add_argument(
        "robot", metavar="ROBOT", help=f"preset name ({', '.join(preset_names())}) or .toml robot file"
    )
    export.add_argument("--format", required=True, choices=EXPORT_FORMATS, help="urdf or mjcf")
    export.add_argument("--out", metavar="FILE", help="file to write (default: the text on stdout)")
    add_common_arguments(export, robot=False)
    export.set_defaults(run=run_export)


def _first_sentence(text: str) -> str:
    head = " ".join(text.split()).split(". ")[0]
    return head if head.endswith(".") or not head else head + "."


def run_list(args: argparse.Namespace) -> Report:
    """The presets with their descriptions."""
    presets = [
        {"name": name, "kind": "rss", "description": Robot.preset(name).description}
        for name in preset_names()
    ] + [
        {"name": name, "kind": "ups", "description": StewartRobot.preset(name).description}
        for name in ups_preset_names()
    ]
    rows = [(item["name"], item["kind"], _first_sentence(item["description"])) for item in presets]
    return Report({"presets": presets}, format_table(("preset", "kind", "description"), rows))


def _geometry(robot: Robot) -> list[dict[str, Any]]:
    """Per-leg geometry in mm and deg, for JSON."""
    return [
        {
            "leg": leg + 1,
            "base_joint_mm": robot.base_joints[leg] * 1e3,
            "platform_joint_mm": robot.platform_joints[leg] * 1e3,
            "crank_axis": robot.crank_axes[leg],
            "crank_reference": robot.crank_references[leg],
            "theta0_deg": np.degrees(robot.theta0[leg]),
            "l_z_mm": robot.crank_offsets[leg] * 1e3,
            "l_bt_mm": robot.crank_lengths[leg] * 1e3,
            "l_at_mm": robot.coupler_lengths[leg] * 1e3,
            "joint_limits_deg": np.degrees(robot.joint_limits[leg]),
            "ik_branch": "+" if robot.ik_branch[leg] > 0 else "-",
        }
        for leg in range(6)
    ]


def _state(robot: Robot, pose: NDArray[np.float64]) -> tuple[dict[str, Any], str | None]:
    """Joint angles, margins, conditioning and singularity at ``pose``; and why it fails, if it does."""
    assessment = robot.assess(pose)
    state: dict[str, Any] = {
        **pose_json(pose),
        "reachable": bool(assessment.ok[0]),
        "angles_deg": np.degrees(assessment.angles[0]),
        "margins": assessment.margins[0],
        "leg_status": [LEG_STATUS_NAMES[code] for code in assessment.status[0]],
        "condition_number": assessment.condition[0],
        "parallel_condition": assessment.parallel_condition[0],
        "singularity": None,
    }
    try:
        robot.ik(pose)
    except UnreachablePoseError as error:
        return state, str(error)
    report = robot.singularity(pose)
    state["singularity"] = {"kind": report.kind, "serial_legs": list(report.serial_legs)}
    return state, None


def _show_text(robot: Robot, pose: NDArray[np.float64], data: dict[str, Any]) -> str:
    legs = format_table(
        (
            "leg",
            "B_i (mm)",
            "a_i (mm)",
            "theta0 (deg)",
            "L_z (mm)",
            "L_BT (mm)",
            "L_AT (mm)",
            "limits (deg)",
            "branch",
        ),
        [
            (
                leg["leg"],
                np.round(leg["base_joint_mm"], 3),
                np.round(leg["platform_joint_mm"], 3),
                round(float(leg["theta0_deg"]), 4),
                round(float(leg["l_z_mm"]), 4),
                round(float(leg["l_bt_mm"]), 4),
                round(float(leg["l_at_mm"]), 4),
                np.round(leg["joint_limits_deg"], 2),
                leg["ik_branch"],
            )
            for leg in data["legs"]
        ],
        title="geometry per leg:",
    )
    state = data["at_pose"]
    joints = format_table(
        ("leg", "theta (deg)", "margin", "status"),
        [
            (
                leg + 1,
                round(float(state["angles_deg"][leg]), 4),
                round(float(state["margins"][leg]), 4),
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
            ("condition number", round(float(state["condition_number"]), 4)),
            ("parallel condition", round(float(state["parallel_condition"]), 4)),
            ("singularity", "-" if singularity is None else singularity["kind"]),
        ],
    )
    about = format_table(
        None,
        [
            ("home pose", pose_text(robot.home)),
            ("platform radius", f"{data['platform_radius_mm']:.6g} mm"),
            ("tool frame", "-" if robot.tool is None else pose_text(robot.tool)),
        ],
    )
    head = f"robot '{robot.name}' ({robot.spec.source})" + (
        "\n" + textwrap.fill(" ".join(robot.description.split()), width=100) if robot.description else ""
    )
    files = [f"wrote {path}" for path in data["files"]]
    return "\n\n".join([head, legs, about, joints, summary, *(["\n".join(files)] if files else [])])


def run_show(args: argparse.Namespace) -> Report:
    """Geometry and the state at ``--pose`` (default home); with ``--out`` the drawing (6-RSS)."""
    try:
        stewart = load_stewart_robot(args.robot)
        robot = load_robot(args.robot) if stewart is None else None
    except RobotConfigError as refusal:
        stewart = load_stewart_robot(args.robot, refusal)
        if stewart is None:
            raise
    if stewart is not None:
        return show_stewart(stewart, None if args.pose is None else pose_from_cli(args.pose))
    assert robot is not None
    pose = robot.home if args.pose is None else pose_from_cli(args.pose)
    state, failure = _state(robot, pose)
    files = []
    if args.out is not None and failure is None:
        from parapose.sim import plots  # matplotlib only when a figure is asked for

        files.append(plots.save_figure(plots.robot_figure(robot, pose), output_dir(args.out) / "robot.png"))
    data = {
        "robot": {"name": robot.name, "source": robot.spec.source, "description": robot.description},
        "legs": _geometry(robot),
        "home": pose_json(robot.home),
        "platform_radius_mm": robot.platform_radius * 1e3,
        "tool": None if robot.tool is None else pose_json(robot.tool),
        "at_pose": state,
        "files": files,
    }
    return Report(data, _show_text(robot, pose, data), failure)


def run_export(args: argparse.Namespace) -> Report:
    """The robot as URDF or MJCF: to ``--out``, or the text itself."""
    robot = load_robot(args.robot)
    text = export_robot(robot, args.format)
    data: dict[str, Any] = {"robot": robot.name, "format": args.format, "out": None}
    if args.out is None:
        return Report({**data, "text": text}, text.rstrip("\n"))
    out = Path(args.out)
    output_dir(out.parent).joinpath(out.name).write_text(text, encoding="utf-8")
    return Report({**data, "out": out}, f"wrote {out} ({args.format} of robot '{robot.name}')")
