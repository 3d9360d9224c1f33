"""Soak: the real-time loop for a long time through real I/O, and its overruns explained.

One run of ``--duration-s`` (default 3600) of the ``thesis-experiment`` trajectory with ``--controller``
(default parapose-cascade) on fresh robot and tracker emulator processes, as ``parapose run`` does it
(SCHED_FIFO and mlockall requested; refusals reported). Prints the overruns' distribution (every
overrun by size), the overruns above 2 ms by named cause (``docs/run-file.md``, "Overruns") and the
share of them given a named cause (target >= 95 %), the largest with their figures, the period error,
and the machine's steal meanwhile.

    python benches/bench_soak.py [--duration-s 3600] [--controller NAME] [--log-decimation N] [--json]

The log keeps every ``--log-decimation``-th tick (default 100 for the hour: a full log of an hour
would be gigabytes in RAM); the accounting is the runtime's, of every tick.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import tempfile
from typing import Any

from parapose.run import RunResult
from parapose.run.compare import cpu_times, experiment_run_file, steal_percent
from parapose.run.emulated import run_on_emulators


def soak(duration_s: float, controller: str, log_decimation: int, out: str) -> tuple[RunResult, float]:
    """The run and the machine's steal over it, percent."""
    run = experiment_run_file(controller, duration_s)
    run = dataclasses.replace(run, log_decimation=log_decimation)
    before = cpu_times()
    result = run_on_emulators(run, out, figures=False)
    return result, steal_percent(before, cpu_times())


def figures(result: RunResult, steal: float) -> dict[str, Any]:
    """The soak's figures from the run's report."""
    report = result.report
    timing = report["timing"]
    explained = report["overruns_explained"]
    named = explained["count"] - explained["by_cause"]["unknown"]
    edges_ms = [edge * 1e3 for edge in explained["histogram_edges_s"]]
    labels = [f"<= {edge:g} ms" for edge in edges_ms] + [f"> {edges_ms[-1]:g} ms"]
    return {
        "stop": report["stop"]["name"],
        "ticks": timing["ticks"],
        "overruns": timing["overruns"],
        "max_overrun_ms": timing["max_overrun_s"] * 1e3,
        "overrun_histogram": dict(zip(labels, explained["histogram"], strict=True)),
        "overruns_over_2ms": explained["count"],
        "by_cause": explained["by_cause"],
        "named_share_percent": None if explained["count"] == 0 else 100.0 * named / explained["count"],
        "largest": explained["largest"][:5],
        "period_error_p99_us": timing["period_error"]["p99_s"] * 1e6,
        "period_error_max_us": timing["period_error"]["max_s"] * 1e6,
        "compute_p50_us": timing["compute"]["p50_s"] * 1e6,
        "sched_fifo": report["sched_fifo"],
        "memory_lock": report["memory_lock"],
        "cpu_steal_percent": steal,
        "target": {"named_share_percent": 95.0},
    }


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--duration-s", type=float, default=3600.0, help="trajectory length, s (3600)")
    parser.add_argument("--controller", default="parapose-cascade", help="controller preset")
    parser.add_argument("--log-decimation", type=int, default=100, help="log every n-th tick (100)")
    parser.add_argument("--json", action="store_true", help="print one JSON document")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="bench-soak-") as out:
        result, steal = soak(args.duration_s, args.controller, args.log_decimation, out)
        document = {"duration_s": args.duration_s, "controller": args.controller, **figures(result, steal)}
    if args.json:
        print(json.dumps(document, indent=2))
        return
    for key, value in document.items():
        print(f"{key:24s} {value if not isinstance(value, float) else f'{value:.2f}'}")


if __name__ == "__main__":
    main()
