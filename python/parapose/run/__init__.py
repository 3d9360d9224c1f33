"""Real-time runs on the robot: the run file, the checks and the move to the start, the runtime's loop,
the results (``parapose run``; ``docs/run-file.md``); joint programs (:func:`run_joint_program`, for
``parapose identify record``)."""

from ..errors import RunError
from .file import DriverSpec, MoveLimits, RunFile, load_run_file, load_run_string
from .joints import JointRunResult, run_joint_program
from .runner import (
    RunResult,
    StartPlan,
    check_trajectory,
    load_driver,
    plan_start,
    print_status,
    run_experiment,
    trajectory_report,
)

__all__ = [
    "DriverSpec",
    "JointRunResult",
    "MoveLimits",
    "RunError",
    "RunFile",
    "RunResult",
    "StartPlan",
    "check_trajectory",
    "load_driver",
    "load_run_file",
    "load_run_string",
    "plan_start",
    "print_status",
    "run_experiment",
    "run_joint_program",
    "trajectory_report",
]
