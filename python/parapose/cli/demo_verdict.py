"""The robot part's verdict in ``parapose demo``: each figure the demo bounds is judged only on a run whose
loop timing was sound (:mod:`parapose.run.disturbance`); a run the machine disturbed twice is reported as
*not judged*, visibly, instead of failing, and an undisturbed run out of bound still fails."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from parapose.run.disturbance import JudgedRun

from .common import format_table

__all__ = ["Check", "Verdict", "verdict_table", "verdicts"]

NOT_JUDGED = "not judged"


@dataclass(frozen=True)
class Check:
    """One bounded figure of one controller's run.

    Attributes
    ----------
    controller : str
        Whose run.
    what : str
        The figure, as printed ("tracker steady state x, y, z (mm)").
    bound : float
        The largest value that passes, in the figure's unit.
    values : callable
        The run's values of the figure (a finished run; ``inf`` where it has none).
    """

    controller: str
    what: str
    bound: float
    values: Callable[[JudgedRun], list[float]]


@dataclass(frozen=True)
class Verdict:
    """The verdict of a run on one check: ``passed`` None when not judged."""

    controller: str
    what: str
    figure: str
    bound: str
    passed: bool | None
    note: str

    def as_json(self) -> dict[str, Any]:
        """The row, JSON-ready."""
        return {
            "controller": self.controller,
            "check": self.what,
            "figure": self.figure,
            "bound": self.bound,
            "passed": self.passed,
            "verdict": self.note,
        }

    def problem(self) -> str | None:
        """The failure to report (None when it passed or was not judged)."""
        if self.passed is not False:
            return None
        return f"{self.controller}'s {self.what} {self.figure} exceeds {self.bound}"


def _disturbed(judged: JudgedRun) -> str | None:
    return None if judged.disturbance is None else f"{NOT_JUDGED}: {judged.disturbance}"


def verdicts(runs: dict[str, JudgedRun], checks: Sequence[Check]) -> list[Verdict]:
    """For every run "finished" and then each of its ``checks``: passed, failed, or not judged (its loop
    disturbed after the rerun)."""
    rows = []
    for controller, judged in runs.items():
        not_judged = _disturbed(judged)
        stop = judged.result.report["stop"]
        finished = bool(stop["finished"])
        figure = "finished" if finished else f"{stop['name']} at {stop['time_s']:.2f} s"
        rows.append(
            Verdict(
                controller,
                "run",
                figure,
                "finished",
                None if not_judged and not finished else finished,
                not_judged if not_judged and not finished else ("pass" if finished else "FAIL"),
            )
        )
        for check in checks:
            if check.controller != controller:
                continue
            values = check.values(judged)
            shown = "[" + ", ".join("-" if math.isinf(v) else f"{v:.4f}" for v in values) + "]"
            bound = f"{check.bound:g}"
            if not_judged:
                rows.append(Verdict(controller, check.what, shown, bound, None, not_judged))
                continue
            passed = finished and max(values) <= check.bound
            rows.append(Verdict(controller, check.what, shown, bound, passed, "pass" if passed else "FAIL"))
    return rows


def verdict_table(rows: Sequence[Verdict], runs: dict[str, JudgedRun]) -> str:
    """The verdicts as printed, with each run's attempts."""
    return format_table(
        ("controller", "check", "figure", "bound", "attempts", "verdict"),
        [
            (row.controller, row.what, row.figure, row.bound, len(runs[row.controller].earlier) + 1, row.note)
            for row in rows
        ],
        title="verdict (a figure is judged only on a run whose loop timing was sound; a disturbed run is "
        "run once more; docs/performance.md 'Disturbed runs'):",
    )
