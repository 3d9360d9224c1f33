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
3. the runtime runs the move and the trajectory as one run (one log, written into the output folder
   from the first tick: a killed run leaves it readable to within 0.25 s of the kill; the metrics
   cover the trajectory only), with a live status line; Ctrl-C (``stop_requested``), SIGTERM and
   SIGHUP (``termination_signal``: ``kill``, systemd, a closed terminal or SSH session) ask for a
   controlled stop, and a second signal changes nothing;
4. the report, ``metrics.json`` and the figures are written into the output folder (the signals still
   held off until they are).

Before the run, a log that a killed run left in the output folder (it has no footer: the runtime never
finalised it) is set aside as ``run-killed-<time>.mcap`` rather than overwritten, and it and any other
unfinished log nearby are named on the ``parapose.run`` logger (stderr by default) and in the report.
"""

from __future__ import annotations

import logging
import math
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal, cast

import numpy as np
from numpy.typing import NDArray

from .. import _core
from ..errors import ParaposeError, RunError, UnreachablePoseError
from ..robot.feasibility import TrajectoryReport
from ..sim.metrics import json_nulls
from ..sim.trajectory import Trajectory, jerk_limited_move
from .file import DriverSpec, RunFile, import_driver_module
from .mcap_records import log_is_finalised
from .view_keys import live_view

if TYPE_CHECKING:
    from .._core import ActuatorsConfig, LimitsConfig, TrackerConfig

__all__ = [
    "RunEnded",
    "RunError",
    "RunResult",
    "StartPlan",
    "check_trajectory",
    "controlled_run",
    "find_unfinished_logs",
    "load_driver",
    "plan_start",
    "read_start_state",
    "run_experiment",
    "trajectory_report",
]

LOG_NAME = "run.mcap"
"""The log's file name in the output folder."""
KILLED_LOG_PATTERN = "run-killed-*.mcap"
"""The names a killed run's log is set aside under, in its output folder."""
LEGACY_STAGING_PATTERN = "/dev/shm/parapose-run-*.mcap"
"""Where earlier versions staged the log during a run (tmpfs): a killed run of theirs left it there."""
STOP_SIGNALS = {
    signal.SIGINT: "stop_requested",
    signal.SIGTERM: "termination_signal",
    signal.SIGHUP: "termination_signal",
}
"""The signals that stop a run under control, and the runtime's stop code of each."""
_LOG = logging.getLogger("parapose.run")
_IN_PROGRESS_S = 5.0
"""A log modified this recently may be another run's in progress (the logger writes every 0.25 s): not
taken for a killed run's."""
_FLAG_FAULT = 1
"""Bit of the actuator state's flags: a fault (docs/wire-formats.md)."""
_POLL_S = 0.2
"""The status line's refresh interval, s."""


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
        Whether a signal (Ctrl-C, SIGTERM, SIGHUP) asked for the stop.
    signal : str or None
        Which: ``"SIGINT"``, ``"SIGTERM"``, ``"SIGHUP"``.
    unfinished_logs : list of Path
        Logs of killed runs found before this one (see :func:`find_unfinished_logs`).
    files : list of Path
        What was written.
    metrics : dict or None
        The metrics of the trajectory part (see :mod:`parapose.run.log`).
    """

    run: RunFile
    out_dir: Path
    plan: StartPlan
    report: dict[str, Any]
    interrupted: bool = False
    signal: str | None = None
    unfinished_logs: list[Path] = field(default_factory=list)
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
        return json_nulls(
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
                "signal": self.signal,
                "unfinished_logs": [os.fspath(path) for path in self.unfinished_logs],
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


def _start(
    run: RunFile,
    setpoints: NDArray[np.float64],
    actuators: Any,
    log_path: Path,
    metadata: dict[str, Any],
    program: str,
    view: _core.ViewServer | None = None,
) -> Any:
    # The run file's reader checked the settings (keys, types, ranges, choices) for the core. A joint
    # program needs no tracker.
    tracker = None if run.tracker.kind == "none" or program == "joints" else run.tracker.settings
    limits = cast("LimitsConfig", dict(run.limits))
    if tracker is None:  # angle-only by design: no degrade, no stop for a tracker that never comes
        limits["tracker_degrade_after_s"] = math.inf
        limits["tracker_stop_after_s"] = math.inf
    described = {"experiment": run.name, "source": run.source, "model": run.model_name, **metadata}
    try:
        return _core.start_run(
            run.model._model,
            setpoints,
            1.0 / run.rate_hz,
            actuators=actuators,
            tracker=cast("TrackerConfig | None", tracker),
            controller=run.controller.spec,
            actuators_model=cast("ActuatorsConfig", run.actuator_models),
            estimator=run.controller.estimator,
            mode=cast('Literal["setpoint", "voltage"]', run.mode),
            limits=limits,
            tracker_latency_s=run.tracker_latency_s,
            tracker_interval_s=1.0 / run.tracker_rate_hz,
            exchange_timeout_s=run.exchange_timeout_s,
            realtime=run.realtime,
            wake_spin_s=run.wake_spin_s,
            log_path=log_path,
            log_decimation=run.log_decimation,
            metadata=described,
            program=cast('Literal["poses", "joints"]', program),
            view=view,
        )
    except (_core.RunError, _core.SimulationError, _core.ActuatorError) as error:
        raise _refused(error) from None


def find_unfinished_logs(out: Path) -> list[Path]:
    """Logs that killed runs left, before a run into ``out``: a log the runtime never finalised (no MCAP
    footer) as ``out/run.mcap`` (set aside here as ``out/run-killed-<time>.mcap``, so that the new run
    does not overwrite it), in the sibling output folders (``out/../*/run.mcap``), and the staging files
    of earlier versions under ``/dev/shm``. Each is named on the ``parapose.run`` logger. A log written
    to in the last 5 s is left alone (another run may be writing it)."""

    def unfinished(path: Path) -> bool:
        return (
            path.is_file()
            and time.time() - path.stat().st_mtime > _IN_PROGRESS_S
            and not log_is_finalised(path)
        )

    found: list[Path] = []
    current = out / LOG_NAME
    if not current.is_symlink() and unfinished(current):
        stamp = time.strftime("%Y%m%d-%H%M%S", time.localtime(current.stat().st_mtime))
        kept = out / KILLED_LOG_PATTERN.replace("*", stamp)
        os.replace(current, kept)
        _LOG.warning("%s: a log left by a killed run (never finalised); kept as %s", current, kept)
        found.append(kept)
    siblings = sorted(out.parent.glob(f"*/{LOG_NAME}")) if out.parent != out else []
    legacy = sorted(Path(LEGACY_STAGING_PATTERN).parent.glob(Path(LEGACY_STAGING_PATTERN).name))
    for path in [*siblings, *legacy]:
        if path.parent != out and unfinished(path):
            _LOG.warning(
                "%s: a log left by a killed run (never finalised); read it with parapose runlog", path
            )
            found.append(path)
    return found


class _StopSignals:
    """While a run goes on (and its results are written), :data:`STOP_SIGNALS` ask for its controlled
    stop instead of ending the process; the first one's code wins and later ones change nothing, so a
    second Ctrl-C or SIGTERM cannot skip the safe state. Python runs the handler in the main thread
    (``RuntimeRun.wait`` lets it run every 5 ms); elsewhere the process's handlers are left alone."""

    def __init__(self) -> None:
        self.received: int | None = None
        self._handle: Any = None
        self._previous: dict[int, Any] = {}

    def __enter__(self) -> _StopSignals:
        if threading.current_thread() is threading.main_thread():
            for number in STOP_SIGNALS:
                self._previous[number] = signal.signal(number, self._on_signal)
        return self

    def __exit__(self, *_: object) -> None:
        for number, previous in self._previous.items():
            signal.signal(number, signal.SIG_DFL if previous is None else previous)

    @property
    def name(self) -> str | None:
        """The first signal's name, e.g. ``"SIGTERM"``."""
        return None if self.received is None else signal.Signals(self.received).name

    def _on_signal(self, number: int, _frame: Any) -> None:
        if self.received is None:
            self.received = number
        if self._handle is not None:
            self._handle.stop(STOP_SIGNALS[signal.Signals(self.received)])

    def attach(self, handle: Any) -> None:
        """Stop ``handle`` at the next signal (at once when one came while it started)."""
        self._handle = handle
        if self.received is not None:
            handle.stop(STOP_SIGNALS[signal.Signals(self.received)])


def _watch(handle: Any, on_status: StatusCallback | None) -> dict[str, Any]:
    """Wait for the run's end, calling ``on_status``. Whatever goes wrong here (the callback raises),
    the run is stopped and its controlled stop waited for before the error goes on."""
    last_samples, last_time = 0, time.monotonic()
    try:
        while True:
            report = handle.wait(_POLL_S)
            if report is not None:
                return dict(report)
            if on_status is not None:
                status = handle.status()
                now = time.monotonic()
                rate = (int(status["tracker_samples"]) - last_samples) / max(now - last_time, 1e-9)
                last_samples, last_time = int(status["tracker_samples"]), now
                on_status(status, rate)
    except BaseException:
        handle.stop()
        handle.wait()
        raise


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
    plan = plan_start(run, read_start_state(driver))
    metadata = {
        "controller_name": run.controller.name,
        "trajectory": run.trajectory.name,
        "trajectory_start_tick": plan.trajectory_start,
        "tracker_kind": run.tracker.kind,
    }
    with controlled_run(run, driver, plan.setpoints, out, metadata=metadata, on_status=on_status) as ended:
        result = RunResult(
            run=run,
            out_dir=out,
            plan=plan,
            report=ended.report,
            interrupted=ended.signal is not None,
            signal=ended.signal,
            unfinished_logs=ended.unfinished_logs,
        )
        if write:
            from . import outputs  # reading the log and plotting: after the loop has ended

            outputs.write_results(result, figures=figures, truth=truth)
    return result


def read_start_state(driver: Any) -> NDArray[np.float64]:
    """The actuators' angles before a run, rad (6,); a :class:`RunError` ``no_initial_state`` (no
    answer within 1 s) or ``actuator_fault`` (the state's fault flag)."""
    try:
        angles, _, flags = _core.read_actuator_state(driver, timeout_s=1.0)
    except _core.RunError as error:
        raise _refused(error) from None
    if flags & _FLAG_FAULT:
        raise RunError(
            f"the actuators report a fault (state flags {flags:#06x}); clear it on the robot before a run",
            code="actuator_fault",
        )
    return np.asarray(angles, dtype=np.float64)


@dataclass(frozen=True)
class RunEnded:
    """How a :func:`controlled_run` ended: the runtime's ``report``, the first stop ``signal``'s name
    (``"SIGINT"``, ``"SIGTERM"``, ``"SIGHUP"``; None without one) and the killed runs' logs found
    before it."""

    report: dict[str, Any]
    signal: str | None
    unfinished_logs: list[Path]


@contextmanager
def controlled_run(
    run: RunFile,
    driver: Any,
    setpoints: NDArray[np.float64],
    out: Path,
    *,
    metadata: dict[str, Any],
    program: Literal["poses", "joints"] = "poses",
    on_status: StatusCallback | None = None,
) -> Iterator[RunEnded]:
    """Run ``setpoints`` (poses, or joint angles with ``program="joints"``) to their end or a
    controlled stop, logging to ``out/run.mcap`` (a killed run's log set aside first); the stop
    signals (:data:`STOP_SIGNALS`) ask for the controlled stop and stay held off while the ``with``
    body writes the results.

    Raises
    ------
    RunError
        The runtime refused the setpoints or a setting (nothing moved), or the log could not be
        written.
    """
    unfinished = find_unfinished_logs(out)
    with _StopSignals() as signals, live_view(run.model, run.view) as view:
        try:
            handle = _start(run, setpoints, driver, out / LOG_NAME, metadata, program, view)
            signals.attach(handle)
            report = _watch(handle, on_status)
        except _core.RunError as error:  # a log that could not be written, a loop thread that died
            raise _refused(error) from None
        yield RunEnded(report, signals.name, unfinished)


def print_status(duration_s: float, stream: Any = sys.stderr, every_s: float = 5.0) -> StatusCallback:
    """A status callback: on a terminal it rewrites one line at each call; elsewhere (a log file, CI) it
    prints a line every ``every_s`` seconds."""
    interactive = bool(getattr(stream, "isatty", lambda: False)())
    last = -math.inf

    def show(status: dict[str, Any], tracker_rate_hz: float) -> None:
        nonlocal last, interactive, every_s
        line = status_line(status, tracker_rate_hz, duration_s)
        try:
            if interactive:
                stream.write("\r" + line + "\x1b[K")
                stream.flush()
            elif time.monotonic() - last >= every_s:
                last = time.monotonic()
                print(line, file=stream, flush=True)
        except (OSError, ValueError):  # the terminal is gone (SIGHUP, a dropped SSH session): stop showing
            interactive, every_s = False, math.inf

    return show
