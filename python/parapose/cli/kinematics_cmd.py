"""``parapose ik`` and ``parapose fk``: one sample from the command line or many from a CSV file, on
a robot of either kind (joint values: crank angles in deg, or strut readings in mm, the unit in every
header and key)."""

from __future__ import annotations

import argparse
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from parapose.errors import InvalidInputError
from parapose.files.posecsv import (
    read_angle_csv,
    read_pose_csv,
    read_strut_csv,
    write_angle_csv,
    write_pose_csv,
    write_strut_csv,
)
from parapose.robot.kinds import AnyRobot, load_any_robot
from parapose.robot.results import FK_STATUS_NAMES, LEG_STATUS_NAMES, UPS_LEG_STATUS_NAMES
from parapose.robot.stewart import StewartRobot

from .common import (
    POSE_HELP,
    Report,
    UsageError,
    add_common_arguments,
    add_pose_option,
    finite_float,
    format_table,
    pose_from_cli,
    pose_json,
    pose_to_cli,
)

__all__ = ["register", "run_fk", "run_ik"]

_SHOWN_ROWS = 20
"""Rows printed as a table; the rest go to --out or --json."""

_IK_EPILOG = """\
Input poses: x y z in mm, alpha beta gamma in deg. Output, for a 6-RSS robot: actuator angles
theta1..theta6 in deg and, per leg, the margin 1 - |K|/rho (0 at the serial singularity where crank
and coupler align); for a 6-UPS robot: strut readings q1..q6 in mm, both passive joints' cone angles
(deg) and, per leg, the margin to the nearest stroke or cone limit as a fraction of its range.
A pose CSV has a header naming each column with its unit, e.g. t_s,x_mm,y_mm,z_mm,alpha_deg,beta_deg,
gamma_deg (t_s optional; x_m and alpha_rad also accepted; lines starting with # are comments).
Exit code 1 when any pose is unreachable or outside the joint limits (strokes, cones), naming the leg.

examples:
  parapose ik --pose 0 0 118.5 0 0 0
  parapose ik --robot linuxcnc-hexapod --pose 0 0 508 0 0 5
  parapose ik --robot my-robot.toml --poses-csv poses.csv --out angles.csv
"""

_FK_EPILOG = """\
Input: crank angles theta1..theta6 in deg (--angles, a 6-RSS robot) or strut readings q1..q6 in mm
(--struts-mm, a 6-UPS robot). Output: the pose, x y z in mm and alpha beta gamma in deg, found by
Newton-Raphson from --guess (default home) and verified by IK. A CSV (header theta1_deg,...,theta6_deg
or q1_mm,...,q6_mm, optional t_s; or _rad, _m) is solved as a trajectory: each solve starts from the
previous pose.
Exit code 1 when any solve fails.

examples:
  parapose fk --angles 10 -5 0 0 5 -10
  parapose fk --angles-csv angles.csv --out poses.csv --json
  parapose fk --robot linuxcnc-hexapod --struts-mm 760 760 750 750 755 755
"""


