"""Reply latency of the robot emulator over loopback UDP, and its tick timing.

Run ``python benches/bench_emulate_robot.py [--exchanges N] [--rate HZ] [--realtime] [--json PATH]``. Starts
:class:`parapose.emulate.robot.RobotEmulator` (scenario ``thesis-experiment``, 1 kHz) in a
background thread of this process, then sends N setpoint commands from a Python UDP socket, one at
a time, paced at the emulator's rate, and times each send → reply (``time.perf_counter_ns``; the
Python client's own cost is included, as a Python runtime would pay it). Prints the median, p99
and max round trip, and the emulator's tick timing (period error, lateness, compute, overruns).
Machine noise applies (the machine may be shared). This is not a test.
"""

from __future__ import annotations

import argparse
import json
import socket
import time
from pathlib import Path
from typing import Any

import numpy as np

from benchutil import machine
from parapose.emulate.robot import RobotEmulator
from parapose.protocol import ActuatorCommand, ActuatorState


def measure(exchanges: int, rate_hz: float, realtime: bool = False) -> dict[str, Any]:
    """Round trips of ``exchanges`` commands, s, and the emulator's stats."""
    emulator = RobotEmulator(bind="127.0.0.1:0", rate_hz=rate_hz, realtime=realtime)
    rest = emulator.scenario.plant.ik(emulator.scenario.plant.home)
    to = emulator.host_port
    client = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    client.settimeout(1.0)
    round_trips = np.empty(exchanges)
    period_s = 1.0 / rate_hz
    with emulator:
        next_send = time.perf_counter()
        for k in range(exchanges):
            datagram = ActuatorCommand(k, rest, "setpoint").encode()
            start = time.perf_counter_ns()
            client.sendto(datagram, to)
            reply, _ = client.recvfrom(256)
            round_trips[k] = (time.perf_counter_ns() - start) * 1e-9
            if ActuatorState.decode(reply).sequence != k:
                raise RuntimeError(f"reply {k} does not echo its sequence")
            next_send += period_s
            time.sleep(max(0.0, next_send - time.perf_counter()))
    client.close()
    return {
        "exchanges": exchanges,
        "rate_hz": rate_hz,
        "round_trip_s": {
            "p50": float(np.median(round_trips)),
            "p99": float(np.quantile(round_trips, 0.99)),
            "max": float(round_trips.max()),
        },
        "emulator": emulator.stats,
    }


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--exchanges", type=int, default=5000)
    parser.add_argument("--rate", type=float, default=1000.0)
    parser.add_argument("--realtime", action="store_true", help="SCHED_FIFO + mlockall for the emulator")
    parser.add_argument("--json", type=Path, metavar="PATH", help="also write the figures as JSON")
    args = parser.parse_args()
    result = measure(args.exchanges, args.rate, args.realtime)
    rt, stats = result["round_trip_s"], result["emulator"]
    us = 1e6
    print(
        f"{args.exchanges} exchanges at {args.rate:g} Hz over loopback: "
        f"round trip p50 {rt['p50'] * us:.1f} us, p99 {rt['p99'] * us:.1f} us, max {rt['max'] * us:.1f} us"
    )
    print(
        f"emulator: {stats['ticks']} ticks, period error p50 {stats['period_error']['p50_s'] * us:.1f} us, "
        f"p99 {stats['period_error']['p99_s'] * us:.1f} us, "
        f"max {stats['period_error']['max_s'] * us:.1f} us; "
        f"compute p50 {stats['compute']['p50_s'] * us:.1f} us, p99 {stats['compute']['p99_s'] * us:.1f} us; "
        f"overruns {stats['overruns']} (max {stats['max_overrun_s'] * us:.1f} us), "
        f"skipped {stats['skipped_deadlines']}; "
        f"SCHED_FIFO {stats['sched_fifo']}, mlock {stats['memory_lock']}"
    )
    if args.json:
        args.json.write_text(json.dumps({"machine": machine(), **result}, indent=2))


if __name__ == "__main__":
    main()
