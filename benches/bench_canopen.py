"""The rate the CiA 402 driver sustains with six drives on python-can's virtual bus, beside the bus-time
limit of a real 1 Mbit/s CAN bus.

Run ``python benches/bench_canopen.py [--calls N] [--duration S] [--rates 250,500,1000] [--json PATH]``.

Six emulated drives (``parapose.emulate.canopen``, in this process: a virtual bus is in-process) in
front of the robot emulator (in-process, its Rust thread at 1 kHz), and:

1. ``exchange`` called ``--calls`` times (default 2000) from the main thread, one every 2 ms: median
   and p99 of its time (write six targets into the RPDOs, send them and a SYNC, wait for the six TPDOs;
   the emulated drives' side — six RPDOs decoded, one UDP round trip to the robot, six TPDOs sent —
   runs on their notifier thread inside that time) and of the master's own part (encode + send);
2. the thesis experiment through the runtime (``run_experiment``, ``kind = "canopen"``, no tracker,
   ``--duration`` s, default 3) at each of ``--rates`` Hz, the exchange timeout 80 % of the period,
   ``safety.max_missed_replies`` 1000 so that every run goes to its end: ticks, overruns, missed
   replies, compute p50/p99 (the tick's work, the exchange included), how it ended;
3. the bus time one cycle needs at 1 Mbit/s — six RPDOs and six TPDOs of 6 data bytes, one SYNC of 0 —
   with the standard frame's bits (47 + 8·n, n data bytes) and the worst-case stuff bits (one per 4
   bits of the 34 + 8·n stuffed ones), and the rate that leaves: the physical limit beside the
   measurements.

The machine may be shared (the load average is in the JSON). This is not a test.
"""

from __future__ import annotations

import argparse
import gc
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from benchutil import machine
from canopen_setup import NODE_IDS, SCALING, actuators_section, channel, open_driver
from parapose.emulate.canopen import EmulatedDrives
from parapose.emulate.robot import RobotEmulator
from parapose.run import load_run_string, run_experiment
from runfiles import thesis_run

BITRATE = 1_000_000
PDO_BYTES = 6
"""Controlword (2) + target position (4); statusword (2) + position actual (4)."""


def frame_bits(data_bytes: int, stuffed: bool) -> int:
    """A CAN 2.0A data frame's bits on the wire, interframe space included: 47 + 8·n, plus the
    worst-case stuff bits (one after every 4 of the 34 + 8·n bits from SOF to the CRC) when ``stuffed``."""
    bits = 47 + 8 * data_bytes
    return bits + ((34 + 8 * data_bytes - 1) // 4 if stuffed else 0)


def bus_limit() -> dict[str, float]:
    """The bus time of one cycle (6 RPDO + 6 TPDO + SYNC) at 1 Mbit/s and the rate it allows."""
    figures: dict[str, float] = {}
    for name, stuffed in (("nominal", False), ("worst_case_stuffing", True)):
        bits = 12 * frame_bits(PDO_BYTES, stuffed) + frame_bits(0, stuffed)
        figures[f"{name}_bits"] = bits
        figures[f"{name}_cycle_s"] = bits / BITRATE
        figures[f"{name}_max_rate_hz"] = BITRATE / bits
    return figures


def _percentile(values: list[float], fraction: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, round(fraction * (len(ordered) - 1)))]


def exchange_times(robot: RobotEmulator, calls: int) -> dict[str, float]:
    """Median and p99 of ``exchange`` and of the master's own part, from the main thread, s."""
    bus = channel()
    with EmulatedDrives(robot.address, NODE_IDS, SCALING, channel=bus) as _drives:
        driver = open_driver(bus, 0.002, heartbeat_timeout_s=0.3)  # the tests' tolerance (a loaded machine)
        with driver:
            state = driver.read_state(0.5)
            assert state is not None, "no first state"
            targets = list(state[0])
            whole: list[float] = []
            master: list[float] = []
            for sequence in range(1, calls + 1):
                start = time.perf_counter()
                driver.exchange(sequence, "setpoint", targets, 0.02)
                whole.append(time.perf_counter() - start)
                time.sleep(0.002)
            for _ in range(calls):  # the master's part: encode the targets and send the RPDOs and SYNC
                start = time.perf_counter()
                for joint, drive in enumerate(driver.drives.nodes):
                    drive.target.raw = driver.scaling.counts(joint, targets[joint])
                    drive.rpdo.transmit()
                driver.drives.network.sync.transmit()
                master.append(time.perf_counter() - start)
                time.sleep(0.002)
            timeouts = driver.stats["timeouts"]
    return {
        "exchange_p50_s": statistics.median(whole),
        "exchange_p99_s": _percentile(whole, 0.99),
        "master_p50_s": statistics.median(master),
        "master_p99_s": _percentile(master, 0.99),
        "timeouts": timeouts,
    }


