"""The HTML reports opened in a real headless browser (Debian's Chromium over the DevTools protocol,
``tests/browser.py``): every image loaded, no console error, nothing fetched from outside the page,
and in a full-page screenshot each figure drawn where it is (its pixels those of the PNG it inlines).

The pages are made by the commands themselves: a run (through a Python actuator driver, in process),
``simulate --out`` (one run and a comparison), ``calibrate`` and the demo's index.
"""

from __future__ import annotations

import io
import math
import re
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from parapose.cli.demo_index import write_index
from parapose.cli.main import main
from parapose.robot.robot import Robot
from parapose.run.file import load_run_string
from parapose.run.runner import run_experiment
from parapose.sim import plots

sys.path.insert(0, str(Path(__file__).parent))
from browser import Browser, PageCheck, chromium
from runfiles import thesis_run

pytestmark = pytest.mark.skipif(chromium() is None, reason="no Chromium: run 'make browser' (apt)")

MIN_INK_FRACTION = 0.02
"""Least share of a figure's pixels in the screenshot that are not the white background."""
MIN_CORRELATION = 0.9
"""Least correlation of a figure's screenshot pixels with its PNG scaled to the drawn size."""
_CELL_PX = 8


class _RobotAtHome:
    """Actuators that always answer the thesis robot's home angles (so the run stops on its error)."""

    def __init__(self) -> None:
        robot = Robot.preset("thesis")
        self.angles = tuple(float(a) for a in robot.ik(robot.home))

    def read_state(self, timeout_s: float) -> tuple[tuple[float, ...], None, int]:
        return self.angles, None, 0

    def exchange(
        self, sequence: int, mode: str, values: tuple[float, ...], timeout_s: float
    ) -> tuple[tuple[float, ...], None, int]:
        return self.angles, None, 0


def _cli(*argv: object) -> None:
    assert main([str(arg) for arg in argv]) == 0, argv


@pytest.fixture(scope="module")
def pages(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    out = tmp_path_factory.mktemp("reports")
    run = load_run_string(thesis_run(0.5, sections='[tracker]\nkind = "none"\n[loop]\nrealtime = false\n'))
    result = run_experiment(run, out / "run", actuators=_RobotAtHome())
    _cli(
        "simulate", "thesis-nonlinear", "--controller", "thesis-ga-pid", "--duration", 1, "--out", out / "sim"
    )
    _cli(
        "simulate",
        "thesis-linear",
        "--compare",
        "open-loop,thesis-pid",
        "--duration",
        1,
        "--out",
        out / "cmp",
    )
    cal = out / "cal"
    cal.mkdir()
    _cli(
        "calibrate",
        "plan",
        "--robot",
        "thesis-ruler",
        "--n",
        24,
        "--candidates",
        300,
        "--out",
        cal / "plan.csv",
    )
    _cli("calibrate", "synthesize", "--plan", cal / "plan.csv", "--truth", "thesis-as-built",
         "--noise-mm", 0.03, "--out", cal / "data.csv")  # fmt: skip
    _cli("calibrate", cal / "data.csv", "--robot", "thesis-ruler", "--out", cal / "calibrated.toml")
    thesis = Robot.preset("thesis")
    plots.save_figure(plots.robot_figure(thesis, thesis.home), out / "robot.png")  # as the demo does
    files = [path for path in out.rglob("*") if path.is_file()]
    index = write_index(out, files, ["a table\n-------\n1  2"], None)
    assert result.files[-1].name == "report.html"
    return {
        "run": out / "run" / "report.html",
        "simulation": out / "sim" / "report.html",
        "comparison": out / "cmp" / "report.html",
        "comparison part": out / "cmp" / "thesis-pid" / "report.html",
        "calibration": cal / "report.html",
        "index": index,
    }


@pytest.fixture(scope="module")
def browser() -> Browser:
    with Browser() as session:
        yield session


def _drawn_like_its_png(check: PageCheck, image: dict[str, object], png: bytes) -> float:
    """Correlation of the figure's screenshot pixels with its PNG, both averaged (grey) on a grid of
    :data:`_CELL_PX` cells so that the browser's and Pillow's resampling of thin lines do not count."""
    region = Image.fromarray(check.region(image)).convert("L")
    cells = (max(1, region.width // _CELL_PX), max(1, region.height // _CELL_PX))
    drawn = np.asarray(region.resize(cells, Image.Resampling.BOX), dtype=float)
    source = Image.open(io.BytesIO(png)).convert("L").resize(cells, Image.Resampling.BOX)
    return float(np.corrcoef(drawn.ravel(), np.asarray(source, dtype=float).ravel())[0, 1])


def _inlined_pngs(page: Path) -> list[bytes]:
    import base64

    found = re.findall(r'src="data:image/png;base64,([A-Za-z0-9+/=]+)"', page.read_text(encoding="utf-8"))
    return [base64.b64decode(data) for data in found]


@pytest.mark.parametrize(
    ("name", "figures"),
    [
        ("run", 3),
        ("simulation", 3),
        ("comparison", 2),
        ("comparison part", 3),
        ("calibration", 3),
        ("index", 1),
    ],
)
def test_the_page_opens_with_every_figure_drawn(
    pages: dict[str, Path], browser: Browser, name: str, figures: int
) -> None:
    page = pages[name]
    check = browser.check(page)
    assert check.console_errors == []
    assert check.external == [] and all(url.startswith("data:") for url in check.resources)
    assert len(check.images) == figures
    for image, png in zip(check.images, _inlined_pngs(page), strict=True):
        assert image["complete"] and image["naturalWidth"] > 0 and image["naturalHeight"] > 0, image
        assert image["width"] > 300 and math.isclose(
            image["height"] / image["width"], image["naturalHeight"] / image["naturalWidth"], rel_tol=0.02
        ), image
        region = check.region(image)
        ink = float((region.min(axis=2) < 200).mean())
        assert ink > MIN_INK_FRACTION, (image["alt"], ink)
        assert _drawn_like_its_png(check, image, png) > MIN_CORRELATION, image["alt"]


def test_the_checks_see_a_broken_image_and_a_console_error(tmp_path: Path, browser: Browser) -> None:
    page = tmp_path / "broken.html"
    page.write_text(
        '<!DOCTYPE html><html><body><img src="data:image/png;base64,AAAA" width="100" height="50">'
        "<script>console.error('boom')</script></body></html>",
        encoding="utf-8",
    )
    check = browser.check(page)
    assert check.images[0]["naturalWidth"] == 0
    assert any("boom" in error for error in check.console_errors)


def test_the_run_page_names_the_stop_and_its_code(pages: dict[str, Path]) -> None:
    text = pages["run"].read_text(encoding="utf-8")
    assert "How the run ended" in text and "(code " in text and "Loop timing" in text
    assert "thesis tables 5.7/5.10" in text  # the published figures beside the run's


def test_the_index_links_every_report_and_each_link_resolves(pages: dict[str, Path]) -> None:
    index = pages["index"]
    links = re.findall(r'<a href="([^"]+)"', index.read_text(encoding="utf-8"))
    reports = {link for link in links if link.endswith("report.html")}
    assert reports == {"run/report.html", "sim/report.html", "cmp/report.html", "cmp/open-loop/report.html",
                       "cmp/thesis-pid/report.html", "cal/report.html"}  # fmt: skip
    assert all((index.parent / link).is_file() for link in links)
