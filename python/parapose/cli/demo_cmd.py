"""``parapose demo``: the kinematics tour over the thesis trajectories, with figures and timing, and a
simulated comparison of the controllers on ``thesis-nonlinear`` beside the thesis's table 4.5."""

from __future__ import annotations

import argparse
import math
import os
import platform
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from parapose.robot import Robot
from parapose.scenario import Scenario, controller_preset_names
from parapose.trajectory import Trajectory, thesis_names, thesis_trajectory

from .check_cmd import feasibility
from .common import Report, add_common_arguments, format_table, output_dir, to_json
from .simulate_cmd import run_comparison
from .workspace_cmd import summary_table, write_workspace

__all__ = ["ANGLE_TOLERANCE_RAD", "POSITION_TOLERANCE_M", "register", "run_demo"]

POSITION_TOLERANCE_M = 1e-9
"""Largest acceptable IK → FK position error, m."""
ANGLE_TOLERANCE_RAD = 1e-9
"""Largest acceptable IK → FK orientation error, rad."""
_RATE_HZ = 1000.0
_TIMING_NOTE = "measured now on this machine"
_TIMING_REPEATS = 3
"""Each batch call is timed this many times; the shortest counts (the others include warm-up noise)."""
_Result = TypeVar("_Result")
_SIMULATED = "thesis-nonlinear"
"""The scenario of the simulated comparison (thesis §4.2, table 4.5)."""
_BASELINE, _TUNED = "open-loop", "thesis-ga-pid"

_EPILOG = f"""\
For every thesis trajectory ({", ".join(thesis_names())}) at 1 kHz over the thesis's duration, on the
preset robot 'thesis': the feasibility check (leg margin, condition number, max |theta| in deg, max joint
speed in deg/s), the IK -> FK round trip (errors in m and rad, FK iterations) and the time per IK pose
and per chained FK solve (microseconds, {_TIMING_NOTE}: the best of {_TIMING_REPEATS} batch calls).
Then the closed-loop digital twin on scenario {_SIMULATED} (nonlinear motors, six spread actuators) with
{_BASELINE}, {_TUNED} and every other controller preset: steady-state error and normalised ITAE per axis
(x, y, z in mm, angles in deg) beside the thesis's table 4.5.
Writes roundtrip_<name>.png, robot.png, the workspace figures and summary.json to DIR, and the
comparison (compare.json, compare.png, <controller>/metrics.json, and {_TUNED}/tracking.png and
error.png: the thesis's figs 4.30-4.35) to DIR/simulation/. Exit code 1 when a trajectory is
infeasible, a round trip errs by more than {POSITION_TOLERANCE_M:g} m or {ANGLE_TOLERANCE_RAD:g} rad,
or {_TUNED} does not reduce the x and y steady-state errors of {_BASELINE}.

example:
  parapose demo --out out/demo
"""


def register(commands: argparse._SubParsersAction[Any]) -> None:
    """Add ``demo`` to the top-level sub-commands."""
    parser = commands.add_parser(
        "demo",
        help="kinematics tour of the thesis trajectories and a simulated controller comparison",
        description="Feasibility, IK -> FK round trip and timing of the thesis trajectories; a simulated "
        "comparison of the controller presets.",
        epilog=_EPILOG,
    )
    add_common_arguments(parser, robot=False)
    parser.add_argument(
        "--out", default="out/demo", metavar="DIR", help="output directory (default out/demo)"
    )
    parser.set_defaults(run=run_demo)


def _timed(call: Callable[[], _Result]) -> tuple[_Result, float]:
    """``call()``'s result and its shortest wall-clock time over ``_TIMING_REPEATS`` calls, s."""
    best = math.inf
    for _ in range(_TIMING_REPEATS):
        start = time.perf_counter()
        result = call()
        best = min(best, time.perf_counter() - start)
    return result, best


def _round_trip(robot: Robot, trajectory: Trajectory, figure_path: Path) -> dict[str, Any]:
    """IK then chained FK of the whole trajectory, each timed as one batch; writes the round-trip figure."""
    from parapose import plots  # matplotlib only when a figure is asked for

    poses = trajectory.poses
    (theta, _), ik_seconds = _timed(lambda: robot.ik(poses, strict=False))
    fk, fk_seconds = _timed(lambda: robot.fk_details(theta, chained=True))
    error = np.where(fk.ok[:, None], fk.poses - poses, np.inf)
    plots.save_figure(
        plots.roundtrip_figure(
            trajectory.times, poses, fk.poses, fk.iterations, f"{trajectory.name}: IK → FK round trip"
        ),
        figure_path,
    )
    return {
        "max_position_error_m": float(np.linalg.norm(error[:, :3], axis=1).max()),
        "max_angle_error_rad": float(np.abs(error[:, 3:]).max()),
        "fk_failures": int((~fk.ok).sum()),
        "fk_iterations_median": float(np.median(fk.iterations)),
        "fk_iterations_max": int(fk.iterations.max()),
        "ik_us_per_pose": ik_seconds / len(poses) * 1e6,
        "fk_us_per_solve": fk_seconds / len(poses) * 1e6,
    }


