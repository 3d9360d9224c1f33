"""``parapose check``: is a whole trajectory feasible before anything moves?"""

from __future__ import annotations

import argparse
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from parapose.errors import InvalidInputError
from parapose.robot.feasibility import TrajectoryFailure, TrajectoryReport
from parapose.robot.kinds import AnyRobot, load_any_robot, robot_kind_of
from parapose.robot.robot import Robot
from parapose.robot.stewart import StewartRobot, UpsTrajectoryReport
from parapose.sim.trajectory import Trajectory, load_trajectory_csv, thesis_names, thesis_trajectory

from .common import (
    Report,
    UsageError,
    add_common_arguments,
    add_feasibility_limits,
    finite_float,
    format_table,
)

__all__ = ["feasibility", "feasibility_rows", "load_trajectory", "register", "run_check", "ups_feasibility"]

_ANGULAR_VALUES = {"outside_limits": "deg", "joint_speed": "deg/s"}
"""Failure reasons whose value (rad, rad/s) the CLI also shows in degrees."""

_EPILOG = f"""\
TRAJECTORY is a thesis trajectory ({", ".join(thesis_names())}), sampled at --rate-hz for --duration s
(default: the thesis's duration), or a pose CSV file (header e.g. t_s,x_mm,y_mm,z_mm,alpha_deg,beta_deg,
gamma_deg, t_s required). --robot takes either kind. On a 6-RSS robot every sample must be
reachable within the joint limits, with leg margin >= --min-margin, condition number <= --max-condition
and actuator speed <= --max-joint-speed-deg-s (deg/s). On a 6-UPS robot every strut must stay within
its stroke and every passive joint within its cone limit (the robot file's stroke_mm and
*_cone_limit_deg), with condition number <= --max-condition and strut speed <= --max-joint-speed-mm-s
(mm/s). Exit code 1 when not feasible, naming the first failing sample, its time, its leg and the limit.

examples:
  parapose check --trajectory thesis-experiment
  parapose check --trajectory thesis-fk --duration 5 --rate-hz 500 --max-joint-speed-deg-s 60
  parapose check --robot my-robot.toml --trajectory poses.csv --json
  parapose check --robot linuxcnc-hexapod --trajectory hexapod-poses.csv --max-joint-speed-mm-s 50
"""


def register(commands: argparse._SubParsersAction[Any]) -> None:
    """Add ``check`` to the top-level sub-commands."""
    parser = commands.add_parser(
        "check",
        help="whole-trajectory feasibility check",
        description="Check a whole trajectory: reachability, joint limits, margins, conditioning, speed.",
        epilog=_EPILOG,
    )
    add_common_arguments(parser, any_kind=True)
    parser.add_argument(
        "--trajectory", required=True, metavar="NAME_OR_CSV", help="thesis trajectory or pose CSV"
    )
    parser.add_argument("--duration", type=finite_float, metavar="S", help="thesis trajectory length, s")
    parser.add_argument(
        "--rate-hz", type=finite_float, metavar="HZ", help="thesis trajectory sample rate, Hz (1000)"
    )
    for flag, what in (
        ("--max-joint-speed-deg-s", "crank speed of a 6-RSS robot, deg/s"),
        ("--max-joint-speed-mm-s", "strut speed of a 6-UPS robot, mm/s"),
    ):
        parser.add_argument(
            flag,
            type=finite_float,
            default=float("inf"),
            metavar="V",
            help=f"largest {what} (default: no limit)",
        )
    add_feasibility_limits(parser)
    parser.set_defaults(run=run_check)


def load_trajectory(
    name_or_csv: str, duration: float | None = None, rate_hz: float | None = None
) -> Trajectory:
    """A thesis trajectory by name, else the pose CSV file (with a ``t_s`` column) at that path.

    Raises
    ------
    UsageError
        ``duration`` or ``rate_hz`` given for a CSV file.
    InvalidInputError
        Neither a thesis name nor a CSV file; a malformed file or one without ``t_s``; bad duration or rate.
    """
    if name_or_csv in thesis_names():
        return thesis_trajectory(name_or_csv, duration, 1000.0 if rate_hz is None else rate_hz)
    if duration is not None or rate_hz is not None:
        raise UsageError(
            "--duration and --rate-hz apply to thesis trajectories only; a CSV file has its own t_s"
        )
    if not Path(name_or_csv).is_file() and not name_or_csv.endswith(".csv"):
        raise InvalidInputError(
            f"unknown trajectory {name_or_csv!r}: not a thesis trajectory ({', '.join(thesis_names())}) "
            "and not a CSV file"
        )
    return load_trajectory_csv(name_or_csv)


