"""``parapose ik`` and ``parapose fk``: one sample from the command line or many from a CSV file."""

from __future__ import annotations

import argparse
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from parapose.files.posecsv import read_angle_csv, read_pose_csv, write_angle_csv, write_pose_csv
from parapose.robot.results import FK_STATUS_NAMES, LEG_STATUS_NAMES
from parapose.robot.robot import Robot

from .common import (
    POSE_HELP,
    Report,
    add_common_arguments,
    add_pose_option,
    finite_float,
    format_table,
    load_robot,
    pose_from_cli,
    pose_json,
    pose_to_cli,
)

__all__ = ["register", "run_fk", "run_ik"]

_SHOWN_ROWS = 20
"""Rows printed as a table; the rest go to --out or --json."""

_IK_EPILOG = """\
Input poses: x y z in mm, alpha beta gamma in deg. Output: actuator angles theta1..theta6 in deg and,
per leg, the margin 1 - |K|/rho (0 at the serial singularity where crank and coupler align).
A pose CSV has a header naming each column with its unit, e.g. t_s,x_mm,y_mm,z_mm,alpha_deg,beta_deg,
gamma_deg (t_s optional; x_m and alpha_rad also accepted; lines starting with # are comments).
Exit code 1 when any pose is unreachable or outside the joint limits.

examples:
  parapose ik --pose 0 0 118.5 0 0 0
  parapose ik --robot my-robot.toml --poses-csv poses.csv --out angles.csv
"""

_FK_EPILOG = """\
Input angles: theta1..theta6 in deg. Output: the pose, x y z in mm and alpha beta gamma in deg, found by
Newton-Raphson from --guess (default home) and verified by IK. A CSV (header theta1_deg,...,theta6_deg,
optional t_s; or _rad) is solved as a trajectory: each solve starts from the previous pose.
Exit code 1 when any solve fails.

examples:
  parapose fk --angles 10 -5 0 0 5 -10
  parapose fk --angles-csv angles.csv --out poses.csv --json
"""


def register(commands: argparse._SubParsersAction[Any]) -> None:
    """Add ``ik`` and ``fk`` to the top-level sub-commands."""
    ik = commands.add_parser(
        "ik",
        help="inverse kinematics: actuator angles for poses",
        description="Inverse kinematics (closed form): actuator angles for platform poses.",
        epilog=_IK_EPILOG,
    )
    add_common_arguments(ik)
    given = ik.add_mutually_exclusive_group(required=True)
    add_pose_option(given, "--pose")
    given.add_argument("--poses-csv", metavar="FILE", help="pose CSV file, one pose per row")
    ik.add_argument(
        "--out", metavar="FILE.csv", help="write the angles (deg) to this CSV, with a reachable column"
    )
    ik.set_defaults(run=run_ik)

    fk = commands.add_parser(
        "fk",
        help="forward kinematics: poses for actuator angles",
        description="Forward kinematics (verified Newton-Raphson): platform poses for actuator angles.",
        epilog=_FK_EPILOG,
    )
    add_common_arguments(fk)
    given = fk.add_mutually_exclusive_group(required=True)
    given.add_argument(
        "--angles",
        nargs=6,
        type=finite_float,
        metavar=("T1", "T2", "T3", "T4", "T5", "T6"),
        help="theta1..6 in deg",
    )
    given.add_argument("--angles-csv", metavar="FILE", help="joint-angle CSV file, solved as a trajectory")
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


def _leg_problems(robot: Robot, angles: NDArray[np.float64], status: NDArray[np.uint8]) -> str:
    """What stops one pose, per failing leg."""
    problems = []
    for leg in np.flatnonzero(status != 0):
        if LEG_STATUS_NAMES[status[leg]] == "outside_limits":
            lo, hi = np.degrees(robot.joint_limits[leg])
            problems.append(
                f"leg {leg + 1} needs {np.degrees(angles[leg]):.2f} deg, outside [{lo:g}, {hi:g}] deg"
            )
        else:
            problems.append(f"leg {leg + 1} {LEG_STATUS_NAMES[status[leg]].replace('_', ' ')}")
    return "; ".join(problems)


