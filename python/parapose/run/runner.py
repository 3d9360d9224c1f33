"""One experiment on the robot: check, move to the start, run, stop, write the results.

:func:`run_experiment` does what ``parapose run`` does, in this order, and nothing moves before the
checks have passed:

1. the trajectory is checked on the model robot (every sample reachable within the joint limits,
   the joint speeds under the run file's ``max_joint_speed_deg_s``) — an :class:`UnreachablePoseError`
   names the first failing sample and leg;
2. the actuators' state is read (a robot that does not answer is refused, ``no_initial_state``),
   the pose of the measured angles is found by the model's FK, and when it is not the trajectory's
   first pose a jerk-limited move (ruckig, :func:`~parapose.jerk_limited_move`) from there to the
   start is put in front of the trajectory and checked the same way;
3. the runtime runs the move and the trajectory as one run (one log; the metrics cover the
   trajectory only), with a live status line; Ctrl-C asks for a controlled stop;
4. the report, the MCAP log, ``metrics.json`` and the figures are written into the output folder.
"""

from __future__ import annotations

import importlib
import importlib.util
import math
import os
import shutil
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .. import _core
from ..errors import ParaposeError, UnreachablePoseError
from ..feasibility import TrajectoryReport
from ..simulation import _null_nan
from ..trajectory import Trajectory, jerk_limited_move
from .file import DriverSpec, RunFile

__all__ = [
    "RunError",
    "RunResult",
    "StartPlan",
    "check_trajectory",
    "load_driver",
    "plan_start",
    "run_experiment",
    "trajectory_report",
]

LOG_NAME = "run.mcap"
"""The log's file name in the output folder."""
_STAGING_DIR = Path("/dev/shm")
"""Where the log is written during the run (RAM, tmpfs) before it is moved into the output folder: on a
disk-backed file system the logger's writes stalled the loop thread by up to 20 ms on the reference
machine (see ARCHITECTURE.md, "Logging to RAM")."""
_FLAG_FAULT = 1
"""Bit of the actuator state's flags: a fault (docs/wire-formats.md)."""
_POLL_S = 0.2
"""The status line's refresh interval, s."""


class RunError(ParaposeError, ValueError):
    """A run refused before any motion (a driver that cannot be opened, a robot that does not answer,
    a setting the runtime refused); ``code`` is the runtime's (``tracker_unavailable``,
    ``actuators_unavailable``, ``no_initial_state``, ``infeasible_setpoint``, ...)."""

    code = "run_refused"


def _refused(error: Exception) -> RunError:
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
        if where.endswith(".py"):
            module_spec = importlib.util.spec_from_file_location(Path(where).stem, where)
            if module_spec is None or module_spec.loader is None:
                raise ImportError(f"cannot load {where}")
            module = importlib.util.module_from_spec(module_spec)
            module_spec.loader.exec_module(module)
        else:
            module = importlib.import_module(where)
        driver_class = getattr(module, name)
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


@dataclass
class RunResult:
    """The outcome of :func:`run_experiment`.

    Attributes
    ----------
    run : RunFile
        What was run.
    out_dir : Path
        Where the results are.
    plan : StartPlan
        The setpoints that were run.
    report : dict
        The runtime's report: ``stop`` (code, name, message, tick, time_s, finished), ``timing``
        (period error, lateness and compute p50/p99/max in s, overruns), ``overruns_explained`` (the
        overruns above 2 ms by cause and the largest, docs/run-file.md "Overruns"), ``sched_fifo``,
        ``memory_lock``, counts, ``tracker`` and ``actuators`` driver statistics, ``log``.
    interrupted : bool
        Whether Ctrl-C asked for the stop.
    files : list of Path
        What was written.
    metrics : dict or None
        The metrics of the trajectory part (see :mod:`parapose.runlog`).
    """

    run: RunFile
    out_dir: Path
    plan: StartPlan
    report: dict[str, Any]
    interrupted: bool = False
    files: list[Path] = field(default_factory=list)
    metrics: dict[str, Any] | None = None

    @property
    def finished(self) -> bool:
        """Whether the trajectory ran to its end."""
        return bool(self.report["stop"]["finished"])

    @property
    def log_path(self) -> Path:
        """The MCAP log."""
        return self.out_dir / LOG_NAME

    def to_dict(self) -> dict[str, Any]:
        """The JSON document of the run (NaN as None)."""
        plan = self.plan
        return _null_nan(
            {
                "experiment": self.run.name,
                "source": self.run.source,
                "controller": self.run.controller.name,
                "model": self.run.model_name,
                "trajectory": self.run.trajectory.name,
                "duration_s": self.run.trajectory.duration,
                "rate_hz": self.run.rate_hz,
                "mode": self.run.mode,
                "wake_spin_s": self.run.wake_spin_s,
                "move_to_start_s": 0.0 if plan.move is None else plan.move.duration,
                "trajectory_start_tick": plan.trajectory_start,
                "interrupted": self.interrupted,
                "report": self.report,
                "metrics": self.metrics,
            }
        )


