"""``parapose run``: one experiment on the robot (or its emulator) from a run file."""

from __future__ import annotations

import argparse
import math
import signal
import sys
from pathlib import Path
from typing import Any

from parapose.run import RunFile, RunResult, load_run_file, print_status, run_experiment, trajectory_report
from parapose.run.file import check_drivers

from .common import Report, add_common_arguments, format_table, output_dir

__all__ = ["register", "run_report", "run_run"]

_EPILOG = """\
RUN.toml is a run file (docs/run-file.md): the model robot, the controller, the trajectory, the loop
(rate, setpoint or voltage mode), the tracker (serial port with the thesis's ASCII frames, UDP pose
datagrams, or none), the actuators (UDP, or a Python driver), the safety limits, the move to the start.

In this order, and nothing moves before the checks pass: the whole file is validated; the trajectory
is checked on the model robot (reachable within the joint limits, joint speeds under
safety.max_joint_speed_deg_s); the drivers are opened and the actuators' state read; a jerk-limited move
from the robot's pose to the trajectory's start is planned and checked; the loop runs the move and the
trajectory with a live status line (time, tracking error of the estimate, tracker rate and age, loop
period error p99/max, overruns); any fault ends in a controlled stop with a stable code; Ctrl-C asks for
one. DIR (default out/run/NAME) then holds run.mcap (open it in Foxglove), report.json, metrics.json and
the figures. Exit code 1 when the run was refused or did not finish (its results are still written).

--check validates the file, checks the trajectory and, without opening a driver, that the addresses
resolve, the serial device exists (a character device) and a Python driver imports with its
read_state and exchange methods; nothing moves.

examples:
  parapose run examples/run-emulated.toml
  parapose run my-robot.toml --out runs/today --json
  parapose run my-robot.toml --check
"""


def register(commands: argparse._SubParsersAction[Any]) -> None:
    """Add ``run`` to the top-level sub-commands."""
    parser = commands.add_parser(
        "run",
        help="run an experiment on the robot: check, move to the start, control, log",
        description="Closed-loop pose control of the robot from a run file, in real time.",
        epilog=_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("run_file", metavar="RUN.toml", help="the run file (docs/run-file.md)")
    parser.add_argument("--out", metavar="DIR", help="output folder (default out/run/NAME)")
    parser.add_argument("--check", action="store_true", help="validate and check only; open nothing")
    parser.add_argument("--no-figures", action="store_true", help="do not write the figures")
    add_common_arguments(parser, robot=False)
    parser.set_defaults(run=run_run)


def _check_report(run: RunFile) -> Report:
    trajectory = run.trajectory
    report = trajectory_report(run)
    ok = report.feasible
    data = {
        "experiment": run.name,
        "trajectory": trajectory.name,
        "duration_s": trajectory.duration,
        "samples": len(trajectory),
        "feasible": ok,
        "max_joint_speed_deg_s": math.degrees(report.max_joint_speed),
        "worst_margin": report.worst_margin,
        "controller": run.controller.name,
        "tracker": run.tracker.kind,
        "actuators": run.actuators.kind,
    }
    text = (
        f"{run.source}: valid. trajectory {trajectory.name}, {trajectory.duration:g} s, "
        f"{len(trajectory)} samples at {run.rate_hz:g} Hz: {'feasible' if ok else 'NOT feasible'} on "
        f"{run.model_name} (max joint speed {math.degrees(report.max_joint_speed):.1f} deg/s, worst margin "
        f"{report.worst_margin:.3f}); "
        f"controller {run.controller.name}, tracker {run.tracker.kind}, actuators {run.actuators.kind}"
    )
    failure = None
    if not ok:
        failure = str(report.first_failure)
    return Report(data, text, failure)


_AXES = ("x", "y", "z", "alpha", "beta", "gamma")
_AGAINST = ("metrics", "metrics_measured", "metrics_tracker")
"""The per-axis metrics of ``RunMetrics.to_dict()``: against the truth, the estimate, the tracker."""


def run_report(result: RunResult) -> Report:
    """The text and JSON of a finished (or stopped) run."""
    report = result.report
    stop = report["stop"]
    timing = report["timing"]
    period = timing["period_error"]
    lines = [
        f"{result.run.name}: {stop['name']} ({stop['code']}) at t = {stop['time_s']:.3f} s: "
        f"{stop['message']}",
        f"loop: {timing['ticks']} ticks at {result.run.rate_hz:g} Hz, period error p50 "
        f"{period['p50_s'] * 1e6:.0f} us, p99 {period['p99_s'] * 1e6:.0f} us, "
        f"max {period['max_s'] * 1e6:.0f} us; {timing['overruns']} overruns (max "
        f"{timing['max_overrun_s'] * 1e3:.2f} ms); SCHED_FIFO {report['sched_fifo']}, mlockall "
        f"{report['memory_lock']}, wake-up spin {result.run.wake_spin_s * 1e6:g} us",
        f"tracker: {report['tracker_samples_used']} samples used, "
        f"{report['angle_only_ticks']} ticks angle-only; "
        f"actuators: {report['commands_sent']} commands, {report['missed_replies']} missed replies",
    ]
    explained = report.get("overruns_explained")
    if explained and explained["count"]:
        causes = ", ".join(f"{name} {n}" for name, n in explained["by_cause"].items() if n)
        worst = explained["largest"][0]
        lines.append(
            f"overruns > {explained['threshold_s'] * 1e3:g} ms: {explained['count']} ({causes}); the largest "
            f"{worst['overrun_s'] * 1e3:.2f} ms at tick {worst['tick']}: {worst['cause']} "
            "(docs/run-file.md, Overruns)"
        )
    if result.plan.move is not None:
        lines.append(f"move to the start: {result.plan.move.duration:.2f} s")
    if result.metrics:
        rows = []
        for against in _AGAINST:  # the document also holds counts, notes and a units dict
            metrics = result.metrics.get(against)
            if not isinstance(metrics, dict):
                continue
            for name in ("steady_state", "nitae"):
                row: list[Any] = [f"{against} {name}"]
                for axis in _AXES:
                    value = metrics[axis][name]
                    row.append(value if axis in ("x", "y", "z") else math.degrees(value))
                rows.append(row)
        if rows:
            headers = ["error", "x (mm)", "y (mm)", "z (mm)", "alpha (deg)", "beta (deg)", "gamma (deg)"]
            lines.append(format_table(headers, rows))
    lines.append(f"results in {result.out_dir}")
    failure = None if result.finished else f"the run stopped: {stop['name']}: {stop['message']}"
    # A signal's stop exits as a shell reports the signal, so a script or systemd can tell it from a fault.
    exit_code = 1 if result.signal is None else 128 + signal.Signals[result.signal].value
    return Report(result.to_dict(), "\n".join(lines), failure, exit_code)


def run_run(args: argparse.Namespace) -> Report:
    """``parapose run RUN.toml``."""
    run = load_run_file(args.run_file)
    if args.check:
        check_drivers(run)
        return _check_report(run)
    out = output_dir(args.out or Path("out") / "run" / run.name)
    show = print_status(run.trajectory.duration, sys.stderr)
    result = run_experiment(run, out, on_status=show, figures=not args.no_figures)
    if sys.stderr.isatty():
        sys.stderr.write("\n")
    return run_report(result)
