"""``parapose demo``: the main job, in two parts.

- *twin*: the kinematics tour over the thesis trajectories (feasibility, IK → FK round trip, timing,
  figures) and a simulated comparison of the controllers on ``thesis-nonlinear`` beside the thesis's
  table 4.5;
- *robot*: the thesis's experiment (chapter 5) in real time on the emulators — the robot emulator and
  the tracker emulator as separate processes, connected to the runtime over loopback UDP and a serial
  pseudo-terminal (the thesis's two-PC setup on one machine) — without a controller, with
  ``thesis-pi`` and with ``parapose-cascade``, beside the thesis's tables 5.7, 5.8 and 5.10.
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import shutil
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, TypeVar

import numpy as np

from parapose.robot.robot import Robot
from parapose.run import RunResult
from parapose.run.compare import DEMO_CONTROLLERS, compare_on_emulators, run_summary
from parapose.run.disturbance import JudgedRun, LoopDisturbance, run_judged
from parapose.sim.controller_file import controller_preset_names
from parapose.sim.scenario import Scenario
from parapose.sim.trajectory import Trajectory, thesis_names, thesis_trajectory

from .check_cmd import feasibility
from .common import (
    Report,
    UsageError,
    add_common_arguments,
    finite_float,
    format_table,
    output_dir,
    to_json,
)
from .demo_index import INDEX_NAME, write_index
from .demo_verdict import Check, verdict_table, verdicts
from .simulate_cmd import MetricRow, comparison_table, reference_json, run_comparison
from .workspace_cmd import summary_table, write_workspace

__all__ = [
    "ANGLE_TOLERANCE_RAD",
    "BEST_BOUND_M",
    "PARTS",
    "POSITION_TOLERANCE_M",
    "THESIS_PI_BOUND_M",
    "register",
    "run_demo",
]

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
_EXPERIMENT = "thesis-experiment"
"""The scenario whose published rows (tables 5.7, 5.8, 5.10) the robot part is compared with."""
_THESIS_PI, _BEST = "thesis-pi", "parapose-cascade"
THESIS_PI_BOUND_M = 2.2e-3
"""thesis-pi's steady-state error bound on x, y, z of the tracker's pose, m: twice the thesis's worst."""
BEST_BOUND_M = 0.1e-3
"""The best controller's steady-state error bound on x, y, z of the true pose."""

