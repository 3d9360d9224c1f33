"""What the QTM RT driver adds, side by side with the serial C-Track in one invocation (issue 15).

1. **Sample → command latency.** The thesis experiment with ``--controller`` (parapose-cascade) for
   ``--seconds`` on fresh emulators, once through the serial C-Track (29 Hz, a pty) and once through
   QTM RT (120 Hz, TCP): the log's tracker-sample arrival (the reader's clock read after the read
   returned, before decoding) to the end of the tick that used it, median and p99 of each, and the
   median's difference (target: QTM adds <= 50 us over the serial baseline). Both include the wait
   for the next 1 kHz tick (up to 1 ms, 0.5 ms on average): the difference is the driver's.
2. **The highest rate without a drop.** An in-process QTM server streams two bodies at each
   ``--rates`` Hz for ``--rate-seconds`` while the driver's probe reads them: frames sent, decoded,
   frame-number gaps and refused packets (target: 360 Hz with none lost; a physical QTM system
   streams up to its camera rate, e.g. 360 Hz for Oqus/Miqus at full field of view). The sender
   is Python: past its own limit the "sent" rate falls below the asked one, which is printed.

    python benches/bench_tracker_qtm.py [--seconds 10] [--rates 120,360,1000] [--json]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import tempfile
import threading
import time
from typing import Any

from benchutil import machine
from parapose import _core  # noqa: PLC2701 (the probe binding is what is measured)
from parapose.emulate.qtm import EMULATED_BODIES, QtmServer, emulated_bodies
from parapose.run.compare import QTM_LATENCY_S, QTM_RATE_HZ, experiment_run_file, tracker_to_command_latency
from parapose.run.emulated import run_on_emulators

POSE = (0.0, 0.0, 0.1185, 0.0, 0.0, 0.0)


def _latency(controller: str, seconds: float, tracker: str) -> dict[str, Any]:
    run = experiment_run_file(controller, seconds)
    if tracker == "qtm":
        run = dataclasses.replace(run, tracker_rate_hz=QTM_RATE_HZ, tracker_latency_s=QTM_LATENCY_S)
    with tempfile.TemporaryDirectory(prefix="bench-qtm-") as out:
        result = run_on_emulators(run, out, tracker="qtm" if tracker == "qtm" else "pty", figures=False)
        latency = tracker_to_command_latency(result)
    return {
        "tracker": tracker,
        "stop": result.report["stop"]["name"],
        "samples": latency["samples"],
        "median_us": None if latency["median_s"] is None else latency["median_s"] * 1e6,
        "p99_us": None if latency["p99_s"] is None else latency["p99_s"] * 1e6,
        "tracker_counts": result.report["tracker"],
    }


def _max_rate(rate_hz: float, seconds: float) -> dict[str, Any]:
    server = QtmServer(EMULATED_BODIES, rate_hz=rate_hz)
    stop = threading.Event()
    sent = [0]

    def stream() -> None:
        period_s, next_s = 1.0 / rate_hz, time.perf_counter()
        bodies = emulated_bodies(POSE, (0.0,) * 6)
        while not stop.is_set():
            server.poll()
            if server.streaming_clients and time.perf_counter() >= next_s:
                server.send_frame(time.monotonic_ns() // 1000, sent[0], bodies)
                sent[0] += 1
                next_s += period_s
            time.sleep(max(0.0, min(next_s - time.perf_counter(), 0.0005)))

    thread = threading.Thread(target=stream, daemon=True)
    thread.start()
    try:
        address = "{}:{}".format(*server.address)
        report = _core.probe_tracker({"kind": "qtm", "address": address}, seconds)
    finally:
        stop.set()
        thread.join()
        server.close()
    span_s = seconds
    return {
        "asked_hz": rate_hz,
        "sent_hz": sent[0] / span_s,
        "decoded": report["frames"],
        "frame_gaps": report["frame_gaps"],
        "refused": report["refused"],
        "platform_rate_hz": report["bodies"][0]["rate_hz"],
        "jitter_us": report["bodies"][0]["interval_jitter_s"] * 1e6,
    }


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--seconds", type=float, default=10.0, help="each experiment run's length, s (10)")
    parser.add_argument("--controller", default="parapose-cascade", help="controller preset")
    parser.add_argument("--rates", default="120,360,1000", help="streamed rates to try, Hz (120,360,1000)")
    parser.add_argument("--rate-seconds", type=float, default=3.0, help="each rate's probe, s (3)")
    parser.add_argument("--json", action="store_true", help="print one JSON document")
    args = parser.parse_args()
    serial = _latency(args.controller, args.seconds, "serial")
    qtm = _latency(args.controller, args.seconds, "qtm")
    added = None
    if serial["median_us"] is not None and qtm["median_us"] is not None:
        added = qtm["median_us"] - serial["median_us"]
    rates = [_max_rate(float(r), args.rate_seconds) for r in args.rates.split(",")]
    figures = {"latency": [serial, qtm], "added_median_us": added, "rates": rates, "machine": machine()}
    if args.json:
        print(json.dumps(figures, indent=2, default=str))
        return
    print("tracker sample arrival -> command (the tick that used it), us:")
    for row in (serial, qtm):
        print(
            f"  {row['tracker']:>6}: median {row['median_us']:.0f}  p99 {row['p99_us']:.0f}  "
            f"({row['samples']} samples, {row['stop']})"
        )
    print(f"  QTM adds {added:.0f} us to the median (target <= 50 us)" if added is not None else "  -")
    print("streamed rate -> decoded by the driver (no drop: gaps 0, refused 0):")
    for row in rates:
        print(
            f"  asked {row['asked_hz']:.0f} Hz, sent {row['sent_hz']:.0f} Hz: decoded {row['decoded']}, "
            f"gaps {row['frame_gaps']}, refused {row['refused']}, platform {row['platform_rate_hz']:.0f} Hz, "
            f"jitter {row['jitter_us']:.0f} us"
        )
    print(f"machine: {figures['machine']}")


if __name__ == "__main__":
    main()
