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

import math
import os
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal, cast

import numpy as np
from numpy.typing import NDArray

from .. import _core
from ..errors import RunError
from ..sim.metrics import json_nulls
from .file import RunFile
from .start import (
    StartPlan,
    check_trajectory,
    core_refusal,
    load_driver,
    plan_start,
    read_start_state,
    trajectory_report,
)
from .status import StatusCallback, print_status
from .stop_signals import StopSignals
from .unfinished_logs import LOG_NAME, find_unfinished_logs
from .view_keys import live_view

if TYPE_CHECKING:
    from .._core import ActuatorsConfig, LimitsConfig, TrackerConfig

__all__ = [
    "LOG_NAME",
    "RunEnded",
    "RunError",
    "RunResult",
    "StartPlan",
    "StatusCallback",
    "check_trajectory",
    "controlled_run",
    "find_unfinished_logs",
    "load_driver",
    "plan_start",
    "print_status",
    "read_start_state",
    "run_experiment",
    "trajectory_report",
]

_POLL_S = 0.2
"""The status line's refresh interval, s."""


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
                "setpoint_source": "trajectory" if self.run.setpoint is None else "stream",
                "move_to_start_s": 0.0 if plan.move is None else plan.move.duration,
                "trajectory_start_tick": plan.trajectory_start,
                "interrupted": self.interrupted,
                "signal": self.signal,
                "unfinished_logs": [os.fspath(path) for path in self.unfinished_logs],
                "report": self.report,
                "metrics": self.metrics,
            }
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
            setpoint=None if run.setpoint is None or program == "joints" else run.setpoint.core_dict(),
        )
    except (_core.RunError, _core.SimulationError, _core.ActuatorError) as error:
        raise core_refusal(error) from None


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
    signals (:data:`~parapose.run.stop_signals.STOP_SIGNALS`) ask for the controlled stop and stay
    held off while the ``with`` body writes the results.

    Raises
    ------
    RunError
        The runtime refused the setpoints or a setting (nothing moved), or the log could not be
        written.
    """
    unfinished = find_unfinished_logs(out)
    with StopSignals() as signals, live_view(run.model, run.view) as view:
        try:
            handle = _start(run, setpoints, driver, out / LOG_NAME, metadata, program, view)
            signals.attach(handle)
            report = _watch(handle, on_status)
        except _core.RunError as error:  # a log that could not be written, a loop thread that died
            raise core_refusal(error) from None
        yield RunEnded(report, signals.name, unfinished)
