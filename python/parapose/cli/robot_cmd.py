"""``parapose robot list``, ``show`` and ``export``: the robots of either kind (6-RSS cranks, 6-UPS
struts), their geometry and joint values at a pose (each kind's columns, units in the headers), their
URDF or MJCF."""

from __future__ import annotations

import argparse
import textwrap
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from parapose.errors import UnreachablePoseError
from parapose.robot.export_xml import EXPORT_FORMATS, export_robot
from parapose.robot.kinds import AnyRobot, all_preset_names, load_any_robot, robot_kind_of
from parapose.robot.results import LEG_STATUS_NAMES, UPS_LEG_STATUS_NAMES, UpsAssessment
from parapose.robot.stewart import StewartRobot

from .common import (
    POSE_HELP,
    Report,
    UsageError,
    add_common_arguments,
    add_pose_option,
    format_table,
    output_dir,
    pose_from_cli,
    pose_json,
    pose_text,
)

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
        help=f"preset name ({', '.join(all_preset_names())}) or .toml robot file (either kind)",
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
        "robot", metavar="ROBOT", help=f"preset name ({', '.join(all_preset_names())}) or .toml robot file"
    )
    export.add_argument("--format", required=True, choices=EXPORT_FORMATS, help="urdf or mjcf")
    export.add_argument("--out", metavar="FILE", help="file to write (default: the text on stdout)")
    add_common_arguments(export, robot=False)
    export.set_defaults(run=run_export)


def _first_sentence(text: str) -> str:
    head = " ".join(text.split()).split(". ")[0]
    return head if head.endswith(".") or not head else head + "."


def run_list(args: argparse.Namespace) -> Report:
    """The presets of every kind with their kinds and descriptions."""
    robots = {name: load_any_robot(name) for name in all_preset_names()}
    presets = [
        {"name": name, "kind": robot_kind_of(robot), "description": robot.description}
        for name, robot in robots.items()
    ]
    rows = [(item["name"], item["kind"], _first_sentence(item["description"])) for item in presets]
    return Report({"presets": presets}, format_table(("preset", "kind", "description"), rows))


def _geometry(robot: AnyRobot) -> list[dict[str, Any]]:
    """Per-leg geometry in mm and deg, for JSON: the joints of every kind, then the kind's own keys."""
    legs = [
        {"leg": leg + 1, "base_joint_mm": base * 1e3, "platform_joint_mm": platform * 1e3}
        for leg, (base, platform) in enumerate(zip(robot.base_joints, robot.platform_joints, strict=True))
    ]
    if isinstance(robot, StewartRobot):
        for leg, row in enumerate(legs):
            row["stroke_mm"] = robot.strokes[leg] * 1e3
            row["strut_offset_mm"] = robot.strut_offsets[leg] * 1e3
            row["cone_limits_deg"] = np.degrees(robot.cone_limits[leg])
        return legs
    for leg, row in enumerate(legs):
        row["crank_axis"] = robot.crank_axes[leg]
        row["crank_reference"] = robot.crank_references[leg]
        row["theta0_deg"] = np.degrees(robot.theta0[leg])
        row["l_z_mm"] = robot.crank_offsets[leg] * 1e3
        row["l_bt_mm"] = robot.crank_lengths[leg] * 1e3
        row["l_at_mm"] = robot.coupler_lengths[leg] * 1e3
        row["joint_limits_deg"] = np.degrees(robot.joint_limits[leg])
        row["ik_branch"] = "+" if robot.ik_branch[leg] > 0 else "-"
    return legs


_GEOMETRY_COLUMNS = {
    "rss": (
        ("B_i (mm)", "base_joint_mm", 3),
        ("a_i (mm)", "platform_joint_mm", 3),
        ("theta0 (deg)", "theta0_deg", 4),
        ("L_z (mm)", "l_z_mm", 4),
        ("L_BT (mm)", "l_bt_mm", 4),
        ("L_AT (mm)", "l_at_mm", 4),
        ("limits (deg)", "joint_limits_deg", 2),
        ("branch", "ik_branch", None),
    ),
    "ups": (
        ("B_i (mm)", "base_joint_mm", 4),
        ("a_i (mm)", "platform_joint_mm", 4),
        ("stroke (mm)", "stroke_mm", 3),
        ("offset (mm)", "strut_offset_mm", 4),
        ("cones (deg)", "cone_limits_deg", 2),
    ),
}
"""Per kind: the geometry table's columns (header with unit, JSON key, rounding digits)."""