def run_ik(args: argparse.Namespace) -> Report:
    """Angles (deg) per pose, per-leg margins and status; exit 1 naming the legs when a pose fails."""
    robot = load_robot(args.robot)
    times, poses, source = _rows(args.pose, args.poses_csv, pose_from_cli, read_pose_csv)
    details = robot.ik_details(poses)
    ok = details.ok
    angles = np.where(ok[:, None], details.angles, np.nan)
    samples = [
        {
            **_sample(row, times),
            **pose_json(poses[row]),
            "reachable": ok[row],
            "angles_deg": np.degrees(angles[row]),
            "margins": details.margins[row],
            "leg_status": [LEG_STATUS_NAMES[code] for code in details.status[row]],
        }
        for row in range(len(poses))
    ]
    files = []
    if args.out is not None:
        files.append(write_angle_csv(args.out, angles, times, extra_columns={"reachable": ok.astype(float)}))
    bad = np.flatnonzero(~ok)
    failure = None
    if bad.size:
        first = bad[0]
        failure = (
            f"not reachable within the joint limits: {_which(bad, len(poses), 'pose')}: "
            f"{_leg_problems(robot, details.angles[first], details.status[first])}. Move the poses into the "
            "workspace (see 'parapose workspace') or widen the joint limits"
        )
    data = {
        "robot": robot.name,
        "input": source,
        "rows": len(poses),
        "unreachable_rows": bad.size,
        "samples": samples,
        "files": files,
    }
    rows: list[Sequence[Any]] = [
        (
            row + 1,
            *np.round(np.degrees(angles[row]), 6),
            round(float(details.margins[row].min()), 4),
            "ok" if ok[row] else _leg_problems(robot, details.angles[row], details.status[row]),
        )
        for row in range(len(poses))
    ]
    header = ("row", *(f"theta{leg} (deg)" for leg in range(1, 7)), "min margin", "status")
    text = "\n".join(
        [
            f"IK of {len(poses)} pose(s) from {source}, robot '{robot.name}':",
            _table(header, rows, times),
            *(f"wrote {path}" for path in files),
        ]
    )
    return Report(data, text, failure)


# --- fk ----------------------------------------------------------------------------------------------


def run_fk(args: argparse.Namespace) -> Report:
    """Pose (mm, deg) per angle set, iterations and status; exit 1 when a solve fails."""
    robot = load_robot(args.robot)
    times, theta, source = _rows(args.angles, args.angles_csv, np.radians, read_angle_csv)
    guess = None if args.guess is None else pose_from_cli(args.guess)
    robot.check_joint_limits(theta)
    result = robot.fk_details(theta, guess, chained=True)
    status = [FK_STATUS_NAMES[code] for code in result.status]
    samples = [
        {
            **_sample(row, times),
            "angles_deg": np.degrees(theta[row]),
            **pose_json(result.poses[row]),
            "iterations": result.iterations[row],
            "status": status[row],
        }
        for row in range(len(theta))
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
            f"forward kinematics failed for {_which(bad, len(theta), 'angle set')}: status {status[first]} "
            f"after {result.iterations[first]} iterations. The angles may be outside the workspace or in "
            "another assembly mode; give --guess near the expected pose (mm, deg)"
        )
    data = {
        "robot": robot.name,
        "input": source,
        "rows": len(theta),
        "failed_rows": bad.size,
        "iterations_median": float(np.median(result.iterations)),
        "iterations_max": int(result.iterations.max()),
        "samples": samples,
        "files": files,
    }
    rows: list[Sequence[Any]] = [
        (row + 1, *np.round(pose_to_cli(result.poses[row]), 6), result.iterations[row], status[row])
        for row in range(len(theta))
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
            f"FK of {len(theta)} angle set(s) from {source}, robot '{robot.name}':",
            _table(header, rows, times),
            *(f"wrote {path}" for path in files),
        ]
    )
    return Report(data, text, failure)