StatusCallback = Callable[[dict[str, Any], float], None]
"""Called about every 0.2 s with the runtime's status and the tracker's rate over the last interval, Hz."""


def status_line(status: dict[str, Any], tracker_rate_hz: float, duration_s: float) -> str:
    """One line: time, tracking error (of the estimate), tracker rate and age, loop timing."""

    def value(key: str, scale: float, fmt: str) -> str:
        number = float(status[key])
        return "  -  " if not math.isfinite(number) else format(number * scale, fmt)

    feedback = "angle-only" if status["angle_only"] else "fused"
    return (
        f"t {value('time_s', 1.0, '6.2f')}/{duration_s:.2f} s"
        f" | error {value('position_error_m', 1e3, '7.3f')} mm"
        f" {value('angle_error_rad', 180 / math.pi, '6.3f')} deg | tracker {tracker_rate_hz:4.1f} Hz"
        f" age {value('tracker_age_s', 1e3, '5.0f')} ms ({feedback}) | period p99"
        f" {value('period_error_p99_s', 1e6, '5.0f')} us max {value('period_error_max_s', 1e6, '6.0f')} us,"
        f" {status['overruns']} overruns"
    )


def _start(run: RunFile, plan: StartPlan, actuators: Any, log_path: Path) -> Any:
    tracker = None if run.tracker.kind == "none" else run.tracker.settings
    limits = dict(run.limits)
    if tracker is None:  # angle-only by design: no degrade, no stop for a tracker that never comes
        limits["tracker_degrade_after_s"] = math.inf
        limits["tracker_stop_after_s"] = math.inf
    metadata = {
        "experiment": run.name,
        "source": run.source,
        "controller_name": run.controller.name,
        "model": run.model_name,
        "trajectory": run.trajectory.name,
        "trajectory_start_tick": plan.trajectory_start,
        "tracker_kind": run.tracker.kind,
    }
    try:
        return _core.start_run(
            run.model._model,
            plan.setpoints,
            1.0 / run.rate_hz,
            actuators=actuators,
            tracker=tracker,
            controller=run.controller.spec,
            actuators_model=run.actuator_models,
            estimator=run.controller.estimator,
            mode=run.mode,
            limits=limits,
            tracker_latency_s=run.tracker_latency_s,
            tracker_interval_s=1.0 / run.tracker_rate_hz,
            exchange_timeout_s=run.exchange_timeout_s,
            realtime=run.realtime,
            wake_spin_s=run.wake_spin_s,
            log_path=log_path,
            log_decimation=run.log_decimation,
            metadata=metadata,
        )
    except (_core.RunError, _core.SimulationError, _core.ActuatorError) as error:
        raise _refused(error) from None


def _staging_path(out: Path) -> Path:
    """A fresh file in RAM (tmpfs) for the log when the machine has one, else the log's final path."""
    if _STAGING_DIR.is_dir() and os.access(_STAGING_DIR, os.W_OK):
        handle, name = tempfile.mkstemp(prefix="parapose-run-", suffix=".mcap", dir=_STAGING_DIR)
        os.close(handle)
        return Path(name)
    return out / LOG_NAME