def register(commands: argparse._SubParsersAction[Any]) -> None:
    """Add ``ik`` and ``fk`` to the top-level sub-commands."""
    ik = commands.add_parser(
        "ik",
        help="inverse kinematics: actuator angles for poses",
        description="Inverse kinematics (closed form): joint values (angles or struts) for platform poses.",
        epilog=_IK_EPILOG,
    )
    add_common_arguments(ik, any_kind=True)
    given = ik.add_mutually_exclusive_group(required=True)
    add_pose_option(given, "--pose")
    given.add_argument("--poses-csv", metavar="FILE", help="pose CSV file, one pose per row")
    ik.add_argument(
        "--out",
        metavar="FILE.csv",
        help="write the joint values (deg or mm) to this CSV, with a reachable column",
    )
    ik.set_defaults(run=run_ik)

    fk = commands.add_parser(
        "fk",
        help="forward kinematics: poses for actuator angles",
        description="Forward kinematics (verified Newton-Raphson): platform poses for joint values.",
        epilog=_FK_EPILOG,
    )
    add_common_arguments(fk, any_kind=True)
    given = fk.add_mutually_exclusive_group(required=True)
    for flag, symbol, what, csv_flag, csv_what in (
        ("--angles", "T", "theta1..6 in deg (a 6-RSS robot)", "--angles-csv", "joint-angle CSV file"),
        ("--struts-mm", "Q", "strut readings q1..6 in mm (a 6-UPS robot)", "--struts-csv", "strut CSV file"),
    ):
        metavar = tuple(f"{symbol}{leg}" for leg in range(1, 7))
        given.add_argument(flag, nargs=6, type=finite_float, metavar=metavar, help=what)
        given.add_argument(csv_flag, metavar="FILE", help=f"{csv_what}, solved as a trajectory")
    add_pose_option(fk, "--guess", f"start pose, {POSE_HELP}")
    fk.add_argument(
        "--out", metavar="FILE.csv", help="write the poses (mm, deg) to this CSV, with iterations and status"
    )
    fk.set_defaults(run=run_fk)


def _rows(
    values: Sequence[float] | None,
    csv_path: str | None,
    from_cli: Callable[[Any], NDArray[np.float64]],
    reader: Callable[[str], tuple[NDArray[np.float64] | None, NDArray[np.float64]]],
) -> tuple[NDArray[np.float64] | None, NDArray[np.float64], str]:
    """``(times_s or None, rows (N, 6) SI, source)`` from the command-line values or the CSV file."""
    if csv_path is None:
        return None, from_cli(values)[None, :], "command line"
    times, rows = reader(csv_path)
    return times, rows, csv_path


def _sample(row: int, times: NDArray[np.float64] | None) -> dict[str, Any]:
    return {"row": row + 1, **({} if times is None else {"t_s": times[row]})}


def _which(failed: NDArray[np.intp], rows: int, noun: str) -> str:
    """ "the pose" for one sample, "3 of 24 poses, first at row 7" for several."""
    return f"the {noun}" if rows == 1 else f"{failed.size} of {rows} {noun}s, first at row {failed[0] + 1}"


def _table(header: Sequence[str], rows: list[Sequence[Any]], times: NDArray[np.float64] | None) -> str:
    """The per-sample table (a time column when there are times), at most ``_SHOWN_ROWS`` rows."""
    if times is not None:
        header = (header[0], "t (s)", *header[1:])
        rows = [(row[0], times[index], *row[1:]) for index, row in enumerate(rows)]
    text = format_table(header, rows[:_SHOWN_ROWS])
    hidden = len(rows) - _SHOWN_ROWS
    return text if hidden <= 0 else f"{text}\n... {hidden} more rows (all of them: --out FILE.csv or --json)"


# --- ik ----------------------------------------------------------------------------------------------


def _leg_problems(robot: AnyRobot, details: Any, row: int) -> str:
    """What stops pose ``row`` of ``details`` (an IK result or a 6-UPS assessment), per failing leg,
    with the value and its limit (deg or mm)."""
    problems = []
    for leg in np.flatnonzero(details.status[row] != 0):
        code = details.status[row, leg]
        if isinstance(robot, StewartRobot):
            name = UPS_LEG_STATUS_NAMES[code]
            if name == "outside_stroke":
                lo, hi = robot.strokes[leg] * 1e3
                problems.append(
                    f"leg {leg + 1} needs a strut of {details.joints[row, leg] * 1e3:.3f} mm, outside its "
                    f"stroke [{lo:g}, {hi:g}] mm"
                )
            elif name in ("base_cone", "platform_cone"):
                side = 0 if name == "base_cone" else 1
                angle = (details.base_cone if side == 0 else details.platform_cone)[row, leg]
                problems.append(
                    f"leg {leg + 1} {name.split('_')[0]} joint tilted {np.degrees(angle):.3f} deg, past its "
                    f"cone limit {np.degrees(robot.cone_limits[leg, side]):g} deg"
                )
            else:
                problems.append(f"leg {leg + 1} {name.replace('_', ' ')}")
        elif LEG_STATUS_NAMES[code] == "outside_limits":
            lo, hi = np.degrees(robot.joint_limits[leg])
            problems.append(
                f"leg {leg + 1} needs {np.degrees(details.angles[row, leg]):.2f} deg, "
                f"outside [{lo:g}, {hi:g}] deg"
            )
        else:
            problems.append(f"leg {leg + 1} {LEG_STATUS_NAMES[code].replace('_', ' ')}")
    return "; ".join(problems)