def feasibility(
    robot: Robot, trajectory: Trajectory, **limits: float
) -> tuple[TrajectoryReport, dict[str, Any]]:
    """Check ``trajectory`` and summarise it in CLI units.

    Parameters
    ----------
    robot : Robot
    trajectory : Trajectory
    **limits
        ``min_margin``, ``max_condition``, ``max_joint_speed`` (rad/s) of :meth:`Robot.check_trajectory`.

    Returns
    -------
    report : TrajectoryReport
    data : dict
        Worst margin, worst condition number, max joint speed (deg/s) and max |theta| (deg), the
        first three with the time (s) where they occur, and the first failure.
    """
    times = trajectory.times
    report = robot.check_trajectory(trajectory.poses, times, **limits)
    angles = robot.ik_details(trajectory.poses).angles
    reachable = np.isfinite(angles).all(axis=1)
    failure = report.first_failure
    data = {
        "trajectory": trajectory.name,
        "samples": report.samples,
        "duration_s": trajectory.duration,
        "feasible": report.feasible,
        "failing_samples": report.failing_samples,
        "first_failure": None if failure is None else {**asdict(failure), "message": failure.describe()},
        "worst_margin": report.worst_margin,
        "worst_margin_t_s": times[report.worst_margin_sample],
        "worst_condition": report.worst_condition,
        "worst_condition_t_s": times[report.worst_condition_sample],
        "max_joint_speed_deg_s": np.degrees(report.max_joint_speed),
        "max_joint_speed_t_s": times[report.max_joint_speed_sample],
        "max_abs_theta_deg": float(np.abs(np.degrees(angles[reachable])).max()) if reachable.any() else None,
    }
    return report, data


def feasibility_rows(data: dict[str, Any]) -> list[tuple[str, Any]]:
    """Key/value rows of :func:`feasibility`'s summary for :func:`format_table`."""

    def at(key: str) -> str:
        return f" at t = {data[key]:.3f} s"

    def number(key: str, digits: int) -> str:
        return "-" if data[key] is None else f"{data[key]:.{digits}f}"

    return [
        ("feasible", data["feasible"]),
        ("samples", data["samples"]),
        ("duration (s)", data["duration_s"]),
        ("worst leg margin", number("worst_margin", 4) + at("worst_margin_t_s")),
        ("worst condition number", number("worst_condition", 3) + at("worst_condition_t_s")),
        ("max joint speed (deg/s)", number("max_joint_speed_deg_s", 2) + at("max_joint_speed_t_s")),
        ("max |theta| (deg)", number("max_abs_theta_deg", 2)),
    ]


def _describe(failure: TrajectoryFailure) -> str:
    """The failure's one-line description, its value also in deg or deg/s when it is an angle or a speed."""
    unit = _ANGULAR_VALUES.get(failure.reason)
    return failure.describe() + ("" if unit is None else f" = {np.degrees(failure.value):.2f} {unit}")


def ups_feasibility(
    robot: StewartRobot, trajectory: Trajectory, *, max_condition: float, max_joint_speed: float
) -> tuple[UpsTrajectoryReport, dict[str, Any]]:
    """Check ``trajectory`` on a 6-UPS robot (strokes, both cones, conditioning, strut speed in
    m/s) and summarise it in CLI units: mm, deg, mm/s, each worst value with its time (s)."""
    times = trajectory.times
    report = robot.check_trajectory(
        trajectory.poses, times, max_condition=max_condition, max_joint_speed=max_joint_speed
    )
    failure = report.first_failure
    first = None
    if failure is not None:
        sample, leg, reason, value, limit = failure
        first = {
            "sample": sample,
            "t_s": times[sample],
            "leg": leg,
            "reason": reason,
            "value": value,
            "limit": limit,
            "message": report.describe(),
        }
    (margin, margin_at), (base, base_at), (platform, platform_at) = (
        report.worst_stroke_margin_m,
        report.worst_base_cone_rad,
        report.worst_platform_cone_rad,
    )
    (condition, condition_at), (speed, speed_at) = report.worst_condition, report.max_joint_speed_m_s
    data = {
        "trajectory": trajectory.name,
        "samples": report.samples,
        "duration_s": trajectory.duration,
        "feasible": report.feasible,
        "failing_samples": report.failing_samples,
        "first_failure": first,
        "worst_stroke_margin_mm": margin * 1e3,
        "worst_stroke_margin_t_s": times[margin_at],
        "worst_base_cone_deg": np.degrees(base),
        "worst_base_cone_t_s": times[base_at],
        "worst_platform_cone_deg": np.degrees(platform),
        "worst_platform_cone_t_s": times[platform_at],
        "worst_condition": condition,
        "worst_condition_t_s": times[condition_at],
        "max_joint_speed_mm_s": speed * 1e3,
        "max_joint_speed_t_s": times[speed_at],
    }
    return report, data


