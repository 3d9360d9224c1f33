"""``report.html`` of a run (docs/reports.md): the stop and its code, the metrics (beside the thesis's
where a scenario preset publishes figures for the run's trajectory), the loop's timing, the figures,
the robot drawn at the start of the trajectory, and the run file that produced it."""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..report import Figure, ReportPage, Section, Table, metric_comparison_table, metrics_table
from ..sim.scenario import Scenario, list_scenarios

if TYPE_CHECKING:
    from .runner import RunResult

__all__ = ["REPORT_NAME", "run_report"]

REPORT_NAME = "report.html"
_FIGURES = {
    "tracking.png": "setpoint and responses per axis (mm, deg)",
    "error.png": "tracking error per axis, steady-state window shaded (mm, deg)",
}
_METRIC_VIEWS = {
    "metrics": "true pose (the emulator's recording)",
    "metrics_measured": "pose estimate of the runtime",
    "metrics_tracker": "tracker samples (at their capture instant)",
}


def _published(result: RunResult) -> list[tuple[str, dict[str, float | None]]]:
    """The tracker-pose steady-state rows that scenario presets on the run's trajectory publish."""
    rows = []
    for name in list_scenarios():
        scenario = Scenario.preset(name)
        if scenario.trajectory_name != result.run.trajectory.name:
            continue
        for reference in scenario.references:
            if reference.against == "measured":
                values = [v * 1e3 if axis < 3 else v for axis, v in enumerate(reference.steady_state)]
                axes = ("x", "y", "z", "alpha", "beta", "gamma")
                rows.append(
                    (reference.label, {a: v if v == v else None for a, v in zip(axes, values, strict=True)})
                )
    return rows


def _stop_section(page: ReportPage, result: RunResult) -> None:
    stop = result.report["stop"]
    facts: list[tuple[str, Any]] = [
        ("stop", f"{stop['name']} (code {stop['code']})"),
        ("at", f"tick {stop['tick']}, t = {stop['time_s']:.3f} s"),
        ("message", stop["message"]),
    ]
    if stop.get("detail"):
        facts.append(("detail", stop["detail"]))
    if result.interrupted:
        facts.append(("interrupted by", result.signal or "a signal"))
    page.section("How the run ended").facts(facts)


def _metrics_section(page: ReportPage, result: RunResult, notes: list[str]) -> None:
    section = page.section("Tracking metrics (trajectory part, t from 0 s)")
    if result.metrics is None:
        section.text("No metrics: " + ("; ".join(notes) or "the run stopped before its trajectory."))
        return
    for key, what in _METRIC_VIEWS.items():
        metrics = result.metrics.get(key)
        if isinstance(metrics, dict):
            section.table(metrics_table(metrics, f"errors of the {what}; x, y, z in mm, angles in deg"))
    tracker = result.metrics.get("metrics_tracker")
    published = _published(result)
    if published:
        status = "finished" if result.finished else result.report["stop"]["name"]
        section.table(
            metric_comparison_table(
                [(result.run.controller.name, tracker if isinstance(tracker, dict) else None, status)],
                published,
                "steady_state",
                "steady-state error of the tracker pose beside the published figures",
            )
        )


def _timing_section(page: ReportPage, result: RunResult) -> None:
    report = result.report
    timing = report["timing"]
    rows = [
        [name.replace("_", " "), *(None if timing[name][k] is None else timing[name][k] * 1e6 for k in keys)]
        for name in ("period_error", "lateness", "compute")
        if isinstance(timing.get(name), dict)
        for keys in [("p50_s", "p99_s", "max_s")]
    ]
    section = page.section("Loop timing")
    section.facts(
        [
            ("ticks", timing["ticks"]),
            ("period", f"{timing['period_s'] * 1e3:g} ms"),
            ("overruns", f"{timing['overruns']} (largest {timing['max_overrun_s'] * 1e3:.3f} ms)"),
            ("skipped deadlines", timing.get("skipped_deadlines")),
            ("SCHED_FIFO", report.get("sched_fifo")),
            ("memory lock", report.get("memory_lock")),
            ("missed replies", report.get("missed_replies")),
            ("telemetry dropped", report.get("telemetry_dropped")),
        ]
    )
    section.table(Table(["", "p50 (µs)", "p99 (µs)", "max (µs)"], rows, "per tick"))
    for side in ("tracker", "actuators"):
        stats = report.get(side)
        if isinstance(stats, dict):
            section.facts([(f"{side} {key}", value) for key, value in stats.items()])


def _settings_section(page: ReportPage, result: RunResult) -> None:
    run = result.run
    section = page.section("Settings")
    section.facts(
        [
            ("experiment", run.name),
            ("run file", run.source),
            ("controller", run.controller.name),
            ("model robot", run.model_name),
            ("trajectory", f"{run.trajectory.name} ({run.trajectory.duration:g} s)"),
            ("loop", f"{run.rate_hz:g} Hz, mode {run.mode}, realtime {run.realtime}"),
            ("tracker", run.tracker.kind),
            ("actuators", run.actuators.kind),
        ]
    )
    source = Path(run.source)
    if source.is_file():
        section.code(source.read_text(encoding="utf-8", errors="replace"), f"the run file {source.name}")


def run_report(result: RunResult, notes: list[str], figures: bool = True) -> ReportPage:
    """The page of ``result`` (its figures read from ``result.out_dir``; the robot drawn when
    ``figures``); ``notes`` say why metrics are missing."""
    stop = result.report["stop"]
    run = result.run
    page = ReportPage(
        f"Run {run.name}: {run.trajectory.name}, controller {run.controller.name}",
        run.description,
        "finished"
        if result.finished
        else f"stopped: {stop['name']} (code {stop['code']}) at t = {stop['time_s']:.3f} s",
        result.finished,
    )
    _stop_section(page, result)
    _metrics_section(page, result, notes)
    shown = page.section("Figures")
    for name, caption in _FIGURES.items():
        if (result.out_dir / name).is_file():
            shown.figure(Figure.from_file(result.out_dir / name, f"{name}: {caption}"))
    if figures:
        from ..sim import plots  # matplotlib only when figures are asked for

        drawing = plots.robot_figure(run.model, run.trajectory.poses[0])
        shown.figure(
            Figure.from_matplotlib(drawing, f"the model robot {run.model_name} at the trajectory's start")
        )
    _timing_section(page, result)
    _settings_section(page, result)
    _files_section(page.section("Files"), result)
    return page


def _files_section(section: Section, result: RunResult) -> None:
    section.links(
        (os.path.relpath(path, result.out_dir), Path(path).name, "")
        for path in [*result.files, result.log_path]
        if Path(path).exists()
    )