_EPILOG = f"""\
For every thesis trajectory ({", ".join(thesis_names())}) at 1 kHz over the thesis's duration, on the
preset robot 'thesis': the feasibility check (leg margin, condition number, max |theta| in deg, max joint
speed in deg/s), the IK -> FK round trip (errors in m and rad, FK iterations) and the time per IK pose
and per chained FK solve (microseconds, {_TIMING_NOTE}: the best of {_TIMING_REPEATS} batch calls).
Then the closed-loop digital twin on scenario {_SIMULATED} (nonlinear motors, six spread actuators) with
{_BASELINE}, {_TUNED} and every other controller preset: steady-state error and normalised ITAE per axis
(x, y, z in mm, angles in deg) beside the thesis's table 4.5.
Then (the robot part) the thesis's experiment in real time: for each of {_BASELINE}, {_THESIS_PI} and
{_BEST}, fresh robot and tracker emulator processes (plant thesis-as-built, C-Track 29 Hz, 35 ms,
0.03 mm) wired to the runtime over loopback UDP and a serial pty, the thesis-experiment trajectory
(--duration, 20 s) after a jerk-limited move to its start, the model the nominal thesis robot:
steady-state error, ITAE and nITAE of the true pose (the emulator's) and of the tracker's pose beside
the thesis's tables 5.7, 5.8 and 5.10, and the loop's timing (period error, overruns, tracker frame to
command latency, SCHED_FIFO). Each run's folder DIR/experiment/<controller>/ holds run.mcap
(Foxglove), report.json, metrics.json, truth.csv and the figures.
Writes roundtrip_<name>.png, robot.png, the workspace figures and summary.json to DIR, and the
comparison (compare.json, compare.png, <controller>/metrics.json, and {_TUNED}/tracking.png and
error.png: the thesis's figs 4.30-4.35) to DIR/simulation/. Exit code 1 when a trajectory is
infeasible, a round trip errs by more than {POSITION_TOLERANCE_M:g} m or {ANGLE_TOLERANCE_RAD:g} rad,
{_TUNED} does not reduce the x and y steady-state errors of {_BASELINE}, a real-time run does not
finish, {_THESIS_PI}'s tracker steady-state error exceeds {THESIS_PI_BOUND_M * 1e3:g} mm on x, y or z, or
{_BEST}'s true steady-state error exceeds {BEST_BOUND_M * 1e3:g} mm on x, y or z — judged only on a run whose
loop timing was sound: a run the machine disturbed (overruns, skipped deadlines, steal or tracker age past
docs/performance.md's thresholds) runs once more, and if still disturbed its figures are printed as "not
judged: the machine disturbed the loop (...)" in the verdict table instead of failing.

With --actuators dynamixel the robot emulator is six Dynamixel XM430 servos on a pty (Protocol 2.0),
driven by the runtime's Dynamixel driver.

example:
  parapose demo --out out/demo
  parapose demo --only robot --duration 10 --json
  parapose demo --only robot --actuators dynamixel
  parapose demo --only robot --tracker qtm     # the same through an emulated Qualisys (QTM RT, 120 Hz)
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
    parser.add_argument(
        "--only",
        choices=tuple(PARTS),
        help="run one part only (default: " + ", then ".join(n for n, (_, d) in PARTS.items() if d) + ")",
    )
    parser.add_argument(
        "--duration",
        type=finite_float,
        default=20.0,
        metavar="S",
        help="length of each real-time run of the thesis-experiment trajectory, s (default 20)",
    )
    parser.add_argument(
        "--tracker",
        choices=("serial", "natnet", "vrpn", "qtm"),
        default="serial",
        help="the robot part's tracker emulator: the C-Track's serial frames (default), a NatNet or a VRPN "
        "server (the same 29 Hz, 35 ms tracker model), or Qualisys QTM RT over TCP (120 Hz, 5 ms); the "
        "motion-capture ones read the platform body relative to the base body",
    )
    parser.add_argument(
        "--actuators",
        choices=("udp", "dynamixel"),
        default="udp",
        help="the robot part's robot emulator: actuator datagrams over UDP (default) or six Dynamixel "
        "servos on a pty (docs/drives.md)",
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
    from parapose.sim import plots  # matplotlib only when a figure is asked for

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


def _twin(out: Path) -> tuple[dict[str, Any], list[str], list[Path], str | None]:
    """The kinematics tour and the simulated comparison: JSON, text blocks, files, failure."""
    from parapose.sim import plots  # matplotlib only when a figure is asked for

    robot = Robot.preset("thesis")
    results = {name: _tour(robot, name, out) for name in thesis_names()}
    files = [r["figure"] for r in results.values()]
    files.append(plots.save_figure(plots.robot_figure(robot, robot.home), out / "robot.png"))
    workspace, workspace_files = write_workspace(robot, out)
    files.extend(workspace_files)
    simulation, simulation_text, reduced = _simulated_comparison(out / "simulation")
    failed = [name for name, r in results.items() if not r["passed"]]
    data = {
        "robot": robot.name,
        "timing": {"note": _TIMING_NOTE, "machine": _machine(), "platform": platform.platform()},
        "tolerances": {"position_m": POSITION_TOLERANCE_M, "angle_rad": ANGLE_TOLERANCE_RAD},
        "trajectories": results,
        "workspace": workspace.summary(),
        "simulation": simulation,
    }
    text = [
        f"Parapose kinematics tour, robot '{robot.name}'",
        _tables(results),
        "workspace at orientation (0, 0, 0) deg, grid 2 mm:\n" + summary_table(workspace),
        f"closed-loop simulation, {simulation_text}\n\nits figures and JSON: {out / 'simulation'}",
    ]
    failure = None
    if failed:
        failure = (
            f"trajectory(ies) {', '.join(failed)} failed: infeasible, or IK -> FK error above "
            f"{POSITION_TOLERANCE_M:g} m / {ANGLE_TOLERANCE_RAD:g} rad"
        )
    elif not reduced:
        failure = f"on {_SIMULATED}, {_TUNED} did not reduce the x and y steady-state errors of {_BASELINE}"
    return data, text, files, failure


def _metrics_of(result: RunResult, against: str) -> dict[str, dict[str, float]] | None:
    metrics = result.metrics or {}
    value = metrics.get(against)
    return value if isinstance(value, dict) else None


def _rows(results: list[RunResult], against: str) -> list[MetricRow]:
    rows: list[MetricRow] = []
    for result in results:
        stop = result.report["stop"]
        status = "finished" if stop["finished"] else f"{stop['name']} at {stop['time_s']:.2f} s"
        rows.append((result.run.controller.name, _metrics_of(result, against), status))
    return rows


def _us(value: float | None) -> str:
    return "-" if value is None else f"{value * 1e6:.0f}"


def _timing_table(summaries: list[dict[str, Any]]) -> str:
    rows = []
    for summary in summaries:
        timing, latency = summary["timing"], summary["tracker_to_command"]
        period = timing["period_error"]
        rows.append(
            (
                summary["controller"],
                timing["ticks"],
                f"{_us(period['p50_s'])} / {_us(period['p99_s'])} / {_us(period['max_s'])}",
                f"{timing['overruns']} ({timing['max_overrun_s'] * 1e3:.2f} ms)",
                f"{_us(timing['compute']['p50_s'])} / {_us(timing['compute']['p99_s'])}",
                f"{_us(latency['median_s'])} / {_us(latency['p99_s'])}",
                summary["missed_replies"],
                summary["tracker"].get("frames", "-"),
                summary["sched_fifo"],
                f"{summary['wake_spin_s'] * 1e6:g}",
                "-" if summary["cpu_steal_percent"] is None else f"{summary['cpu_steal_percent']:.1f}",
            )
        )
    header = (
        "controller",
        "ticks",
        "period err p50/p99/max (us)",
        "overruns (max)",
        "compute p50/p99 (us)",
        "tracker->command med/p99 (us)",
        "missed",
        "frames",
        "SCHED_FIFO",
        "spin (us)",
        "steal %",
    )
    return format_table(
        header,
        rows,
        title="loop timing (1 kHz; steal: the share of CPU time the virtual machine's host took, which "
        "no priority inside the machine can prevent):",
    )


def _axis_values(metrics: dict[str, dict[str, float]] | None, metric: str) -> list[float]:
    if metrics is None:
        return [math.inf] * 3
    return [metrics[axis][metric] for axis in ("x", "y", "z")]


def _checks() -> list[Check]:
    """The figures the robot part bounds: thesis-pi's tracker and the best controller's true steady state."""

    def steady(against: str) -> Callable[[JudgedRun], list[float]]:
        return lambda judged: _axis_values(_metrics_of(judged.result, against), "steady_state")

    return [
        Check(
            _THESIS_PI,
            "tracker steady state x, y, z (mm)",
            THESIS_PI_BOUND_M * 1e3,
            steady("metrics_tracker"),
        ),
        Check(_BEST, "true steady state x, y, z (mm)", BEST_BOUND_M * 1e3, steady("metrics")),
    ]


def _judged_runs(
    out: Path,
    duration_s: float,
    tracker: Literal["serial", "natnet", "vrpn", "qtm"],
    protocol: Literal["udp", "dynamixel"],
) -> dict[str, JudgedRun]:
    """One run per controller of :data:`DEMO_CONTROLLERS`, each run once more when the machine disturbed
    its loop (the first attempt's folder kept as ``<controller>-disturbed``)."""
    import sys

    def progress(line: str) -> None:
        print(line, file=sys.stderr)

    runs = {}
    for index, controller in enumerate(DEMO_CONTROLLERS, start=1):
        label = f"[{index}/{len(DEMO_CONTROLLERS)}] {controller}"

        def attempt(number: int, controller: str = controller, label: str = label) -> RunResult:
            if number > 1:
                kept = out / f"{controller}-disturbed"
                shutil.rmtree(kept, ignore_errors=True)
                (out / controller).rename(kept)
            progress(f"{label}: starting the emulators and the run" + (" (again)" if number > 1 else ""))
            (result,) = compare_on_emulators(
                out,
                [controller],
                duration_s=duration_s,
                tracker="pty" if tracker == "serial" else tracker,
                protocol=protocol,
            )
            stop = result.report["stop"]
            progress(f"{label}: {stop['name']} at t = {stop['time_s']:.2f} s")
            return result

        def rerun(disturbance: LoopDisturbance, label: str = label) -> None:
            progress(f"{label}: {disturbance}: running it once more")

        runs[controller] = run_judged(attempt, on_rerun=rerun)
    return runs


def _robot(
    out: Path,
    duration_s: float,
    tracker: Literal["serial", "natnet", "vrpn", "qtm"] = "serial",
    protocol: Literal["udp", "dynamixel"] = "udp",
) -> tuple[dict[str, Any], list[str], list[Path], str | None]:
    """The thesis's experiment on the emulators: JSON, text blocks, files, failure."""
    runs = _judged_runs(out, duration_s, tracker, protocol)
    results = [judged.result for judged in runs.values()]
    scenario = Scenario.preset(_EXPERIMENT)
    measured = [r for r in scenario.references if r.against == "measured"]
    tables = [
        comparison_table(_rows(results, "metrics"), [], "steady_state", "true pose (the emulator's)"),
        comparison_table(
            _rows(results, "metrics_tracker"), measured, "steady_state", "tracker pose (table 5.7)"
        ),
        comparison_table(_rows(results, "metrics_tracker"), measured, "itae", "tracker pose (table 5.8)"),
        comparison_table(_rows(results, "metrics_tracker"), measured, "nitae", "tracker pose (table 5.10)"),
        comparison_table(_rows(results, "metrics"), [], "nitae", "true pose"),
    ]
    summaries = [
        {**run_summary(judged.result), "timing_verdict": judged.as_json()} for judged in runs.values()
    ]
    tables.append(_timing_table(summaries))
    rows = verdicts(runs, _checks())
    tables.append(verdict_table(rows, runs))
    problems = [problem for row in rows if (problem := row.problem())]
    not_judged = sorted({row.controller for row in rows if row.passed is None})
    head = (
        f"real-time experiment on the emulators (thesis ch. 5): {_EXPERIMENT} trajectory, {duration_s:g} s "
        "after a jerk-limited move to its start; plant thesis-as-built "
        f"(robot emulator process, {protocol}), "
        + (
            "Qualisys QTM RT 120 Hz / 5 ms / 0.03 mm (tracker emulator process, TCP), "
            if tracker == "qtm"
            else "C-Track 29 Hz / 35 ms / 0.03 mm (tracker emulator process, "
            f"{'serial pty' if tracker == 'serial' else tracker}), "
        )
        + "model thesis; "
        "x, y, z in mm, angles in deg"
    )
    data = {
        "duration_s": duration_s,
        "runs": summaries,
        "reference": [reference_json(reference) for reference in measured],
        "bounds": {"thesis_pi_tracker_m": THESIS_PI_BOUND_M, "best_true_m": BEST_BOUND_M},
        "verdicts": [row.as_json() for row in rows],
        "not_judged": not_judged,
        "passed": not problems,
    }
    files = [path for result in results for path in result.files]
    return data, [head, *tables], files, "; ".join(problems) or None


@dataclass(frozen=True)
class Part:
    """What one part of the demo gives: ``data`` merged into summary.json, its text blocks, its files, its
    failure (None when it passed) and its notes (figures not judged, printed and on the index page)."""

    data: dict[str, Any]
    text: list[str]
    files: list[Path]
    failure: str | None
    notes: list[str] = field(default_factory=list)


def _twin_part(args: argparse.Namespace, out: Path) -> Part:
    data, text, files, failure = _twin(out)
    return Part(data, text, files, failure)


def _robot_part(args: argparse.Namespace, out: Path) -> Part:
    data, text, files, failure = _robot(out / "experiment", args.duration, args.tracker, args.actuators)
    notes = [
        f"{row['controller']}'s {row['check']}: {row['verdict']}"
        for row in data["verdicts"]
        if row["passed"] is None
    ]
    return Part({"experiment": data}, text, files, failure, notes)


PARTS: dict[str, tuple[Callable[[argparse.Namespace, Path], Part], bool]] = {
    "twin": (_twin_part, True),
    "robot": (_robot_part, True),
}
"""The demo's parts in the order they run: name (``--only NAME``) → (the part, whether it runs by default)."""


def run_demo(args: argparse.Namespace) -> Report:
    """Run the default parts (or one, ``--only``); exit 1 when a part failed."""
    if args.duration <= 0:
        raise UsageError("--duration must be > 0 s (see 'parapose demo --help')")
    out = output_dir(args.out)
    data: dict[str, Any] = {}
    text: list[str] = []
    files: list[Path] = []
    failures: list[str] = []
    notes: list[str] = []
    for name, (part_of, default) in PARTS.items():
        if args.only == name or (args.only is None and default):
            part = part_of(args, out)
            data.update(part.data)
            text += part.text
            files += part.files
            failures += [part.failure] if part.failure else []
            notes += part.notes
    summary_path = out / "summary.json"
    index_path = out / INDEX_NAME
    files += [index_path, summary_path]
    data["passed"] = not failures
    data["not_judged"] = notes
    data["files"] = files
    data["index"] = index_path
    summary_path.write_text(to_json(data) + "\n", encoding="utf-8")
    write_index(out, files, text, "; ".join(failures) or None, notes)
    text.insert(0, f"report: {index_path}")
    if notes:
        text.insert(1, "\n".join(notes))
    text.append("files written:\n" + "\n".join(f"  {path}" for path in files))
    return Report(data, "\n\n".join(text), "; ".join(failures) or None)