_UPS_WORST = (
    ("worst stroke margin (mm)", "worst_stroke_margin_mm", "worst_stroke_margin_t_s", 3),
    ("worst base cone (deg)", "worst_base_cone_deg", "worst_base_cone_t_s", 3),
    ("worst platform cone (deg)", "worst_platform_cone_deg", "worst_platform_cone_t_s", 3),
    ("worst condition number", "worst_condition", "worst_condition_t_s", 3),
    ("max strut speed (mm/s)", "max_joint_speed_mm_s", "max_joint_speed_t_s", 2),
)
"""The rows of :func:`ups_feasibility`'s summary: label with unit, value key, time key, digits."""


def _ups_rows(data: dict[str, Any]) -> list[tuple[str, Any]]:
    head = [
        ("feasible", data["feasible"]),
        ("samples", data["samples"]),
        ("duration (s)", data["duration_s"]),
    ]
    return head + [
        (label, f"{data[value]:.{digits}f} at t = {data[time]:.3f} s")
        for label, value, time, digits in _UPS_WORST
    ]


def _refuse_other_kind_limits(args: argparse.Namespace, robot: AnyRobot) -> None:
    """A limit of the other kind's joints given for this robot: a usage error naming the right one."""
    if isinstance(robot, StewartRobot):
        if args.max_joint_speed_deg_s != float("inf") or args.min_margin != 0.0:
            raise UsageError(
                f"robot '{robot.name}' has struts (6-UPS): give --max-joint-speed-mm-s (mm/s), not "
                "--max-joint-speed-deg-s; its limits are the strokes and cone limits of its robot file, "
                "not --min-margin"
            )
    elif args.max_joint_speed_mm_s != float("inf"):
        raise UsageError(
            f"robot '{robot.name}' has cranks (6-RSS): give --max-joint-speed-deg-s (deg/s), not "
            "--max-joint-speed-mm-s"
        )


def run_check(args: argparse.Namespace) -> Report:
    """Feasibility of ``--trajectory`` on either kind; exit 1 naming the first failing sample, time,
    leg and limit."""
    robot = load_any_robot(args.robot)
    _refuse_other_kind_limits(args, robot)
    trajectory = load_trajectory(args.trajectory, args.duration, args.rate_hz)
    if isinstance(robot, StewartRobot):
        ups_report, data = ups_feasibility(
            robot,
            trajectory,
            max_condition=args.max_condition,
            max_joint_speed=args.max_joint_speed_mm_s / 1e3,
        )
        rows = _ups_rows(data)
        first = data["first_failure"]
        where = None if first is None else f"t = {first['t_s']:.4f} s: {ups_report.describe()}"
    else:
        report, data = feasibility(
            robot,
            trajectory,
            min_margin=args.min_margin,
            max_condition=args.max_condition,
            max_joint_speed=np.radians(args.max_joint_speed_deg_s),
        )
        rows = feasibility_rows(data)
        where = None
        if report.first_failure is not None:
            where = (
                f"{report.failing_samples} of {report.samples} samples fail; first at "
                f"{_describe(report.first_failure)}"
            )
    failure = None
    if where is not None:
        failure = f"trajectory {trajectory.name} is not feasible: {where}"
        rows.insert(1, ("first failure", where))
    text = format_table(None, rows, title=f"trajectory {trajectory.name} on robot '{robot.name}':")
    return Report({"robot": robot.name, "kind": robot_kind_of(robot), **data}, text, failure)
