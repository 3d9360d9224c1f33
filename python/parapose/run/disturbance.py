"""Whether the machine disturbed a real-time run's loop, from the run's own figures — so that a verdict on
the run's accuracy (a steady-state bound, "it finished") is given only on a run whose timing was sound.

A run on a shared or virtual machine can lose its CPU for tens of milliseconds (other processes, the
host's *steal*); its loop then overruns, skips deadlines and uses stale tracker samples, and its accuracy
says more about the machine than about the controller. :func:`loop_disturbance` reads the report's loop
timing (``overruns``, ``max_overrun_s``, ``skipped_deadlines`` over ``ticks``), the machine's steal over
the run (``report["cpu_steal_percent"]`` when the caller measured it) and the tracker samples' age in the
log, and names every figure beyond its threshold (the module's constants, ``docs/performance.md``
"Disturbed runs"). :func:`run_judged` runs an attempt, and once more when the first was disturbed; a
still-disturbed run is *not judged* — its figures are reported, not failed — while an undisturbed run
out of bound still fails.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from .compare import cpu_times, steal_percent
from .log import read_run_log
from .runner import RunResult

__all__ = [
    "MAX_OVERRUN_S",
    "MAX_OVERRUN_SHARE",
    "MAX_SKIPPED_SHARE",
    "MAX_STEAL_PERCENT",
    "TRACKER_AGE_PERIODS",
    "JudgedRun",
    "LoopDisturbance",
    "loop_disturbance",
    "run_judged",
]

MAX_OVERRUN_SHARE = 0.01
"""A run is disturbed when more than this share of its ticks overran (ended after the next deadline)."""
MAX_OVERRUN_S = 0.020
"""... or its largest overrun exceeds this, s (20 ticks at 1 kHz, over half a 29 Hz tracker frame)."""
MAX_SKIPPED_SHARE = 0.01
"""... or it skipped more deadlines than this share of its ticks."""
MAX_STEAL_PERCENT = 5.0
"""... or the host took more than this share of the machine's CPU time over the run (steal), %."""
TRACKER_AGE_PERIODS = 3.0
"""... or the 99th percentile of the newest tracker sample's age (since its arrival) exceeds this many of
the tracker's frame periods: undisturbed it stays below one period; a tracker process starved of CPU
delivers late (p99 1.7 periods at load 10 on 2 cores, a run whose figures were still sound)."""


@dataclasses.dataclass(frozen=True)
class LoopDisturbance:
    """What disturbed a run's loop: its figures and the ones beyond their threshold.

    Attributes
    ----------
    ticks, overruns, skipped_deadlines : int
        The report's counts.
    max_overrun_s : float
        The largest overrun, s.
    steal_percent : float or None
        The host's share of the CPU time over the run, % (None when not measured).
    tracker_age_p99_s : float or None
        The 99th percentile of the newest tracker sample's age over the ticks that had one, s (None
        without a log or tracker samples).
    reasons : tuple of str
        One phrase per figure beyond its threshold ("2683 overruns > 1 % of 21000 ticks").
    """

    ticks: int
    overruns: int
    max_overrun_s: float
    skipped_deadlines: int
    steal_percent: float | None
    tracker_age_p99_s: float | None
    reasons: tuple[str, ...]

    def __str__(self) -> str:
        return (
            f"the machine disturbed the loop ({self.overruns} overruns, max {self.max_overrun_s * 1e3:.1f} ms"
            f"; {'; '.join(self.reasons)})"
        )

    def as_json(self) -> dict[str, Any]:
        """The figures and reasons, JSON-ready."""
        return {**dataclasses.asdict(self), "reasons": list(self.reasons), "message": str(self)}


def _tracker_age_p99_s(result: RunResult) -> float | None:
    if not result.log_path.is_file():
        return None
    age_s = read_run_log(result.log_path, strict=False).tracker_age_s
    age_s = age_s[np.isfinite(age_s)]
    return float(np.percentile(age_s, 99)) if age_s.size else None


