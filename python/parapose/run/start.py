"""Before a run moves anything: the actuator driver loaded, the actuators' state read, the trajectory
checked on the model robot and the jerk-limited move to its start planned (steps 1 and 2 of
:func:`~parapose.run.runner.run_experiment`)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .. import _core
from ..errors import ParaposeError, RunError, UnreachablePoseError
from ..robot.feasibility import TrajectoryReport
from ..sim.trajectory import Trajectory, jerk_limited_move
from .driver_check import import_driver_module
from .driver_keys import DriverSpec
from .file import RunFile

__all__ = [
    "StartPlan",
    "check_trajectory",
    "core_refusal",
    "load_driver",
    "plan_start",
    "read_start_state",
    "trajectory_report",
]

_FLAG_FAULT = 1
"""Bit of the actuator state's flags: a fault (docs/wire-formats.md)."""


def core_refusal(error: Exception) -> RunError:
    """A ``_core.RunError`` or ``_core.SimulationError`` as a :class:`RunError`."""
    code, message = str(error.args[0]), str(error.args[-1])
    return RunError(message, code=code)


def load_driver(spec: DriverSpec) -> Any:
    """The actuators for the runtime: the core's dict, or an instance of a Python driver class.

    A Python driver is named ``"path/to/file.py:Class"`` or ``"package.module:Class"`` and built with
    the run file's ``[actuators.options]`` as keyword arguments (``docs/actuator-driver.md``).
    """
    if spec.kind != "python":
        return spec.settings
    where, _, name = str(spec.settings["driver"]).rpartition(":")
    try:
        driver_class = getattr(import_driver_module(where), name)
    except (ImportError, AttributeError, OSError) as error:
        raise RunError(
            f"actuators.driver: cannot load {spec.settings['driver']!r} ({error}); "
            "check the file and the class",
            code="driver_unavailable",
        ) from None
    try:
        return driver_class(**spec.settings["options"])
    except Exception as error:  # the user's constructor: any failure is a refusal
        raise RunError(
            f"actuators.driver: {name}(**options) failed: {error}", code="driver_unavailable"
        ) from None


@dataclass(frozen=True)
class StartPlan:
    """The setpoints of a run: the move to the start (maybe none) and the trajectory.

    Attributes
    ----------
    start_angles_rad : ndarray, shape (6,)
        The actuators' angles when the run was planned.
    start_pose : ndarray, shape (6,)
        Their pose on the model (FK), m and rad.
    move : Trajectory or None
        The jerk-limited move to the trajectory's first pose; None when the robot is already there.
    setpoints : ndarray, shape (n, 6)
        The move (without its last sample, which is the trajectory's first) and the trajectory.
    trajectory_start : int
        Index of the trajectory's first sample in ``setpoints``.
    """

    start_angles_rad: NDArray[np.float64]
    start_pose: NDArray[np.float64]
    move: Trajectory | None
    setpoints: NDArray[np.float64]
    trajectory_start: int


def trajectory_report(run: RunFile, trajectory: Trajectory | None = None) -> TrajectoryReport:
    """Feasibility of ``trajectory`` (default the run's) on the model robot, with the run file's joint
    speed limit."""
    chosen = run.trajectory if trajectory is None else trajectory
    return chosen.check(run.model, max_joint_speed=run.max_joint_speed_rad_s)


def check_trajectory(run: RunFile, trajectory: Trajectory | None = None, what: str | None = None) -> None:
    """Refuse ``trajectory`` (default the run's) when the model robot cannot follow it.

    Raises
    ------
    UnreachablePoseError
        Naming ``what`` (default the trajectory) and the first failing sample and leg: unreachable,
        beyond the joint limits, or faster than ``max_joint_speed_deg_s``.
    """
    chosen = run.trajectory if trajectory is None else trajectory
    report = trajectory_report(run, chosen)
    if not report.feasible:
        what = what or f"trajectory {chosen.name}"
        try:
            report.raise_if_infeasible()
        except UnreachablePoseError as error:
            raise UnreachablePoseError(f"{what}: {error}", samples=error.samples, legs=error.legs) from None


def plan_start(run: RunFile, angles_rad: NDArray[np.float64]) -> StartPlan:
    """The setpoints from the robot's ``angles_rad`` on: a move to the start (when needed), checked on
    the model robot, and the trajectory (which :func:`check_trajectory` has checked before any driver
    was opened).

    Raises
    ------
    UnreachablePoseError
        The move is not feasible, or too fast for ``max_joint_speed_deg_s``.
    RunError
        ``unknown_start_pose``: the measured angles assemble no pose of the model robot.
    """
    trajectory = run.trajectory
    first = trajectory.poses[0]
    try:
        pose = np.asarray(run.model.fk(angles_rad, guess=first), dtype=np.float64)
    except ParaposeError as error:
        raise RunError(
            f"the measured actuator angles {np.degrees(angles_rad).round(3).tolist()} deg assemble no pose "
            f"of the model robot {run.model_name} ({error}); check the robot file and the actuators' zero",
            code="unknown_start_pose",
        ) from None
    move_limits = run.move
    distance_m = float(np.linalg.norm(pose[:3] - first[:3]))
    distance_rad = float(np.max(np.abs(pose[3:] - first[3:])))
    if distance_m <= move_limits.tolerance_m and distance_rad <= move_limits.tolerance_rad:
        return StartPlan(np.array(angles_rad), pose, None, trajectory.poses.copy(), 0)
    # Arriving with the trajectory's initial rates, so that it continues the move without a jump
    # of velocity (the run file's reader has checked them against the limits).
    velocity, acceleration = trajectory.start_rates()
    move = jerk_limited_move(
        pose,
        first,
        move_limits.velocity,
        move_limits.acceleration,
        move_limits.jerk,
        rate_hz=run.rate_hz,
        goal_velocity=velocity,
        goal_acceleration=acceleration,
        name="move to start",
    )
    check_trajectory(run, move, "the move to the start")
    setpoints = np.vstack([move.poses[:-1], trajectory.poses])
    return StartPlan(np.array(angles_rad), pose, move, setpoints, len(move) - 1)


def read_start_state(driver: Any) -> NDArray[np.float64]:
    """The actuators' angles before a run, rad (6,); a :class:`RunError` ``no_initial_state`` (no
    answer within 1 s) or ``actuator_fault`` (the state's fault flag)."""
    try:
        angles, _, flags = _core.read_actuator_state(driver, timeout_s=1.0)
    except _core.RunError as error:
        raise core_refusal(error) from None
    if flags & _FLAG_FAULT:
        raise RunError(
            f"the actuators report a fault (state flags {flags:#06x}); clear it on the robot before a run",
            code="actuator_fault",
        )
    return np.asarray(angles, dtype=np.float64)
