"""The timing-aware verdict (parapose.run.disturbance, the demo's robot part): a run is *disturbed* from its
own figures (overruns, the largest overrun, skipped deadlines, steal, tracker age) against documented
thresholds; a disturbed run is run once more; a still-disturbed figure is "not judged", never a failure;
an undisturbed run out of bound still fails."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace
from typing import Any

from parapose.cli.demo_verdict import Check, verdict_table, verdicts
from parapose.run import RunResult
from parapose.run.disturbance import (
    MAX_OVERRUN_S,
    MAX_OVERRUN_SHARE,
    JudgedRun,
    loop_disturbance,
    run_judged,
)

TICKS = 21_000


def _result(overruns: int = 9, max_overrun_s: float = 0.001, skipped: int = 13, **report: Any) -> RunResult:
    """A stand-in for a run's result: its report's timing and stop, no log (no tracker age)."""
    timing = {
        "ticks": TICKS,
        "overruns": overruns,
        "max_overrun_s": max_overrun_s,
        "skipped_deadlines": skipped,
    }
    stop = {"name": "finished", "finished": True, "time_s": 20.87}
    full = {"timing": timing, "stop": stop, "cpu_steal_percent": 0.3, **report}
    run = SimpleNamespace(tracker_rate_hz=29.0)
    return SimpleNamespace(report=full, run=run, log_path=Path("/nonexistent/run.mcap"))  # type: ignore[return-value]


# The CI run that failed the demo: half the CPU stolen, 2683 overruns, the largest 52 ms.
DISTURBED = {"overruns": 2683, "max_overrun_s": 0.052, "skipped": 2900, "cpu_steal_percent": 50.0}


def test_a_sound_run_is_not_disturbed_and_the_thresholds_name_each_figure() -> None:
    # The figures of a demo run at load 8 on 2 cores whose bounds held (parapose-cascade, thesis-pi).
    assert loop_disturbance(_result()) is None
    assert (
        loop_disturbance(_result(overruns=42, max_overrun_s=0.0094, skipped=71, cpu_steal_percent=1.0))
        is None
    )
    disturbance = loop_disturbance(_result(**DISTURBED))
    assert disturbance is not None
    assert str(disturbance).startswith("the machine disturbed the loop (2683 overruns, max 52.0 ms; ")
    assert len(disturbance.reasons) == 4, disturbance.reasons  # overruns, largest, skipped, steal
    # Each threshold alone.
    just_over = int(MAX_OVERRUN_SHARE * TICKS) + 1
    assert loop_disturbance(_result(overruns=just_over)) is not None
    assert loop_disturbance(_result(overruns=just_over - 1)) is None
    assert loop_disturbance(_result(max_overrun_s=MAX_OVERRUN_S * 1.01)) is not None
    assert loop_disturbance(_result(skipped=just_over)) is not None
    assert loop_disturbance(_result(cpu_steal_percent=None)) is None  # steal not measured: not a reason


def test_a_disturbed_run_is_run_once_more_and_a_sound_one_is_not() -> None:
    attempts: list[int] = []
    told: list[str] = []

    def attempt(figures: list[dict[str, Any]]) -> Any:
        def run(number: int) -> RunResult:
            attempts.append(number)
            return _result(**figures[number - 1])

        return run

    sound = run_judged(attempt([{}]), on_rerun=lambda d: told.append(str(d)))
    assert sound.judged and attempts == [1] and not told and sound.as_json()["attempts"] == 1
    attempts.clear()
    recovered = run_judged(attempt([DISTURBED, {}]), on_rerun=lambda d: told.append(str(d)))
    assert recovered.judged and attempts == [1, 2] and len(told) == 1 and len(recovered.earlier) == 1
    attempts.clear()
    still = run_judged(attempt([DISTURBED, DISTURBED]))
    assert not still.judged and attempts == [1, 2]
    assert still.as_json()["disturbance"]["overruns"] == 2683


def _steady(value_mm: float) -> Check:
    return Check("cascade", "true steady state x, y, z (mm)", 0.1, lambda _: [0.05, value_mm, 0.04])


def test_the_verdict_fails_an_undisturbed_run_out_of_bound_and_does_not_judge_a_disturbed_one() -> None:
    sound, disturbed = _result(), _result(**DISTURBED)
    dist = loop_disturbance(disturbed)
    # In bound and undisturbed: passes.
    rows = verdicts({"cascade": JudgedRun(sound, None)}, [_steady(0.09)])
    assert [row.note for row in rows] == ["pass", "pass"] and not any(row.problem() for row in rows)
    # Out of bound and undisturbed: fails, naming the figure and the bound.
    rows = verdicts({"cascade": JudgedRun(sound, None)}, [_steady(0.15)])
    assert rows[1].passed is False
    assert (
        rows[1].problem() == "cascade's true steady state x, y, z (mm) [0.0500, 0.1500, 0.0400] exceeds 0.1"
    )
    # Out of bound and disturbed twice: not judged, visibly, and no failure.
    runs = {"cascade": JudgedRun(disturbed, dist, (dist,))}  # type: ignore[arg-type]
    rows = verdicts(runs, [_steady(0.15)])
    assert rows[1].passed is None and rows[1].problem() is None
    assert rows[1].note.startswith("not judged: the machine disturbed the loop (2683 overruns, max 52.0 ms")
    table = verdict_table(rows, runs)
    assert "not judged: the machine disturbed the loop" in table and "  2  " in table
    # A disturbed run that stopped (missed replies on a starved machine) is not judged either.
    disturbed.report["stop"] = {"name": "actuator_missed_reply", "finished": False, "time_s": 3.2}
    rows = verdicts(runs, [_steady(0.15)])
    assert [row.passed for row in rows] == [None, None]
    assert rows[0].figure == "actuator_missed_reply at 3.20 s"
    # ... while an undisturbed one that stopped fails.
    sound.report["stop"] = disturbed.report["stop"]
    rows = verdicts({"cascade": JudgedRun(sound, None)}, [_steady(0.05)])
    assert [row.passed for row in rows] == [False, False]
