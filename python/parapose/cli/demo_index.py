"""``index.html`` of ``parapose demo`` (docs/reports.md): a link to every part's ``report.html`` and to
every file written, the terminal's tables (the thesis's figures beside), and the robot drawn."""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

from parapose.report import Figure, ReportPage

__all__ = ["INDEX_NAME", "write_index"]

INDEX_NAME = "index.html"


def _label(out: Path, page: Path) -> str:
    """What a part's page is, from its folder: ``simulation/thesis-pid`` → that folder's name path."""
    folder = page.parent.relative_to(out)
    return "the demo's folder" if folder == Path() else folder.as_posix()


def write_index(
    out: Path, files: Sequence[Path], text: Sequence[str], failure: str | None, notes: Sequence[str] = ()
) -> Path:
    """Write ``out/index.html``: links to the reports under ``out`` and to ``files``, the text blocks
    ``text`` as they were printed, and ``out/robot.png`` inline when it is there; the verdict names the
    ``notes`` (figures not judged); return its path."""
    verdict = "passed" if failure is None else f"failed: {failure}"
    page = ReportPage(
        "Parapose demo",
        "Every part of the demo: the kinematics tour, the closed-loop simulation and the real-time "
        "experiment on the emulators, each with its own report.",
        verdict + "".join(f"; {note}" for note in notes),
        failure is None,
    )
    reports = sorted(out.rglob("report.html"))
    page.section("Reports").links(
        (os.path.relpath(path, out), _label(out, path), "report.html") for path in reports
    )
    robot = out / "robot.png"
    if robot.is_file():
        page.section("Robot").figure(Figure.from_file(robot, "the thesis robot at home"))
    tables = page.section("Tables (as printed; published figures are the thesis's)")
    for block in text:
        tables.code(block)
    page.section("Files").links((os.path.relpath(path, out), Path(path).name, "") for path in files)
    return page.write(out / INDEX_NAME)
