"""The soak benchmark's 60 s version (``benches/bench_soak.py``): the experiment on the emulator
processes, and the overruns' accounting checked against the run's log — every overrun counted, every
one above 2 ms given the cause its figures say (``docs/run-file.md``, "Overruns"). The figures
themselves (how many, which causes) are the machine's, not checked."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from parapose.run.log import read_run_log

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benches"))
from bench_soak import figures, soak

SOAK_S = 30.0
"""The trajectory's length, s (with the move to the start, the emulator processes and the log read:
~65 s in all)."""


def _expected_cause(r: dict) -> str:
    """The documented rule, written again from the document."""
    if r["major_faults"] > 0:
        return "page_fault"
    candidates = [("steal", r["host_s"]), ("preempted", r["run_delay_s"]), ("compute", r["compute_s"])]
    name, seconds = max(candidates, key=lambda c: c[1])
    if 2 * seconds >= r["overrun_s"] - 1e-12:
        return name
    return "logger_backlog" if r["logger_backlog"] >= 4096 else "unknown"


def test_a_minute_of_soak_accounts_for_every_overrun(tmp_path) -> None:
    result, steal = soak(SOAK_S, "parapose-cascade", 1, str(tmp_path))
    report = result.report
    summary = figures(result, steal)
    print(summary)
    assert report["stop"]["name"] == "finished", report["stop"]
    timing, explained = report["timing"], report["overruns_explained"]
    # Every overrun is in the histogram; every one above the threshold has one cause.
    assert sum(explained["histogram"]) == timing["overruns"]
    assert sum(explained["by_cause"].values()) == explained["count"]
    above = sum(
        n
        for n, edge in zip(explained["histogram"], [*explained["histogram_edges_s"], np.inf], strict=True)
        if edge > 2e-3
    )
    assert explained["count"] == above
    assert len(explained["largest"]) == min(16, explained["count"])
    sizes = [r["overrun_s"] for r in explained["largest"]]
    assert sizes == sorted(sizes, reverse=True) and all(s > 2e-3 for s in sizes)
    for r in explained["largest"]:
        assert r["cause"] == _expected_cause(r), r
    # Against the log (every tick logged): the ticks whose work ended more than 2 ms after the next
    # deadline, deadline = start + ⌊(wake − start) / T⌋ · T as the schedule runs it.
    assert report["telemetry_dropped"] == 0
    log = read_run_log(result.log_path)
    assert log.monotonic_ns is not None
    period_ns = round(timing["period_s"] * 1e9)
    wake = log.monotonic_ns.astype(np.int64)
    running = log.phase == "running"
    start_ns = int(np.min(wake[running] - log.tick[running].astype(np.int64) * period_ns))
    deadline = start_ns + (wake - start_ns) // period_ns * period_ns
    overrun_ns = wake + log.compute_ns.astype(np.int64) - (deadline + period_ns)
    # The log's start is the least late tick's: up to its lateness (µs) off, so a band at the edge.
    assert np.count_nonzero(overrun_ns > 2_050_000) <= explained["count"]
    assert explained["count"] <= np.count_nonzero(overrun_ns > 1_950_000)
    assert (
        np.count_nonzero(overrun_ns > 50_000) <= timing["overruns"] <= np.count_nonzero(overrun_ns > -50_000)
    )