def _tour(robot: Robot, name: str, out: Path) -> dict[str, Any]:
    """Feasibility and round trip of one thesis trajectory."""
    trajectory = thesis_trajectory(name, rate_hz=_RATE_HZ)
    _, checked = feasibility(robot, trajectory)
    figure = out / f"roundtrip_{name}.png"
    trip = _round_trip(robot, trajectory, figure)
    passed = (
        checked["feasible"]
        and trip["max_position_error_m"] <= POSITION_TOLERANCE_M
        and trip["max_angle_error_rad"] <= ANGLE_TOLERANCE_RAD
    )
    return {
        "rate_hz": _RATE_HZ,
        "feasibility": checked,
        "round_trip": trip,
        "passed": passed,
        "figure": figure,
    }


def _machine() -> str:
    python = f"{platform.python_implementation()} {platform.python_version()}"
    return f"{python}, {platform.machine()}, {os.cpu_count()} CPUs"


def _tables(results: dict[str, dict[str, Any]]) -> str:
    feasible = format_table(
        (
            "trajectory",
            "samples",
            "feasible",
            "worst margin",
            "worst cond.",
            "max |theta| (deg)",
            "max speed (deg/s)",
        ),
        [
            (
                name,
                r["feasibility"]["samples"],
                r["feasibility"]["feasible"],
                f"{r['feasibility']['worst_margin']:.4f}",
                f"{r['feasibility']['worst_condition']:.3f}",
                "-"
                if r["feasibility"]["max_abs_theta_deg"] is None
                else f"{r['feasibility']['max_abs_theta_deg']:.2f}",
                f"{r['feasibility']['max_joint_speed_deg_s']:.2f}",
            )
            for name, r in results.items()
        ],
        title="feasibility (1 kHz, thesis durations):",
    )
    trips = format_table(
        (
            "trajectory",
            "max pos. err (m)",
            "max angle err (rad)",
            "FK iter. median/max",
            "IK (µs/pose)",
            "FK (µs/solve)",
            "pass",
        ),
        [
            (
                name,
                f"{r['round_trip']['max_position_error_m']:.2e}",
                f"{r['round_trip']['max_angle_error_rad']:.2e}",
                f"{r['round_trip']['fk_iterations_median']:g} / {r['round_trip']['fk_iterations_max']}",
                f"{r['round_trip']['ik_us_per_pose']:.2f}",
                f"{r['round_trip']['fk_us_per_solve']:.2f}",
                r["passed"],
            )
            for name, r in results.items()
        ],
        title=f"IK -> chained FK round trip; timing {_TIMING_NOTE} ({_machine()}),\n"
        f"best of {_TIMING_REPEATS} wall-clock times of one whole-trajectory batch call / samples:",
    )
    return f"{feasible}\n\n{trips}"


def _simulated_comparison(out: Path) -> tuple[dict[str, Any], str, bool]:
    """The controller presets on :data:`_SIMULATED`: JSON, tables, and whether the tuned PID won."""
    controllers = [_BASELINE, _TUNED]
    controllers += [name for name in controller_preset_names() if name not in controllers]
    data, text = run_comparison(
        Scenario.preset(_SIMULATED), controllers, out, figures_of={_TUNED}, progress=False
    )
    baseline, tuned = (data["runs"][controllers.index(name)] for name in (_BASELINE, _TUNED))
    reduced = tuned["status"] == "completed" and all(
        tuned["metrics"][axis]["steady_state"] < baseline["metrics"][axis]["steady_state"]
        for axis in ("x", "y")
    )
    return data, text, reduced


def run_demo(args: argparse.Namespace) -> Report:
    """Run the tour and the comparison; exit 1 on an infeasible trajectory, a round trip beyond the
    tolerances, or a tuned PID that does not beat open loop on x and y."""
    from parapose import plots  # matplotlib only when a figure is asked for

    out = output_dir(args.out)
    robot = Robot.preset("thesis")
    results = {name: _tour(robot, name, out) for name in thesis_names()}
    files = [r["figure"] for r in results.values()]
    files.append(plots.save_figure(plots.robot_figure(robot, robot.home), out / "robot.png"))
    workspace, workspace_files = write_workspace(robot, out)
    files.extend(workspace_files)
    simulation, simulation_text, reduced = _simulated_comparison(out / "simulation")
    summary_path = out / "summary.json"
    files.append(summary_path)
    failed = [name for name, r in results.items() if not r["passed"]]
    data = {
        "robot": robot.name,
        "timing": {"note": _TIMING_NOTE, "machine": _machine(), "platform": platform.platform()},
        "tolerances": {"position_m": POSITION_TOLERANCE_M, "angle_rad": ANGLE_TOLERANCE_RAD},
        "trajectories": results,
        "workspace": workspace.summary(),
        "simulation": simulation,
        "passed": not failed and reduced,
        "files": files,
    }
    summary_path.write_text(to_json(data) + "\n", encoding="utf-8")
    text = "\n\n".join(
        [
            f"Parapose kinematics tour, robot '{robot.name}'",
            _tables(results),
            "workspace at orientation (0, 0, 0) deg, grid 2 mm:\n" + summary_table(workspace),
            f"closed-loop simulation, {simulation_text}\n\nits figures and JSON: {out / 'simulation'}",
            "files written:\n" + "\n".join(f"  {path}" for path in files),
        ]
    )
    failure = None
    if failed:
        failure = (
            f"trajectory(ies) {', '.join(failed)} failed: infeasible, or IK -> FK error above "
            f"{POSITION_TOLERANCE_M:g} m / {ANGLE_TOLERANCE_RAD:g} rad (see {summary_path})"
        )
    elif not reduced:
        failure = f"on {_SIMULATED}, {_TUNED} did not reduce the x and y steady-state errors of {_BASELINE}"
    return Report(data, text, failure)