_JOINT_COLUMNS = {
    "rss": (("theta (deg)", "angles_deg", 4), ("margin", "margins", 4)),
    "ups": (
        ("strut (mm)", "joints_mm", 4),
        ("base cone (deg)", "base_cone_deg", 3),
        ("platform cone (deg)", "platform_cone_deg", 3),
        ("margin", "margins", 4),
    ),
}
"""Per kind: the joint table's columns at a pose (the joint value in its unit first)."""

_LEGS_TITLE = {
    "rss": "geometry per leg:",
    "ups": "struts (6-UPS: universal joint at B_i, spherical at a_i):",
}


def _cell(value: Any, digits: int | None) -> Any:
    if digits is None or isinstance(value, str):
        return value
    return np.round(value, digits) if np.ndim(value) else round(float(value), digits)


def _state(robot: AnyRobot, pose: NDArray[np.float64]) -> tuple[dict[str, Any], str | None]:
    """Joint values (in the kind's unit), margins, conditioning and singularity at ``pose``; and why
    it fails, if it does."""
    assessment = robot.assess(pose)
    state: dict[str, Any] = {
        **pose_json(pose),
        "reachable": bool(assessment.ok[0]),
        "margins": assessment.margins[0],
        "condition_number": assessment.condition[0],
        "parallel_condition": assessment.parallel_condition[0],
        "singularity": None,
    }
    if isinstance(assessment, UpsAssessment):
        state["joints_mm"] = assessment.joints[0] * 1e3
        state["base_cone_deg"] = np.degrees(assessment.base_cone[0])
        state["platform_cone_deg"] = np.degrees(assessment.platform_cone[0])
        state["leg_status"] = [UPS_LEG_STATUS_NAMES[code] for code in assessment.status[0]]
    else:
        state["angles_deg"] = np.degrees(assessment.angles[0])
        state["leg_status"] = [LEG_STATUS_NAMES[code] for code in assessment.status[0]]
    try:
        robot.ik(pose)
    except UnreachablePoseError as error:
        return state, str(error)
    if isinstance(robot, StewartRobot):
        state["singularity"] = {"kind": robot.singularity(pose)[0], "serial_legs": []}
    else:
        report = robot.singularity(pose)
        state["singularity"] = {"kind": report.kind, "serial_legs": list(report.serial_legs)}
    return state, None


def _show_text(robot: AnyRobot, pose: NDArray[np.float64], data: dict[str, Any]) -> str:
    kind = robot_kind_of(robot)
    columns = _GEOMETRY_COLUMNS[kind]
    legs = format_table(
        ("leg", *(header for header, _, _ in columns)),
        [(leg["leg"], *(_cell(leg[key], digits) for _, key, digits in columns)) for leg in data["legs"]],
        title=_LEGS_TITLE[kind],
    )
    state = data["at_pose"]
    joint_columns = _JOINT_COLUMNS[kind]
    joints = format_table(
        ("leg", *(header for header, _, _ in joint_columns), "status"),
        [
            (leg + 1, *(_cell(state[key][leg], digits) for _, key, digits in joint_columns), status)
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
            ("kind", f"{kind} (joint values in {'mm' if kind == 'ups' else 'deg'})"),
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
    robot = load_any_robot(args.robot)
    pose = robot.home if args.pose is None else pose_from_cli(args.pose)
    state, failure = _state(robot, pose)
    files = []
    if args.out is not None and failure is None:
        if isinstance(robot, StewartRobot):
            raise UsageError(
                f"--out draws 6-RSS robots only for now; '{robot.name}' is a 6-UPS robot: leave out --out "
                "(the struts are in the table and in --json), or export it (robot export --format mjcf)"
            )
        from parapose.sim import plots  # matplotlib only when a figure is asked for

        files.append(plots.save_figure(plots.robot_figure(robot, pose), output_dir(args.out) / "robot.png"))
    data = {
        "robot": {
            "name": robot.name,
            "kind": robot_kind_of(robot),
            "source": robot.spec.source,
            "description": robot.description,
        },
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
    robot = load_any_robot(args.robot)
    text = export_robot(robot, args.format)
    data: dict[str, Any] = {"robot": robot.name, "format": args.format, "out": None}
    if args.out is None:
        return Report({**data, "text": text}, text.rstrip("\n"))
    out = Path(args.out)
    output_dir(out.parent).joinpath(out.name).write_text(text, encoding="utf-8")
    return Report({**data, "out": out}, f"wrote {out} ({args.format} of robot '{robot.name}')")
