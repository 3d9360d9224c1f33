"""``report.html`` of ``parapose calibrate`` (docs/reports.md), beside the calibrated robot file: the
terminal's tables (pose errors beside the thesis's table 5.5), the figures, the calibrated robot
drawn at home, the robot file written and the command that produced it."""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from parapose.report import Figure, ReportPage, Table
from parapose.robot.stewart import StewartRobot

if TYPE_CHECKING:
    from matplotlib.figure import Figure as MplFigure

    from parapose.calibrate import CalibrationResult

__all__ = ["REPORT_NAME", "TableBlock", "write_calibration_report"]

REPORT_NAME = "report.html"
TableBlock = tuple[str, Sequence[str] | None, Sequence[Sequence[Any]]]
"""A table of the command's output: title, header (None: a key/value block), rows."""

_CAPTIONS = {
    "singular_values.png": "singular values of the scaled identification Jacobian",
    "residuals.png": "pose errors before (nominal) and after (calibrated), mm and deg",
}


def write_calibration_report(
    result: CalibrationResult,
    tables: Sequence[TableBlock],
    figures: Mapping[str, MplFigure],
    files: Sequence[Path],
) -> Path:
    """Write ``report.html`` into the folder of the calibrated robot file (``files[0]``); return its path."""
    from parapose.sim import plots  # matplotlib only when figures are drawn

    folder = files[0].parent
    page = ReportPage(
        f"Calibration of '{result.nominal.name}' → '{result.robot.name}'",
        f"{result.samples} measurements from {result.source}",
        "converged" if result.converged else f"NOT converged: {result.message}",
        result.converged,
    )
    section = page.section("Results")
    for title, header, rows in tables:
        if header is None:
            section.text(title).facts((str(row[0]), row[1]) for row in rows)
        else:
            section.table(Table(header, rows, title))
    shown = page.section("Figures")
    for name, figure in figures.items():
        shown.figure(Figure.from_matplotlib(figure, f"{name}: {_CAPTIONS.get(name, name)}"))
    if not isinstance(result.robot, StewartRobot):  # the drawing is of cranks (a strut robot: its table)
        drawing = plots.robot_figure(result.robot, result.robot.home)
        shown.figure(Figure.from_matplotlib(drawing, f"the calibrated robot {result.robot.name} at home"))
    page.section("The calibrated robot file").code(files[0].read_text(encoding="utf-8"), files[0].name)
    page.section("Files").links((os.path.relpath(path, folder), path.name, "") for path in files)
    return page.write(folder / REPORT_NAME)
