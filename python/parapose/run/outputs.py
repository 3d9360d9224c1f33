"""What a run leaves in its output folder besides ``run.mcap``: ``report.json``, ``metrics.json``, the
figures ``tracking.png`` and ``error.png`` and the page ``report.html`` (docs/reports.md), all from the
run's log (so that they describe what the robot did, as the log recorded it)."""

from __future__ import annotations

import dataclasses
import json
from typing import TYPE_CHECKING, Any

import numpy as np

from ..emulate.truth import TruthRecording
from ..errors import InvalidInputError, RunError, RunLogError
from .log import RunLog, read_run_log
from .metrics import run_metrics
from .report_page import REPORT_NAME, run_report

if TYPE_CHECKING:
    from .runner import RunResult

__all__ = ["trajectory_part", "write_results"]


def trajectory_part(log: RunLog, trajectory_start: int, period_s: float) -> RunLog:
    """The ticks of the trajectory (the move to the start left out), its time restarted at 0 s."""
    part = log.select(log.tick >= trajectory_start)
    return dataclasses.replace(part, time_s=part.time_s - trajectory_start * period_s)


def _write_json(result: RunResult, name: str, document: dict[str, Any]) -> None:
    """Write ``name``; an output folder that cannot be written (full, read-only) is a ``RunError``
    ``output_not_written`` that says how the run ended, since the report is not on disk."""
    path = result.out_dir / name
    try:
        path.write_text(json.dumps(document, indent=2, allow_nan=False) + "\n", encoding="utf-8")
    except OSError as error:
        stop = result.report["stop"]
        raise RunError(
            f"cannot write {path} ({error.strerror or error}): the results of this run are not on disk. "
            f"The run ended: {stop['name']} ({stop['code']}) at t = {stop['time_s']:.3f} s: "
            f"{stop['message']}. "
            "Free space in the output folder or give another one (--out)",
            code="output_not_written",
        ) from None
    result.files.append(path)


def _figures(result: RunResult, part: RunLog, truth: TruthRecording | None) -> None:
    from ..sim import plots  # matplotlib only when figures are asked for

    running = part.running()
    if len(running) < 2:
        return
    t = running.time_s
    run = result.run
    responses: list[tuple[str, Any, Any]] = [("estimate", t, running.pose_estimate)]
    errors: list[tuple[str, Any, Any]] = [("estimate", t, running.pose_setpoint - running.pose_estimate)]
    if truth is not None and running.monotonic_ns is not None:
        true_pose = truth.at(running.monotonic_ns)
        responses.insert(0, ("true pose (emulator)", t, true_pose))
        errors.insert(0, ("true pose (emulator)", t, running.pose_setpoint - true_pose))
    samples = running.tracker.select(running.tracker.accepted)
    latency = float(running.metadata.get("tracker_latency_s", "nan"))
    if len(samples) and running.monotonic_ns is not None and np.isfinite(latency):
        capture_ns = samples.arrival_ns - round(latency * 1e9)
        inside = (capture_ns >= running.monotonic_ns[0]) & (capture_ns <= running.monotonic_ns[-1])
        at = np.interp(capture_ns[inside], running.monotonic_ns, t)
        responses.append(("tracker", at, samples.pose[inside]))
        setpoint = np.column_stack([np.interp(at, t, running.pose_setpoint[:, i]) for i in range(6)])
        errors.append(("tracker", at, setpoint - samples.pose[inside]))
    title = f"{run.name}: {run.trajectory.name}, controller {run.controller.name}"
    stop = result.report["stop"]
    if not stop["finished"]:
        title += f" — stopped: {stop['name']} at t = {stop['time_s']:.3f} s"
    window = (1.0 - run.steady_state_fraction) * float(t[-1])
    for name, figure in (
        ("tracking.png", plots.run_tracking_figure(t, running.pose_setpoint, responses, title)),
        ("error.png", plots.run_error_figure(errors, window, title + " — tracking error")),
    ):
        result.files.append(plots.save_figure(figure, result.out_dir / name))


def write_results(result: RunResult, *, figures: bool = True, truth: TruthRecording | None = None) -> None:
    """Write ``report.json``, and from the log ``metrics.json`` and the figures, into ``result.out_dir``.

    The metrics cover the trajectory (not the move to the start), its time from 0 s; against the true
    pose when ``truth`` (an emulator's recording) is given. A log that cannot be read, or a run that
    stopped before the trajectory, leaves ``result.metrics`` None and says why in ``report.json``.
    """
    notes: list[str] = []
    try:
        log = read_run_log(result.log_path, strict=False)
        part = trajectory_part(log, result.plan.trajectory_start, 1.0 / result.run.rate_hz)
        metrics = run_metrics(part, truth, result.run.steady_state_fraction)
        result.metrics = metrics.to_dict()
        _write_json(result, "metrics.json", result.metrics)
        if figures:
            _figures(result, part, truth)
    except (RunLogError, InvalidInputError) as error:
        notes.append(f"no metrics: {error}")
    document = result.to_dict()
    document["notes"] = notes
    _write_json(result, "report.json", document)
    _write_page(result, notes, figures)


def _write_page(result: RunResult, notes: list[str], figures: bool) -> None:
    """Write ``report.html`` (:mod:`parapose.run.report_page`); like the JSON, a folder that cannot be
    written is a ``RunError`` ``output_not_written``."""
    path = result.out_dir / REPORT_NAME
    try:
        run_report(result, notes, figures).write(path)
    except OSError as error:
        raise RunError(
            f"cannot write {path} ({error.strerror or error}); report.json is written. "
            "Free space in the output folder or give another one (--out)",
            code="output_not_written",
        ) from None
    result.files.append(path)
