"""``parapose emulate robot``: a scenario's plant in real time behind the actuator UDP protocol.

This module adds the ``robot`` action to the ``emulate`` command's sub-actions
(:func:`add_robot_parser`); :func:`run_robot` runs it.
"""

from __future__ import annotations

import argparse
import signal
import sys
import time
from types import FrameType
from typing import Any

from parapose.emulate.dynamixel import DynamixelEmulator
from parapose.emulate.robot import DEFAULT_BIND, DEFAULT_SCENARIO, RobotEmulator

from .common import Report, UsageError, add_common_arguments, finite_float

__all__ = ["add_robot_parser", "run_robot"]

_JOIN_POLL_S = 0.1
"""The main thread waits for the emulator thread in steps of this, s, so that signals are handled."""

_EPILOG = f"""\
Runs the plant of SCENARIO (default {DEFAULT_SCENARIO}: plant robot thesis-as-built, its actuators and
potentiometer zero offsets) at --rate Hz on absolute deadlines, at rest at its home pose, and answers
every actuator command datagram on --bind at once with an actuator state (the command's sequence, the
potentiometer angles of the latest tick, flags fault / stopped / at_limit; docs/wire-formats.md).
Commands are held from the next tick on (voltage or setpoint mode); after the first command, none for
--watchdog s holds the robot at 0 V with the stopped flag until the next. Datagrams that are not valid
commands are counted, never answered. With --pose-to the true platform pose is sent each tick as a pose
datagram (the side channel of `parapose emulate tracker`).

With --protocol dynamixel the robot is six Dynamixel XM430-W350 servos (Protocol 2.0, ids 1-6, zero at
2048 ticks) on a pseudo-terminal instead, the plant behind their position loop (docs/drives.md); the
first line is then `robot dynamixel DEVICE` (--bind and --watchdog do not apply).

The first line on stdout is `robot udp HOST:PORT` (the bound address; with --json it goes to stderr,
so that stdout carries the JSON document only). Runs until Ctrl-C, SIGTERM, SIGHUP or --duration, then prints
the counts and the tick timing (period error, lateness, compute time, overruns).

examples:
  parapose emulate robot
  parapose emulate robot --bind 127.0.0.1:0 --pose-to 127.0.0.1:9200 --duration 30 --json
  parapose emulate robot --protocol dynamixel --pose-to 127.0.0.1:9200
"""


def add_robot_parser(actions: argparse._SubParsersAction[Any]) -> argparse.ArgumentParser:
    """Add ``robot`` to the ``emulate`` command's sub-actions; returns its parser."""
    parser = actions.add_parser(
        "robot",
        help="the plant in real time behind the actuator UDP protocol",
        description="The emulated robot: a scenario's plant stepped in real time, answering actuator "
        "command datagrams over UDP.",
        epilog=_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    add_common_arguments(parser, robot=False)
    parser.add_argument(
        "--scenario",
        default=DEFAULT_SCENARIO,
        metavar="SCENARIO",
        help=f"scenario preset or .toml file whose plant is emulated (default {DEFAULT_SCENARIO})",
    )
    parser.add_argument(
        "--protocol",
        choices=["udp", "dynamixel"],
        default="udp",
        help="the actuator datagrams over UDP (default), or Dynamixel servos on a pseudo-terminal",
    )
    parser.add_argument(
        "--bind",
        default=DEFAULT_BIND,
        metavar="HOST:PORT",
        help=f"address of the actuator socket (default {DEFAULT_BIND}; port 0 = any free port)",
    )
    parser.add_argument(
        "--rate",
        type=finite_float,
        default=1000.0,
        metavar="HZ",
        help="plant steps per second (default 1000)",
    )
    parser.add_argument(
        "--pose-to", metavar="HOST:PORT", help="send the true pose each tick to this address (side channel)"
    )
    parser.add_argument(
        "--duration", type=finite_float, metavar="S", help="stop after S seconds (default: run until stopped)"
    )
    parser.add_argument(
        "--seed", type=int, help="actuator seed (spread, sensor noise, zero offsets; default: the scenario's)"
    )
    parser.add_argument(
        "--watchdog",
        type=float,
        default=0.1,
        metavar="S",
        help="hold at 0 V when no command came for S seconds (default 0.1; inf = never)",
    )
    parser.add_argument(
        "--realtime",
        action="store_true",
        help="ask for SCHED_FIFO (priority 80) and locked memory; a refusal is reported, not fatal",
    )
    parser.set_defaults(run=run_robot)
    return parser


def run_robot(args: argparse.Namespace) -> Report:
    """Run the emulator until SIGINT, SIGTERM, SIGHUP or ``args.duration``; report its counts and timing."""
    if args.duration is not None and args.duration < 0:
        raise UsageError(f"--duration {args.duration}: must be >= 0 s")
    emulator: RobotEmulator | DynamixelEmulator
    if args.protocol == "dynamixel":
        emulator = DynamixelEmulator(
            args.scenario, rate_hz=args.rate, pose_to=args.pose_to, seed=args.seed, realtime=args.realtime
        )
        first_line = f"robot dynamixel {emulator.device}"
    else:
        emulator = RobotEmulator(
            args.scenario,
            bind=args.bind,
            rate_hz=args.rate,
            pose_to=args.pose_to,
            seed=args.seed,
            watchdog_s=args.watchdog,
            realtime=args.realtime,
        )
        first_line = f"robot udp {emulator.address}"

    def on_signal(signum: int, frame: FrameType | None) -> None:
        emulator.stop()

    # A closed terminal (SIGHUP) ends it as SIGTERM does: the report is printed, the socket closed.
    previous = {sig: signal.signal(sig, on_signal) for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)}
    started = time.monotonic()
    try:
        emulator.start(args.duration)
        # Printed once the run has started: a pty, unlike a socket, has a client that opens it and
        # talks at once (the driver's first Ping waits 100 ms, a loaded machine may take longer to
        # start a thread).
        print(first_line, file=sys.stderr if args.json else sys.stdout, flush=True)
        while emulator.running:
            emulator.join(_JOIN_POLL_S)
    finally:
        emulator.stop()
        emulator.join()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    ran_s = time.monotonic() - started
    return _report(emulator, ran_s)


