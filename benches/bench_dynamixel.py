"""The Dynamixel driver's exchange over a pty at 1 kHz, its own cost, and what a real line needs.

Run ``python benches/bench_dynamixel.py [--exchanges N] [--json PATH]``. Builds and runs the Rust
example ``crates/parapose-rt/examples/dynamixel_exchange_cost.rs`` (release): the Dynamixel emulator's
six servos in a thread, Parapose's driver doing one Sync Write of six goal positions + one Sync Read of
six present positions per exchange, paced at 1 kHz, exchange timeout 0.9 ms. Prints

- the exchange's wall time over the pty (median, p99, max; the emulator's answer included),
- the driver's own CPU time per exchange (the calling thread's, its write/ppoll/read syscalls
  included) and the codec's alone (encoding both instructions, decoding the six statuses in memory),
- beside them, what the bytes need on a real bus: 154 bytes of 10 bits (start, 8 data, stop) at
  4 Mbit/s (and 1 Mbit/s), return delay time 0 as the driver sets it, and the tick (1 ms).

A pty moves bytes at memory speed, so the measured exchange is the software's latency; a real U2D2
adds the line time printed and the USB latency timer (set it to 1 ms, docs/drives.md). Machine
noise applies (the machine may be shared). This is not a test.
"""

from __future__ import annotations

import argparse
import json
import subprocess
from pathlib import Path
from typing import Any

from benchutil import machine

ROOT = Path(__file__).resolve().parents[1]
BITS_PER_BYTE = 10
"""UART framing: one start bit, eight data bits, one stop bit."""
TICK_S = 1e-3


def measure(exchanges: int) -> dict[str, Any]:
    """The example's JSON line, plus the line time of its bytes."""
    command = [
        "cargo",
        "run",
        "--quiet",
        "--release",
        "-p",
        "parapose-rt",
        "--example",
        "dynamixel_exchange_cost",
    ]
    output = subprocess.run(
        [*command, "--", str(exchanges)], cwd=ROOT, check=True, capture_output=True, text=True
    )
    result: dict[str, Any] = json.loads(output.stdout.strip().splitlines()[-1])
    bits = result["wire_bytes"] * BITS_PER_BYTE
    result["line_s"] = {f"{baud // 1_000_000}M": bits / baud for baud in (4_000_000, 1_000_000)}
    return result


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--exchanges", type=int, default=5000)
    parser.add_argument("--json", type=Path, metavar="PATH", help="also write the figures as JSON")
    args = parser.parse_args()
    result = measure(args.exchanges)
    us = 1e-3  # ns → µs
    rt, cpu, codec = result["round_trip_ns"], result["driver_cpu_ns"], result["codec_ns"]
    print(
        f"{result['replied']} of {result['exchanges']} exchanges at 1 kHz over the pty "
        f"({result['exchanges'] - result['replied']} missed the 0.9 ms timeout): "
        f"round trip p50 {rt['p50'] * us:.1f} us, "
        f"p99 {rt['p99'] * us:.1f} us, max {rt['max'] * us:.1f} us"
    )
    print(
        f"own cost per exchange: driver CPU (syscalls included) p50 {cpu['p50'] * us:.1f} us, "
        f"p99 {cpu['p99'] * us:.1f} us; codec alone p50 {codec['p50'] * us:.2f} us, "
        f"p99 {codec['p99'] * us:.2f} us "
        f"(target: <= 20 us)"
    )
    line = result["line_s"]
    print(
        f"on a real bus: {result['wire_bytes']} bytes x {BITS_PER_BYTE} bits = "
        f"{line['4M'] * 1e6:.0f} us at 4 Mbit/s ({line['4M'] / TICK_S:.0%} of the 1 ms tick), "
        f"{line['1M'] * 1e6:.0f} us at 1 Mbit/s; return delay 0 us; the measured p50 over the pty is "
        f"{rt['p50'] * us / (line['4M'] * 1e6):.2f}x the 4 Mbit/s line time"
    )
    if args.json:
        args.json.write_text(json.dumps({"machine": machine(), **result}, indent=2))


if __name__ == "__main__":
    main()
