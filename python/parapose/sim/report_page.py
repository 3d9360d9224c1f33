"""``report.html`` of a simulation folder (docs/reports.md): one run (:func:`simulation_report`) or a
comparison of controllers (:func:`comparison_report`), the metrics beside the scenario's published
figures, the figures inline, the model robot drawn, and the scenario file that produced it."""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING

from ..report import Figure, ReportPage, metric_comparison_table, metrics_table
from .metrics import AXES

if TYPE_CHECKING:
    from .result import SimulationResult
    from .scenario import Reference, Scenario

__all__ = ["REPORT_NAME", "comparison_report", "simulation_report"]

REPORT_NAME = "report.html"
_METRIC_NAMES = {"steady_state": "steady-state error", "nitae": "normalised ITAE"}
_VIEWS = (
    ("true", "metrics", "true pose"),
    ("measured", "metrics_measured", "measured pose (tracker, noise)"),
)


def _published(
    references: Sequence[Reference], against: str, metric: str
) -> list[tuple[str, dict[str, float | None]]]:
    """The scenario's published rows of one metric, in mm and rad (None: not published)."""
    rows = []
    for reference in references:
        if reference.against != against:
            continue
        values = getattr(reference, metric)
        shown = [value * 1e3 if axis < 3 else value for axis, value in enumerate(values)]
        rows.append(
            (
                reference.label,
                {name: v if math.isfinite(v) else None for name, v in zip(AXES, shown, strict=True)},
            )
        )
    return rows


def _status(result: SimulationResult) -> str:
    return "completed" if result.completed else f"{result.status} at {result.stop_time_s:.3f} s"


def _scenario_text(scenario: Scenario) -> str | None:
    """The scenario file's text: the file, or the preset's."""
    source = Path(scenario.source)
    if source.is_file():
        return source.read_text(encoding="utf-8", errors="replace")
    preset = resources.files("parapose.scenarios") / f"{scenario.name}.toml"
    return preset.read_text(encoding="utf-8") if preset.is_file() else None


def _settings(page: ReportPage, scenario: Scenario, results: Sequence[SimulationResult]) -> None:
    section = page.section("Settings")
    section.facts(
        [
            ("scenario", f"{scenario.name} ({scenario.source})"),
            ("description", scenario.description),
            ("plant / model robot", f"{scenario.plant.name} / {scenario.model.name}"),
            ("trajectory", scenario.trajectory_name),
            ("duration", f"{results[0].duration_s:g} s at {1 / scenario.step_s:g} Hz"),
            ("noise seed", results[0].seed),
            ("controllers", ", ".join(result.controller for result in results)),
        ]
    )
    text = _scenario_text(scenario)
    if text is not None:
        section.code(text, "the scenario file")


def _robot_figure(page: ReportPage, result: SimulationResult) -> None:
    from . import plots  # matplotlib only when figures are asked for

    scenario = result.scenario
    start = scenario.model.home if result.pose_setpoint is None else result.pose_setpoint[0]
    drawing = plots.robot_figure(scenario.model, start)
    page.section("Robot").figure(
        Figure.from_matplotlib(drawing, f"the model robot {scenario.model.name} at the start")
    )


def _links(page: ReportPage, out: Path, files: Sequence[Path]) -> None:
    page.section("Files").links(
        (os.path.relpath(path, out), os.path.relpath(path, out), "") for path in files
    )


def simulation_report(
    result: SimulationResult, out: Path, files: Sequence[Path], figures: bool
) -> ReportPage:
    """The page of one run in ``out`` beside ``files`` (its figures inlined from there when ``figures``)."""
    scenario = result.scenario
    page = ReportPage(
        f"Simulation {scenario.name}, controller {result.controller}",
        result.message,
        _status(result),
        result.completed,
    )
    section = page.section("Tracking metrics")
    views = _VIEWS if scenario.measurement_differs else _VIEWS[:1]
    for against, key, what in views:
        metrics = getattr(result, key)
        section.table(metrics_table(metrics, f"errors of the {what}; x, y, z in mm, angles in deg"))
        for metric in ("steady_state", "nitae"):
            published = _published(scenario.references, against, metric)
            if published:
                section.table(
                    metric_comparison_table(
                        [(result.controller, metrics, _status(result))],
                        published,
                        metric,
                        f"{_METRIC_NAMES[metric]} of the {what} beside the published figures",
                    )
                )
    if figures:
        shown = page.section("Figures")
        for path in files:
            if path.suffix == ".png":
                shown.figure(Figure.from_file(path, path.name))
        _robot_figure(page, result)
    _settings(page, scenario, [result])
    _links(page, out, files)
    return page


def comparison_report(results: Sequence[SimulationResult], out: Path, files: Sequence[Path]) -> ReportPage:
    """The page of a comparison in ``out``: a thesis-style table per metric and pose with the published
    rows, ``compare.png`` and the links to each controller's own page."""
    scenario = results[0].scenario
    completed = all(result.completed for result in results)
    page = ReportPage(
        f"Comparison on {scenario.name}: {', '.join(result.controller for result in results)}",
        scenario.description,
        "all completed" if completed else "some runs did not complete",
        completed,
    )
    section = page.section("Tracking metrics")
    views = _VIEWS if scenario.measurement_differs else _VIEWS[:1]
    for against, key, what in views:
        for metric in ("steady_state", "nitae"):
            section.table(
                metric_comparison_table(
                    [(r.controller, getattr(r, key), _status(r)) for r in results],
                    _published(scenario.references, against, metric),
                    metric,
                    f"{_METRIC_NAMES[metric]} of the {what}; x, y, z in mm, angles in deg",
                )
            )
    shown = page.section("Figures")
    for path in files:
        if path.parent == out and path.suffix == ".png":
            shown.figure(Figure.from_file(path, path.name))
    _robot_figure(page, results[0])
    _settings(page, scenario, results)
    _links(page, out, [path for path in files if path.suffix != ".png" or path.parent == out])
    return page