def _ik_sample(robot: AnyRobot, details: Any, row: int, joints: NDArray[np.float64]) -> dict[str, Any]:
    """One pose's joint values in the kind's unit (``angles_deg`` or ``joints_mm`` and cone angles)."""
    if isinstance(robot, StewartRobot):
        return {
            "joints_mm": joints[row] * 1e3,
            "base_cone_deg": np.degrees(details.base_cone[row]),
            "platform_cone_deg": np.degrees(details.platform_cone[row]),
            "margins": details.margins[row],
            "leg_status": [UPS_LEG_STATUS_NAMES[code] for code in details.status[row]],
        }
    return {
        "angles_deg": np.degrees(joints[row]),
        "margins": details.margins[row],
        "leg_status": [LEG_STATUS_NAMES[code] for code in details.status[row]],
    }


def run_ik(args: argparse.Namespace) -> Report:
    """Joint values (deg or mm) per pose, per-leg margins and status; exit 1 naming the legs when a
    pose fails."""
    robot = load_any_robot(args.robot)
    times, poses, source = _rows(args.pose, args.poses_csv, pose_from_cli, read_pose_csv)
    struts = isinstance(robot, StewartRobot)
    details: Any = robot.assess(poses) if isinstance(robot, StewartRobot) else robot.ik_details(poses)
    raw = details.joints if struts else details.angles
    ok = details.ok
    joints = np.where(ok[:, None], raw, np.nan)
    samples = [
        {
            **_sample(row, times),
            **pose_json(poses[row]),
            "reachable": ok[row],
            **_ik_sample(robot, details, row, joints),
        }
        for row in range(len(poses))
    ]
    files = []
    if args.out is not None:
        extra = {"reachable": ok.astype(float)}
        write = write_strut_csv if struts else write_angle_csv
        files.append(write(args.out, joints, times, extra_columns=extra))
    bad = np.flatnonzero(~ok)
    failure = None
    if bad.size:
        first = bad[0]
        failure = (
            f"not reachable within the joint limits: {_which(bad, len(poses), 'pose')}: "
            f"{_leg_problems(robot, details, first)}. Move the poses into the "
            "workspace (see 'parapose workspace') or widen the limits in the robot file"
        )
    data = {
        "robot": robot.name,
        "joint_unit": "mm" if struts else "deg",
        "input": source,
        "rows": len(poses),
        "unreachable_rows": bad.size,
        "samples": samples,
        "files": files,
    }
    shown = joints * 1e3 if struts else np.degrees(joints)
    rows: list[Sequence[Any]] = [
        (
            row + 1,
            *np.round(shown[row], 6),
            round(float(details.margins[row].min()), 4),
            "ok" if ok[row] else _leg_problems(robot, details, row),
        )
        for row in range(len(poses))
    ]
    columns = (f"q{leg} (mm)" if struts else f"theta{leg} (deg)" for leg in range(1, 7))
    header = ("row", *columns, "min margin", "status")
    text = "\n".join(
        [
            f"IK of {len(poses)} pose(s) from {source}, robot '{robot.name}':",
            _table(header, rows, times),
            *(f"wrote {path}" for path in files),
        ]
    )
    return Report(data, text, failure)


# --- fk ----------------------------------------------------------------------------------------------