def loop_disturbance(result: RunResult) -> LoopDisturbance | None:
    """The disturbance of ``result``'s loop, or None when every figure is within its threshold (the
    module's constants; the steal only when ``result.report["cpu_steal_percent"]`` was measured)."""
    report: Mapping[str, Any] = result.report
    timing = report["timing"]
    ticks = max(int(timing["ticks"]), 1)
    overruns, skipped = int(timing["overruns"]), int(timing["skipped_deadlines"])
    max_overrun_s = float(timing["max_overrun_s"])
    steal = report.get("cpu_steal_percent")
    age_p99_s = _tracker_age_p99_s(result)
    age_limit_s = TRACKER_AGE_PERIODS / result.run.tracker_rate_hz
    reasons = []
    if overruns > MAX_OVERRUN_SHARE * ticks:
        reasons.append(f"{overruns} overruns > {MAX_OVERRUN_SHARE:.0%} of {ticks} ticks")
    if max_overrun_s > MAX_OVERRUN_S:
        reasons.append(f"largest overrun {max_overrun_s * 1e3:.1f} ms > {MAX_OVERRUN_S * 1e3:g} ms")
    if skipped > MAX_SKIPPED_SHARE * ticks:
        reasons.append(f"{skipped} deadlines skipped > {MAX_SKIPPED_SHARE:.0%} of {ticks} ticks")
    if steal is not None and steal > MAX_STEAL_PERCENT:
        reasons.append(f"steal {steal:.1f} % > {MAX_STEAL_PERCENT:g} %")
    if age_p99_s is not None and age_p99_s > age_limit_s:
        reasons.append(f"tracker age p99 {age_p99_s * 1e3:.0f} ms > {age_limit_s * 1e3:.0f} ms")
    if not reasons:
        return None
    return LoopDisturbance(
        ticks=int(timing["ticks"]),
        overruns=overruns,
        max_overrun_s=max_overrun_s,
        skipped_deadlines=skipped,
        steal_percent=None if steal is None or not math.isfinite(steal) else float(steal),
        tracker_age_p99_s=age_p99_s,
        reasons=tuple(reasons),
    )


@dataclasses.dataclass(frozen=True)
class JudgedRun:
    """A run whose loop timing was checked (see :func:`run_judged`).

    Attributes
    ----------
    result : RunResult
        The last attempt.
    disturbance : LoopDisturbance or None
        Its disturbance: None when its figures may be judged; else they are *not judged*.
    earlier : tuple of LoopDisturbance
        The disturbances of the attempts before it (empty when the first was sound).
    """

    result: RunResult
    disturbance: LoopDisturbance | None
    earlier: tuple[LoopDisturbance, ...] = ()

    @property
    def judged(self) -> bool:
        """Whether the run's accuracy may be judged (its loop was not disturbed)."""
        return self.disturbance is None

    def as_json(self) -> dict[str, Any]:
        """``judged``, ``attempts``, the disturbance (or None) and the earlier ones, JSON-ready."""
        return {
            "judged": self.judged,
            "attempts": len(self.earlier) + 1,
            "disturbance": None if self.disturbance is None else self.disturbance.as_json(),
            "earlier": [d.as_json() for d in self.earlier],
        }


def run_judged(
    attempt: Callable[[int], RunResult], *, on_rerun: Callable[[LoopDisturbance], None] | None = None
) -> JudgedRun:
    """``attempt(1)``; when the machine disturbed its loop (:func:`loop_disturbance`), ``on_rerun`` is
    told and ``attempt(2)`` runs once more. The machine's steal over each attempt is measured into its
    report's ``cpu_steal_percent`` unless the attempt measured it itself."""

    def measured(number: int) -> RunResult:
        before = cpu_times()
        result = attempt(number)
        if result.report.get("cpu_steal_percent") is None:
            result.report["cpu_steal_percent"] = steal_percent(before, cpu_times())
        return result

    first = measured(1)
    disturbance = loop_disturbance(first)
    if disturbance is None:
        return JudgedRun(first, None)
    if on_rerun is not None:
        on_rerun(disturbance)
    second = measured(2)
    return JudgedRun(second, loop_disturbance(second), (disturbance,))
