"""What the VRPN tracker driver adds: sample → command latency beside the serial tracker's, and the
rate it follows.

Run ``python benches/bench_tracker_vrpn.py [--quick] [--json PATH]``. Two parts:

1. **Latency over the serial baseline.** The thesis experiment with ``parapose-cascade`` on fresh
   emulator processes (:func:`parapose.run.emulated.run_on_emulators`), once with the serial tracker
   (the C-Track's ASCII frames on a pty) and once through the VRPN emulator, both at ``--rate`` Hz:
   from each accepted sample's arrival (the log's ``/tracker`` ``arrival_ns``, taken by the reader
   right after its read returned) to the end of the tick that used it
   (:func:`parapose.run.compare.tracker_to_command_latency`), median and p99, and the difference of
   the medians: what VRPN's reader (TCP read, framing, descriptions, Pos_Quat decode, the base
   reference, the publish) costs over the serial reader. The loop's 1 ms tick dominates both (a sample
   waits for the next tick: ~0.5 ms on average); the physical limit is that tick.
2. **Rate.** Parapose's probe (the driver's own connection and decoder) against the emulated server
   sending ``N`` samples/s (4 messages each) for 2 s, N = 120, 360, 1000, 2000: the poses received
   against those sent. TCP loses nothing; a reader that could not keep up would fall behind (fewer
   received in the window). The Python emulator's own send rate is the ceiling measured.

Machine noise applies (the machine may be shared: the load is printed). This is not a test.
"""

from __future__ import annotations

import argparse
import json
import threading
import time
from pathlib import Path
from tempfile import TemporaryDirectory
from typing import Any, Literal

from benchutil import print_machine
from parapose.emulate.vrpn import VrpnServer
from parapose.run.compare import tracker_to_command_latency
from parapose.run.emulated import run_on_emulators
from parapose.run.file import load_run_string
from parapose.run.probe import probe_tracker

RATES_HZ = (120, 360, 1000, 2000)


_RUN = """
[experiment]
name = "bench-{tracker}"
[robot]
model = "thesis"
[controller]
use = "parapose-cascade"
[trajectory]
thesis = "thesis-experiment"
duration_s = {duration_s!r}
[tracker]
kind = "serial"
device = "(the emulator's)"
rate_hz = {rate_hz!r}
latency_ms = 5.0
[safety]
max_missed_replies = 50
check_setpoint_rate = false
"""
"""The experiment at the tracker's rate; the emulators fill in the tracker and the actuators. The
setpoint-rate check is off: parapose-cascade's start transient at a fast tracker trips it (the same with
every tracker), which is not what is measured."""


def _latency(tracker: Literal["pty", "vrpn"], rate_hz: float, duration_s: float, out: Path) -> dict[str, Any]:
    run = load_run_string(_RUN.format(tracker=tracker, duration_s=duration_s, rate_hz=rate_hz))
    result = run_on_emulators(run, out / tracker, tracker=tracker, figures=False)
    latency = tracker_to_command_latency(result)
    return {
        "tracker": tracker,
        "finished": result.finished,
        "stop": result.report["stop"]["name"],
        "samples": latency["samples"],
        "median_us": None if latency["median_s"] is None else latency["median_s"] * 1e6,
        "p99_us": None if latency["p99_s"] is None else latency["p99_s"] * 1e6,
    }


def _rate(rate_hz: int, seconds: float) -> dict[str, Any]:
    server = VrpnServer(port=0)
    sent = 0
    stop = threading.Event()

    def serve() -> None:
        nonlocal sent
        period_ns = round(1e9 / rate_hz)
        next_ns = time.monotonic_ns()
        while not stop.is_set():
            now = time.monotonic_ns()
            if now >= next_ns:
                server.send(now, (0.0, 0.0, 0.5, 0.0, 0.0, 0.0))
                sent += 1
                next_ns += period_ns
            else:
                server.poll()
                time.sleep(min(1e-3, (next_ns - now) * 1e-9))

    thread = threading.Thread(target=serve, daemon=True)
    thread.start()
    try:
        report = probe_tracker(f"vrpn://127.0.0.1:{server.address[1]}", seconds)
    finally:
        stop.set()
        thread.join()
        server.close()
    platform = next((b for b in report.bodies if b.name == "Platform"), None)
    received = 0 if platform is None else platform.frames_seen
    return {
        "target_hz": rate_hz,
        "sent": sent,
        "sent_hz": sent / seconds,
        "received": received,
        "received_hz": float("nan") if platform is None else platform.rate_hz,
        "jitter_us": float("nan") if platform is None else platform.interval_jitter_s * 1e6,
        "refused": report.refused,
    }


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--quick", action="store_true", help="3 s runs instead of 10 s")
    parser.add_argument("--rate", type=float, default=120.0, help="tracker rate of the latency runs, Hz")
    parser.add_argument("--json", type=Path, help="write the figures here")
    args = parser.parse_args()
    info = print_machine("parapose VRPN tracker driver benchmark", args.quick)
    duration_s = 3.0 if args.quick else 10.0
    with TemporaryDirectory() as tmp:
        trackers: tuple[Literal["pty", "vrpn"], ...] = ("pty", "vrpn")
        latency = [_latency(t, args.rate, duration_s, Path(tmp)) for t in trackers]
    print(f"\nsample -> command latency at {args.rate:g} Hz (median / p99, us):")
    for row in latency:
        print(
            f"  {row['tracker']:5s} {row['median_us']!s:>10.10} / {row['p99_us']!s:>10.10}  "
            f"({row['samples']} samples, {row['stop']})"
        )
    added = None
    if all(row["median_us"] is not None for row in latency):
        added = latency[1]["median_us"] - latency[0]["median_us"]
        print(f"  VRPN - serial, medians: {added:+.1f} us (target <= 50 us; the tick is 1000 us)")
    rates = [_rate(rate, 2.0) for rate in RATES_HZ]
    print("\nrate (2 s each): target, sent/s, received/s, jitter us, refused")
    for row in rates:
        print(
            f"  {row['target_hz']:5d} {row['sent_hz']:8.1f} {row['received_hz']:8.1f} "
            f"{row['jitter_us']:8.1f} {row['refused']}"
        )
    if args.json:
        args.json.write_text(
            json.dumps(
                {"machine": info, "latency": latency, "added_median_us": added, "rates": rates}, indent=1
            )
        )


if __name__ == "__main__":
    main()