def _fk_input(
    args: argparse.Namespace, robot: AnyRobot
) -> tuple[NDArray[np.float64] | None, NDArray[np.float64], str]:
    """The joint values of ``fk`` in SI, from the options of the robot's kind (a usage error naming
    the right option for the other kind's), checked against the joint limits or strokes."""
    if isinstance(robot, StewartRobot):
        if args.angles is not None or args.angles_csv is not None:
            raise UsageError(
                f"robot '{robot.name}' has struts (6-UPS): give --struts-mm Q1..Q6 (mm) or --struts-csv, "
                "not crank angles"
            )
        times, rows, source = _rows(
            args.struts_mm, args.struts_csv, lambda mm: np.asarray(mm) / 1e3, read_strut_csv
        )
        strokes = robot.strokes
        outside = (rows < strokes[:, 0]) | (rows > strokes[:, 1])
        if outside.any():
            sample, leg = (int(index) for index in np.argwhere(outside)[0])
            low, high = strokes[leg] * 1e3
            raise InvalidInputError(
                f"joints: row {sample + 1}, leg {leg + 1}: {rows[sample, leg] * 1e3:.3f} mm is outside its "
                f"stroke [{low:g}, {high:g}] mm; give strut readings within the stroke (stroke_mm in the "
                "robot file)",
                code="outside_stroke",
            )
        return times, rows, source
    if args.struts_mm is not None or args.struts_csv is not None:
        raise UsageError(
            f"robot '{robot.name}' has cranks (6-RSS): give --angles T1..T6 (deg) or --angles-csv, not struts"
        )
    times, rows, source = _rows(args.angles, args.angles_csv, np.radians, read_angle_csv)
    robot.check_joint_limits(rows)
    return times, rows, source


def run_fk(args: argparse.Namespace) -> Report:
    """Pose (mm, deg) per joint set, iterations and status; exit 1 when a solve fails."""
    robot = load_any_robot(args.robot)
    struts = isinstance(robot, StewartRobot)
    noun = "strut set" if struts else "angle set"
    times, joints, source = _fk_input(args, robot)
    guess = None if args.guess is None else pose_from_cli(args.guess)
    if isinstance(robot, StewartRobot):
        result = robot.fk_details(joints, guess)  # a batch is a trajectory: each solve from the last
    else:
        result = robot.fk_details(joints, guess, chained=True)
    status = [FK_STATUS_NAMES[code] for code in result.status]
    samples = [
        {
            **_sample(row, times),
            **({"joints_mm": joints[row] * 1e3} if struts else {"angles_deg": np.degrees(joints[row])}),
            **pose_json(result.poses[row]),
            "iterations": result.iterations[row],
            "status": status[row],
        }
        for row in range(len(joints))
    ]
    files = []
    if args.out is not None:
        extra = {"iterations": result.iterations.astype(float), "converged": result.ok.astype(float)}
        files.append(write_pose_csv(args.out, result.poses, times, extra_columns=extra))
    bad = np.flatnonzero(~result.ok)
    failure = None
    if bad.size:
        first = bad[0]
        failure = (
            f"forward kinematics failed for {_which(bad, len(joints), noun)}: status {status[first]} "
            f"after {result.iterations[first]} iterations. The joint values may be outside the workspace or "
            "in another assembly mode; give --guess near the expected pose (mm, deg)"
        )
    data = {
        "robot": robot.name,
        "input": source,
        "rows": len(joints),
        "failed_rows": bad.size,
        "iterations_median": float(np.median(result.iterations)),
        "iterations_max": int(result.iterations.max()),
        "samples": samples,
        "files": files,
    }
    rows: list[Sequence[Any]] = [
        (row + 1, *np.round(pose_to_cli(result.poses[row]), 6), result.iterations[row], status[row])
        for row in range(len(joints))
    ]
    header = (
        "row",
        "x (mm)",
        "y (mm)",
        "z (mm)",
        "alpha (deg)",
        "beta (deg)",
        "gamma (deg)",
        "iterations",
        "status",
    )
    text = "\n".join(
        [
            f"FK of {len(joints)} {noun}(s) from {source}, robot '{robot.name}':",
            _table(header, rows, times),
            *(f"wrote {path}" for path in files),
        ]
    )
    return Report(data, text, failure)