def _us(seconds: float) -> str:
    return f"{seconds * 1e6:.1f}"


def _report(emulator: RobotEmulator | DynamixelEmulator, ran_s: float) -> Report:
    if isinstance(emulator, DynamixelEmulator):
        return _dynamixel_report(emulator, ran_s)
    stats = emulator.stats
    data = {
        "scenario": emulator.scenario.name,
        "plant": emulator.scenario.plant.name,
        "address": emulator.address,
        "pose_to": emulator.pose_to,
        "rate_hz": emulator.rate_hz,
        "ran_s": ran_s,
        **stats,
    }
    period, lateness, compute = stats["period_error"], stats["lateness"], stats["compute"]
    lines = [
        f"robot emulator: scenario {emulator.scenario.name} (plant {emulator.scenario.plant.name}) on "
        f"{emulator.address} at {emulator.rate_hz:g} Hz for {ran_s:.2f} s",
        f"  commands {stats['commands']}, replies {stats['replies']}, "
        f"bad datagrams {stats['bad_datagrams']}, "
        f"watchdog stops {stats['watchdog_stops']}, clamped {stats['clamped_commands']}, "
        f"faulted {'yes' if stats['faulted'] else 'no'}",
        f"  ticks {stats['ticks']}: period error p50 {_us(period['p50_s'])} us, "
        f"p99 {_us(period['p99_s'])} us, "
        f"max {_us(period['max_s'])} us; lateness p99 {_us(lateness['p99_s'])} us; compute p50 "
        f"{_us(compute['p50_s'])} us, p99 {_us(compute['p99_s'])} us; overruns {stats['overruns']} "
        f"(max {_us(stats['max_overrun_s'])} us), skipped deadlines {stats['skipped_deadlines']}",
        f"  SCHED_FIFO {stats['sched_fifo']}, locked memory {stats['memory_lock']}",
    ]
    if emulator.pose_to is not None:
        lines.append(
            f"  pose datagrams to {emulator.pose_to}: {stats['pose_datagrams']} sent, "
            f"{stats['pose_errors']} failed (nobody listening yet counts as failed)"
        )
    failure = "the plant faulted (a step failed); see the counts above" if stats["faulted"] else None
    return Report(data=data, text="\n".join(lines), failure=failure)


def _dynamixel_report(emulator: DynamixelEmulator, ran_s: float) -> Report:
    stats = emulator.stats
    data = {
        "scenario": emulator.scenario.name,
        "plant": emulator.scenario.plant.name,
        "protocol": "dynamixel",
        "device": emulator.device,
        "pose_to": emulator.pose_to,
        "rate_hz": emulator.rate_hz,
        "ran_s": ran_s,
        **stats,
    }
    lines = [
        f"dynamixel emulator: scenario {emulator.scenario.name} (plant {emulator.scenario.plant.name}) on "
        f"{emulator.device} at {emulator.rate_hz:g} Hz for {ran_s:.2f} s",
        f"  packets {stats['packets']}, bad packets {stats['bad_packets']}, statuses {stats['statuses']} "
        f"({stats['error_statuses']} with an error), sync writes {stats['sync_writes']}, "
        f"faulted {'yes' if stats['faulted'] else 'no'}",
        f"  ticks {stats['ticks']}: overruns {stats['overruns']}, "
        f"skipped deadlines {stats['skipped_deadlines']}; "
        f"SCHED_FIFO {stats['sched_fifo']}",
    ]
    failure = "the plant faulted (a step failed); see the counts above" if stats["faulted"] else None
    return Report(data=data, text="\n".join(lines), failure=failure)
