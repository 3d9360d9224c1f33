"""``parapose workspace``: constant-orientation slices of the feasible region, figures and summary."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import numpy as np

from parapose.robot.kinds import AnyRobot, load_any_robot
from parapose.robot.workspace import Workspace, WorkspaceSlice, sample_workspace

from .common import (
    Report,
    add_common_arguments,
    add_feasibility_limits,
    finite_float,
    format_table,
    output_dir,
    to_json,
)

__all__ = ["register", "run_workspace", "summary_table", "write_workspace"]

_EPILOG = """\
All lengths are mm, angles deg; --robot takes either kind. A grid point is feasible when every leg
reaches the pose within its limits (a crank: its joint limits; a strut: its stroke and both passive
joints' cone limits), with margin >= --min-margin (a crank: 0 at the serial singularity; a strut: the
nearest limit as a fraction of its range, 0 at the limit) and condition number of dq/dpose
(rotations scaled by the platform radius) <= --max-condition.
Writes DIR/workspace_slices.png, DIR/workspace_conditioning.png (at the home height) and
DIR/workspace.json.

examples:
  parapose workspace --out out/workspace
  parapose workspace --robot linuxcnc-hexapod --out out/hexapod --range-mm -200 200 -200 200 \\
      --resolution-mm 5
  parapose workspace --robot my-robot.toml --out out/ws --z-mm 110 120 130 --orientation-deg 0 0 5 \\
      --resolution-mm 1 --range-mm -60 60 -60 60 --max-condition 10
"""


def register(commands: argparse._SubParsersAction[Any]) -> None:
    """Add ``workspace`` to the top-level sub-commands."""
    parser = commands.add_parser(
        "workspace",
        help="workspace slices at a fixed orientation, with figures",
        description="Sample the workspace on horizontal slices at a fixed platform orientation.",
        epilog=_EPILOG,
    )
    add_common_arguments(parser, any_kind=True)
    parser.add_argument(
        "--out", required=True, metavar="DIR", help="directory for the figures and workspace.json"
    )
    parser.add_argument(
        "--z-mm",
        nargs="+",
        type=finite_float,
        metavar="Z",
        help="slice heights, mm (default: home and ±10, ±20 mm)",
    )
    parser.add_argument(
        "--orientation-deg",
        nargs=3,
        type=finite_float,
        default=[0.0, 0.0, 0.0],
        metavar=("A", "B", "G"),
        help="alpha beta gamma of every sample, deg (default 0 0 0)",
    )
    parser.add_argument(
        "--resolution-mm", type=finite_float, default=2.0, metavar="R", help="grid step, mm (default 2)"
    )
    parser.add_argument(
        "--range-mm",
        nargs=4,
        type=finite_float,
        default=[-80.0, 80.0, -80.0, 80.0],
        metavar=("XMIN", "XMAX", "YMIN", "YMAX"),
        help="grid bounds, mm (default -80 80 -80 80)",
    )
    add_feasibility_limits(parser)
    parser.set_defaults(run=run_workspace)


def _home_slice(robot: AnyRobot, workspace: Workspace, options: dict[str, Any]) -> WorkspaceSlice:
    """The slice at the home height: one of ``workspace``'s, else sampled with the same options."""
    home_z = float(robot.home[2])
    for piece in workspace.slices:
        if abs(piece.z - home_z) < 1e-9:
            return piece
    return sample_workspace(robot, **{**options, "z_values": [home_z]}).slices[0]


def write_workspace(robot: AnyRobot, out: Path, **options: Any) -> tuple[Workspace, list[Path]]:
    """Sample the workspace and write its two figures and ``workspace.json`` into ``out``.

    Parameters
    ----------
    robot : Robot or StewartRobot
        The robot, either kind.
    out : Path
        An existing directory.
    **options
        Passed to :func:`~parapose.robot.workspace.sample_workspace` (SI units).

    Returns
    -------
    workspace : Workspace
    files : list of Path
        ``workspace_slices.png``, ``workspace_conditioning.png``, ``workspace.json``.
    """
    from parapose.sim import plots  # matplotlib only when a figure is asked for

    workspace = sample_workspace(robot, **options)
    home = _home_slice(robot, workspace, options)
    files = [
        plots.save_figure(plots.workspace_figure(workspace), out / "workspace_slices.png"),
        plots.save_figure(
            plots.workspace_conditioning_figure(workspace, home), out / "workspace_conditioning.png"
        ),
    ]
    summary_path = out / "workspace.json"
    summary_path.write_text(to_json(workspace.summary()) + "\n", encoding="utf-8")
    files.append(summary_path)
    return workspace, files


def summary_table(workspace: Workspace) -> str:
    """One row per slice: height, feasible area, extent and conditioning."""
    rows = [
        (
            round(piece["z_mm"], 3),
            round(piece["feasible_area_mm2"]),
            None if piece["extent_mm"] is None else np.round(piece["extent_mm"], 1),
            None if piece["best_condition"] is None else round(piece["best_condition"], 3),
            None
            if piece["worst_feasible_condition"] is None
            else round(piece["worst_feasible_condition"], 3),
        )
        for piece in workspace.summary()["slices"]
    ]
    header = (
        "z (mm)",
        "feasible area (mm²)",
        "extent x0 x1 y0 y1 (mm)",
        "best condition",
        "worst feasible cond.",
    )
    return format_table(header, rows)


def run_workspace(args: argparse.Namespace) -> Report:
    """Sample, write the figures and JSON, print the per-slice summary and the paths."""
    robot = load_any_robot(args.robot)
    xmin, xmax, ymin, ymax = (value / 1e3 for value in args.range_mm)
    options = {
        "x_range": (xmin, xmax),
        "y_range": (ymin, ymax),
        "z_values": None if args.z_mm is None else np.asarray(args.z_mm) / 1e3,
        "orientation": np.radians(args.orientation_deg),
        "resolution": args.resolution_mm / 1e3,
        "min_margin": args.min_margin,
        "max_condition": args.max_condition,
    }
    workspace, files = write_workspace(robot, output_dir(args.out), **options)
    orientation = ", ".join(f"{v:g}" for v in args.orientation_deg)
    text = "\n".join(
        [
            f"workspace of robot '{robot.name}' at orientation ({orientation}) deg, "
            f"grid {args.resolution_mm:g} mm:",
            summary_table(workspace),
            "",
            *(f"wrote {path}" for path in files),
        ]
    )
    return Report({"robot": robot.name, **workspace.summary(), "files": files}, text)