def one_run(robot: RobotEmulator, rate_hz: float, duration_s: float, out: Path) -> dict[str, Any]:
    """The thesis experiment at ``rate_hz`` through the runtime: its report's figures."""
    bus = channel()
    sections = (
        '[tracker]\nkind = "none"\n'
        f"[loop]\nrate_hz = {rate_hz}\nexchange_timeout_ms = {0.8e3 / rate_hz}\nrealtime = false\n"
        "[safety]\nmax_missed_replies = 1000\n"
        + actuators_section(bus, heartbeat_period_ms=50, heartbeat_timeout_ms=300)
    )
    run = load_run_string(thesis_run(duration_s, name="bench-canopen", sections=sections))
    with EmulatedDrives(robot.address, NODE_IDS, SCALING, channel=bus):
        result = run_experiment(run, out, figures=False)
        gc.collect()
    report = result.report
    result.log_path.unlink(missing_ok=True)
    timing = report["timing"]
    return {
        "rate_hz": rate_hz,
        "stop": report["stop"]["name"],
        "driver_error": report["actuators"]["driver_error"],
        "ticks": timing["ticks"],
        "overruns": timing["overruns"],
        "missed_replies": report["missed_replies"],
        "compute_p50_s": timing["compute"]["p50_s"],
        "compute_p99_s": timing["compute"]["p99_s"],
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=2000, help="exchanges timed from the main thread")
    parser.add_argument("--duration", type=float, default=3.0, help="trajectory of each run, s")
    parser.add_argument("--rates", default="250,500,1000", help="loop rates of the runs, Hz")
    parser.add_argument("--json", type=Path, help="write the figures here")
    args = parser.parse_args()
    us = 1e6
    limit = bus_limit()
    print(
        f"bus limit at 1 Mbit/s, 6 RPDO + 6 TPDO (6 bytes) + SYNC: {limit['nominal_bits']:.0f} bits "
        f"({limit['nominal_cycle_s'] * us:.0f} us, {limit['nominal_max_rate_hz']:.0f} Hz) nominal, "
        f"{limit['worst_case_stuffing_bits']:.0f} bits ({limit['worst_case_stuffing_cycle_s'] * us:.0f} us, "
        f"{limit['worst_case_stuffing_max_rate_hz']:.0f} Hz) with worst-case stuffing",
        flush=True,
    )
    with RobotEmulator(bind="127.0.0.1:0") as robot:
        direct = exchange_times(robot, args.calls)
        p50, p99 = direct["exchange_p50_s"] * us, direct["exchange_p99_s"] * us
        print(
            f"exchange from the main thread ({args.calls} calls): p50 {p50:.0f} us, p99 {p99:.0f} us, "
            f"{direct['timeouts']} timeouts (20 ms); the master's encode + send "
            f"p50 {direct['master_p50_s'] * us:.0f} us, p99 {direct['master_p99_s'] * us:.0f} us",
            flush=True,
        )
        runs = []
        with tempfile.TemporaryDirectory(prefix="bench-canopen-") as folder:
            for rate in (float(r) for r in args.rates.split(",")):
                run = one_run(robot, rate, args.duration, Path(folder) / f"{rate:g}")
                runs.append(run)
                print(
                    f"{rate:6.0f} Hz: {run['stop']}, {run['ticks']} ticks, {run['overruns']} overruns, "
                    f"{run['missed_replies']} missed replies, compute p50 {run['compute_p50_s'] * us:.0f} us "
                    f"p99 {run['compute_p99_s'] * us:.0f} us"
                    + (f" ({run['driver_error']})" if run["driver_error"] else ""),
                    flush=True,
                )
    if args.json:
        data = {"bus_limit": limit, "exchange": direct, "runs": runs, "machine": machine()}
        args.json.write_text(json.dumps(data, indent=2) + "\n", encoding="utf-8")


if __name__ == "__main__":
    main()
