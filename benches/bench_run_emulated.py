"""The real-time loop at 1 kHz through real I/O against both emulators (issue 5's loop targets).

One run of ``--seconds`` (default 60) of the ``thesis-experiment`` trajectory with ``--controller``
(default parapose-cascade) on fresh robot and tracker emulator processes (loopback UDP and a serial
pty), SCHED_FIFO and mlockall requested, the log written into the output folder (a temporary
folder: ``TMPDIR=/dev/shm`` puts it in RAM) as ``parapose run`` does. Prints the
period error p50/p99/max, the overruns and the largest, the compute time, the tracker-frame-arrival to
command latency (median, p99), what SCHED_FIFO and mlockall gave, and the share of CPU time the
virtual machine's host took meanwhile (steal: no priority inside the machine helps against it), and
the CPU the runtime's process used (one vCPU = 100 %; ``--wake-spin-us`` spends up to its share of
the period).
Targets: period error p99 <= 200 us, no overrun > 2 ms, latency median <= 1 ms.

    python benches/bench_run_emulated.py [--seconds 60] [--controller NAME] [--wake-spin-us US] [--json]
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time

from benchutil import machine
from parapose.run.compare import cpu_times, experiment_run_file, steal_percent, tracker_to_command_latency
from parapose.run.emulated import run_on_emulators


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--seconds", type=float, default=60.0, help="trajectory length, s (60)")
    parser.add_argument("--controller", default="parapose-cascade", help="controller preset")
    parser.add_argument(
        "--wake-spin-us",
        type=float,
        default=None,
        help="[loop] wake_spin_us: wake this early and spin to each deadline (the run file's default)",
    )
    parser.add_argument("--json", action="store_true", help="print one JSON document")
    args = parser.parse_args()
    run = experiment_run_file(args.controller, args.seconds, wake_spin_us=args.wake_spin_us)
    with tempfile.TemporaryDirectory(prefix="bench-run-") as out:
        before, cpu_before, wall_before = cpu_times(), os.times(), time.monotonic()
        result = run_on_emulators(run, out, figures=False)
        steal = steal_percent(before, cpu_times())
        cpu_after, wall_s = os.times(), time.monotonic() - wall_before
        process_cpu_s = (cpu_after.user + cpu_after.system) - (cpu_before.user + cpu_before.system)
        latency = tracker_to_command_latency(result)
    report = result.report
    timing = report["timing"]
    figures = {
        "seconds": args.seconds,
        "controller": args.controller,
        "wake_spin_us": run.wake_spin_s * 1e6,
        "stop": report["stop"]["name"],
        "ticks": timing["ticks"],
        "period_error_p50_us": timing["period_error"]["p50_s"] * 1e6,
        "period_error_p99_us": timing["period_error"]["p99_s"] * 1e6,
        "period_error_max_us": timing["period_error"]["max_s"] * 1e6,
        "overruns": timing["overruns"],
        "max_overrun_ms": timing["max_overrun_s"] * 1e3,
        "skipped_deadlines": timing["skipped_deadlines"],
        "compute_p50_us": timing["compute"]["p50_s"] * 1e6,
        "compute_p99_us": timing["compute"]["p99_s"] * 1e6,
        "tracker_to_command_median_us": None if latency["median_s"] is None else latency["median_s"] * 1e6,
        "tracker_to_command_p99_us": None if latency["p99_s"] is None else latency["p99_s"] * 1e6,
        "missed_replies": report["missed_replies"],
        "sched_fifo": report["sched_fifo"],
        "memory_lock": report["memory_lock"],
        "cpu_steal_percent": steal,
        "runtime_process_cpu_percent": 100.0 * process_cpu_s / wall_s,
        "targets": {"period_error_p99_us": 200, "max_overrun_ms": 2.0, "tracker_to_command_median_us": 1000},
        "machine": machine(),
    }
    if args.json:
        print(json.dumps(figures, indent=2))
        return
    for key, value in figures.items():
        if key != "machine":
            print(f"{key:32s} {value if not isinstance(value, float) else f'{value:.1f}'}")


if __name__ == "__main__":
    main()