def _watch(handle: Any, on_status: StatusCallback | None) -> tuple[dict[str, Any], bool]:
    """Wait for the run's end, calling ``on_status``; Ctrl-C asks for the controlled stop."""
    interrupted = False
    last_samples, last_time = 0, time.monotonic()
    while True:
        try:
            report = handle.wait(_POLL_S)
            if report is not None:
                return report, interrupted
            if on_status is not None:
                status = handle.status()
                now = time.monotonic()
                rate = (int(status["tracker_samples"]) - last_samples) / max(now - last_time, 1e-9)
                last_samples, last_time = int(status["tracker_samples"]), now
                on_status(status, rate)
        except KeyboardInterrupt:
            interrupted = True
            handle.stop()


def run_experiment(
    run: RunFile,
    out_dir: str | os.PathLike[str],
    *,
    on_status: StatusCallback | None = None,
    actuators: Any = None,
    figures: bool = True,
    truth: Any = None,
    write: bool = True,
) -> RunResult:
    """Check, move to the start, run and stop; write the results into ``out_dir``.

    Parameters
    ----------
    run : RunFile
        The validated run file (:func:`~parapose.run.load_run_file`).
    out_dir : path-like
        The output folder (created): ``run.mcap``, ``report.json``, ``metrics.json``, figures.
    on_status : callable, optional
        ``on_status(status, tracker_rate_hz)`` about every 0.2 s while the loop runs.
    actuators : object, optional
        A Python actuator driver instance to use in place of the run file's ``[actuators]``.
    figures : bool
        Write the figures.
    truth : TruthRecording, optional
        The true pose of an emulated robot (:func:`parapose.emulate.truth.read_truth`), for the
        metrics against the true pose.
    write : bool
        Write ``report.json``, ``metrics.json`` and the figures (else only the log; call
        :func:`parapose.run.outputs.write_results` later, e.g. once a truth recording is complete).

    Raises
    ------
    UnreachablePoseError
        The trajectory or the move to the start is infeasible (nothing moved).
    RunError
        A driver could not be opened, the robot does not answer, or the runtime refused a setting
        (nothing moved).
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    driver = load_driver(run.actuators) if actuators is None else actuators
    check_trajectory(run)
    try:
        angles, _, flags = _core.read_actuator_state(driver, timeout_s=1.0)
    except _core.RunError as error:
        raise _refused(error) from None
    if flags & _FLAG_FAULT:
        raise RunError(
            f"the actuators report a fault (state flags {flags:#06x}); clear it on the robot before a run",
            code="actuator_fault",
        )
    plan = plan_start(run, np.asarray(angles, dtype=np.float64))
    staging = _staging_path(out)
    try:
        handle = _start(run, plan, driver, staging)
        report, interrupted = _watch(handle, on_status)
    except _core.RunError as error:  # a log that could not be written, a loop thread that died
        raise _refused(error) from None
    finally:
        # Whatever the run wrote (its whole log, or what a failed run left) goes to the output folder.
        if staging != out / LOG_NAME and staging.exists():
            if staging.stat().st_size > 0:
                shutil.move(staging, out / LOG_NAME)
            else:
                staging.unlink()
    if report.get("log"):
        report["log"]["path"] = os.fspath(out / LOG_NAME)
    result = RunResult(run=run, out_dir=out, plan=plan, report=report, interrupted=interrupted)
    if write:
        from . import outputs  # reading the log and plotting: after the loop has ended

        outputs.write_results(result, figures=figures, truth=truth)
    return result


def print_status(duration_s: float, stream: Any = sys.stderr, every_s: float = 5.0) -> StatusCallback:
    """A status callback: on a terminal it rewrites one line at each call; elsewhere (a log file, CI) it
    prints a line every ``every_s`` seconds."""
    interactive = bool(getattr(stream, "isatty", lambda: False)())
    last = -math.inf

    def show(status: dict[str, Any], tracker_rate_hz: float) -> None:
        nonlocal last
        line = status_line(status, tracker_rate_hz, duration_s)
        if interactive:
            stream.write("\r" + line + "\x1b[K")
            stream.flush()
        elif time.monotonic() - last >= every_s:
            last = time.monotonic()
            print(line, file=stream, flush=True)

    return show
