"""What the live view adds to the tick (docs/live-view.md; target <= 5 µs at p99).

Runs ``crates/parapose-rt/examples/view_tick_cost.rs`` in release: the 1 kHz loop on the simulated
plant, interleaved rounds of (no view | a view, no client | a view with Foxglove's client subscribed to
every topic, full-rate plots included), each round's compute time per tick (p50, p99; it includes
the telemetry pushes), then ``ViewTap::offer`` alone per call. Medians over the rounds, the
differences against no view, and the clock read's own cost beside them (the floor of a per-call
timing). Not a timed assert: figures to read.

    .venv/bin/python benches/bench_live_view.py [--seconds 3] [--rounds 5]
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
from pathlib import Path

from benchutil import print_machine

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=3.0, help="length of one run, s")
    parser.add_argument("--rounds", type=int, default=5, help="interleaved rounds")
    parser.add_argument("--quick", action="store_true", help="2 rounds of 2 s")
    args = parser.parse_args()
    seconds, rounds = (2.0, 2) if args.quick else (args.seconds, args.rounds)
    print_machine("live view: added tick cost", args.quick)
    command = ["cargo", "run", "--quiet", "--release", "-p", "parapose-rt", "--example", "view_tick_cost"]
    output = subprocess.run(
        [*command, "--", str(seconds), str(rounds)], cwd=ROOT, check=True, capture_output=True, text=True
    )
    result = json.loads(output.stdout.strip().splitlines()[-1])
    rows = result["rounds"]

    def median(key: str) -> float:
        return statistics.median(row[key] for row in rows) / 1e3

    print(f"{rounds} rounds of {seconds:g} s at 1 kHz; compute time per tick, µs (median over rounds)")
    print(f"{'case':<28}{'p50':>8}{'p99':>8}{'Δp50':>8}{'Δp99':>8}")
    for case, label in (
        ("none", "no view"),
        ("idle", "view, no client"),
        ("client", "view, client on every topic"),
    ):
        p50, p99 = median(f"{case}_p50_ns"), median(f"{case}_p99_ns")
        d50, d99 = p50 - median("none_p50_ns"), p99 - median("none_p99_ns")
        print(f"{label:<28}{p50:>8.2f}{p99:>8.2f}{d50:>+8.2f}{d99:>+8.2f}")
    if not result["client_connected"]:
        print("(the client was not installed or did not connect: run `make view-client`)")
    print(
        f"ViewTap::offer alone: p50 {result['offer_p50_ns']} ns, p99 {result['offer_p99_ns']} ns, "
        f"max {result['offer_max_ns']} ns; a clock read: p50 {result['clock_read_p50_ns']} ns, "
        f"p99 {result['clock_read_p99_ns']} ns (the floor of each timing); target: <= 5 µs added at p99"
    )
    print(
        f"items the runs' ticks dropped for the view: {result['runs_view_dropped']} "
        f"(the offer loop, far faster than the view drains: {result['offer_loop_dropped']} of 200000)"
    )


if __name__ == "__main__":
    main()
